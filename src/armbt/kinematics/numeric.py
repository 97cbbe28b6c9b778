"""Numeric inverse kinematics: damped least squares on :func:`~armbt.kinematics.forward.joint_frames`, for
arms the seed's §IV does not fit (the same candidates, in the same order, as the geometric solver)."""

from __future__ import annotations

import math
from typing import NamedTuple, Sequence

import numpy as np

from ..model import ArmModel
from .candidates import IKSolutions, as_psis, candidate_labels, is_vertical
from .forward import joint_frames
from .rotations import CUBE_SYMMETRY, PI, rotation_zxy_batch, wrap_angle

NUMERIC_STEPS = 40
#: a candidate is reached when the gripper point is this close (m) and the gripper frame this close (rad)
NUMERIC_TOLERANCE = 1e-10
#: damping lambda of the least-squares step (keeps the step finite at singular poses)
NUMERIC_DAMPING = 1e-3
#: a step must shrink the pose error below this fraction of the last one, or the candidate is given up
NUMERIC_PROGRESS = 0.9


class _Planar(NamedTuple):
    """The arm's in-plane geometry at home, read off its joint points: the planar guess's constants."""

    shoulder_yz: np.ndarray  # (2,) the shoulder's point
    link1: tuple[float, float]  # (length, home angle) shoulder -> elbow
    link2: tuple[float, float]  # (length, home angle) elbow -> wrist pitch point
    grip: np.ndarray  # (2,) wrist pitch point -> gripper point at home (y, z)
    signs: tuple[float, float, float]  # +-1: joint angle -> turn about +x, shoulder / elbow / wrist
    roll_sign: float  # +-1: the wrist roll's angle -> turn about +y


def _planar(model: ArmModel) -> _Planar:
    return model.cached("planar_geometry", _compute_planar)


def _compute_planar(model: ArmModel) -> _Planar:
    P = model.joint_points
    sh, el, wr = model.shoulder, model.elbow, model.wrist
    u1, u2 = P[el, 1:] - P[sh, 1:], P[wr, 1:] - P[el, 1:]
    return _Planar(P[sh, 1:].copy(), (math.hypot(*u1), math.atan2(u1[1], u1[0])),
                   (math.hypot(*u2), math.atan2(u2[1], u2[0])), model.M[1:3, 3] - P[wr, 1:],
                   tuple(float(np.sign(model.S[0, j])) for j in (sh, el, wr)), float(np.sign(model.S[1, model.roll])))


def _lateral(model: ArmModel) -> tuple[float, float, float] | None:
    """(x of the roll axis, x and z of the gripper point from it at home): what puts the gripper point beside
    the arm's plane as the roll turns; None when it stays in the plane (every shipped arm but the SO-101)."""
    def compute(m: ArmModel):
        P = m.joint_points[m.roll]
        o = m.M[:3, 3] - P
        values = (float(P[0]), float(o[0]), float(o[2]))
        return None if max(abs(v) for v in (values[0], values[1])) < 1e-9 and abs(o[2]) < 1e-9 else values
    return model.cached("lateral_offset", compute)


def _planar_guess(model: ArmModel, heading, pitch, roll, target, up) -> np.ndarray:
    """(M, n) starting joint angles: the waist at ``heading``, the shoulder-elbow pair by the law of
    cosines on the links between the joint points (the seed's §IV triangle, for any arm of this
    family), the wrist pitch making up ``pitch``, the wrist roll at ``roll``, every other joint 0."""
    g = _planar(model)
    c, s = np.cos(heading), np.sin(heading)
    Y = -s * target[:, 0] + c * target[:, 1]  # the target in the vertical plane the waist faces
    Z = target[:, 2]
    cp, sp = np.cos(pitch), np.sin(pitch)
    wy = Y - (cp * g.grip[0] - sp * g.grip[1]) - g.shoulder_yz[0]  # wrist pitch point from the shoulder
    wz = Z - (sp * g.grip[0] + cp * g.grip[1]) - g.shoulder_yz[1]
    (L1, phi1), (L2, phi2) = g.link1, g.link2
    cos_b = np.clip((wy * wy + wz * wz - L1 * L1 - L2 * L2) / (2.0 * L1 * L2), -1.0, 1.0)
    beta = np.where(up, -1.0, 1.0) * np.arccos(cos_b)  # link 2's turn from link 1: negative = elbow up
    a1 = np.arctan2(wz, wy) - np.arctan2(L2 * np.sin(beta), L1 + L2 * np.cos(beta)) - phi1
    a2 = beta + phi1 - phi2
    q = np.zeros((len(target), model.n))
    q[:, 0] = heading
    q[:, model.shoulder] = g.signs[0] * a1
    q[:, model.elbow] = g.signs[1] * a2
    q[:, model.wrist] = g.signs[2] * (pitch - a1 - a2)
    q[:, model.roll] = g.roll_sign * (roll - model.roll_zero)
    return wrap_angle(q)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b over the last axis (3, same shapes): np.cross's products and differences, in its order (the same
    numbers), without its axis bookkeeping, which costs more than the products for the solver's small arrays."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def elbow_up(model: ArmModel, q) -> np.ndarray:
    """True where the elbow at ``q`` (..., n) bends up: link 2 (elbow -> wrist pitch point) turned from
    link 1 (shoulder -> elbow) clockwise about the arm's pitch axis, as at home. The geometric
    solver's elbow-up candidates (beta > 0 in seed §IV) are exactly these (the tests check it)."""
    F = joint_frames(model, q)
    o = F[..., :, :3, 3]
    d1 = o[..., model.elbow, :] - o[..., model.shoulder, :]
    d2 = o[..., model.wrist, :] - o[..., model.elbow, :]
    heading = np.asarray(q, dtype=float)[..., 0]
    axis = np.stack([np.cos(heading), np.sin(heading), np.zeros_like(heading)], axis=-1)  # +x turned by the waist
    return np.einsum("...i,...i->...", _cross(d1, d2), axis) < 0.0


def _rotation_error(R_target: np.ndarray, R: np.ndarray) -> np.ndarray:
    """(M, 3) the rotation vector of R_target R^T (space frame): log of the remaining turn."""
    E = R_target @ np.swapaxes(R, -1, -2)
    v = 0.5 * np.stack([E[:, 2, 1] - E[:, 1, 2], E[:, 0, 2] - E[:, 2, 0], E[:, 1, 0] - E[:, 0, 1]], axis=1)
    sin_a = np.linalg.norm(v, axis=1)
    cos_a = 0.5 * (np.trace(E, axis1=1, axis2=2) - 1.0)
    angle = np.arctan2(sin_a, cos_a)
    scale = np.where(sin_a > 1e-12, angle / np.maximum(sin_a, 1e-300), 1.0)
    return v * scale[:, None]


def _dls(model: ArmModel, q: np.ndarray, p_target: np.ndarray, R_target: np.ndarray):
    """Damped least squares from ``q`` (M, n) to the gripper poses: (q, reached (M,))."""
    w = model.S[:3]
    damping = NUMERIC_DAMPING ** 2 * np.eye(6)
    reached = np.zeros(len(q), dtype=bool)
    active = np.arange(len(q))
    last = np.full(len(q), np.inf)
    for _ in range(NUMERIC_STEPS + 1):
        F = joint_frames(model, q[active])
        p = F[:, -1, :3, 3]
        err = np.concatenate([p_target[active] - p, _rotation_error(R_target[active], F[:, -1, :3, :3])], axis=1)
        size = np.linalg.norm(err, axis=1)
        done = (np.linalg.norm(err[:, :3], axis=1) < NUMERIC_TOLERANCE) & \
               (np.linalg.norm(err[:, 3:], axis=1) < NUMERIC_TOLERANCE)
        reached[active[done]] = True
        # a step that no longer shrinks the error has found the nearest pose there is: out of reach
        keep = ~done & (size < NUMERIC_PROGRESS * last[active])
        last[active] = size
        active, F, p, err = active[keep], F[keep], p[keep], err[keep]
        if not len(active):
            break
        axes = np.einsum("mjab,bj->mja", F[:, :-1, :3, :3], w)  # each joint's axis in the world
        lever = p[:, None, :] - F[:, :-1, :3, 3]
        J = np.concatenate([_cross(axes, lever), axes], axis=2).transpose(0, 2, 1)  # (m, 6, n)
        JJt = J @ J.transpose(0, 2, 1) + damping
        q[active] += (J.transpose(0, 2, 1) @ np.linalg.solve(JJt, err[:, :, None]))[:, :, 0]
    return q, reached


def ik_numeric(model: ArmModel, positions, psis: Sequence[float] | float | None = None, *, block_yaw=None,
               roll=None, eta: float = 0.0, yaw_symmetry: float = CUBE_SYMMETRY) -> IKSolutions:
    """:func:`ik_batch`'s candidates for any arm of the model family, by damped least squares.

    Each candidate asks for the gripper pose the geometric solver's would have -- position, and the
    frame ``Rz(theta1) Rx(psi) Ry(theta5)`` (front) or ``Rz(theta1 + pi) Rx(pi - psi) Ry(theta5')``
    (over the top) with theta5 from ``roll`` (one for all targets, or one per target) / ``block_yaw`` as
    in :func:`ik` -- starting from :func:`_planar_guess` on the candidate's elbow branch. ``reachable``: the
    step converged to that pose on that branch (joint limits aside, as the seed's flag); ``within_limits`` as
    :func:`ik`.
    """
    P = np.asarray(positions, dtype=float).reshape(-1, 3)
    N = len(P)
    psis_t = as_psis(psis)
    psi_lab, up_lab, flip_lab = candidate_labels(psis_t)
    K = len(psi_lab)
    theta1 = np.arctan2(-P[:, 0], P[:, 1])
    flip = np.where(theta1 > 0.0, theta1 - PI, theta1 + PI)
    heading = np.where(flip_lab[None, :], flip[:, None], theta1[:, None])  # (N, K)
    pitch = np.where(flip_lab, PI - psi_lab, psi_lab)[None, :].repeat(N, axis=0)
    t5 = np.zeros((N, K))
    if roll is not None and np.ndim(roll) == 0:
        t5[:] = np.where(flip_lab, wrap_angle(float(roll) - PI), wrap_angle(float(roll)))
    elif roll is not None:  # one roll per target, each wrapped as a lone one is (the same bits as asked alone)
        for row, r in enumerate(roll):
            t5[row] = np.where(flip_lab, wrap_angle(float(r) - PI), wrap_angle(float(r)))
    planar = len(model.pitch_joints) + 2 == model.n  # nothing but waist, pitch joints and the roll
    lateral = _lateral(model) if planar else None
    for _ in range(3 if lateral is not None else 1):
        if lateral is not None:
            # a gripper point off the arm's plane (the SO-101's, 7.9 mm off its roll axis): the waist turns by
            # asin(d / r) so that the point, d beside the plane, lies on the target (r sin(h - theta1) = d)
            x0, ox, oz = lateral
            a = t5 - model.roll_zero
            d = x0 + np.cos(a) * ox + np.sin(a) * oz
            r = np.maximum(np.hypot(P[:, 0], P[:, 1]), 1e-9)[:, None]
            shift = np.arcsin(np.clip(d / r, -1.0, 1.0))
            heading = wrap_angle(np.where(flip_lab[None, :], flip[:, None] - shift, theta1[:, None] + shift))
        if roll is None and block_yaw is not None:
            yaw = np.broadcast_to(np.asarray(block_yaw, dtype=float), (N,))
            half = 0.5 * yaw_symmetry
            vertical = np.array([is_vertical(p) for p in psi_lab])
            # the smallest turn of the roll joint (whose zero is the frame's roll_zero) that squares the jaws
            folded = model.roll_zero + half - np.mod(half - (heading - yaw[:, None] - model.roll_zero), yaw_symmetry)
            t5[:, vertical] = folded[:, vertical]
    target = np.repeat(P[:, None, :], K, axis=1)
    if eta:  # the seed's gravity adjustment moves the wrist, and so the gripper point, back by eta r^2
        reach = np.linalg.norm(_planar(model).grip)
        r = np.hypot(P[:, 0], P[:, 1])[:, None] - reach * np.cos(psi_lab)[None, :]
        shift = eta * r * r
        outward = np.stack([-np.sin(theta1), np.cos(theta1)], axis=1)[:, None, :]
        target[:, :, :2] -= shift[:, :, None] * np.cos(psi_lab)[None, :, None] * outward
        target[:, :, 2] -= shift * np.sin(psi_lab)[None, :]
    angles = np.stack([heading, pitch, t5], axis=-1).reshape(-1, 3)
    R_target = rotation_zxy_batch(angles)
    flat_target = target.reshape(-1, 3)
    up = np.broadcast_to(up_lab, (N, K)).reshape(-1)
    q0 = _planar_guess(model, heading.reshape(-1), pitch.reshape(-1), t5.reshape(-1), flat_target, up)
    q, reached = _dls(model, q0, flat_target, R_target)
    q = wrap_angle(q)
    reached &= elbow_up(model, q) == up  # converged, but onto the other branch: not this candidate
    return IKSolutions(
        q=q.reshape(N, K, model.n),
        psi=np.broadcast_to(psi_lab, (N, K)),
        elbow_up=np.broadcast_to(up_lab, (N, K)),
        flipped=np.broadcast_to(flip_lab, (N, K)),
        reachable=reached.reshape(N, K),
        within_limits=model.within_limits(q).reshape(N, K),
    )


