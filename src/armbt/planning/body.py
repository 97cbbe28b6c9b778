"""The arm's body as the clearance model sees it (points with radii along the links, the gripper and a
held block), and the IK poses the recipes plan with."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..kinematics import fk, ik, ik_each, joint_frames, wrap_angle
from .params import HALF_PI, RecipeParams
from .plans import Held


def arm_points(model, q) -> dict[str, np.ndarray]:
    """World positions of the shoulder, elbow and wrist pitch joints (:func:`armbt.kinematics.joint_frames`)
    and the gripper point, plus the gripper frame ``R`` (columns: finger axis x, approach axis y, z)."""
    F = joint_frames(model, q)
    T = fk(model, q)
    return {"shoulder": F[model.shoulder, :3, 3], "elbow": F[model.elbow, :3, 3], "wrist": F[model.wrist, :3, 3],
            "gripper": T[:3, 3].copy(), "R": T[:3, :3].copy()}


def body_points(model, Q, p: RecipeParams, held: Held | None) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Sample points (S, N, 3) of the arm (and held block) at each of the joint samples Q (S, n), with
    their radii (N,) and part names -- one batched FK for a whole segment of the clearance check."""
    Q = np.atleast_2d(np.asarray(Q, dtype=float))
    F = joint_frames(model, Q)
    T = F[:, -1]  # the gripper frame of the same product (within 1e-15 of fk's closed form)
    R = T[:, :3, :3]
    xa, ya, za = R[:, :, 0], R[:, :, 1], R[:, :, 2]
    gp = T[:, :3, 3]
    pts, rad, names = [], [], []

    def seg(p0, p1, n, r, name):
        t = np.linspace(0.0, 1.0, n)
        pts.append(p0[:, None, :] + t[None, :, None] * (p1 - p0)[:, None, :])
        rad.extend([r] * n)
        names.extend([name] * n)

    def point(P, r, name):
        pts.append(P[:, None, :])
        rad.append(r)
        names.append(name)

    shoulder, elbow, wrist = (F[:, j, :3, 3] for j in (model.shoulder, model.elbow, model.wrist))
    seg(shoulder, elbow, 4, p.link_radius, "upper arm")
    seg(elbow, wrist, 5, p.link_radius, "forearm")
    bar = gp - p.gripper_bar_back * ya
    seg(wrist, bar, 3, p.gripper_radius, "wrist")
    for s in (-1.0, -0.5, 0.5, 1.0):
        point(bar + s * p.gripper_half_width * xa, 0.012, "gripper bar")
    if p.gripper_body:  # a one-jaw gripper's servo housing: as wide across (z) as along the closing axis
        x0, x1, b0, b1, zh = p.gripper_body
        r = 0.010
        for x in np.linspace(x0 + r, x1 - r, 3):
            for back in (b0 + r, b1 - r):
                for z in (-zh + r, zh - r):
                    point(gp + x * xa - back * ya + z * za, r, "gripper body")
    # the pads' centres along x: two fingers either side of the gripper point; one moving jaw closing onto a
    # fixed one whose inner face passes through it (the held block between them, its centre at grasp_offset)
    width = 2.0 * p.finger_open_half if held is None else held.edge
    centre = model.grasp_offset(width)
    half = 0.5 * width + p.finger_half_thickness
    for s in (-1.0, 1.0):
        for back in (-p.finger_beyond, 0.012):  # fingertip and a point up the pad
            for across in (-p.finger_half_width, 0.0, p.finger_half_width):  # the pad is 20 mm wide
                point(gp - back * ya + (centre + s * half) * xa + across * za, p.finger_half_thickness, "finger")
    if held is not None:
        # the held block stays upright (fingers pinch it along their horizontal axis)
        ez = np.array([0.0, 0.0, 1.0])
        bx = np.stack([xa[:, 0], xa[:, 1], np.zeros(len(Q))], axis=1)
        bx = bx / np.array([np.linalg.norm(b) or 1.0 for b in bx])[:, None]
        by = np.cross(ez, bx)
        centre = gp + (held.grasp_depth - 0.5 * held.edge) * ez + model.grasp_offset(held.edge) * bx
        h = 0.5 * held.edge
        for sx in (-1, 1):
            for sy in (-1, 1):
                for sz in (-1, 1):
                    point(centre + h * (sx * bx + sy * by + sz * ez), 0.0, "held block")
    return np.concatenate(pts, axis=1), np.array(rad), names


def _body_points(model, q, p: RecipeParams, held: Held | None) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Sample points (N, 3), radii (N,) and part names of the arm (and held block) at q."""
    P, r, names = body_points(model, np.asarray(q, dtype=float)[None], p, held)
    return P[0], r, names


# ---------------------------------------------------------------------------------------------
# IK helpers
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Pose:
    q: np.ndarray
    xyz: np.ndarray
    psi: float
    roll: float | None
    branch: tuple[bool, bool]  # (flipped, elbow_up)


def _solve(model, xyz, psi: float, roll: float | None, branch=None) -> _Pose | None:
    sols = ik(model, xyz, [psi], roll=roll if roll is not None else 0.0)
    for k in np.flatnonzero(sols.valid):
        br = (bool(sols.flipped[k]), bool(sols.elbow_up[k]))
        if branch is None or br == branch:
            return _Pose(sols.q[k].copy(), np.asarray(xyz, float), psi, roll, br)
    return None


def _why_not(model, xyz, psi: float) -> str:
    sols = ik(model, xyz, [psi])
    return "out of reach" if not sols.reachable.any() else "outside the joint limits"


def _solve_any(model, xyz, psis, roll=None) -> _Pose | None:
    for psi in psis:
        pose = _solve(model, xyz, psi, roll if _vertical(psi) else 0.0)
        if pose is not None:
            return pose
    return None


def _solve_any_each(model, points, psis, roll=None) -> list[_Pose | None]:
    """:func:`_solve_any` for each of ``points``: the same poses, each psi's IK asked for every point still
    without one at once (:func:`~armbt.kinematics.ik_each`)."""
    points = [np.asarray(p, dtype=float) for p in points]
    out: list[_Pose | None] = [None] * len(points)
    for psi in psis:
        todo = [i for i, pose in enumerate(out) if pose is None]
        if not todo:
            break
        r = roll if _vertical(psi) else 0.0
        for i, sols in zip(todo, ik_each(model, [points[i] for i in todo], [psi], roll=r if r is not None else 0.0)):
            for k in np.flatnonzero(sols.valid):
                out[i] = _Pose(sols.q[k].copy(), points[i], psi, r, (bool(sols.flipped[k]), bool(sols.elbow_up[k])))
                break
    return out


def _finger_yaw(model, q) -> float:
    """World yaw of the finger (sliding) axis, the gripper frame's x column."""
    R = fk(model, q)[:3, :3]
    return math.atan2(R[1, 0], R[0, 0])


def _vertical(psi: float) -> bool:
    return abs(wrap_angle(psi + HALF_PI)) < 1e-9


def _axis(theta1: float, psi: float) -> np.ndarray:
    """Unit gripper approach direction for heading theta1 (facing target) and pitch psi."""
    return np.array([-math.sin(theta1) * math.cos(psi), math.cos(theta1) * math.cos(psi), math.sin(psi)])


def _line_ok(model, a: _Pose, b: _Pose, n: int) -> list[np.ndarray] | None:
    """IK samples of the straight line a -> b on a's branch, or None if any is invalid (every sample's IK
    asked at once, :func:`~armbt.kinematics.ik_each`)."""
    points = [a.xyz + t * (b.xyz - a.xyz) for t in np.linspace(0.0, 1.0, max(n, 2))[1:-1]]
    out = []
    for sols in ik_each(model, points, [b.psi], roll=b.roll if b.roll is not None else 0.0):
        q = next((sols.q[k] for k in np.flatnonzero(sols.valid)
                  if (bool(sols.flipped[k]), bool(sols.elbow_up[k])) == a.branch), None)
        if q is None:
            return None
        out.append(q.copy())
    return out + [b.q]

