"""The route search shared by pickup and place: psi -> wrist roll -> approach offset -> transit route,
the first candidate the clearance check passes."""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from ..errors import Unreachable
from ..kinematics import fk
from .body import _axis, _line_ok, _Pose, _solve, _solve_any, _vertical, _why_not
from .clearance import check_segments
from .params import RecipeParams
from .plans import Held, Plan, Step


def _start(model, start_q) -> np.ndarray:
    if start_q is None:
        return np.zeros(model.n)
    q = np.asarray(start_q, dtype=float).reshape(model.n)
    return q


def _over_base(model, theta1: float, p: RecipeParams) -> _Pose | None:
    xyz = np.array([-math.sin(theta1) * p.over_base_radius, math.cos(theta1) * p.over_base_radius,
                    p.over_base_height])
    return _solve_any(model, xyz, p.hover_psis)


def _hover(model, xy, z: float, p: RecipeParams, roll_vertical: float | None) -> _Pose | None:
    return _solve_any(model, (xy[0], xy[1], z), p.hover_psis, roll_vertical)


def _mk(name, pose: _Pose, **kw) -> Step:
    return Step(name=name, q=pose.q.copy(), xyz=pose.xyz.copy(), psi=pose.psi, roll=pose.roll, **kw)


def _transit_routes(model, start_q, start_pose_xyz, approach: _Pose, p: RecipeParams, strategy: str,
                    holding: bool):
    """Candidate (steps, poses, note) routes from start_q to the approach point, in preference order."""
    t1 = float(approach.q[0])
    roll_v = approach.roll if _vertical(approach.psi) else None
    if strategy == "seed":
        hov = _hover(model, approach.xyz[:2], max(p.hover_height, approach.xyz[2]), p, roll_v)
        if hov is None:
            return
        rot_q = np.asarray(start_q, float).copy()
        rot_q[0] = hov.q[0]
        steps = [Step("rotate", rot_q, holding=holding, settle=p.settle_waypoint),
                 _mk("hover", hov, holding=holding, settle=p.settle_waypoint)]
        yield steps, [None, hov], "seed route: rotate, hover 300 mm"
        return
    yield [], [], "direct to the approach point"
    for H in p.transit_heights:
        if H <= approach.xyz[2] + 1e-6:
            continue
        hov = _hover(model, approach.xyz[:2], H, p, roll_v)
        if hov is None:
            continue
        yield ([_mk("hover", hov, holding=holding, blend=True)], [hov], f"hop at {1000 * H:.0f} mm over the target")
        if start_pose_xyz is not None and start_pose_xyz[2] < H:
            rise = _solve_any(model, (start_pose_xyz[0], start_pose_xyz[1], H), p.hover_psis)
            if rise is not None:
                yield ([_mk("rise", rise, holding=holding, blend=True), _mk("hover", hov, holding=holding, blend=True)],
                       [rise, hov],
                       f"rise to {1000 * H:.0f} mm, hop over the target")
    del t1


def _finish(kind, strategy, steps, start_q, psi, target, held, target_xy, excl, notes, placed_yaw=None,
            approach_offset=0.0) -> Plan:
    return Plan(kind=kind, strategy=strategy, steps=steps, start_q=np.asarray(start_q, float).copy(), psi=psi,
                target=np.asarray(target, float).copy(), held=held, target_xy=np.asarray(target_xy, float).copy(),
                exclude_radius=excl, placed_yaw=placed_yaw, approach_offset=approach_offset, notes=notes)


def _offsets(p: RecipeParams) -> list[float]:
    out = [p.approach_offset]
    a = p.approach_offset
    while a - 0.01 >= p.min_approach_offset - 1e-9:
        a = round(a - 0.01, 6)
        out.append(a)
    return out


def _at_offset(model, target_xyz, psi: float, roll, offset: float) -> _Pose | None:
    """The pose that puts the centre of what the jaws hold at ``target_xyz``: that centre sits ``offset``
    along the gripper frame's x axis from the gripper point (a one-jaw gripper's, see
    :meth:`~armbt.model.ArmModel.grasp_offset`), so the gripper point goes to ``target - offset x`` -- x
    of the pose found, which turns a little with it (three rounds settle it below a micrometre)."""
    target = np.asarray(target_xyz, float)
    pose = _solve(model, target, psi, roll)
    for _ in range(3 if offset else 0):
        if pose is None:
            return None
        x = fk(model, pose.q)[:3, 0]
        pose = _solve(model, target - offset * x, psi, roll, pose.branch)
    return pose


def _plan_at(model, kind, strategy, p, start_q, target_xyz, psis, roll_for, obstacles, target_xy, excl,
             held: Held, pre_near, post_steps_fn, what: str, carried: Sequence = (), offset: float = 0.0):
    """Shared search: psi -> roll -> approach offset -> route. Returns (Plan pieces) or raises. ``offset``:
    where the held thing's centre sits along the gripper's x axis (:func:`_at_offset`), 0 between two
    fingers."""
    reasons = []
    start_q = _start(model, start_q)
    start_xyz = fk(model, start_q)[:3, 3]
    for psi in psis:
        t1_front = math.atan2(-target_xyz[0], target_xyz[1])
        rolls = roll_for(t1_front, psi)
        why = None
        for roll in rolls:
            tgt = _at_offset(model, target_xyz, psi, roll, offset)
            if tgt is None:
                why = f"the {kind} point is {_why_not(model, target_xyz, psi)}"
                continue
            axis = _axis(t1_front, psi)  # the same world direction on the over-the-top branch
            for a in _offsets(p):
                app = _solve(model, tgt.xyz - a * axis, psi, roll, tgt.branch)
                if app is None:
                    reason = _why_not(model, tgt.xyz - a * axis, psi)
                    why = f"its approach point {1000 * a:.0f} mm back is {reason}"
                    continue
                if _line_ok(model, app, tgt, p.line_samples) is None:
                    why = "the straight line from the approach point leaves the joint limits"
                    continue
                near_steps, near_poses = pre_near(app, tgt, a)
                post_steps, post_poses = post_steps_fn(tgt, app)
                if p.check_clearance:
                    # everything after the approach point is the same whatever the route to it: checked
                    # once here, not once per route (a retreat into a neighbour failed all 13 routes of a
                    # roll in turn: 0.7 s of a real arm standing still)
                    problems = check_segments(model, near_steps[0].q, near_steps[1:] + post_steps,
                                              near_poses[1:] + post_poses, obstacles, target_xy, excl, held, p,
                                              carried, start_pose=near_poses[0])
                    if problems:
                        why = problems[0]
                        continue
                # a place carries its block along the route (its kind here is the action at the target)
                for route, route_poses, note in _transit_routes(model, start_q, start_xyz, app, p, strategy,
                                                                holding=(kind == "release")):
                    steps = route + near_steps + post_steps
                    if p.check_clearance:  # the route and the move onto the approach point
                        problems = check_segments(model, start_q, route + near_steps[:1], route_poses + near_poses[:1],
                                                  obstacles, target_xy, excl, held, p, carried)
                        if problems:
                            why = problems[0]
                            continue
                    notes = [note, f"psi {math.degrees(psi):.0f} deg, approach {1000 * a:.0f} mm"]
                    if a < p.approach_offset - 1e-9:
                        notes.append(f"approach shortened from {1000 * p.approach_offset:.0f} mm to reach")
                    return steps, tgt, a, notes
        reasons.append(f"psi {math.degrees(psi):.0f} deg: {why}")
    raise Unreachable(f"cannot {what}: " + "; ".join(reasons))

