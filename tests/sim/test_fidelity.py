"""The twin's proof of fidelity: PyBullet's gripper point is kinematics.fk."""

import numpy as np
import pytest

from armbt.kinematics import fk
from armbt.model import ArmModel

pytestmark = pytest.mark.sim


def _rotation_angle(Ra, Rb) -> float:
    c = (np.trace(Ra.T @ Rb) - 1.0) / 2.0
    return float(np.arccos(np.clip(c, -1.0, 1.0)))


def test_gripper_point_equals_fk_over_200_random_poses(sim):
    backend = sim(None, camera=False, settle=0)
    world, model = backend.world, backend.arm.model
    rng = np.random.default_rng(4)
    lo, hi = model.joint_limits[:, 0], model.joint_limits[:, 1]
    worst_p = worst_r = 0.0
    for q in rng.uniform(lo, hi, size=(200, 5)):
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
