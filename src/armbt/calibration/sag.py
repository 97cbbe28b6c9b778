"""The error model and its inverse: the torque each joint holds against gravity, the sag it causes, where
the marker is predicted for encoder angles, and the joint limits in the calibrated model's angles."""

from __future__ import annotations

import numpy as np

from ..kinematics import fk_batch, joint_frames, stretched_level
from .data import ArmCalibration

GRAVITY = 9.81

def holding_torques(model, q) -> np.ndarray:
    """The torque (N m) each joint's servo holds against gravity at ``q`` (n,) or (N, n) -> the same shape, from
    the model's link masses as point masses halfway along each link (upper arm, forearm, wrist, gripper) -- a real
    arm's calibration cannot know more, and the compliance fit absorbs the rest.

    Batched: a calibrated arm converts every sample of every trajectory through it (one pose at a time this was
    two thirds of an event's computing)."""
    q = np.asarray(q, dtype=float)
    Q = q.reshape(-1, model.n)
    F = joint_frames(model, Q)  # (N, n + 1, 4, 4); frame n is the gripper (fk)
    shoulder, elbow, wrist = (F[:, j, :3, 3] for j in (model.shoulder, model.elbow, model.wrist))
    grip, approach = F[:, -1, :3, 3], F[:, -1, :3, 1]
    masses = model.link_masses or {}
    loads = [  # (mass, centre) from the shoulder out: joint j carries loads j-1 onwards
        (masses.get("upper_arm", 0.0), 0.5 * (shoulder + elbow)),
        (masses.get("forearm", 0.0), 0.5 * (elbow + wrist)),
        (masses.get("wrist", 0.0), wrist + 0.0325 * approach),
        (masses.get("gripper", 0.0), grip - 0.05 * approach),
    ]
    # the pitch joints a gravity load bends (shoulder, elbow, wrist angle); waist and rolls carry none
    axes = ((model.shoulder, shoulder), (model.elbow, elbow), (model.wrist, wrist))
    # the pitch axes are horizontal, perpendicular to the arm's plane: along the waist-turned x axis (c, s, 0);
    # the torque of a weight (0, 0, -m g) at lever l about it is (l x (0, 0, -m g)) . axis = m g (s l_x - c l_y)
    c, s_ = np.cos(Q[:, 0]), np.sin(Q[:, 0])
    tau = np.zeros_like(Q)
    for rank, (j, origin) in enumerate(axes):
        sign = np.sign(model.S[0, j])
        for k, (m, centre) in enumerate(loads):
            if m == 0.0 or k < rank:  # load k is moved by the rank-th pitch joint only if it is distal to it
                continue
            lever = centre - origin
            tau[:, j] -= sign * m * GRAVITY * (s_ * lever[:, 0] - c * lever[:, 1])
    return tau.reshape(q.shape)


def sag(model, q, compliance: float) -> np.ndarray:
    """How far each joint's output droops below its motor at ``q`` (n,) or (N, n) (rad):
    ``-compliance x holding torque``."""
    q = np.asarray(q, dtype=float)
    if compliance == 0.0:
        return np.zeros_like(q)
    return -compliance * holding_torques(model, q)


def predicted_marker(model, q_encoder, offsets, compliance, marker_offset, torques=None) -> np.ndarray:
    """(N, 3) world marker positions predicted for encoder angles (N, n) under the error model.

    ``torques`` (N, n): the holding torques at each pose, if already known -- the fit evaluates them once at
    the measured angles (an offset of a degree changes them by about 2 %, the sag by a hundredth of that)."""
    q = np.asarray(q_encoder, dtype=float) - offsets
    if compliance:
        if torques is None:
            torques = holding_torques(model, q)
        q = q - compliance * np.asarray(torques)
    T = fk_batch(model, q)
    return np.einsum("nij,j->ni", T[:, :3, :3], marker_offset) + T[:, :3, 3]


#: how far above the empty arm's largest gravity torque a joint's may go (a carried block, the model's masses
#: being estimates): the margin of :func:`sag_torque_bounds`
SAG_TORQUE_MARGIN = 1.25


def sag_torque_bounds(model) -> np.ndarray:
    """N m per joint, above any gravity torque the joint holds: ``SAG_TORQUE_MARGIN`` x the torque with the arm
    stretched out level (upper arm and forearm horizontal, wrist straight), where every pitch joint's lever is
    longest (on the RX200 model: shoulder 1.81, elbow 0.67, wrist 0.11 N m)."""
    return SAG_TORQUE_MARGIN * np.abs(holding_torques(model, stretched_level(model)))


def model_limits(model, calibration: ArmCalibration) -> np.ndarray:
    """The joint limits in the calibrated model's angles: the servos enforce theirs on the encoder angles, and
    ``q_encoder = q_model + offset`` (plus the sag's few tenths of a degree on the pitch joints) -- a planner
    keeping the nominal limits may ask for the waist at exactly -180 deg, which an offset of -0.02 deg puts past
    the encoder's limit, and the servo refuses it. The sag's room is each joint's own (:func:`sag_torque_bounds`):
    one bound for all, the shoulder's, would take 0.8 deg off the wrist's range, which a rainbow line's far slot
    needs (its wrist just inside the nominal limit)."""
    limits = np.asarray(model.joint_limits, dtype=float) - np.asarray(calibration.offsets, dtype=float)[:, None]
    room = calibration.compliance * sag_torque_bounds(model)
    return np.stack([limits[:, 0] + room, limits[:, 1] - room], axis=1)

