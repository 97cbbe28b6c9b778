"""One safety check for the twin and the arm: the same motion or tree is refused by both, in the same words."""

import math

import numpy as np
import pytest

pytest.importorskip("pybullet")

from rx200_helpers import assert_refused_alike, line  # noqa: E402

from armbt.drivers import open_backend  # noqa: E402
from armbt.drivers.base import JointTrajectory  # noqa: E402
from armbt.drivers.safety import UnsafeMotion  # noqa: E402

ZERO = np.zeros(5)
UNSAFE = {
    "below the board": line(ZERO, [0.0, 1.2, -0.3, -1.3, 0.0], 4.0),
    "too fast": line(ZERO, [0, 0, 0, 0, 1.5], 0.2),
    "joint limit": line(ZERO, np.radians([0, 0, 120, 0, 0]), 5.0),
    "not a number": JointTrajectory([0.0, 1.0], [ZERO, np.full(5, np.nan)]),
    "far from the present pose": line([0.5, 0, 0, 0, 0], [0.6, 0, 0, 0, 0], 1.0),
}


@pytest.fixture
def twin():
    backend = open_backend("sim", scene=None, camera=False, start_pose="home")
    yield backend
    backend.close()


@pytest.mark.parametrize("case", list(UNSAFE))
def test_the_twin_refuses_what_the_arm_refuses(arm, emu, twin, case):
    with pytest.raises(UnsafeMotion) as on_arm:
        arm.execute(UNSAFE[case])
    with pytest.raises(UnsafeMotion) as in_twin:
        twin.arm.execute(UNSAFE[case])
    assert str(in_twin.value) == str(on_arm.value)
    assert not any(s.torque for s in emu.servos.values())  # the arm never even turned torque on


def test_a_tree_refused_on_the_arm_is_refused_identically_in_the_twin(tmp_path, emu):
    assert_refused_alike(tmp_path, emu.port)
    assert math.isclose(abs(emu.present(2) - 2048), 0, abs_tol=3)  # the arm never left home
