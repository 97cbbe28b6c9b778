"""Joint trajectories under each servo's velocity and acceleration limits (the vendor's semantics).

The Interbotix SDK moves the arm with a *moving time* and an *acceleration time* written to every servo's
profile registers: each joint follows a trapezoidal velocity profile with the same two times, so all
joints start and arrive together. :func:`move` does the same: given no times it picks the shortest
``(moving_time, accel_time)`` that keeps every joint within its limits; given times it checks them and
refuses (:class:`~armbt.errors.ArmbtError`, nothing moves) if any joint would exceed a limit -- like
``set_joint_positions``.

:func:`through` chains waypoints (stopping at each, as vendor moves do); :func:`line` is a straight
Cartesian segment of the gripper point solved by :func:`armbt.kinematics.ik` at every few millimetres
first (one unreachable point: :class:`~armbt.errors.Unreachable`, nothing runs), then time-scaled so
no joint exceeds its limits. All return :class:`~armbt.drivers.base.JointTrajectory` sampled every
``dt`` (default 1/240 s, the sim's physics step; linear interpolation between samples never exceeds
the profile's velocity).
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from ..core import JointTrajectory
from ..errors import ArmbtError, Unreachable
from ..kinematics import fk, ik, wrap_angle
from ..model import ArmModel

DT = 1.0 / 240.0
TOL = 1e-9


def profile_times(delta, vmax, amax) -> tuple[float, float]:
    """Shortest common (moving_time, accel_time) moving each joint by ``delta`` within its limits.

    With one (moving_time T, accel_time ta) for all joints, joint i peaks at v_i = |d_i| / (T - ta) and
    accelerates at v_i / ta. Let Dv = max |d_i| / vmax_i and Da = max |d_i| / amax_i: if Da <= Dv^2 the
    profile is a trapezoid with T = Dv + Da / Dv, ta = Da / Dv; else a triangle, T = 2 sqrt(Da), ta = T/2.
    """
    d = np.abs(np.asarray(delta, dtype=float))
    Dv = float(np.max(d / np.asarray(vmax, dtype=float))) if d.size else 0.0
    Da = float(np.max(d / np.asarray(amax, dtype=float))) if d.size else 0.0
    if Dv <= 0.0:
        return 0.0, 0.0
    if Da <= Dv * Dv:
        return Dv + Da / Dv, Da / Dv
    T = 2.0 * math.sqrt(Da)
    return T, T / 2.0


def _trapezoid_fraction(t: np.ndarray, T: float, ta: float) -> np.ndarray:
    """Fraction of the move done at times t for a unit trapezoid (moving_time T, accel_time ta)."""
    if T <= 0.0:
        return np.ones_like(t)
    t = np.clip(t, 0.0, T)
    if ta <= 0.0:
        return t / T
    v = 1.0 / (T - ta)
    a = v / ta
    return np.where(t < ta, 0.5 * a * t * t,
                    np.where(t <= T - ta, 0.5 * a * ta * ta + v * (t - ta), 1.0 - 0.5 * a * (T - t) ** 2))


def _times(T: float, dt: float) -> np.ndarray:
    if T <= 0.0:
        return np.array([0.0])
    n = int(math.floor(T / dt + 1e-9))
    t = np.arange(n + 1) * dt
    if T - t[-1] > 1e-9:
        t = np.append(t, T)
    return t


def move(model: ArmModel, q0, q1, *, moving_time: float | None = None, accel_time: float | None = None,
         speed: float = 1.0, dt: float = DT) -> JointTrajectory:
    """Point-to-point joint move q0 -> q1, all joints arriving together.

    ``moving_time``/``accel_time`` given: the vendor's profile, checked against the limits (accel_time
    defaults to moving_time / 4, must be <= moving_time / 2). Not given: the fastest profile at ``speed``
    (0 < speed <= 1) times the velocity limits and speed^2 times the acceleration limits.
    """
    q0 = np.asarray(q0, dtype=float).reshape(model.n)
    q1 = np.asarray(q1, dtype=float).reshape(model.n)
    _check_inside(model, q1, "target")
    delta = q1 - q0
    vmax, amax = model.velocity_limits, model.accel_limits
    if moving_time is None:
        if not 0.0 < speed <= 1.0:
            raise ArmbtError(f"speed must be in (0, 1], got {speed}")
        T, ta = profile_times(delta, vmax * speed, amax * speed * speed)
    else:
        T = float(moving_time)
        ta = T / 4.0 if accel_time is None else float(accel_time)
        if T < 0 or ta < 0 or ta > T / 2.0 + TOL:
            raise ArmbtError(f"accel_time ({ta:.3f} s) must be between 0 and half the moving_time ({T:.3f} s)")
        if np.any(np.abs(delta) > 0) and (T <= 0 or ta <= 0):
            raise ArmbtError("a move needs a positive moving_time and accel_time")
        if T > 0:
            v = np.abs(delta) / (T - ta)
            a = v / ta if ta > 0 else np.full(model.n, np.inf) * (v > 0)
            over_v = np.flatnonzero(v > vmax * (1 + 1e-9))
            over_a = np.flatnonzero(a > amax * (1 + 1e-9))
            if len(over_v) or len(over_a):
                j = (list(over_v) + list(over_a))[0]
                raise ArmbtError(
                    f"a {T:.2f} s move (accel {ta:.2f} s) exceeds the {model.joint_names[j]} joint's limits "
                    f"({v[j]:.2f} rad/s of {vmax[j]:.2f}, {a[j]:.1f} rad/s^2 of {amax[j]:.1f}); nothing moved")
    t = _times(T, dt)
    f = _trapezoid_fraction(t, T, ta)
    return JointTrajectory(t, q0[None, :] + f[:, None] * delta[None, :])


def _check_inside(model: ArmModel, q, what: str) -> None:
    lo, hi = model.joint_limits[:, 0], model.joint_limits[:, 1]
    bad = np.flatnonzero((q < lo - 1e-9) | (q > hi + 1e-9))
    if len(bad):
        j = bad[0]
        raise ArmbtError(f"{what} puts {model.joint_names[j]} at {math.degrees(q[j]):.1f} deg, outside "
                         f"[{math.degrees(lo[j]):.0f}, {math.degrees(hi[j]):.0f}] deg")


def concatenate(trajectories: Sequence[JointTrajectory]) -> JointTrajectory:
    """One trajectory running the given ones back to back (each starts where the previous ended)."""
    times, pos, offset = [], [], 0.0
    for k, tr in enumerate(trajectories):
        t, p = tr.times, tr.positions
        if k:
            t, p = t[1:], p[1:]
        times.append(t + offset)
        pos.append(p)
        offset += tr.duration
    if not times:
        raise ArmbtError("nothing to concatenate")
    return JointTrajectory(np.concatenate(times), np.concatenate(pos))


def through(model: ArmModel, waypoints, *, start=None, speed: float = 1.0, dt: float = DT) -> JointTrajectory:
    """Joint waypoints -> one trajectory, a limit-respecting stop-and-go move to each in turn.

    ``start`` (the present joint angles) defaults to the first waypoint.
    """
    wps = [np.asarray(w, dtype=float).reshape(model.n) for w in waypoints]
    if start is not None:
        wps.insert(0, np.asarray(start, dtype=float).reshape(model.n))
    if not wps:
        raise ArmbtError("no waypoints")
    if len(wps) == 1:
        return JointTrajectory([0.0], [wps[0]])
    return concatenate([move(model, a, b, speed=speed, dt=dt) for a, b in zip(wps[:-1], wps[1:])])


def line(model: ArmModel, q0, end, *, psi: float = -math.pi / 2, speed: float = 0.10, accel: float = 0.4,
         step: float = 0.002, dt: float = DT, max_joint_step: float = 0.3) -> JointTrajectory:
    """Straight line of the gripper point from fk(q0) to ``end`` (x, y, z) at wrist angle ``psi``.

    Every ``step`` metres the IK candidate nearest the previous point is taken (the finger axis keeps its
    world yaw for a vertical psi, the wrist roll stays for others); any unreachable point or a branch jump
    (> ``max_joint_step`` rad) raises :class:`Unreachable` before anything runs. The Cartesian ``speed``
    (m/s) and ``accel`` (m/s^2) profile is slowed wherever a joint would exceed its limits. If q0's pose
    is not on the line's first IK solution, a joint move to it is prepended.
    """
    q0 = np.asarray(q0, dtype=float).reshape(model.n)
    p0 = fk(model, q0)[:3, 3]
    p1 = np.asarray(end, dtype=float).reshape(3)
    length = float(np.linalg.norm(p1 - p0))
    n = max(2, int(math.ceil(length / step)) + 1)
    s = np.linspace(0.0, 1.0, n)
    vertical = abs(wrap_angle(psi + math.pi / 2)) < 1e-9
    finger_yaw = q0[0] - q0[model.roll]
    qs = np.empty((n, model.n))
    prev = q0
    for k, sk in enumerate(s):
        p = p0 + sk * (p1 - p0)
        if vertical:
            sol = ik(model, p, [psi], block_yaw=finger_yaw, yaw_symmetry=2 * math.pi)
        else:
            sol = ik(model, p, [psi], roll=q0[model.roll])
        valid = np.flatnonzero(sol.valid)
        if not len(valid):
            raise Unreachable("straight line to ({:.0f}, {:.0f}, {:.0f}) mm leaves the workspace at "
                              "({:.0f}, {:.0f}, {:.0f}) mm; nothing moved".format(*(1000 * p1), *(1000 * p)))
        cand = sol.q[valid]
        best = cand[int(np.argmin(np.abs(cand - prev).max(axis=1)))]
        if k and np.abs(best - prev).max() > max_joint_step:
            raise Unreachable("straight line to ({:.0f}, {:.0f}, {:.0f}) mm needs a branch change of the arm "
                              "at ({:.0f}, {:.0f}, {:.0f}) mm; nothing moved".format(*(1000 * p1), *(1000 * p)))
        qs[k] = best
        prev = best
    pre = None
    if np.abs(qs[0] - q0).max() > 1e-6:
        pre = move(model, q0, qs[0], dt=dt)
    if length < 1e-9:
        seg = JointTrajectory([0.0], [qs[0]])
    else:
        # joint-space derivatives along the path parameter s in [0, 1]
        d1 = np.abs(np.gradient(qs, s, axis=0)).max(axis=0)
        d2 = np.abs(np.gradient(np.gradient(qs, s, axis=0), s, axis=0)).max(axis=0)
        vs, as_ = speed / length, accel / length
        vmax, amax = model.velocity_limits, model.accel_limits
        kv = float(np.max(d1 * vs / vmax))
        ka = float(np.max((d2 * vs * vs + d1 * as_) / amax))
        k = max(1.0, kv, math.sqrt(ka))
        vs, as_ = vs / k, as_ / (k * k)
        T, ta = profile_times([1.0], [vs], [as_])
        t = _times(T, dt)
        f = _trapezoid_fraction(t, T, ta)
        pos = np.stack([np.interp(f, s, qs[:, j]) for j in range(model.n)], axis=1)
        seg = JointTrajectory(t, pos)
    return concatenate([pre, seg]) if pre is not None else seg


def peak_rates(trajectory: JointTrajectory) -> tuple[np.ndarray, np.ndarray]:
    """Largest |velocity| and |acceleration| per joint of a sampled trajectory (finite differences)."""
    t, q = trajectory.times, trajectory.positions
    if len(t) < 3:
        return np.zeros(q.shape[1]), np.zeros(q.shape[1])
    dt = np.diff(t)
    keep = dt > 1e-12
    v = np.diff(q, axis=0)[keep] / dt[keep, None]
    tm = (t[:-1] + t[1:])[keep] / 2
    a = np.diff(v, axis=0) / np.diff(tm)[:, None] if len(v) > 1 else np.zeros((1, q.shape[1]))
    return np.abs(v).max(axis=0), np.abs(a).max(axis=0)
