"""The seed's motion recipes (§V-A pickup, §V-B place) as waypoint plans, pure functions of plain data.

A :class:`Plan` is a list of :class:`Step`: a joint target ``q`` (n,), what the gripper does on arrival
(``None`` | ``"open"`` | ``"close"``), whether the segment *into* this step should be a Cartesian
straight line (``cartesian``; the IK target ``xyz``/``psi``/``roll`` of the step lets a trajectory
generator interpolate it) and how long to wait after (``settle``). Semantics of one step: move from
the previous step's ``q`` (the plan's ``start_q`` for the first) to ``q``, then apply ``gripper``,
then wait ``settle`` seconds.

The pieces live beside this module: :mod:`.params` (the constants, strategies), :mod:`.plans` (the plan
types), :mod:`.body` (the arm's body and IK poses), :mod:`.clearance` (the collision check), :mod:`.routes`
(the route search); this module is the recipes themselves (pickup, place, park) and re-exports the
public names of the others.

Errors
    :class:`armbt.errors.Unreachable` with the reasons for every psi tried when no plan exists.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import inspect
from collections import deque
from dataclasses import replace
from typing import Callable, Iterable, Sequence

import numpy as np

from ..errors import ArmbtError
from ..kinematics import CUBE_SYMMETRY, fold_angle, square_rolls
from . import trajectory
from .body import _finger_yaw, _vertical, arm_points
from .clearance import _boxes, _joint_move_clear, check_plan, check_segments, path_collisions
from .layout import Slot, as_block, as_blocks
from .params import ADAPTIVE, HALF_PI, SEED, STRATEGIES, VERTICAL, RecipeParams, params_for
from .plans import Held, Plan, Step
from .routes import _finish, _hover, _mk, _over_base, _plan_at

__all__ = ["ADAPTIVE", "HALF_PI", "SEED", "STRATEGIES", "VERTICAL", "Held", "Plan", "RecipeParams", "Step",
           "arm_points", "check_plan", "check_segments", "first_placeable", "grasp_point", "park_route",
           "params_for", "plan_pickup", "plan_place", "release_point", "yaw_error", "PARK_CHECK",
           "blend_where_clear"]


#: rad: a plan asked for again from joints this close to the first ask's (each joint) is the first plan
#: (two encoder ticks: a holding servo's reading flickers by one between two reads in the same tick)
REUSE_TOLERANCE = 0.003


def _reusing_recent(plan_fn):
    """Let ``plan_fn`` hand back (a copy of) one of its last few plans when asked again with the same
    arguments from (nearly) the same joints.

    The trees check a plan before they commit to it -- ``select_block`` with ``pickable`` plans the
    pickup, ``plan_slot`` with ``placeable`` the place -- and the motion node that follows, in the same
    tick, plans it again: up to half a second of planning per block that a real arm spends standing still
    (the sim backend's clock does not see it). Same arguments = the same plain values (:func:`plain_key`;
    the model by identity); joints within :data:`REUSE_TOLERANCE`. A copy both ways: the motion nodes add steps and
    blends to the plan they get."""
    signature = inspect.signature(plan_fn)
    recent: deque = deque(maxlen=8)

    @functools.wraps(plan_fn)
    def plan(model, *args, **kwargs):
        bound = signature.bind(model, *args, **kwargs)
        bound.apply_defaults()
        arguments = dict(bound.arguments)
        del arguments["model"]
        start = arguments.pop("start_q")
        start = None if start is None else np.asarray(start, dtype=float)
        try:
            key = plain_key(arguments)
        except TypeError:  # an argument of a kind with no plain value: planned afresh
            return plan_fn(model, *args, **kwargs)
        for seen_model, seen_key, seen_start, seen_plan in recent:
            if seen_model is model and seen_key == key and _close(seen_start, start):
                return copy.deepcopy(seen_plan)
        result = plan_fn(model, *args, **kwargs)
        recent.append((model, key, start, copy.deepcopy(result)))
        return result

    return plan


def plain_key(value) -> tuple:
    """``value`` as nested tuples of plain values, equal exactly when the values are: the type of every
    number, string and container counts (``1`` is not ``1.0``, ``-0.0`` not ``0.0``), an array by its dtype,
    shape and bytes, a dataclass by its type and fields, a mapping in its order. TypeError for a value of
    any other kind."""
    if isinstance(value, np.generic):  # before float: numpy's float64 is a float
        return (value.dtype.str, value.tobytes())
    if value is None or type(value) in (bool, int, str, bytes):
        return (type(value).__name__, value)
    if type(value) is float:
        return ("float", value.hex())
    if isinstance(value, np.ndarray):
        return ("ndarray", value.dtype.str, value.shape, value.tobytes())
    if type(value) in (list, tuple):
        return (type(value).__name__, tuple(plain_key(v) for v in value))
    if type(value) is dict:
        return ("dict", tuple((plain_key(k), plain_key(v)) for k, v in value.items()))
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return (type(value).__qualname__,
                tuple((f.name, plain_key(getattr(value, f.name))) for f in dataclasses.fields(value)))
    raise TypeError(f"no plain value for a {type(value).__name__}")


def _close(a, b) -> bool:
    if a is None or b is None:
        return a is None and b is None
    return a.shape == b.shape and bool(np.all(np.abs(a - b) <= REUSE_TOLERANCE))


# ---------------------------------------------------------------------------------------------
# Pickup (seed §V-A)
# ---------------------------------------------------------------------------------------------
def grasp_point(block, params: RecipeParams = SEED) -> np.ndarray:
    """Gripper point for grasping ``block``: its top-face centre lowered by a fraction of its height."""
    b = as_block(block)
    z = max(b.top - params.grasp_depth_fraction * b.height, params.min_grasp_z)
    return np.array([b.position[0], b.position[1], z])


@_reusing_recent
def plan_pickup(model, block, strategy: str = "seed", obstacles: Sequence = (), *, start_q=None,
                params: RecipeParams | dict | None = None) -> Plan:
    """Plan to grasp ``block`` (Block or dict, top-face centre given) and lift it.

    ``obstacles``: the other blocks/distractors on the board (the target itself, matched by position,
    is removed). ``start_q``: where the arm is (default: home, all zeros). Returns a :class:`Plan`
    whose ``held`` says how the block sits in the gripper (give it to :func:`plan_place`).
    """
    p = params_for(strategy, params, model)
    b = as_block(block)
    target = grasp_point(b, p)
    depth = b.top - target[2]
    others = [o for o in as_blocks(obstacles)
              if np.linalg.norm(np.asarray(o.position) - np.asarray(b.position)) > 0.002
              and not (b.id is not None and o.id == b.id)]
    excl = 0.5 * b.edge
    what = f"pick up the {b.size} {b.colour} block at ({', '.join(f'{1000 * v:.0f}' for v in b.position)}) mm"
    held_open = Held(b.size, b.height, depth, 0.0, b.colour)

    def roll_for(t1, psi):
        return square_rolls(t1, b.yaw, model.roll_zero) if _vertical(psi) else [0.0]

    def near(app, tgt, a):
        return ([_mk("approach", app, settle=p.settle_waypoint),
                 _mk("descend", tgt, cartesian=True, near_target=True),
                 _mk("grasp", tgt, gripper="close", settle=p.settle_gripper, near_target=True),
                 _mk("lift", app, cartesian=True, holding=True, near_target=True)],
                [app, tgt, tgt, app])

    def post(tgt, app):
        if strategy != "seed":
            return [], []
        roll_v = app.roll if _vertical(app.psi) else None
        hov = _hover(model, app.xyz[:2], max(p.hover_height, app.xyz[2]), p, roll_v)
        base = _over_base(model, float(app.q[0]), p)
        steps, poses = [], []
        if hov is not None:
            steps.append(_mk("retreat", hov, holding=True, settle=p.settle_waypoint))
            poses.append(hov)
        if base is not None:
            steps.append(_mk("over_base", base, holding=True, settle=p.settle_waypoint))
            poses.append(base)
        return steps, poses

    # the target counts as an obstacle on the way in (not at the target segments), not once it is held
    obstacles_in = others + [b]
    # a one-jaw gripper comes down with its fixed jaw jaw_gap clear of the block's face; the moving jaw then
    # pushes the block against it (held: its centre at grasp_offset)
    jaw = model.grasp_offset(b.edge) - (model.jaw_gap if model.gripper_jaws == 1 else 0.0)
    steps, tgt, a, notes = _plan_at(model, "grasp", strategy, p, start_q, target, p.pick_psis, roll_for, obstacles_in,
                                    b.xy, excl, held_open, near, post, what, carried=[b], offset=jaw)
    # open the gripper on the way: on the first step
    steps[0].gripper = "open" if steps[0].gripper is None else steps[0].gripper
    for step in steps:
        if step.gripper == "close":
            step.closes_on = b.edge + (model.jaw_gap if model.gripper_jaws == 1 else 0.0)
    finger_yaw = _finger_yaw(model, tgt.q)
    held = Held(b.size, b.height, depth, fold_angle(b.yaw - finger_yaw, CUBE_SYMMETRY), b.colour, psi=tgt.psi)
    return _finish("pickup", strategy, steps, start_q if start_q is not None else np.zeros(model.n), tgt.psi, target,
                   held, b.xy, excl, notes, approach_offset=a)


# ---------------------------------------------------------------------------------------------
# Place (seed §V-B)
# ---------------------------------------------------------------------------------------------
def release_point(xy, support_height: float, held: Held, params: RecipeParams = SEED) -> np.ndarray:
    """Gripper point at release: the held block's bottom ``release_gap`` above the support."""
    return np.array([xy[0], xy[1], support_height + params.release_gap + held.edge - held.grasp_depth])


@_reusing_recent
def plan_place(model, target_xyz, yaw: float = 0.0, support_height: float | None = None, strategy: str = "seed", *,
               held=None, obstacles: Sequence = (), start_q=None, params: RecipeParams | dict | None = None) -> Plan:
    """Plan to put the held block down at ``target_xyz`` and let go.

    ``target_xyz``: a :class:`~armbt.planning.layout.Slot` (its position, support height and yaw are
    used) or (x, y[, z]) where the block's centre goes; ``support_height`` is the height of the surface
    it rests on (default: a Slot's, else 0). ``yaw``: wanted world yaw of the block (the gripper turns
    to make it so for a vertical place; a horizontal place cannot turn the block and reports the yaw it
    gets in ``plan.placed_yaw``). ``held``: the pickup plan's ``held`` (or a Block / size name).
    ``obstacles``: the blocks on the board (the column under the target is the support, not an obstacle).
    """
    p = params_for(strategy, params, model)
    h = Held.of(held)
    if isinstance(target_xyz, Slot):
        slot = target_xyz
        xy = slot.xy
        support = slot.support_height if support_height is None else support_height
        yaw = slot.yaw if yaw == 0.0 else yaw
    else:
        xy = np.asarray(target_xyz, float)[:2]
        support = 0.0 if support_height is None else float(support_height)
    target = release_point(xy, support, h, p)
    excl = 0.5 * h.edge
    what = (f"place the {h.size} block at ({1000 * xy[0]:.0f}, {1000 * xy[1]:.0f}) mm on a support "
            f"{1000 * support:.0f} mm high")

    def roll_for(t1, psi):
        return square_rolls(t1, yaw - h.yaw_offset, model.roll_zero) if _vertical(psi) else [0.0]

    def near(app, tgt, a):
        return ([_mk("approach", app, holding=True, settle=p.settle_waypoint),
                 _mk("descend", tgt, cartesian=True, holding=True, near_target=True),
                 _mk("release", tgt, gripper="open", settle=p.settle_gripper, holding=True, near_target=True),
                 _mk("retreat", app, cartesian=True, near_target=True)],
                [app, tgt, tgt, app])

    def post(tgt, app):
        if strategy != "seed":
            return [], []
        base = _over_base(model, float(app.q[0]), p)
        return ([_mk("over_base", base, settle=p.settle_waypoint)], [base]) if base is not None else ([], [])

    # the seed places vertically or horizontally; a block grasped at another pitch is tilted in the hand
    # by the difference, so its own pitch comes first
    psis = p.place_psis if _vertical(h.psi) else (h.psi,) + tuple(q for q in p.place_psis if abs(q - h.psi) > 1e-9)
    steps, tgt, a, notes = _plan_at(model, "release", strategy, p, start_q, target, psis, roll_for,
                                    as_blocks(obstacles), xy, excl, h, near, post, what,
                                    offset=model.grasp_offset(h.edge))
    finger_yaw = _finger_yaw(model, tgt.q)
    placed = fold_angle(finger_yaw + h.yaw_offset, CUBE_SYMMETRY)
    return _finish("place", strategy, steps, start_q if start_q is not None else np.zeros(model.n), tgt.psi, target, h,
                   xy, excl, notes, placed_yaw=placed, approach_offset=a)


def yaw_error(a: float, b: float) -> float:
    """|a - b| folded by the cube's quarter-turn symmetry."""
    return abs(fold_angle(a - b, CUBE_SYMMETRY))


# ---------------------------------------------------------------------------------------------
# Out of the camera's view
# ---------------------------------------------------------------------------------------------

#: the park route's check is stricter than the plans' (fatter links, wider side margin): the sim's arm
#: links are boxes around the servos, and a 6-high stack knocked by an elbow passing 45 mm beside it
#: and 50 mm above it was "clear" under the plans' margins
PARK_CHECK = dict(link_radius=0.035, gripper_radius=0.025, side_margin=0.015)


def park_route(model, start_q, park_q, obstacles: Sequence = (), params: RecipeParams | None = None,
               extra_height: float = 0.06) -> list[tuple[str, np.ndarray]]:
    """Joint targets from ``start_q`` to the park pose that keep the arm clear of ``obstacles``.

    A direct joint move if it is clear (every obstacle counted ``extra_height`` taller: a block just
    placed on a known column is not in a stale block list), else ``upright`` (the arm straight up in
    the current waist direction: the model's named pose ``upright``), ``turn`` (the waist to the park
    pose's, still upright), then park:
    the folded park pose has its elbow low behind the base, and turning the waist on the way there
    sweeps it (or the upper arm) through whatever stands around the base."""
    p = replace(params or SEED, **PARK_CHECK)
    q0 = np.asarray(start_q, float)
    park_q = np.asarray(park_q, float)
    boxes = [replace(b, top=b.top + extra_height) for b in _boxes(obstacles)]
    if _joint_move_clear(model, q0, park_q, boxes, p):
        return [("park", park_q)]
    up, turn = model.pose("upright"), model.pose("upright")
    up[0], up[model.roll] = q0[0], q0[model.roll]
    turn[0], turn[model.roll] = park_q[0], park_q[model.roll]
    return [("upright", up), ("turn", turn), ("park", park_q)]


def first_placeable(choose: Callable[[list], Slot], plan: Callable[[Slot], Plan], tries: int,
                    reserved: Iterable = ()) -> tuple[Slot, Plan]:
    """The first slot ``choose(reserved)`` offers that ``plan(slot)`` can place into, with that plan.

    A slot whose plan fails is set aside (added to ``reserved`` as a point) and the next is asked for,
    up to ``tries`` slots. Raises :class:`ArmbtError`: when no slot is left (``choose`` raised) or none
    of ``tries`` could be planned, with the last refusal's reason.
    """
    reserved = list(reserved)
    problem = None
    for _ in range(tries):
        try:
            slot = choose(reserved)
        except ArmbtError as error:
            raise ArmbtError(str(error) if problem is None else f"{error} (last refused: {problem})") from None
        try:
            return slot, plan(slot)
        except ArmbtError as error:
            problem = error
            reserved.append((slot.xy, 0.001))
    raise ArmbtError(f"no slot a place plan exists for among {tries} tried: {problem}")



#: the corner cuts tried at a via point, largest first (fractions of the ramps that overlap)
BLEND_FRACTIONS = (1.0, 0.5, 0.25)


def blend_where_clear(model, plan: Plan, obstacles: Sequence = (), carried: Sequence = (), speed: float = 1.0,
                      params: RecipeParams | None = None, line_speed: float = trajectory.LINE_SPEED,
                      accel: float = 1.0) -> Plan:
    """Let the arm pass each of the plan's via points without stopping where the clearance check allows.

    A via point is a step with no settle that is not the last, and no gripper action but an open with
    nothing held (which the executor passes when the fingers are open already). For each, the two
    segments meeting there are blended (:func:`trajectory.blend`) with the largest of ``BLEND_FRACTIONS``
    whose rounded corner -- the samples of the overlap, at the executor's timing -- keeps the arm (and the
    held block) clear of every obstacle, the target column included: the checked plan went straight
    through the point, the blend does not. None clear: the arm stops there (``blend`` 0). ``carried``:
    what the hand holds on the holding steps (a pickup's block, not an obstacle then). Sets ``blend`` on
    the steps in place and returns the plan.
    """
    p = params or params_for(plan.strategy, model=model)
    steps = plan.steps
    free = list(as_blocks(obstacles))
    carried_blocks = as_blocks(carried)
    # a pickup's block: an obstacle until it is held (matched by position, like the plans' ``carried``)
    held_away = [o for o in free if not any(np.linalg.norm(o.xy - c.xy) < 0.002 and abs(o.top - c.top) < 0.002
                                            for c in carried_blocks)]
    q_prev = np.asarray(plan.start_q, float)
    for k in range(len(steps) - 1):
        a, b = steps[k], steps[k + 1]
        q_from = q_prev
        q_prev = np.asarray(a.q, float)
        # an open with nothing held is passed when the fingers are open already (the executor's rule)
        if (a.gripper and not (a.gripper == "open" and not a.holding)) or a.settle > 1e-9:
            continue
        seg_a = trajectory.step_trajectory(model, q_from, a, speed, line_speed, accel)
        seg_b = trajectory.step_trajectory(model, a.q, b, speed, line_speed, accel)
        chosen = 0.0
        for fraction in BLEND_FRACTIONS:
            traj, ends = trajectory.blend(model, [seg_a, seg_b], [fraction])
            t0 = ends[1] - seg_b.duration  # when b starts: the overlap is [t0, end of a]
            window = (traj.times >= t0 - 1e-9) & (traj.times <= ends[0] + 1e-9)
            if not window.any() or ends[0] - t0 < 1e-6:
                break  # nothing overlaps (the blend was refused at the limits): a stop
            holding = a.holding or b.holding
            obs = held_away if holding else free
            if not path_collisions(model, traj.positions[window][::2], obs, plan.held if holding else None, p):
                chosen = fraction
                break
        a.blend = chosen
    return plan
