"""Forward kinematics
    :func:`fk_poe` is §III literally: ``T(q) = prod_i exp([S_i] theta_i) M`` with Rodrigues' formula.
    :func:`joint_frames` is the same product batched over any leading shape, stopped after every
    joint: each joint's frame and the gripper's -- the one chain the clearance model, the trace, the
    safety check, the URDF and the numeric IK follow. :func:`fk` / :func:`fk_batch` compute the
    gripper's in closed form for arms of the RX200's shape (waist about z, three pitch axes parallel
    to x, a wrist roll about y): the pitch joints compose into a planar chain, so
    ``R = Rz(t1) Rx(pitch) Ry(t5)`` and the position is a sum of rotated offsets between the axes'
    points (taken from S itself, q_i = w_i x v_i); for any other arm they are :func:`joint_frames`'
    last frame. The tests check both equal :func:`fk_poe` to 1e-12.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..errors import ArmbtError
from ..model import ArmModel


def _skew(w) -> np.ndarray:
    """[w], the so(3) matrix of seed §III."""
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def exp_twist(S_i, theta: float) -> np.ndarray:
    """exp([S_i] theta) for a revolute screw (|w| = 1), seed §III with Rodrigues' formula."""
    w, v = np.asarray(S_i[:3], dtype=float), np.asarray(S_i[3:], dtype=float)
    W = _skew(w)
    W2 = W @ W
    T = np.eye(4)
    T[:3, :3] = np.eye(3) + math.sin(theta) * W + (1.0 - math.cos(theta)) * W2
    T[:3, 3] = (np.eye(3) * theta + (1.0 - math.cos(theta)) * W + (theta - math.sin(theta)) * W2) @ v
    return T


def fk_poe(model: ArmModel, q) -> np.ndarray:
    """Seed §III literally: T(q) = [prod_{i=1..n} exp([S_i] theta_i)] M. The reference for :func:`fk`."""
    T = np.eye(4)
    for i, theta in enumerate(np.asarray(q, dtype=float)):
        T = T @ exp_twist(model.S[:, i], float(theta))
    return T @ model.M


_EYE3 = np.eye(3)


def _joint_skews(model: ArmModel) -> tuple[tuple[np.ndarray, np.ndarray], ...]:
    """([w_j], [w_j]^2) of every joint axis, once per model: Rodrigues' constants, the same numbers each time."""
    def compute(m: ArmModel):
        return tuple((W, W @ W) for W in (_skew(m.S[:3, j]) for j in range(m.n)))
    return model.cached("joint_skews", compute)


def _rotations(W: np.ndarray, WW: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """(N,) angles about the unit axis w -> (N, 3, 3), Rodrigues' formula (seed §III); W = [w], WW = [w]^2."""
    s, c = np.sin(theta)[:, None, None], np.cos(theta)[:, None, None]
    return _EYE3 + s * W + (1.0 - c) * WW


def base_box(model: ArmModel) -> tuple[float, float, float]:
    """The base's box (x, y, z extents, m), centred on the waist axis and standing on the board: its link's
    ``size``, else the RX200's footprint up to the waist joint. The one definition the twin builds and the
    clearance model avoids."""
    size = model.links[0].size if model.links else None
    if size:
        return tuple(float(v) for v in size)
    return (0.249, 0.103, float(joint_frames(model, np.zeros(model.n))[0, :3, 3][2]))


def joint_frames(model: ArmModel, q) -> np.ndarray:
    """The arm's frames at joint angles ``q`` (..., n): (..., n + 1, 4, 4).

    Frame j (j < n) sits at the model's joint point j (on axis j), axes parallel to the world's at home,
    and moves with joints 0..j: ``T_j = [prod_{i<=j} exp([S_i] theta_i)] H_j`` with H_j the home
    translation to the joint point (seed §III's product, stopped after joint j). Frame n is the
    gripper, ``T(q) = [prod_i exp([S_i] theta_i)] M`` -- equal to :func:`fk` (the tests check 1e-12).
    The one chain every user of the arm's shape follows: the clearance model, the trace's skeleton,
    the safety check, the URDF builder's joint origins and the numeric IK's Jacobian.
    """
    q = np.asarray(q, dtype=float)
    n = model.n
    if q.shape[-1:] != (n,):
        raise ArmbtError(f"joint angles for the {model.name} have {n} values, got shape {q.shape}")
    lead = q.shape[:-1]
    Q = q.reshape(-1, n)
    N = len(Q)
    P = model.joint_points
    skews = _joint_skews(model)
    out = np.zeros((N, n + 1, 4, 4))
    out[:, :, 3, 3] = 1.0
    R = np.broadcast_to(_EYE3, (N, 3, 3))
    t = np.zeros((N, 3))
    for j in range(n):
        Rj = _rotations(*skews[j], Q[:, j])
        # exp([S_j] theta) is a turn about the axis through P_j: (Rj, P_j - Rj P_j); T <- T exp(...)
        t = t + np.einsum("nij,nj->ni", R, P[j] - Rj @ P[j])
        R = R @ Rj
        out[:, j, :3, :3] = R
        out[:, j, :3, 3] = t + R @ P[j]
    out[:, n, :3, :3] = R @ model.M[:3, :3]
    out[:, n, :3, 3] = t + R @ model.M[:3, 3]
    return out.reshape(*lead, n + 1, 4, 4)


class ClosedFormShape(NamedTuple):
    """The RX200-shape constants of a model, read off its screw axes (cached per model)."""

    signs: tuple[float, float, float]  # sign of w_x for the pitch joints 2, 3, 4
    roll_sign: float  # sign of w_y for joint 5
    points: tuple[tuple[float, float], ...]  # (y, z) of the pitch axes 2, 3, 4
    roll_point: tuple[float, float]  # (x, z) of the roll axis
    M: np.ndarray


def closed_form_shape(model: ArmModel) -> ClosedFormShape | None:
    """Closed-form constants if the model has the RX200's axis layout, else None (use PoE)."""
    return model.cached("kinematic_shape", _compute_shape)


def _compute_shape(model: ArmModel) -> ClosedFormShape | None:
    S = model.S
    w, v = S[:3], S[3:]
    ok = (model.n == 5 and np.allclose(w[:, 0], [0, 0, 1]) and np.allclose(v[:, 0], 0)
          and all(np.allclose(np.abs(w[:, i]), [1, 0, 0]) for i in (1, 2, 3))
          and np.allclose(np.abs(w[:, 4]), [0, 1, 0])
          and np.allclose(model.M[:3, :3], np.eye(3)))
    if not ok:
        return None
    pts = [np.cross(w[:, i], v[:, i]) for i in range(5)]  # closest point of each axis to the origin
    return ClosedFormShape(
        signs=tuple(float(np.sign(w[0, i])) for i in (1, 2, 3)),
        roll_sign=float(np.sign(w[1, 4])),
        points=tuple((float(pts[i][1]), float(pts[i][2])) for i in (1, 2, 3)),
        roll_point=(float(pts[4][0]), float(pts[4][2])),
        M=model.M.copy(),
    )


def _joint_list(q) -> list:
    return q.tolist() if isinstance(q, np.ndarray) else [float(a) for a in q]


def fk(model: ArmModel, q) -> np.ndarray:
    """Pose (4, 4) of the gripper point for joint angles q (n,), seed §III.

    Closed form of the PoE product for RX200-shaped arms (the product itself, :func:`joint_frames`,
    otherwise):
    joint 5 turns the home pose about its y-axis line, joints 4, 3, 2 each turn it about their x-axis
    lines (a planar chain in y-z), joint 1 about z. Written out in floats: this is the hot path.
    """
    sh = closed_form_shape(model)
    if sh is None:
        return joint_frames(model, q)[-1]
    t1, t2, t3, t4, t5 = _joint_list(q)
    M = sh.M
    (y2, z2), (y3, z3), (y4, z4) = sh.points
    xr, zr = sh.roll_point
    # e^{[S5] t5} M: rotate the home point about the roll axis (through x = xr, z = zr)
    a5 = sh.roll_sign * t5
    c5, s5 = math.cos(a5), math.sin(a5)
    px, pz = M[0, 3] - xr, M[2, 3] - zr
    x = c5 * px + s5 * pz + xr
    z = -s5 * px + c5 * pz + zr
    y = M[1, 3]
    # e^{[S2]t2} e^{[S3]t3} e^{[S4]t4}: rotations about x through the axis points, applied 4, 3, 2
    sg2, sg3, sg4 = sh.signs
    a = sg4 * t4
    c, s = math.cos(a), math.sin(a)
    dy, dz = y - y4, z - z4
    y, z = c * dy - s * dz + y4, s * dy + c * dz + z4
    a = sg3 * t3
    c, s = math.cos(a), math.sin(a)
    dy, dz = y - y3, z - z3
    y, z = c * dy - s * dz + y3, s * dy + c * dz + z3
    a = sg2 * t2
    c, s = math.cos(a), math.sin(a)
    dy, dz = y - y2, z - z2
    y, z = c * dy - s * dz + y2, s * dy + c * dz + z2
    pitch = sg2 * t2 + sg3 * t3 + sg4 * t4
    c1, s1 = math.cos(t1), math.sin(t1)
    cp, sp = math.cos(pitch), math.sin(pitch)
    # R = Rz(t1) Rx(pitch) Ry(a5)  (M's rotation is the identity for this shape)
    r10, r12 = sp * s5, -sp * c5
    return np.array((
        c1 * c5 - s1 * r10, -s1 * cp, c1 * s5 - s1 * r12, c1 * x - s1 * y,
        s1 * c5 + c1 * r10, c1 * cp, s1 * s5 + c1 * r12, s1 * x + c1 * y,
        -cp * s5, sp, cp * c5, z,
        0.0, 0.0, 0.0, 1.0,
    )).reshape(4, 4)


def stretched_level(model: ArmModel) -> np.ndarray:
    """Joint angles with the arm stretched out level in front (upper arm and forearm horizontal, wrist straight):
    where every pitch joint's gravity lever is longest. Seed signs: a positive shoulder tilts the arm forward, a
    positive elbow raises the forearm; the angle tilts the shoulder-elbow line level."""
    q = np.zeros(model.n)
    dy, dz = model.joint_points[model.elbow, 1:] - model.joint_points[model.shoulder, 1:]
    q[model.shoulder] = q[model.elbow] = math.pi / 2 - math.atan2(dy, dz)
    return q


def fk_batch(model: ArmModel, q) -> np.ndarray:
    """(N, n) joint angles -> (N, 4, 4) poses; the batched form of :func:`fk`."""
    q = np.asarray(q, dtype=float).reshape(-1, model.n)
    n = len(q)
    sh = closed_form_shape(model)
    if sh is None:
        return joint_frames(model, q)[:, -1]
    M = sh.M
    a5 = sh.roll_sign * q[:, 4]
    c5, s5 = np.cos(a5), np.sin(a5)
    px, pz = M[0, 3] - sh.roll_point[0], M[2, 3] - sh.roll_point[1]
    x = c5 * px + s5 * pz + sh.roll_point[0]
    z = -s5 * px + c5 * pz + sh.roll_point[1]
    y = np.full(n, M[1, 3])
    (y2, z2), (y3, z3), (y4, z4) = sh.points
    a2, a3, a4 = sh.signs[0] * q[:, 1], sh.signs[1] * q[:, 2], sh.signs[2] * q[:, 3]
    for a, yc, zc in ((a4, y4, z4), (a3, y3, z3), (a2, y2, z2)):
        c, s = np.cos(a), np.sin(a)
        dy, dz = y - yc, z - zc
        y, z = c * dy - s * dz + yc, s * dy + c * dz + zc
    pitch = a2 + a3 + a4
    c1, s1 = np.cos(q[:, 0]), np.sin(q[:, 0])
    cp, sp = np.cos(pitch), np.sin(pitch)
    T = np.zeros((n, 4, 4))
    r10, r12 = sp * s5, -sp * c5
    T[:, 0, 0] = c1 * c5 - s1 * r10
    T[:, 0, 1] = -s1 * cp
    T[:, 0, 2] = c1 * s5 - s1 * r12
    T[:, 1, 0] = s1 * c5 + c1 * r10
    T[:, 1, 1] = c1 * cp
    T[:, 1, 2] = s1 * s5 + c1 * r12
    T[:, 2, 0] = -cp * s5
    T[:, 2, 1] = sp
    T[:, 2, 2] = cp * c5
    T[:, 0, 3] = c1 * x - s1 * y
    T[:, 1, 3] = s1 * x + c1 * y
    T[:, 2, 3] = z
    T[:, 3, 3] = 1.0
    return T


def approach_pitch(T) -> float:
    """The IK's psi of a gripper pose: pitch of the gripper axis (its y column) in the vertical plane
    through the gripper point, from the outward horizontal. -pi/2 = pointing down."""
    T = np.asarray(T)
    x, y = T[0, 3], T[1, 3]
    heading = math.atan2(-x, y)
    d = T[:3, 1]
    outward = -math.sin(heading) * d[0] + math.cos(heading) * d[1]
    return math.atan2(d[2], outward)

