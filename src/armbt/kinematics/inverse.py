"""Inverse kinematics
    :func:`ik` follows §IV equation by equation and returns every candidate. Corrections against the
    seed, where its own FK says otherwise (FK is the truth):

    * theta1 = -atan(x/y) is ``atan2(-x, y)``: the quadrant matters once y < 0.
    * gamma = atan(s/r) is ``atan2(s, r)``: the wrist may sit behind the shoulder (r < 0).
    * theta5: with the gripper pointing down the finger axis lies at world yaw ``theta1 - theta5``
      (from ``Rz(t1) Rx(-pi/2) Ry(t5)``), so a block of yaw thetaB needs
      ``theta5 = theta1 - thetaB`` (the seed wrote ``theta1 + thetaB - pi/2 sign(theta1)``: its
      image-frame yaw has the opposite sign and its pi/2 term is a cube-symmetry fold, which we do
      explicitly: theta5 is folded by the block's symmetry to the smallest wrist turn).
    * Beyond the seed: theta1 always faces the target in §IV, so targets the arm reaches "over the
      top" (facing away, leaning back) were unreachable. Each psi also gets the flipped branch
      ``theta1 + pi`` with in-plane pitch ``pi - psi``; its wrist centre is the front one mirrored
      (r -> -r), so it reuses the same law-of-cosines solution.

    psi is the gripper's pitch in the vertical plane through the target, measured from the outward
    horizontal: -pi/2 points straight down, 0 points away from the base, |psi| > pi/2 leans back.
    For a front-facing pose it equals the ZXY Euler psi of the gripper (see :func:`approach_pitch`).

    That solver is the model's ``ik_solver: geometric`` (the RX200). Any other arm (``numeric``, the
    WidowX-250) gets :func:`ik_numeric`: the same candidates in the same order, each asking for the
    gripper pose the geometric candidate would reach, found by damped least squares on
    :func:`joint_frames` from the §IV triangle drawn between the model's joint points.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from typing import Sequence

import numpy as np

from ..errors import ArmbtError
from ..model import ArmModel
from .candidates import IKSolutions, as_psis, candidate_labels, choose, is_vertical
from .forward import approach_pitch, closed_form_shape
from .numeric import ik_numeric
from .rotations import CUBE_SYMMETRY, HALF_PI, PI, TWO_PI, fold_angle, rot_z, wrap_angle

#: numeric IK answers kept per model (least recently asked dropped first): a trial asks ~1000 distinct targets
IK_MEMO_SIZE = 4096


def _ik_constants(model: ArmModel):
    """(l0, l3, l4, sqrt(l1^2 + l2^2), alpha, flat limits with 1e-9 slack), computed once per model."""
    return model.cached("ik_constants", _compute_ik_constants)


def _compute_ik_constants(model: ArmModel):
    if closed_form_shape(model) is None:
        raise ArmbtError(f"arm model {model.name!r}: the geometric IK (seed §IV) needs the RX200's shape "
                         "(waist, three pitch joints, a wrist roll); use ik_solver: numeric")
    l0, l1, l2, l3, l4 = model.ik_lengths
    lo = (model.joint_limits[:, 0] - 1e-9).tolist()
    hi = (model.joint_limits[:, 1] + 1e-9).tolist()
    limits = tuple(v for pair in zip(lo, hi) for v in pair)
    alpha = math.atan2(l2, l1)  # seed: alpha = atan(l2 / l1)
    return (l0, l3, l4, model.upper_arm_length, alpha, limits)


def ik(model: ArmModel, position, psis: Sequence[float] | float | None = None, *,
       block_yaw: float | None = None, roll: float | None = None, eta: float = 0.0,
       yaw_symmetry: float = CUBE_SYMMETRY) -> IKSolutions:
    """All IK candidates for gripper point ``position`` (x, y, z) and each wrist angle in ``psis``.

    theta5 (the wrist roll, the model's last joint): ``roll`` if given (the wrist roll theta5 would have
    with theta1 facing the target, i.e. the ZXY phi of a front-facing pose); else, for a vertical psi
    with a ``block_yaw``, theta1 - block_yaw folded by ``yaw_symmetry`` (seed §IV, corrected); else 0.
    ``eta`` is the seed's gravity adjustment (0 = none).

    The solver is the model's ``ik_solver``: the seed's geometric one (RX200 shape), or
    :func:`ik_numeric` -- the same candidates, gripper poses and flags for any other arm.
    """
    if model.ik_solver == "geometric":
        return _ik_geometric(model, position, psis, block_yaw=block_yaw, roll=roll, eta=eta,
                             yaw_symmetry=yaw_symmetry)
    P = np.asarray(position, dtype=float).reshape(1, 3)
    psis = as_psis(psis)
    # planning asks the same target again (a slot's clearance check, then its route; each poll of a line):
    # the damped least squares is the costly part of a tick on a real-time backend, and its answer is a
    # pure function of these inputs, so a repeated question gets the stored answer (copied: callers own it)
    return _ik_numeric_each(model, P, psis, block_yaw, [None if roll is None else float(roll)], eta, yaw_symmetry)[0]


def ik_each(model: ArmModel, positions, psis: Sequence[float] | float | None = None, *,
            roll: float | Sequence[float] | None = None, eta: float = 0.0) -> list[IKSolutions]:
    """:func:`ik` for each of (N, 3) targets (the same answers, to the bit): a list of N results. ``roll`` is
    one wrist roll for every target, or one per target.

    A numeric arm solves the targets it has not been asked before in one damped-least-squares batch (whose
    rows are independent: a batch's answer for a target is the one the target alone gets); a planner that
    tries many targets and keeps one (free spots, look poses) asks them together."""
    P = np.asarray(positions, dtype=float).reshape(-1, 3)
    rolls = _rolls_per_row(roll, len(P))
    if model.ik_solver == "geometric":
        return [ik(model, p, psis, roll=r, eta=eta) for p, r in zip(P, rolls)]
    return _ik_numeric_each(model, P, as_psis(psis), None, rolls, eta, CUBE_SYMMETRY)


def _rolls_per_row(roll, n: int) -> list[float | None]:
    if roll is None or np.ndim(roll) == 0:
        return [None if roll is None else float(roll)] * n
    rolls = [float(r) for r in roll]
    if len(rolls) != n:
        raise ValueError(f"ik_each: {len(rolls)} rolls for {n} targets")
    return rolls


def _ik_numeric_each(model: ArmModel, P: np.ndarray, psis: tuple[float, ...], block_yaw, rolls, eta: float,
                     yaw_symmetry: float) -> list[IKSolutions]:
    """Each row of ``P`` (wrist roll ``rolls[i]``, None: from ``block_yaw`` or 0) through the per-model store of
    answers, the ones not in it solved together."""
    yaw = None if block_yaw is None else float(block_yaw)
    keys = [(P[i:i + 1].tobytes(), psis, yaw, rolls[i], float(eta), float(yaw_symmetry)) for i in range(len(P))]
    memo = model.cached("ik_memo", lambda _: OrderedDict())
    out: list = [memo.get(key) for key in keys]
    missing = [i for i, sols in enumerate(out) if sols is None]
    for i, sols in enumerate(out):
        if sols is not None:
            memo.move_to_end(keys[i])
    if missing:
        given = [rolls[i] for i in missing]
        # one roll for the batch where they agree (None stays None: the roll then follows block_yaw)
        roll = given[0] if all(r == given[0] for r in given) else given
        batch = ik_numeric(model, P[missing], psis, block_yaw=block_yaw, roll=roll, eta=eta,
                           yaw_symmetry=yaw_symmetry)
        for row, i in enumerate(missing):
            out[i] = memo[keys[i]] = IKSolutions(*(field[row].copy() for field in batch))
        while len(memo) > IK_MEMO_SIZE:
            memo.popitem(last=False)
    return [IKSolutions(*(field.copy() for field in sols)) for sols in out]


def _ik_geometric(model: ArmModel, position, psis, *, block_yaw, roll, eta, yaw_symmetry) -> IKSolutions:
    """Seed §IV for one target (see :func:`ik`)."""
    x, y, z = position.tolist() if isinstance(position, np.ndarray) else (float(c) for c in position)
    psis = as_psis(psis)
    l0, l3, l4, L, alpha, limits = _ik_constants(model)
    lo1, hi1, lo2, hi2, lo3, hi3, lo4, hi4, lo5, hi5 = limits

    theta1 = math.atan2(-x, y)  # seed: theta1 = -atan(x / y)
    r_ee = math.hypot(x, y)  # seed: r_ee = sqrt(x^2 + y^2)
    s_ee = z - l0  # seed: s_ee = z - l0
    theta1_flip = theta1 - PI if theta1 > 0.0 else theta1 + PI
    denom = 2.0 * L * l3
    base = L * L + l3 * l3
    floor = math.floor

    qs: list[float] = []
    reach_flags: list[bool] = []
    limit_flags: list[bool] = []
    for psi in psis:
        cpsi, spsi = math.cos(psi), math.sin(psi)
        # wrist centre (seed: r = r_ee - l4 cos(-psi), s = s_ee + l4 sin(-psi))
        r = r_ee - l4 * cpsi
        s = s_ee - l4 * spsi
        if eta:  # gravity adjustment: pull the wrist back in proportion to r^2
            r, s = r - eta * r * r * cpsi, s - eta * r * r * spsi
        # seed: beta = +-acos((l1^2+l2^2+l3^2-(r^2+s^2)) / (2 sqrt(l1^2+l2^2) l3))
        cos_b = (base - r * r - s * s) / denom
        reachable = -1.0 - 1e-12 <= cos_b <= 1.0 + 1e-12
        cos_b = 1.0 if cos_b > 1.0 else (-1.0 if cos_b < -1.0 else cos_b)
        b = math.acos(cos_b)
        # rho = atan(l3 sin(pi - beta) / (sqrt(l1^2+l2^2) + l3 cos(pi - beta))); its sign follows beta
        rho = math.atan2(l3 * math.sin(b), L - l3 * cos_b)
        if roll is not None:
            t5_front = wrap_angle(roll)
            t5_flip = wrap_angle(roll - PI)  # Rz(t1+pi) Rx(pi-psi) Ry(t5) = Rz(t1) Rx(psi) Ry(t5+pi)
        elif block_yaw is not None and is_vertical(psi):
            t5_front = fold_angle(theta1 - block_yaw, yaw_symmetry)
            t5_flip = fold_angle(theta1_flip - block_yaw, yaw_symmetry)
        else:
            t5_front = t5_flip = 0.0
        # seed: theta3 = beta - alpha - pi/2, elbow up (beta > 0) and down (beta < 0), wrapped to (-pi, pi]
        t3_up = b - alpha - HALF_PI
        t3_down = -b - alpha - HALF_PI
        if t3_down <= -PI:
            t3_down += TWO_PI
        # the front branch (the seed's) and the over-the-top one: mirrored wrist (-r, s), pitch pi - psi
        for t1, gamma, p, t5 in ((theta1, math.atan2(s, r), psi, t5_front),
                                 (theta1_flip, math.atan2(s, -r), PI - psi, t5_flip)):
            for t3, sr in ((t3_up, rho), (t3_down, -rho)):
                t2 = HALF_PI - alpha - sr - gamma  # seed: theta2 = pi/2 - alpha - rho - gamma
                t4 = t2 - t3 + p  # seed: theta4 = theta2 - theta3 + psi
                t2 += TWO_PI * floor((PI - t2) / TWO_PI)  # wrap to (-pi, pi]
                t4 += TWO_PI * floor((PI - t4) / TWO_PI)
                qs += (t1, t2, t3, t4, t5)
                reach_flags.append(reachable)
                limit_flags.append(lo1 <= t1 <= hi1 and lo2 <= t2 <= hi2 and lo3 <= t3 <= hi3
                                   and lo4 <= t4 <= hi4 and lo5 <= t5 <= hi5)
    labels = candidate_labels(psis)
    return IKSolutions(np.array(qs).reshape(-1, 5), labels[0], labels[1], labels[2],
                       np.array(reach_flags), np.array(limit_flags))



def _wrap_inplace(a: np.ndarray) -> np.ndarray:
    """Wrap to (-pi, pi] in place, for angles within (-3 pi, 3 pi]."""
    a[a > PI] -= TWO_PI
    a[a <= -PI] += TWO_PI
    a[a > PI] -= TWO_PI
    return a


#: targets per pass of :func:`ik_batch`: small enough that the temporaries stay in cache
IK_CHUNK = 16384


def ik_batch(model: ArmModel, positions, psis: Sequence[float] | float | None = None, *,
             block_yaw=None, eta: float = 0.0, yaw_symmetry: float = CUBE_SYMMETRY) -> IKSolutions:
    """Batched :func:`ik`: (N, 3) targets (``block_yaw`` None, a scalar or (N,)) -> fields with a
    leading N axis: ``q`` (N, K, n), flags (N, K). Same candidate order as :func:`ik`.
    """
    P = np.asarray(positions, dtype=float).reshape(-1, 3)
    N = len(P)
    psis_t = as_psis(psis)
    if model.ik_solver != "geometric":
        return ik_numeric(model, P, psis_t, block_yaw=block_yaw, eta=eta, yaw_symmetry=yaw_symmetry)
    if N <= IK_CHUNK:
        return _ik_chunk(model, P, psis_t, block_yaw, eta, yaw_symmetry)
    yaw = None if block_yaw is None else np.broadcast_to(np.asarray(block_yaw, dtype=float), (N,))
    K = 4 * len(psis_t)
    # the chunks' (joint, candidate, target) layout is kept for the whole batch, so each chunk is
    # copied as contiguous rows; the result is a transposed view, like a single pass
    q = np.empty((5, K, N))
    reachable = np.empty((K, N), dtype=bool)
    within = np.empty((K, N), dtype=bool)
    for start in range(0, N, IK_CHUNK):
        part = slice(start, start + IK_CHUNK)
        sols = _ik_chunk(model, P[part], psis_t, None if yaw is None else yaw[part], eta, yaw_symmetry)
        q[:, :, part] = sols.q.transpose(2, 1, 0)
        reachable[:, part] = sols.reachable.T
        within[:, part] = sols.within_limits.T
    psi_lab, up_lab, flip_lab = candidate_labels(psis_t)
    return IKSolutions(q.transpose(2, 1, 0), np.broadcast_to(psi_lab, (N, K)), np.broadcast_to(up_lab, (N, K)),
                       np.broadcast_to(flip_lab, (N, K)), reachable.T, within.T)


def _ik_chunk(model: ArmModel, P: np.ndarray, psis_t: tuple[float, ...], block_yaw, eta: float,
              yaw_symmetry: float) -> IKSolutions:
    """One pass of :func:`ik_batch`, on a (joint, psi, branch, N) layout so that every array
    operation runs over contiguous memory; ``q`` is returned as a transposed view of it."""
    N = len(P)
    n = len(psis_t)
    l0, l3, l4, L, alpha, _ = _ik_constants(model)
    x, y = P[:, 0], P[:, 1]
    theta1 = np.arctan2(-x, y)  # (N,)
    r_ee = np.hypot(x, y)
    s_ee = P[:, 2] - l0
    psi = np.array(psis_t)[:, None]  # (n, 1)
    r = r_ee - l4 * np.cos(psi)  # (n, N) wrist centre
    s = s_ee - l4 * np.sin(psi)
    if eta:
        r2 = r * r
        r, s = r - eta * r2 * np.cos(psi), s - eta * r2 * np.sin(psi)
    cos_b = (L * L + l3 * l3 - r * r - s * s) * (1.0 / (2.0 * L * l3))
    reachable = np.abs(cos_b) <= 1.0 + 1e-12
    np.clip(cos_b, -1.0, 1.0, out=cos_b)
    b = np.arccos(cos_b)
    rho = np.arctan2(l3 * np.sqrt(1.0 - cos_b * cos_b), L - l3 * cos_b)
    gamma = np.arctan2(s, r)  # the flipped branch's gamma is pi - gamma (mod 2 pi)

    out = np.empty((5, n, 4, N))
    t1, t2, t3, t4, t5 = out
    t1[:, 0:2] = theta1
    flip = theta1 + PI
    flip[flip > PI] -= TWO_PI
    t1[:, 2:4] = flip
    t3[:, 0] = b - (alpha + HALF_PI)
    t3[:, 1] = -b - (alpha + HALF_PI)
    _wrap_inplace(t3[:, 1])
    t3[:, 2] = t3[:, 0]
    t3[:, 3] = t3[:, 1]
    c2 = HALF_PI - alpha
    t2[:, 0] = c2 - rho - gamma
    t2[:, 1] = c2 + rho - gamma
    t2[:, 2] = (c2 - PI) - rho + gamma
    t2[:, 3] = (c2 - PI) + rho + gamma
    _wrap_inplace(t2)
    np.subtract(t2, t3, out=t4)
    t4[:, 0:2] += psi[:, :, None]
    t4[:, 2:4] += (PI - psi)[:, :, None]
    t4 += TWO_PI * np.floor((PI - t4) * (1.0 / TWO_PI))
    t5[...] = 0.0
    if block_yaw is not None:
        yaw = np.broadcast_to(np.asarray(block_yaw, dtype=float), (N,))
        half = 0.5 * yaw_symmetry
        for j, p in enumerate(psis_t):
            if is_vertical(p):
                t5[j, 0:2] = half - np.mod(half - (theta1 - yaw), yaw_symmetry)
                t5[j, 2:4] = half - np.mod(half - (flip - yaw), yaw_symmetry)
    lo = model.joint_limits[:, 0] - 1e-9
    hi = model.joint_limits[:, 1] + 1e-9
    within = (t1 >= lo[0]) & (t1 <= hi[0])
    for k in range(1, 5):
        within &= (out[k] >= lo[k]) & (out[k] <= hi[k])
    K = 4 * n
    psi_lab, up_lab, flip_lab = candidate_labels(psis_t)
    return IKSolutions(
        q=out.reshape(5, K, N).transpose(2, 1, 0),
        psi=np.broadcast_to(psi_lab, (N, K)),
        elbow_up=np.broadcast_to(up_lab, (N, K)),
        flipped=np.broadcast_to(flip_lab, (N, K)),
        reachable=np.repeat(reachable, 4, axis=0).T,
        within_limits=within.reshape(K, N).T,
    )



def solve(model: ArmModel, position, psis=None, **kwargs) -> np.ndarray:
    """``choose(ik(...))``: joint angles for the most preferred valid candidate."""
    return choose(ik(model, position, psis, **kwargs), position)


def pose_targets(T) -> tuple[np.ndarray, float, float]:
    """(position, psi, roll) of a gripper pose, in the terms :func:`ik` takes.

    ``roll`` is the wrist roll theta5 the pose has when theta1 faces the target:
    Rz(heading)^T R = Rx(psi) Ry(roll), whose first row is (cos roll, 0, sin roll).
    """
    T = np.asarray(T)
    p = T[:3, 3].copy()
    psi = approach_pitch(T)
    heading = math.atan2(-p[0], p[1])
    Rf = rot_z(heading).T @ T[:3, :3]
    return p, psi, math.atan2(Rf[0, 2], Rf[0, 0])


def ik_pose(model: ArmModel, T, **kwargs) -> IKSolutions:
    """All candidates reaching the full gripper pose T (position, pitch psi and wrist roll)."""
    p, psi, roll = pose_targets(T)
    return ik(model, p, [psi], roll=roll, **kwargs)
