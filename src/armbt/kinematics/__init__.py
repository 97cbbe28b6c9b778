"""Kinematics of the seed report (§III forward, §IV inverse) as pure functions of plain arrays.

Every function takes an :class:`armbt.model.ArmModel` and numbers; nothing here has state or does I/O.
Each has a scalar form and a batched form over a leading axis of N poses.

One module a part: :mod:`.rotations` (rotations, Euler ZXY), :mod:`.forward` (§III), :mod:`.candidates`
(the IK candidate set and the choice among them), :mod:`.inverse` (§IV, the geometric solver) and
:mod:`.numeric` (damped least squares for other arms). The names below are the package's interface.
"""

from .candidates import DEFAULT_PSIS, IKSolutions, choose
from .forward import approach_pitch, base_box, exp_twist, fk, fk_batch, fk_poe, joint_frames, stretched_level
from .inverse import ik, ik_batch, ik_each, ik_pose, pose_targets, solve
from .numeric import elbow_up, ik_numeric
from .rotations import (
    CUBE_SYMMETRY,
    euler_zxy,
    euler_zxy_batch,
    fold_angle,
    rot_x,
    rot_y,
    rot_z,
    rotation_zxy,
    rotation_zxy_batch,
    square_rolls,
    wrap_angle,
)

__all__ = [
    "DEFAULT_PSIS", "IKSolutions", "choose", "approach_pitch", "base_box", "exp_twist", "fk", "fk_batch", "fk_poe",
    "joint_frames", "stretched_level", "ik", "ik_batch", "ik_each", "ik_pose", "pose_targets", "solve", "elbow_up",
    "ik_numeric", "CUBE_SYMMETRY", "euler_zxy", "euler_zxy_batch", "fold_angle", "rot_x", "rot_y", "rot_z",
    "rotation_zxy", "rotation_zxy_batch", "square_rolls", "wrap_angle",
]
