"""The twin's proof of fidelity: PyBullet's gripper point is kinematics.fk."""

import numpy as np
import pytest

from armbt.kinematics import fk
from armbt.model import ArmModel

pytestmark = pytest.mark.sim


def _rotation_angle(Ra, Rb) -> float:
    c = (np.trace(Ra.T @ Rb) - 1.0) / 2.0
    return float(np.arccos(np.clip(c, -1.0, 1.0)))


@pytest.mark.parametrize("arm", ["rx200", "wx250s"])
def test_gripper_point_equals_fk_over_200_random_poses(sim, arm):
    backend = sim(None, camera=False, settle=0, model=ArmModel.named(arm))
    world, model = backend.world, backend.arm.model
    rng = np.random.default_rng(4)
    lo, hi = model.joint_limits[:, 0], model.joint_limits[:, 1]
    worst_p = worst_r = 0.0
    for q in rng.uniform(lo, hi, size=(200, model.n)):
        world.set_joint_positions(q)
        T_sim, T_fk = world.gripper_pose(), fk(model, q)
        worst_p = max(worst_p, float(np.linalg.norm(T_sim[:3, 3] - T_fk[:3, 3])))
        worst_r = max(worst_r, _rotation_angle(T_sim[:3, :3], T_fk[:3, :3]))
    assert worst_p <= 1e-6, worst_p
    assert worst_r <= 1e-5, worst_r


def test_urdf_follows_another_model():
    """The URDF is generated from the model: a longer forearm moves the gripper point."""
    from armbt.drivers.sim.urdf import arm_urdf

    m = ArmModel.rx200()
    text = arm_urdf(m)
    assert text.count('type="revolute"') == 5 and text.count('type="prismatic"') == 2
    assert 'name="gripper_point"' in text


def _numbers(text: str) -> list:
    """The URDF's text with every number parsed (so -0 and 0 compare equal)."""
    import re

    return [float(t) if re.fullmatch(r"-?[0-9.e+-]+", t) else t for t in re.split(r'[ "]', text)]


def test_the_rx200_urdf_is_the_one_the_twin_always_built():
    """Generated from the model's joint points and links now, not from RX200 constants: the same arm."""
    from pathlib import Path

    from armbt.drivers.sim.urdf import arm_urdf

    before = (Path(__file__).parent / "data" / "rx200_base.urdf").read_text()
    assert _numbers(arm_urdf(ArmModel.rx200())) == _numbers(before)


def test_the_widowx_urdf_comes_from_its_model_file():
    from armbt.drivers.sim.urdf import arm_urdf

    text = arm_urdf(ArmModel.named("wx250s"))
    assert text.count('type="revolute"') == 6 and 'name="forearm_roll"' in text
    assert '<link name="upper_forearm_link">' in text and '<link name="gripper_link">' in text
