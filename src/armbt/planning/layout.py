"""Which block next, and where it goes: pure functions of the block list (no I/O, no randomness).

Blocks
    A block is a :class:`Block` or a plain dict with the same keys::

        {"colour": "red", "size": "large", "position": [x, y, z_top], "yaw": 0.0, "level": 0}

    ``position`` is the centre of the block's **top face** in the world frame (metres), ``level`` 0 means
    resting on the board (1 = on one block, ...). ``color`` is accepted for ``colour``; ``id`` is kept.
    Anything with ``kind`` other than ``"block"`` (a distractor) is never selected, only avoided.

Selection
    :func:`select_block` filters (region / half_plane / colour / size / level / top / misplaced) and orders
    (distance / rainbow / size) the blocks and returns the first, or ``None``. ``misplaced`` takes a
    layout object (anything with ``holds(blocks, i)``); :mod:`armbt.events` resolves a tree's layout spec.

Slots
    The geometry every layout builds on (the layouts themselves are in :mod:`armbt.events`, each with
    the event that owns it): :func:`find_free_spot`, :func:`stack_slot` and :func:`stack_candidates`,
    :func:`stacked_on`, columns and stacks. Every slot choice is a function of its inputs only: candidates
    are generated on a fixed grid and tried in a fixed order (distance, then x, then y), so the same blocks
    give the same slot. A slot is returned only if a vertical place there (and its approach point) is
    within the arm's joint limits; :class:`NoSlot` says why when none is.
"""

from __future__ import annotations

import functools
import itertools
import math
from typing import Iterable, Mapping, Sequence

import numpy as np

from ..errors import ArmbtError, did_you_mean
from ..world import (  # noqa: F401
    BOARD_Z_TOL,
    COLOURS,
    RAINBOW,
    SIZES,
    TAG_SIZE,
    Block,
    Slot,
    as_block,
    as_blocks,
    board,
    box_distance,
    clear_of_base,
    on_board,
    stack_fillings,
)

#: the margin slots keep from the arm's base
BASE_MARGIN = 0.02
#: free gap kept between a new slot's footprint and any other footprint (room for the open fingers)
SLOT_GAP = 0.020
#: margin kept from the board tags (slots never cover a tag, so calibration keeps working)
TAG_MARGIN = 0.010
#: horizontal / vertical tolerance for "this block stands on that one"
STACK_XY_TOL = 0.015
STACK_Z_TOL = 0.008


class NoSlot(ArmbtError):
    """No slot of the requested layout is free and reachable."""


# ---------------------------------------------------------------------------------------------
# Blocks
# ---------------------------------------------------------------------------------------------
def footprint_distance(a_xy, a_edge: float, a_yaw: float, b_xy, b_edge: float, b_yaw: float) -> float:
    """A lower bound on the horizontal gap between two square footprints (0 if they may touch).

    Uses the separating-axis test on both squares' axes (exact for two squares)."""
    a_xy, b_xy = np.asarray(a_xy, float), np.asarray(b_xy, float)
    d = b_xy - a_xy
    gap = -math.inf
    for yaw in (a_yaw, b_yaw):
        for ang in (yaw, yaw + math.pi / 2):
            axis = np.array([math.cos(ang), math.sin(ang)])
            ra = _half_extent_on(axis, a_edge, a_yaw)
            rb = _half_extent_on(axis, b_edge, b_yaw)
            gap = max(gap, abs(float(d @ axis)) - ra - rb)
    return max(gap, 0.0)


SQRT_2, SQRT_HALF = math.sqrt(2.0), math.sqrt(0.5)


def _certainly_apart(a_xy, a_edge: float, b_xy, b_edge: float, gap: float) -> bool:
    """True when :func:`footprint_distance` of the two squares (any yaws) is at least ``gap`` for sure, from their
    centres' distance alone: on one of a square's own axes the centres lie at least |d| / sqrt 2 apart, that
    square reaches half its edge along it and the other at most half its diagonal. Cheap, so a check against
    many footprints computes the exact gap only for the near ones (with a margin over the rounding)."""
    d = math.hypot(b_xy[0] - a_xy[0], b_xy[1] - a_xy[1]) * SQRT_HALF
    ha, hb = 0.5 * a_edge, 0.5 * b_edge
    return d - max(ha + SQRT_2 * hb, SQRT_2 * ha + hb) >= gap + 1e-9


def _half_extent_on(axis, edge: float, yaw: float) -> float:
    c, s = math.cos(yaw), math.sin(yaw)
    h = edge / 2
    return h * (abs(axis[0] * c + axis[1] * s) + abs(-axis[0] * s + axis[1] * c))


def stack_parents(blocks: Sequence) -> list[int | None]:
    """For each block the index of the block it stands on (None: on the board or unsupported)."""
    bl = as_blocks(blocks)
    parents: list[int | None] = []
    for i, b in enumerate(bl):
        best = None
        for j, o in enumerate(bl):
            if j == i:
                continue
            if abs(o.top - b.bottom) <= STACK_Z_TOL and np.linalg.norm(o.xy - b.xy) <= max(
                    STACK_XY_TOL, 0.5 * min(o.edge, b.edge)):
                if best is None or np.linalg.norm(o.xy - b.xy) < np.linalg.norm(bl[best].xy - b.xy):
                    best = j
        parents.append(best)
    return parents


def is_top(blocks: Sequence, i: int) -> bool:
    """Nothing stands on block i (its top is free to grasp)."""
    bl = as_blocks(blocks)
    b = bl[i]
    for j, o in enumerate(bl):
        # centres closer than half the edges' sum: the footprints overlap whatever the yaws (each square
        # holds its inscribed circle), so no separate footprint test is needed
        if j != i and o.bottom >= b.top - STACK_Z_TOL and o.bottom <= b.top + STACK_Z_TOL \
                and np.linalg.norm(o.xy - b.xy) < 0.5 * (o.edge + b.edge):
            return False
    return True


# ---------------------------------------------------------------------------------------------
# Selection
# ---------------------------------------------------------------------------------------------
def _inside(box, x: float, y: float, shrink: float = 0.0) -> bool:
    return box[0] + shrink <= x <= box[1] - shrink and box[2] + shrink <= y <= box[3] - shrink


REGIONS = {
    "positive_half": lambda x, y: y > 0.0,
    "negative_half": lambda x, y: y < 0.0,
    "left": lambda x, y: x < 0.0,
    "right": lambda x, y: x > 0.0,
    "tag_box": lambda x, y: _inside(board().tag_box, x, y),
    # the tag box shrunk by 12 mm: where event 2's inputs start (fully inside it); its stacks sit on the corners
    "tag_box_inside": lambda x, y: _inside(board().tag_box, x, y, 0.012),
    "board": lambda x, y: _inside((*board().x, *board().y), x, y),
}
HALF_PLANES = {"positive": "positive_half", "negative": "negative_half", "left": "left", "right": "right",
               "y>0": "positive_half", "y<0": "negative_half", "x<0": "left", "x>0": "right"}


def _in_region(region, x: float, y: float) -> bool:
    if region is None:
        return True
    if isinstance(region, str):
        key = HALF_PLANES.get(region, region)
        if key not in REGIONS:
            raise ArmbtError(f"unknown region {region!r} (known: {', '.join(sorted(REGIONS))} or "
                             "{x: [min, max], y: [min, max]})")
        return REGIONS[key](x, y)
    if isinstance(region, Mapping):
        xr = region.get("x", (-math.inf, math.inf))
        yr = region.get("y", (-math.inf, math.inf))
        return xr[0] <= x <= xr[1] and yr[0] <= y <= yr[1]
    if isinstance(region, (list, tuple)) and len(region) == 4:
        return region[0] <= x <= region[1] and region[2] <= y <= region[3]
    raise ArmbtError(f"region {region!r}: a name, {{x: [min, max], y: [min, max]}} or [xmin, xmax, ymin, ymax]")


def _as_set(v):
    if v is None:
        return None
    if isinstance(v, (str, int)):
        return {v}
    return set(v)


WHERE_KEYS = {"region", "half_plane", "colour", "color", "size", "level", "top", "not_id", "misplaced"}


def where_problem(where: Mapping) -> str | None:
    """What is wrong with the keys of a ``where`` filter (None: nothing): a typo must not pass every block."""
    unknown = [k for k in where if k not in WHERE_KEYS]
    if not unknown:
        return None
    return (f"unknown filter key {unknown[0]!r} (known: {', '.join(sorted(WHERE_KEYS))})"
            + did_you_mean(str(unknown[0]), sorted(WHERE_KEYS)))


def matches(blocks: Sequence, i: int, where: Mapping | None) -> bool:
    """Does block i of ``blocks`` satisfy the filter ``where`` (see :func:`select_block`)?"""
    bl = as_blocks(blocks)
    b = bl[i]
    if b.kind != "block":
        return False
    where = dict(where or {})
    problem = where_problem(where)
    if problem:
        raise ArmbtError(problem)
    x, y = b.position[0], b.position[1]
    if not _in_region(where.get("region"), x, y):
        return False
    hp = where.get("half_plane")
    if hp is not None and not _in_region(hp, x, y):
        return False
    colours = _as_set(where.get("colour", where.get("color")))
    if colours is not None and b.colour not in colours:
        return False
    sizes = _as_set(where.get("size"))
    if sizes is not None and b.size not in sizes:
        return False
    levels = _as_set(where.get("level"))
    if levels is not None and b.level not in levels:
        return False
    top = where.get("top", True)
    if top and not is_top(bl, i):
        return False
    ids = _as_set(where.get("not_id"))
    if ids is not None and b.id in ids:
        return False
    layout = where.get("misplaced")
    if layout is not None:
        if not hasattr(layout, "holds"):  # a tree's layout spec: armbt.events resolves it to its Layout
            raise ArmbtError("misplaced: a Layout (armbt.events.layout_of) is needed here, got "
                             f"{layout!r}; use armbt.events.filter_blocks")
        if layout.holds(bl, i):
            return False
    return True


def _um(v: float) -> float:
    """A length to the micrometre: what the orders compare, so float noise below that is a tie, not a rank."""
    return round(v, 6)


def order_key(b: Block, order_by: str) -> tuple:
    """Sort key: ``distance`` (nearest first), ``rainbow`` (ROYGBV, large before small, then nearest),
    ``size`` (large first, then nearest); ``-`` in front reverses the primary criterion. Lengths equal to
    the micrometre tie; ties are broken by level (top-most first), x, y, so the order is total and
    deterministic (y, the last key, is compared as it is)."""
    reverse = order_by.startswith("-")
    key = order_by.lstrip("-+")
    tie = (-b.level, _um(b.position[0]), b.position[1])
    sgn = -1 if reverse else 1
    size_rank = 0 if b.size == "large" else 1
    if key == "distance":
        return (sgn * _um(b.distance),) + tie
    if key == "rainbow":
        return (sgn * b.rainbow, size_rank, _um(b.distance)) + tie
    if key == "size":
        return (sgn * size_rank, _um(b.distance)) + tie
    if key == "height":  # highest top first (unstacking)
        return (-sgn * _um(b.top), _um(b.distance)) + tie
    raise ArmbtError(f"unknown order_by {order_by!r} (known: distance, rainbow, size, height)")


def filter_blocks(blocks: Sequence, where: Mapping | None = None, order_by: str = "distance") -> list[Block]:
    """Every block matching ``where``, in ``order_by`` order."""
    bl = as_blocks(blocks)
    hits = [b for i, b in enumerate(bl) if matches(bl, i, where)]
    return sorted(hits, key=lambda b: order_key(b, order_by))


def select_block(blocks: Sequence, where: Mapping | None = None, order_by: str = "distance") -> Block | None:
    """The first block matching ``where`` in ``order_by`` order, or None.

    ``where`` keys (all optional, all must hold):
      ``region``: ``positive_half`` | ``negative_half`` | ``left`` | ``right`` | ``tag_box`` | ``board`` |
      ``{x: [lo, hi], y: [lo, hi]}`` | ``[xmin, xmax, ymin, ymax]``;
      ``half_plane``: ``positive`` (y > 0) | ``negative`` | ``left`` (x < 0) | ``right``;
      ``colour``/``color``, ``size``, ``level``: a value or a list of values;
      ``top``: only blocks with nothing on them (default True: a covered block cannot be picked);
      ``not_id``: ids to skip;
      ``misplaced``: a layout object: only blocks it does not hold (``armbt.events`` passes a tree's layout).
    """
    hits = filter_blocks(blocks, where, order_by)
    return hits[0] if hits else None


# ---------------------------------------------------------------------------------------------
# Slots
# ---------------------------------------------------------------------------------------------



def _model(model):
    return _default_model() if model is None else model


@functools.lru_cache(maxsize=None)
def _default_model():
    """The RX200, built once: a model never changes, and its per-model stores (IK, place checks) then serve every
    caller that names no arm."""
    from ..model import ArmModel

    return ArmModel.rx200()


def vertical_place_ok(model, xy, support_height: float, edge: float, approach_offset: float = 0.03,
                      grasp_depth_fraction: float = 0.5, release_gap: float = 0.004) -> bool:
    """Is a vertical place of a block of ``edge`` at ``xy`` on ``support_height`` (and its approach
    point ``approach_offset`` above) inside the joint limits? Same heights as :mod:`.recipes`. An arm whose
    file names its own ``recipe: place_psis`` (the SO-101, which reaches a stack's top only tilted or level)
    may place there at any of them, its approach point ``approach_offset`` back along that psi."""
    return vertical_places_ok(model, [xy], support_height, edge, approach_offset, grasp_depth_fraction,
                              release_gap)[0]


#: answers of the place checks kept per model: a run's free-spot searches ask the same grid spots again
PLACE_MEMO_SIZE = 20000


def _remembered(model, check, xys, *args) -> list[bool]:
    """``check(model, xys, *args)`` through a per-model store of answers (each a pure function of the model, the
    spot and ``args``): the spots not in it are asked together, in their order."""
    memo = model.cached("place_memo", lambda _: {})
    keys = [(check.__name__, float(xy[0]), float(xy[1]), *args) for xy in xys]
    missing = [i for i, key in enumerate(keys) if key not in memo]
    if missing:
        for i, answer in zip(missing, check(model, [xys[i] for i in missing], *args)):
            memo[keys[i]] = answer
        if len(memo) > PLACE_MEMO_SIZE:
            memo.clear()
    return [memo[key] for key in keys]


def vertical_places_ok(model, xys, support_height: float, edge: float, approach_offset: float = 0.03,
                       grasp_depth_fraction: float = 0.5, release_gap: float = 0.004) -> list[bool]:
    """:func:`vertical_place_ok` at each of ``xys``: each psi's IK asked for every spot still undecided at once
    (:func:`~armbt.kinematics.ik_each`; the same answers as one spot at a time)."""
    return _remembered(_model(model), _vertical_places_ok, xys, float(support_height), float(edge),
                       float(approach_offset), float(grasp_depth_fraction), float(release_gap))


def _vertical_places_ok(model, xys, support_height, edge, approach_offset, grasp_depth_fraction, release_gap):
    from ..kinematics import ik_each

    z = support_height + release_gap + edge * (1.0 - grasp_depth_fraction)
    psis = model.recipe.get("place_psis", (-math.pi / 2,))
    ok = [False] * len(xys)
    for psi in psis:
        todo = [i for i in range(len(xys)) if not ok[i]]
        if not todo:
            break
        points = []
        for i in todo:
            xy = xys[i]
            if psi == -math.pi / 2:
                points += [(xy[0], xy[1], z), (xy[0], xy[1], z + approach_offset)]
            else:
                heading = math.atan2(-xy[0], xy[1])
                axis = (-math.sin(heading) * math.cos(psi), math.cos(heading) * math.cos(psi), math.sin(psi))
                points += [(xy[0], xy[1], z), (xy[0] - approach_offset * axis[0], xy[1] - approach_offset * axis[1],
                                               z - approach_offset * axis[2])]
        sols = ik_each(model, points, [psi])
        for k, i in enumerate(todo):
            ok[i] = bool(sols[2 * k].valid.any() and sols[2 * k + 1].valid.any())
    return ok


def offset_place_ok(model, xy, support_height: float, edge: float, approach_offset: float = 0.03,
                    grasp_depth_fraction: float = 0.5, release_gap: float = 0.004) -> bool:
    """Can a place put an unturned block of ``edge`` at ``xy`` where a one-jaw gripper holds it? Its jaws hold the
    block's centre :meth:`~armbt.model.ArmModel.grasp_offset` along the gripper's x axis, so a place's gripper
    point stands half an edge off the spot, towards the face the fixed jaw is on, and which face that is follows
    the wrist roll: the check asks the poses a place asks (each psi of the arm's ``place_psis``; a vertical one
    at the rolls that leave the block unturned, :func:`~armbt.kinematics.square_rolls`) and the approach point
    ``approach_offset`` back from each, a level one only where the gripper's body stays above the board, each
    facing the spot (not over the top).
    Near the edge of an arm's reach the centre alone (what
    :func:`vertical_places_ok` asks) is reachable where none of these is. Always True where the held centre is
    the gripper point (two fingers)."""
    return offset_places_ok(model, [xy], support_height, edge, approach_offset, grasp_depth_fraction,
                            release_gap)[0]


def offset_places_ok(model, xys, support_height: float, edge: float, approach_offset: float = 0.03,
                     grasp_depth_fraction: float = 0.5, release_gap: float = 0.004) -> list[bool]:
    """:func:`offset_place_ok` at each of ``xys``, every (spot, roll) pose of a psi solved in one IK batch per
    round (:func:`~armbt.kinematics.ik_each`: the same answers as one spot at a time). The damped least squares
    of a numeric arm costs about as much for forty targets as for one, and a free-spot search asks several
    spots of which many fail every pose."""
    return _remembered(_model(model), _offset_places_ok, xys, float(support_height), float(edge),
                       float(approach_offset), float(grasp_depth_fraction), float(release_gap))


def _offset_places_ok(model, xys, support_height, edge, approach_offset, grasp_depth_fraction, release_gap):
    from ..kinematics import fk_batch, ik_each, square_rolls
    from .params import params_for  # noqa: PLC0415

    offset = model.grasp_offset(edge)
    if not offset:
        return [True] * len(xys)
    body = params_for("adaptive", None, model).gripper_body

    def body_below(T) -> bool:  # the gripper body's box (the arm's ``recipe: gripper_body``) dips under the board
        if not body:
            return False
        x0, x1, b0, b1, zh = body
        return min(T[2, 3] + x * T[2, 0] - back * T[2, 1] + z * T[2, 2]
                   for x in (x0, x1) for back in (b0, b1) for z in (-zh, zh)) < 0.0

    def facing(sols, branch=None):
        for k in np.flatnonzero(sols.valid):
            # facing the spot: a pose over the top (the pan half a turn round, the arm bent back over its base)
            # sweeps the row of sorted blocks beside the spot on its way down (measured: one knocked 45 mm)
            if (branch is None and not sols.flipped[k]) or (bool(sols.flipped[k]), bool(sols.elbow_up[k])) == branch:
                return sols.q[k], (bool(sols.flipped[k]), bool(sols.elbow_up[k]))
        return None

    def solve(points, rolls, branches):
        return [facing(s, b) for s, b in zip(ik_each(model, points, [psi], roll=rolls), branches)]

    def grippers(live):  # the gripper frames of the live poses, in one FK batch (the same bits as one at a time)
        return fk_batch(model, [poses[c][0] for c in live]) if live else []

    z = support_height + release_gap + edge * (1.0 - grasp_depth_fraction)
    ok = [False] * len(xys)
    for psi in model.recipe.get("place_psis", (-math.pi / 2,)):
        vertical = abs(psi + math.pi / 2) < 1e-9
        spot, targets, axes, rolls = [], [], [], []  # one entry per (spot, roll) pose
        for i, xy in enumerate(xys):
            if ok[i]:
                continue
            heading = math.atan2(-xy[0], xy[1])
            axis = np.array([-math.sin(heading) * math.cos(psi), math.cos(heading) * math.cos(psi), math.sin(psi)])
            for roll in square_rolls(heading, 0.0, model.roll_zero) if vertical else [0.0]:
                spot.append(i)
                targets.append(np.array([xy[0], xy[1], z]))
                axes.append(axis)
                rolls.append(roll)
        if not spot:
            break
        points = list(targets)
        poses = solve(points, rolls, [None] * len(spot))
        for _ in range(3):  # the gripper's x turns a little with the pose: three rounds settle it
            live = [c for c, pose in enumerate(poses) if pose is not None]
            for c, T in zip(live, grippers(live)):
                points[c] = targets[c] - offset * T[:3, 0]
            for c, pose in zip(live, solve([points[c] for c in live], [rolls[c] for c in live],
                                           [poses[c][1] for c in live])):
                poses[c] = pose
        live = [c for c, pose in enumerate(poses) if pose is not None]
        live = [c for c, T in zip(live, grippers(live)) if not body_below(T)]
        approach = solve([points[c] - approach_offset * axes[c] for c in live], [rolls[c] for c in live],
                         [poses[c][1] for c in live])
        for c, pose in zip(live, approach):
            if pose is not None:
                ok[spot[c]] = True
    return ok


def _slot_on_board(xy, edge: float) -> bool:
    # a slot is placed unturned: its half edge, plus 5 mm so a place's release offset stays on the board
    return on_board(xy[0], xy[1], 0.5 * edge + 0.005)


def _clear_of_tags(xy, edge: float) -> bool:
    # a slot's footprint is axis-aligned here and a tag's square is known: the exact gap, not the scene
    # generator's bounding circles (which keep new scenes further off)
    desk = board()
    for tx, ty in desk.tags.values():
        if not _certainly_apart(xy, edge, (tx, ty), desk.tag_size, TAG_MARGIN) and \
                footprint_distance(xy, edge, 0.0, (tx, ty), desk.tag_size, 0.0) < TAG_MARGIN:
            return False
    return True


def spot_is_free(xy, edge: float, blocks: Sequence, *, gap: float = SLOT_GAP, ignore: Iterable[int] = (),
                 reserved: Iterable = ()) -> bool:
    """No block (except indices in ``ignore``) and no reserved (xy, edge) comes within ``gap`` of an unturned
    square of ``edge`` at ``xy`` (a slot is placed unturned; a reserved footprint is unturned too)."""
    ign = set(ignore)
    for i, o in enumerate(as_blocks(blocks)):
        if i in ign or _certainly_apart(xy, edge, o.xy, o.edge, gap):
            continue
        if footprint_distance(xy, edge, 0.0, o.xy, o.edge, o.yaw) < gap:
            return False
    for r_xy, r_edge in reserved:
        if not _certainly_apart(xy, edge, r_xy, r_edge, gap) and footprint_distance(xy, edge, 0.0, r_xy, r_edge,
                                                                                    0.0) < gap:
            return False
    return True


def _grid(region, pitch: float) -> list[tuple[float, float]]:
    """Grid points inside ``region`` ([xmin, xmax, ymin, ymax]) on a lattice through the arm's base (0, 0)."""
    xmin, xmax, ymin, ymax = region
    i0, i1 = math.ceil(xmin / pitch - 1e-9), math.floor(xmax / pitch + 1e-9)
    j0, j1 = math.ceil(ymin / pitch - 1e-9), math.floor(ymax / pitch + 1e-9)
    return [(round(i * pitch, 9), round(j * pitch, 9)) for i in range(i0, i1 + 1) for j in range(j0, j1 + 1)]


def index_of(blocks: Sequence, block) -> int | None:
    """Index of ``block`` in ``blocks`` (by id if both have one, else by position within 2 mm)."""
    b = as_block(block)
    bl = as_blocks(blocks)
    for i, o in enumerate(bl):
        if b.id is not None and o.id == b.id:
            return i
    for i, o in enumerate(bl):
        if np.linalg.norm(np.asarray(o.position) - np.asarray(b.position)) < 0.002:
            return i
    return None


#: free spots whose reach find_free_spot checks together at first; each further batch is twice as large (up to
#: REACH_CHUNK_MAX): a search that meets a stretch out of reach crosses it in a few batches
REACH_CHUNK = 8
REACH_CHUNK_MAX = 64


def body_reach(model) -> float | None:
    """m: how near a block's centre a large block may stand before the gripper's body, coming down on that block
    from above, strikes it: the body's farthest corner from the gripper point (the arm's ``recipe:
    gripper_body``), the side margin and a large block's half-diagonal. None for an arm without such a body (the
    Interbotix arms: two fingers and a bar that passes a neighbour the fingers pass)."""
    from .params import params_for  # noqa: PLC0415

    p = params_for("adaptive", None, model)
    if not p.gripper_body:
        return None
    x0, x1, _b0, _b1, z_half = p.gripper_body
    return math.hypot(max(abs(x0), abs(x1)), z_half) + p.side_margin + SIZES["large"] / math.sqrt(2)


def find_free_spot(block, blocks: Sequence, *, model=None, near=None, region=None, pitch: float = 0.025,
                   gap: float = SLOT_GAP, reserved: Iterable = (), approach_offset: float = 0.03,
                   layout: str = "free", avoid: Iterable = ()) -> Slot:
    """The free board spot nearest ``near`` (default: the block itself) for ``block``.

    Candidates lie on a ``pitch`` grid over ``region`` ([xmin, xmax, ymin, ymax], default the whole
    board); a candidate is free when it is on the board, clear of the base and the tags, at least ``gap``
    from every block footprint (the moved block itself excluded) and every ``reserved`` (xy, edge), its
    centre at least r from every ``avoid`` (xy, r), and a vertical place there is reachable (:func:`vertical_places_ok`;
    on a one-jaw gripper also where its jaws hold the block, :func:`offset_place_ok`). Order: distance
    to ``near``, then x, then y.
    """
    model = _model(model)
    b = as_block(block)
    blocks = as_blocks(blocks)  # once, not once per candidate spot
    me = index_of(blocks, b)  # a stacked block's own footprint stays taken: the column below remains
    near = b.xy if near is None else np.asarray(near, float)[:2]
    extent = (*board().x, *board().y)
    region = region or extent
    if isinstance(region, str) or isinstance(region, Mapping):
        pts = [p for p in _grid(extent, pitch) if _in_region(region, *p)]
    else:
        pts = _grid(region, pitch)
    pts.sort(key=lambda p: (round(math.hypot(p[0] - near[0], p[1] - near[1]), 9), p[0], p[1]))
    reserved = list(reserved)
    avoid = [(np.asarray(xy, float)[:2], float(r)) for xy, r in avoid]
    free = (p for p in pts
            if not any(math.hypot(p[0] - xy[0], p[1] - xy[1]) < r for xy, r in avoid)
            and _slot_on_board(p, b.edge) and clear_of_base(p[0], p[1], b.edge * math.sqrt(0.5), BASE_MARGIN)
            and _clear_of_tags(p, b.edge)
            and spot_is_free(p, b.edge, blocks, gap=gap, ignore=() if me is None or b.level > 0 else (me,),
                             reserved=reserved))
    # the reach check (IK) of a few free spots at once: on a numeric-IK arm one batch costs little more than
    # one spot, and near spots are often out of reach together
    size = REACH_CHUNK
    while chunk := list(itertools.islice(free, size)):
        size = min(2 * size, REACH_CHUNK_MAX)
        reached = [p for p, ok in zip(chunk, vertical_places_ok(model, chunk, 0.0, b.edge, approach_offset)) if ok]
        for p, ok in zip(reached, offset_places_ok(model, reached, 0.0, b.edge, approach_offset)):
            if ok:
                return Slot(position=(p[0], p[1], b.edge), support_height=0.0, level=0, layout=layout,
                            note=f"free spot nearest ({near[0]:.3f}, {near[1]:.3f})")
    raise NoSlot(f"no free reachable spot for the {b.size} {b.colour} block in the region {region}")


# -- stacks -------------------------------------------------------------------------------------
def column_at(blocks: Sequence, xy, tol: float = 0.02) -> list[Block]:
    """The blocks standing in a column over ``xy`` (within ``tol``), bottom first."""
    col = [b for b in as_blocks(blocks) if b.kind == "block" and np.linalg.norm(b.xy - np.asarray(xy, float)) <= tol]
    return sorted(col, key=lambda b: b.top)


def column_height(col: Sequence[Block]) -> int:
    """How many blocks a column (bottom first, from :func:`column_at`) holds. A camera looking down
    sees only the top face of a stack, so the top block's ``level`` (blocks below it) counts too."""
    if not col:
        return 0
    return max(len(col), int(col[-1].level) + 1)


#: m: how closely the blocks under a stack's top must fill its height to be a way the stack may be built
#: (each block half a millimetre off its size, the top's height measured to a few millimetres: under harsh
#: realism a top reads 2 mm low, and with a 2 mm bound the start would count 3 small cubes under it, not 2 large,
#: so a board with every block in place would seem a block short)
COUNT_TOLERANCE = 0.004


def blocks_under(top_height: float, size: str, most: bool = False, tolerance: float = COUNT_TOLERANCE,
                 one_size: bool = False) -> int | None:
    """The fewest (``most``: the most) cubes that fill the height under a ``size`` top face at ``top_height``
    within ``tolerance``; None when no combination does. A height cannot tell two large cubes (76 mm) from three
    small ones (75 mm), nor five small (125) from two large and two small (126): the detector's level takes the
    nearer, which under depth noise can read a stack of four as five and fail the goal check of a board with
    every block in place. A count that must not exceed the truth takes the fewest, one
    that must not fall short of it the most."""
    below = float(top_height) - SIZES[size]
    if one_size:  # cubes of the top's size only (``one_size``): a height then has one filling at most
        n = round(below / SIZES[size])
        return n if n >= 0 and abs(below - n * SIZES[size]) <= tolerance else None
    fits = [n for n, height in stack_fillings() if abs(below - height) <= tolerance]
    if not fits:
        return None
    return max(fits) if most else min(fits)


def count_blocks(blocks: Sequence, most: bool = False, one_size: bool = False) -> int:
    """How many cubes a block list accounts for: each one nothing stands on, with the blocks under it (a camera
    looking down sees only a stack's top, and a lower block it does see is under that top and counted there) --
    as few as fill its height (``most``: as many; :func:`blocks_under`), else its ``level``. Distractors do not
    count. ``goal_met`` compares the most the board may hold now with the fewest it held at the start: a stack
    that is ambiguous in height never reads as a block lost (a stack of six small cubes, 150 mm, counted as few
    as possible is 2 large + 2 small + the top: one short).
    ``one_size``: every stack is of its top's size (a goal layout of one-size stacks): no ambiguity, and no
    slack to hide a lost block in (a block pushed off the board must fail the goal check)."""
    bl = as_blocks(blocks)
    total = 0
    for i, b in enumerate(bl):
        if b.kind != "block" or not is_top(bl, i):
            continue
        under = blocks_under(b.position[2], b.size, most, one_size=one_size) if b.size in SIZES else None
        total += (int(b.level or 0) if under is None else under) + 1
    return total


def stack_slot(blocks, block: Block, xy, model, approach_offset, layout, note) -> Slot | None:
    """The slot on top of the column at ``xy`` (or on the board there), if reachable; placed unturned."""
    from .params import params_for  # noqa: PLC0415

    col = [c for c in column_at(blocks, xy) if not (block.id is not None and c.id == block.id)
           and np.linalg.norm(np.asarray(c.position) - np.asarray(block.position)) > 0.002]
    support = col[-1].top if col else 0.0
    level = column_height(col)
    if col:
        # on the block that is really there, drawn back towards the spot by at most the arm's ``recentre``
        # (:class:`~armbt.planning.params.RecipeParams`; the arm file's ``recipe:`` may change it): the next layer is
        # judged (by the scorer too) against the block below it, and a real arm's last layer may sit 10+ mm
        # off the spot -- aiming at the spot would hit it; following the top alone lets a few mm of release
        # offset per layer add up until the tower falls
        top, spot = col[-1].xy, np.asarray(xy, dtype=float)
        pull = spot - top
        recentre = params_for("adaptive", None, _model(model)).recentre
        xy = top + pull * min(1.0, recentre / max(float(np.linalg.norm(pull)), 1e-12))

    if not vertical_place_ok(model, xy, support, block.edge, approach_offset):
        return None
    return Slot(position=(float(xy[0]), float(xy[1]), support + block.edge), support_height=support,
                level=level, layout=layout, note=note)


PLACED_TOLERANCE = 0.02  # a block this close to where its layout puts it counts as placed


def spots(points) -> list[tuple[float, float]]:
    """One [x, y] or a list of them, as a list of (x, y)."""
    if points and isinstance(points[0], (int, float)):
        points = [points]
    return [tuple(float(v) for v in xy[:2]) for xy in points]


def stacked_on(blocks: Sequence, i: int, at: Sequence) -> bool:
    """Does block ``i`` stand in a column on one of the spots ``at`` (within ``PLACED_TOLERANCE``)?

    A stacked block is there only if it stands, by the same rule the scorer builds stacks with
    (:func:`stack_parents`), on a column whose bottom block rests on the board at a spot: a layer that slid
    off its support is misplaced even when it is still near the spot. A camera sees only a stack's top:
    when the blocks under a raised block are not in the list, it must itself be within the scorer's
    stacking tolerance of the spot (the strictest any layer below allows)."""
    bl = as_blocks(blocks)
    b = bl[i]
    root = column_root(bl, i)
    if root is None and b.level and stack_parents(bl)[i] is None:
        return any(float(np.hypot(*(b.xy - np.asarray(xy)))) <= STACK_XY_TOL for xy in at)
    if root is None:
        return False
    return any(float(np.hypot(*(bl[root].xy - np.asarray(xy)))) <= PLACED_TOLERANCE for xy in at)


def stack_candidates(blocks: Sequence, b: Block, at: Sequence, height: float = math.inf, fits=None) -> list:
    """The spots of ``at`` whose column (without ``b``) can take ``b``: under ``height`` blocks, never a large
    block on a small one, and ``fits(index in at, column)`` when given. Each as (index in ``at``, spot,
    column), in order."""
    out = []
    for k, xy in enumerate(at):
        col = [c for c in column_at(blocks, xy) if index_of([c], b) is None]
        if column_height(col) >= height or (col and col[-1].size == "small" and b.size == "large"):
            continue
        if fits is not None and not fits(k, col):
            continue
        out.append((k, xy, col))
    return out


def column_root(blocks: Sequence, i: int) -> int | None:
    """The bottom block of the column block ``i`` stands in (``i`` itself on the board), or None when the
    column is broken somewhere: a block neither on the board nor standing on another (:func:`stack_parents`)."""
    bl = as_blocks(blocks)
    parents = stack_parents(bl)
    seen = set()
    while parents[i] is not None and i not in seen:
        seen.add(i)
        i = parents[i]
    return i if abs(bl[i].bottom) <= STACK_Z_TOL or (parents[i] is None and bl[i].level == 0) else None


def unstack_targets(blocks: Sequence, where: Mapping) -> list[Block]:
    """Blocks that must come off a stack first: every top block with level > 0, highest first."""
    bl = as_blocks(blocks)
    parents = stack_parents(bl)
    # a block with a detected block under it, or (top faces only, as a camera sees them) level > 0
    out = [b for i, b in enumerate(bl) if b.kind == "block" and (parents[i] is not None or b.level > 0)
           and is_top(bl, i)
           and matches(bl, i, {**where, "top": True})]
    return sorted(out, key=lambda b: order_key(b, "height"))
