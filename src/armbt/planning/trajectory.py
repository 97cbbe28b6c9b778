"""Joint trajectories under each servo's velocity and acceleration limits (the vendor's semantics).

The Interbotix SDK moves the arm with a *moving time* and an *acceleration time* written to every servo's
profile registers: each joint follows a trapezoidal velocity profile with the same two times, so all
joints start and arrive together. :func:`move` does the same: given no times it picks the shortest
``(moving_time, accel_time)`` that keeps every joint within its limits; given times it checks them and
refuses (:class:`~armbt.errors.ArmbtError`, nothing moves) if any joint would exceed a limit -- like
``set_joint_positions``.

:func:`through` chains waypoints (stopping at each, as vendor moves do); :func:`blend` runs segments
back to back but starts each one while the previous is still slowing down, so the arm passes the via
point between them without stopping (within every joint's limits); :func:`line` is a straight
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
from ..kinematics import IKSolutions, fk, ik, ik_numeric, wrap_angle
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
         speed: float = 1.0, dt: float = DT, accel_scale: float = 1.0) -> JointTrajectory:
    """Point-to-point joint move q0 -> q1, all joints arriving together.

    ``moving_time``/``accel_time`` given: the vendor's profile, checked against the limits (accel_time
    defaults to moving_time / 4, must be <= moving_time / 2). Not given: the fastest profile at ``speed``
    (0 < speed <= 1) times the velocity limits and speed^2 times the acceleration limits; ``accel_scale``
    multiplies the acceleration limits (above 1: beyond the model's, for a sweep of how hard the arm may
    accelerate before the held block slips -- the safety check limits speed, not acceleration).
    """
    q0 = np.asarray(q0, dtype=float).reshape(model.n)
    q1 = np.asarray(q1, dtype=float).reshape(model.n)
    _check_inside(model, q1, "target")
    delta = q1 - q0
    vmax, amax = model.velocity_limits, model.accel_limits * accel_scale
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
         step: float = 0.002, dt: float = DT, max_joint_step: float = 0.3, accel_scale: float = 1.0) -> JointTrajectory:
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
    # the gripper frame's roll is the roll joint's angle plus the frame's turn at home (model.roll_zero)
    frame_roll = q0[model.roll] + model.roll_zero
    finger_yaw = q0[0] - frame_roll
    qs = np.empty((n, model.n))
    prev = q0
    points = p0 + s[:, None] * (p1 - p0)
    aim = dict(block_yaw=finger_yaw, yaw_symmetry=2 * math.pi) if vertical else dict(roll=frame_roll)
    if model.ik_solver == "geometric":
        sols = (ik(model, p, [psi], **aim) for p in points)
    else:  # damped least squares over every point at once: each point's answer is the one it gets alone
        batch = ik_numeric(model, points, [psi], **aim)
        sols = (IKSolutions(*(field[k] for field in batch)) for k in range(n))
    for k, (p, sol) in enumerate(zip(points, sols)):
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
        pre = move(model, q0, qs[0], dt=dt, accel_scale=accel_scale)
    if length < 1e-9:
        seg = JointTrajectory([0.0], [qs[0]])
    else:
        # joint-space derivatives along the path parameter s in [0, 1]
        d1 = np.abs(np.gradient(qs, s, axis=0)).max(axis=0)
        d2 = np.abs(np.gradient(np.gradient(qs, s, axis=0), s, axis=0)).max(axis=0)
        vs, as_ = speed / length, accel / length
        vmax, amax = model.velocity_limits, model.accel_limits * accel_scale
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


def ramp_times(trajectory: JointTrajectory, model: ArmModel) -> tuple[float, float]:
    """How long ``trajectory`` speeds up at its start and slows down at its end (s).

    The speed is the largest joint velocity as a fraction of its limit; the ramps end / start where it
    first / last comes within 2 % of its peak (a trapezoid: both are its accel_time)."""
    t, q = trajectory.times, trajectory.positions
    if len(t) < 3:
        return 0.0, 0.0
    dt = np.diff(t)
    keep = dt > 1e-12
    speed = (np.abs(np.diff(q, axis=0))[keep] / dt[keep, None] / model.velocity_limits).max(axis=1)
    mid = (0.5 * (t[:-1] + t[1:]))[keep]
    if not len(speed) or speed.max() <= 0.0:
        return 0.0, 0.0
    near = np.flatnonzero(speed >= 0.98 * speed.max())
    return float(mid[near[0]]), float(trajectory.duration - mid[near[-1]])


def blend(model: ArmModel, segments: Sequence[JointTrajectory], may_blend: Sequence[float] | None = None,
          dt: float = DT) -> tuple[JointTrajectory, list[float]]:
    """Segments run so that each starts while the one before it slows down (a via point passed at speed).

    Segment k + 1 starts ``overlap_k = min(slow-down of k, speed-up of k + 1)`` (:func:`ramp_times`) before
    segment k ends, and the two *displacements* add: the arm's velocity during the overlap is the sum of
    a falling and a rising ramp, which stays within the larger of the two for a joint that keeps its
    direction; a joint that turns back would add two accelerations, so a junction whose blend breaks a
    joint's velocity or acceleration limit (2 % sampling tolerance) runs stop-and-go instead.
    ``may_blend[k]`` scales junction k's overlap (1 or True: the full ramps; 0 or False keeps a full stop,
    a point the arm must really be at; in between: a smaller corner cut). Every segment must start where
    the previous ends. Returns the trajectory and, per segment, the time it ends in it (what a caller
    reports as "the step being run").
    """
    segs = [s for s in segments]
    if not segs:
        raise ArmbtError("nothing to blend")
    n = len(segs)
    may = [1.0] * (n - 1) if may_blend is None else [min(max(float(m), 0.0), 1.0) for m in may_blend]
    ramps = [ramp_times(s, model) for s in segs]
    overlaps = [may[k] * min(ramps[k][1], ramps[k + 1][0]) for k in range(n - 1)]
    # the limits, or what the segments themselves reach when sampling round-off puts them a little over
    peaks = [peak_rates(s) for s in segs]
    vmax = np.maximum(model.velocity_limits, np.max([p[0] for p in peaks], axis=0))
    amax = np.maximum(model.accel_limits, np.max([p[1] for p in peaks], axis=0))
    while True:
        traj, starts = _superpose(segs, overlaps, dt)
        bad = _over_limits(traj, vmax, amax)
        if bad is None:
            break
        # unblend the junction whose overlap window holds the first violation
        windows = [(starts[k + 1], starts[k + 1] + overlaps[k]) for k in range(n - 1)]
        hit = [k for k, (a, b) in enumerate(windows) if overlaps[k] > 0 and a - 2 * dt <= bad <= b + 2 * dt]
        if not hit:
            hit = [k for k in range(n - 1) if overlaps[k] > 0]
            if not hit:  # stop-and-go breaks nothing the segments do not break themselves
                break
        overlaps[hit[0]] = 0.0
    ends = [starts[k] + segs[k].duration for k in range(n)]
    return traj, ends


def _superpose(segs, overlaps, dt):
    # every segment starts on the sample grid, so its samples and the sum's coincide (interpolating one
    # between its samples would turn its smooth velocity into steps, and those into acceleration spikes)
    starts = [0.0]
    for k in range(1, len(segs)):
        starts.append(math.ceil((starts[-1] + segs[k - 1].duration - overlaps[k - 1]) / dt - 1e-6) * dt)
    total = starts[-1] + segs[-1].duration
    t = _times(total, dt)
    q = np.repeat(segs[0].positions[:1], len(t), axis=0).astype(float)
    for s0, seg in zip(starts, segs):
        local = t - s0
        base = seg.positions[0]
        for j in range(q.shape[1]):
            q[:, j] += np.interp(local, seg.times, seg.positions[:, j]) - base[j]
    return JointTrajectory(t, q), starts


def _over_limits(traj: JointTrajectory, vmax, amax) -> float | None:
    """The first time a joint's velocity or acceleration exceeds its limit by more than 2 %, or None."""
    t, q = traj.times, traj.positions
    if len(t) < 3:
        return None
    dt = np.diff(t)
    keep = dt > 1e-12
    tv, v = (0.5 * (t[:-1] + t[1:]))[keep], np.diff(q, axis=0)[keep] / dt[keep, None]
    over_v = np.flatnonzero((np.abs(v) > vmax * 1.02).any(axis=1))
    a = np.diff(v, axis=0) / np.maximum(np.diff(tv), 1e-12)[:, None]
    over_a = np.flatnonzero((np.abs(a) > amax * 1.02).any(axis=1))
    times = ([tv[over_v[0]]] if len(over_v) else []) + ([tv[over_a[0]]] if len(over_a) else [])
    return min(times) if times else None


#: the straight segments near blocks (m/s, m/s^2) at speed 1; :func:`line` slows them further wherever a
#: joint would break its limits
LINE_SPEED = 0.40
LINE_ACCEL = 4.0


def step_trajectory(model: ArmModel, q_from, step, speed: float = 1.0, line_speed: float = LINE_SPEED,
                    accel_scale: float = 1.0) -> JointTrajectory:
    """The joint trajectory into a plan step: a straight line when it asks for one and one exists (at
    ``line_speed`` m/s, accelerating to it in ``LINE_SPEED / LINE_ACCEL`` s, both scaled by ``speed``),
    else a joint move; ``accel_scale`` multiplies every acceleration limit (see :func:`move`)."""
    q_to = np.asarray(step.q, dtype=float)
    if getattr(step, "cartesian", False) and getattr(step, "xyz", None) is not None:
        psi = step.psi if step.psi is not None else -math.pi / 2
        try:
            straight = line(model, q_from, step.xyz, psi=psi, speed=line_speed * speed,
                            accel=line_speed * LINE_ACCEL / LINE_SPEED * speed * speed * accel_scale,
                            accel_scale=accel_scale)
        except ArmbtError:
            straight = None
        # the line's last IK solution may differ from the planned q in the wrist roll; finish at q
        if straight is not None:
            if np.abs(straight.final - q_to).max() > 1e-6:
                return concatenate([straight, move(model, straight.final, q_to, speed=speed,
                                                   accel_scale=accel_scale)])
            return straight
    return move(model, q_from, q_to, speed=speed, accel_scale=accel_scale)
