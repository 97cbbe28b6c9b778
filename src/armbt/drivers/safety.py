"""The one motion safety check every backend runs before it moves (the twin and the real arm alike).

:func:`check_motion` refuses a joint trajectory -- raising :class:`UnsafeMotion`, before anything moves
or any byte is sent, never clamping -- when it

* is malformed (not one column per joint of the model) or holds NaN / infinite values;
* leaves the model's joint limits at any sample;
* turns any joint faster than its velocity limit (capped at ``velocity_limit``) between samples;
* puts any gripper point (wrist, gripper body, gripper point, fingertips, both finger tips) below the
  board plus ``fingertip_margin``, checked by FK along the path every 0.02 rad -- of the angles the arm
  will really reach when an arm calibration says how they differ from the encoder angles commanded
  (``calibrated``): a nominal FK of a calibrated arm's commands is off by the very error it corrects.
  A path that starts inside the margin (a place left the arm a little lower than planned: a real arm
  never ends exactly where it was sent) may leave it, never going lower than it starts, and never
  below half the margin;
and :func:`check_start` refuses one that starts more than ``start_tolerance`` away from the arm's
present joint angles (a backend reads them after the first check passed: a refused path costs no bus
traffic at all).

The limits are :class:`SafetyLimits`; the RX200 calibration's ``safety:`` block overrides its defaults.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from ..errors import ArmbtError
from ..kinematics import joint_frames
from ..model import ArmModel
from .base import JointTrajectory


class UnsafeMotion(ArmbtError):
    """A commanded motion breaks a limit (joint, velocity, board, start): refused, nothing was sent."""


@dataclass(frozen=True)
class SafetyLimits:
    """What :func:`check_motion` allows beyond the model's joint and velocity limits (SI units)."""

    velocity_limit: float = math.pi  # rad/s, every joint (the vendor's cap: 131 x 0.229 rpm)
    velocity_tolerance: float = 1.02  # allowed ratio over the limit (sampling round-off)
    board_z: float = 0.0  # the board plane, m
    fingertip_margin: float = 0.010  # every gripper point stays this far above the board, m
    finger_length: float = 0.0  # fingertips beyond the gripper point along the gripper axis, m
    start_tolerance: float = 0.10  # rad: the first sample is this close to the present pose

    @classmethod
    def from_dict(cls, data: dict) -> "SafetyLimits":
        """Defaults overridden by the known keys of ``data`` (other keys belong to someone else)."""
        known = {f.name for f in fields(cls)}
        return cls(**{k: float(v) for k, v in data.items() if k in known})


def gripper_points(model: ArmModel, q, *, finger_length: float, half_width: float | None = None) -> np.ndarray:
    """(N, 6, 3): wrist pitch point, mid gripper, gripper point, fingertip centre, both finger tips."""
    F = joint_frames(model, np.atleast_2d(q))
    T = F[:, -1]
    p = T[:, :3, 3]
    approach = T[:, :3, 1]  # the gripper points along the tool y axis (M has identity rotation, +y)
    lateral = T[:, :3, 0]  # fingers slide along the tool x axis
    half = model.gripper_max / 2.0 if half_width is None else half_width
    wrist = F[:, model.wrist, :3, 3]
    tip = p + finger_length * approach
    return np.stack([wrist, 0.5 * (wrist + p), p, tip, tip + half * lateral, tip - half * lateral], axis=1)


def check_motion(model: ArmModel, limits: SafetyLimits, trajectory: JointTrajectory, calibrated=None) -> None:
    """Raise :class:`UnsafeMotion` if ``trajectory`` breaks any check of this module (see its doc).

    ``calibrated`` maps commanded (encoder) angles (N, n) to the angles whose FK is where the gripper really
    goes (:attr:`armbt.drivers.base.Arm.calibrated`); the joint and speed limits stay on the commands."""
    Q = np.asarray(trajectory.positions, dtype=float)
    t = np.asarray(trajectory.times, dtype=float)
    names = list(model.joint_names)
    if Q.ndim != 2 or Q.shape[1] != model.n:
        raise UnsafeMotion(f"a trajectory for the {model.name} has {model.n} joint columns, got shape {Q.shape}")
    if not np.all(np.isfinite(Q)) or not np.all(np.isfinite(t)):
        raise UnsafeMotion("trajectory contains NaN or infinite values")
    _check_joint_limits(model, Q, names)
    _check_speed(model, limits, Q, t, names)
    _check_board(model, limits, Q, calibrated)


def check_start(model: ArmModel, limits: SafetyLimits, trajectory: JointTrajectory, present,
                commanded=None) -> None:
    """Raise :class:`UnsafeMotion` unless ``trajectory`` starts within ``start_tolerance`` of where the arm is:
    ``commanded`` -- where a trajectory still running puts the joints now -- when there is one (a trajectory
    that takes a moving arm over continues its command; the joints lag it by the servos' following error),
    else the ``present`` joints."""
    reference = present if commanded is None else commanded
    gap = np.abs(np.asarray(trajectory.positions, dtype=float)[0] - np.asarray(reference, dtype=float))
    if np.max(gap) > limits.start_tolerance:
        j = int(np.argmax(gap))
        raise UnsafeMotion(f"refused: the trajectory starts {math.degrees(gap[j]):.1f} deg away from the present "
                           f"{model.joint_names[j]} angle (tolerance {math.degrees(limits.start_tolerance):.1f} "
                           f"deg); plan from the present pose (nothing was sent)")


def _check_joint_limits(model: ArmModel, Q: np.ndarray, names: list[str]) -> None:
    lo, hi = model.joint_limits[:, 0], model.joint_limits[:, 1]
    bad = (Q < lo - 1e-9) | (Q > hi + 1e-9)
    if bad.any():
        k, j = map(int, np.argwhere(bad)[0])
        raise UnsafeMotion(
            f"refused: sample {k} puts {names[j]} at {math.degrees(Q[k, j]):.1f} deg, outside its limits "
            f"[{math.degrees(lo[j]):.0f}, {math.degrees(hi[j]):.0f}] deg (nothing was sent)")


def _check_speed(model: ArmModel, limits: SafetyLimits, Q: np.ndarray, t: np.ndarray, names: list[str]) -> None:
    if len(t) < 2:
        return
    vmax = np.minimum(model.velocity_limits, limits.velocity_limit)
    dq = np.abs(np.diff(Q, axis=0))
    dt = np.diff(t)
    with np.errstate(divide="ignore", invalid="ignore"):
        v = np.where(dt[:, None] > 0, dq / dt[:, None], np.where(dq > 1e-9, np.inf, 0.0))
    over = v > vmax * limits.velocity_tolerance
    if over.any():
        k, j = map(int, np.argwhere(over)[0])
        raise UnsafeMotion(
            f"refused: {names[j]} would turn at {v[k, j]:.2f} rad/s between t={t[k]:.3f} and {t[k + 1]:.3f} s, "
            f"above its limit {vmax[j]:.2f} rad/s (nothing was sent)")


def _check_board(model: ArmModel, limits: SafetyLimits, Q: np.ndarray, calibrated=None) -> None:
    # densify so no segment jumps over a dip below the board
    dense = [Q[:1]]
    for a, b in zip(Q[:-1], Q[1:]):
        n = max(1, int(math.ceil(float(np.max(np.abs(b - a))) / 0.02)))
        w = np.linspace(0.0, 1.0, n + 1)[1:, None]
        dense.append(a + w * (b - a))
    D = np.concatenate(dense)
    if calibrated is not None:
        D = calibrated(D)  # batched: (N, n) encoder angles -> model angles
    z = gripper_points(model, D, finger_length=limits.finger_length)[:, :, 2]
    floor = limits.board_z + limits.fingertip_margin
    # from inside the margin, the way out: no sample lower than the start (harsh realism: the look after a
    # small block's release started 0.04 mm inside it and was refused -- event1-l2 seeds 4, 17)
    floor = max(min(floor, float(z[0].min()) - 1e-4), limits.board_z + 0.5 * limits.fingertip_margin)
    if np.any(z < floor):
        k = int(np.argmin(z.min(axis=1)))
        which = ["wrist", "gripper body", "gripper point", "fingertip", "finger", "finger"][int(np.argmin(z[k]))]
        raise UnsafeMotion(
            f"refused: the {which} would reach z = {1000 * z[k].min():.1f} mm at q = "
            f"{np.round(np.degrees(D[k]), 1).tolist()} deg, below the board plus margin "
            f"({1000 * floor:.1f} mm) (nothing was sent)")
