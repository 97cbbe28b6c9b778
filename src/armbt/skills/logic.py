"""Deciding, not moving: which block next, where it goes, is there work left."""

from __future__ import annotations

import math

import numpy as np
from py_trees.common import Status

from .. import events
from ..bt import Param, Ref, Skill, skill
from ..bt.skill import NodeError
from ..bt.vocabulary import check_goal, check_goal_layout, check_layout, check_where
from ..errors import ArmbtError
from ..planning import layout
from .base import DISTRACTORS, STRATEGY, UNEXPLAINED
from .execute import resting_joints
from .manipulation import standing_footprints

WHERE = Param("where", "dict", default=None, check=check_where,
              doc="filter, every key optional: region (positive_half | negative_half | left | right | tag_box | "
                  "board | [xmin, xmax, ymin, ymax] | {x: [lo, hi], y: [lo, hi]}), colour, size, level (blocks "
                  "below: 0 = on the board; a value or a list), top (default true), not_id, misplaced (a "
                  "layout as for plan_slot: only blocks not where it puts them)")
FROM = Param(
    "from", "any", default=Ref("blocks"), holds="blocks", doc="the block list (default: $blocks, written by detect)"
)


def _blocks(value) -> list:
    if value is None:
        return []
    if not isinstance(value, (list, tuple)):
        raise NodeError(f"expected a block list, got {type(value).__name__}")
    return list(value)


@skill("select_block")
class SelectBlock(Skill):
    """Pick the first block matching ``where`` in ``order_by`` order into the blackboard; FAILURE if none.

    With ``pickable: true`` a block is chosen only if a pickup plan for it exists from where the arm is
    (its neighbours leave room for the fingers and the wrist): a boxed-in block waits until the blocks
    around it have gone, instead of failing the same way on every retry. With ``slot_in: LAYOUT`` a block is
    chosen only if that layout has a free slot for it now (plan_slot's answer): where a twin of one colour stands
    in the other's place, the one in the way is chosen, not the one that would wait for it on every round.
    """

    params = [
        FROM, WHERE,
        Param("order_by", "choice", choices=("distance", "rainbow", "-rainbow", "size"), default="distance",
              doc="order: nearest first, ROYGBV (-rainbow: VBGYOR), or large first"),
        Param("pickable", "bool", default=False, doc="skip blocks the pickup planner cannot reach now"),
        Param("slot_in", "any", default=None, check=lambda v: None if v is None else check_layout(v),
              doc="skip blocks with no free slot in this layout now, e.g. {rainbow_lines: {}}"),
        STRATEGY,  # the pickup's: the pickable check plans with it
        DISTRACTORS,  # the pickable check avoids them
        Param("into", "key", writes=True, default="target", holds="block", doc="blackboard key for the chosen block"),
    ]

    def update(self) -> Status:
        blocks = _blocks(self.params["from"])
        # no try: a filter the planner refuses is a misconfiguration (ERROR), not "no block matches"
        candidates = events.filter_blocks(blocks, self.params["where"], self.params["order_by"])
        if not candidates:
            return self.fail("no block matches")
        chosen, first_reason = candidates[0], None
        if self.params["pickable"] or self.params["slot_in"] is not None:
            chosen = None
            for block in candidates:
                reason = self._slot_problem(block, blocks) or (
                    self._pickup_problem(block, blocks) if self.params["pickable"] else None)
                if reason is None:
                    chosen = block
                    break
                first_reason = first_reason or reason
            if chosen is None:
                can = "be picked" if self.params["slot_in"] is None else "move to a free slot"
                return self.fail(f"none of the {len(candidates)} matching blocks can {can} now: {first_reason}")
        self.blackboard[self.params["into"]] = chosen.to_dict()
        self.feedback_message = f"{chosen.colour} {chosen.size}"
        return Status.SUCCESS

    def _slot_problem(self, block, blocks) -> str | None:
        if self.params["slot_in"] is None:
            return None
        try:
            slot_for(self, block, self.params["slot_in"], blocks)
        except ArmbtError as error:
            return str(error)
        return None

    def _pickup_problem(self, block, blocks) -> str | None:
        from ..planning import recipes
        from .manipulation import obstacles

        others = obstacles(blocks, self.params["distractors"] or [], exclude=[block.position])
        try:
            recipes.plan_pickup(self.arm.model, block, self.params["strategy"], others,
                                start_q=resting_joints(self.arm, self.clock))
        except ArmbtError as error:
            return str(error)
        return None


def slot_for(skill_, block, layout_spec, blocks, reserved=()):
    """The slot ``layout_spec`` has for ``block`` among ``blocks`` now, with the arm's model, keeping clear of
    ``reserved`` and of what else the skill knows stands on the board (:func:`standing_footprints`); raises
    NoSlot (an ArmbtError) when it has none."""
    model = skill_.arm.model if skill_.arm is not None else None
    return events.plan_slot(block, layout_spec, blocks, model=model,
                            reserved=[*reserved, *standing_footprints(skill_)])


@skill("plan_slot")
class PlanSlot(Skill):
    """Choose where a block goes under a layout (any layout: by_size, stack, row, free, ...; `armbt schema` lists them).

    With ``placeable: true`` a slot is taken only if a place plan into it exists from where the arm is
    (the fingers can open there without touching a neighbour); spots that fail are set aside and the
    next one is tried, up to ``tries`` of them.
    """

    params = [
        Param("for", "any", holds="block", doc="the block to place (e.g. $target)"),
        Param(
            "layout",
            "any",
            check=check_layout,
            doc="layout spec, e.g. {by_size: {}} or {rainbow_lines: {pitch: 50 mm}}",
        ),
        Param("blocks", "any", default=Ref("blocks"), holds="blocks", doc="every block now on the board"),
        DISTRACTORS,  # the placeable check avoids them, and a free slot keeps its gap from them
        UNEXPLAINED,  # as from the distractors
        Param("placeable", "bool", default=False, doc="only slots a place plan exists for"),
        STRATEGY,  # the place's: the placeable check plans with it
        Param("tries", "int", default=12, range=(1, 100), doc="slots to try with placeable"),
        Param("holding", "any", default=Ref("holding", optional=True), holds="held",
              doc="what the gripper holds (default: $holding, if set): the placeable check plans the place with "
                  "it in the fingers; a slot chosen before the pickup plans with empty fingers"),
        Param("into", "key", writes=True, default="slot", holds="slot", doc="blackboard key for the slot"),
    ]

    def update(self) -> Status:
        from ..planning import recipes

        blocks = _blocks(self.params["blocks"])

        def choose(reserved):
            return slot_for(self, self.params["for"], self.params["layout"], blocks, reserved)

        try:
            if self.params["placeable"]:
                slot, _plan = recipes.first_placeable(choose, self._plan_place, self.params["tries"])
            else:
                slot = choose([])
        except ArmbtError as error:
            return self.fail(str(error))
        self.blackboard[self.params["into"]] = slot
        self.feedback_message = slot.note or slot.layout
        return Status.SUCCESS

    def _plan_place(self, slot):
        from ..planning import recipes
        from .manipulation import skill_obstacles

        held = self.params["holding"]
        exclude = [held["block"]["position"]] if held else []
        return recipes.plan_place(self.arm.model, slot, strategy=self.params["strategy"],
                                  held=held["held"] if held else None, obstacles=skill_obstacles(self, exclude=exclude),
                                  start_q=resting_joints(self.arm, self.clock))


@skill("blocks_remaining")
class BlocksRemaining(Skill):
    """SUCCESS while at least ``count`` blocks match ``where``, else FAILURE (a loop condition)."""

    condition = True  # a BT.CPP Condition in the interchange
    params = [FROM, WHERE, Param("count", "int", default=1, range=(0, None), doc="how many must match")]

    def update(self) -> Status:
        found = events.filter_blocks(_blocks(self.params["from"]), self.params["where"])  # a bad filter: ERROR
        self.feedback_message = f"{len(found)} match"
        # a condition answering "no" is not a failure of the run: no reason is recorded
        return Status.SUCCESS if len(found) >= self.params["count"] else Status.FAILURE


#: m: a distractor now within this of one at the start is that one (distractors stay where they are)
SAME_DISTRACTOR = 0.03


def _new_cube_sized(now, at_start) -> list:
    """The cube-sized distractors of ``now`` with no distractor of ``at_start`` within SAME_DISTRACTOR: a block
    misread as one (under harsh realism a small cube can read as round at the end, and the count of a six-block
    stack -- as many as may fill its height -- then hides its loss)."""
    if at_start is None:
        return []
    old = [np.asarray(d["position"][:2], float) for d in at_start]
    return [d for d in now or [] if d.get("cube_sized")
            and not any(np.hypot(*(np.asarray(d["position"][:2], float) - p)) < SAME_DISTRACTOR for p in old)]


@skill("goal_met")
class GoalMet(Skill):
    """SUCCESS only if the goal holds *as the camera sees it* (by default the tree's own goal; achieve's check).

    FAILURE, with the reason, when a block in ``from`` is not where ``layout`` puts it (the same
    :func:`~armbt.events.in_place` rule the ``misplaced`` filter and the scorer's stacks use), when
    fewer than ``min_blocks`` blocks are seen at all, when fewer blocks are seen than the run's first detection
    saw (``at_start``: a block knocked off the board or out of the camera's view is in no list, so "every
    block seen is in place" would hold without it), when the last detection reported foreground it could
    not explain as blocks or distractors (a camera or calibration fault must not read as "all done"), or a
    cube-sized distractor where the first detection had none (a block misread: not checked).
    Blocks hidden under a stack's top count by its height (:func:`~armbt.planning.layout.count_blocks`).
    """

    params = [
        FROM,
        Param("layout", "any", default=None, check=check_goal_layout,
              doc="the goal layout, as for plan_slot (e.g. {by_size: {}}); or give 'goal'"),
        Param("goal", "any", default=None, check=check_goal,
              doc="a tree goal instead of a layout: {event: ...}, {layout, where} or {all: [parts]} (each "
                  "block a part's where names must be where its layout puts it); without this and 'layout', "
                  "the tree's own goal"),
        Param("min_blocks", "int", default=1, range=(0, None), doc="fewer blocks seen than this: not met"),
        Param("at_start", "any", default=Ref("blocks_at_start", optional=True), holds="blocks",
              doc="the run's first block list (default: $blocks_at_start, written by the first detect): fewer "
                  "blocks seen now than then is not met"),
        Param("unexplained", "any", default=Ref("unexplained"),
              doc="foreground the last detect could not explain (default: $unexplained, written by detect)"),
        Param("distractors", "any", default=Ref("distractors", optional=True), holds="distractors",
              doc="the last detect's distractors (default: $distractors)"),
        Param("distractors_at_start", "any", default=Ref("distractors_at_start", optional=True),
              holds="distractors",
              doc="the first detect's distractors (default: $distractors_at_start): a cube-sized distractor "
                  "where there was none is a block misread, and the goal is not checked"),
        Param("holding", "any", default=Ref("holding", optional=True), holds="held",
              doc="what the gripper holds (default: $holding; pickup writes it, place clears it): a block gone "
                  "from the table while the arm holds none and its last fix succeeded was taken away by "
                  "someone, and the goal holds without it"),
    ]

    #: record an unmet goal as a failure of the run (an ``achieve`` loop's check does not: unmet is its "go on")
    records = True
    #: set by ``achieve``: the fix before this check failed (a block may have been lost by the arm)
    after_failed_fix = False

    def update(self) -> Status:
        reason = self.problem()
        if reason is None:
            return Status.SUCCESS
        if not self.records:
            self.feedback_message = reason
            return Status.FAILURE
        return self.fail(reason)

    def problem(self) -> str | None:
        """Why the goal does not hold as seen (None: it holds; ``feedback_message`` then counts the blocks)."""
        blocks = _blocks(self.params["from"])
        unexplained = self.params["unexplained"] or []
        if unexplained:
            why = sorted({str(u.get("reason", "?")) if isinstance(u, dict) else "?" for u in unexplained})
            return (f"goal not checked: the camera sees {len(unexplained)} foreground region(s) it cannot "
                    f"explain as blocks ({', '.join(why)}; check the camera calibration and lighting)")
        new = _new_cube_sized(self.params["distractors"], self.params["distractors_at_start"])
        if new:
            where = ", ".join(f"{d.get('colour')} at ({1000 * d['position'][0]:.0f}, {1000 * d['position'][1]:.0f}) mm"
                              for d in new[:3])
            return (f"goal not checked: {len(new)} cube-sized distractor(s) the board did not have at the "
                    f"start ({where}: a block read as something else?)")
        held = self._in_the_fingers()
        if held:  # carried out of the camera's view (a detect parks the arm): never "every block seen is in place"
            return f"goal not met: the gripper still holds the {held}"
        cubes = [i for i, b in enumerate(layout.as_blocks(blocks)) if b.kind == "block"]
        if len(cubes) < self.params["min_blocks"]:
            return f"goal not met: {len(cubes)} blocks seen, expected at least {self.params['min_blocks']}"
        # the most the board may hold now against the fewest it held then: an ambiguous stack is never a loss
        # a goal of one-size stacks (event 4) counts a stack built to it in cubes of its top's size: the start's
        # stacks may be mixed, so its count stays as few as may fill their heights
        parts = self._parts()
        one_size = all(events.layout_of(lay).one_size_stacks for lay, _ in parts)
        seen = layout.count_blocks(blocks, most=True, one_size=one_size)
        at_start = layout.count_blocks(_blocks(self.params["at_start"]))
        taken = self._taken_away(blocks, seen, layout.count_blocks(blocks))
        if seen + taken < at_start:
            return (f"goal not met: {seen} blocks seen, {at_start} at the start (a block off the board or "
                    f"out of the camera's view is not in place)")
        # no try: the layout was checked at load; a fault here is an ERROR, not "goal not met"
        wrong, named = [], 0
        for i in cubes:
            lays = [lay for lay, where in parts if where is None or events.matches(blocks, i, where)]
            named += bool(lays)
            if not all(events.in_place(blocks, i, lay) for lay in lays):
                wrong.append(layout.as_blocks(blocks)[i])
        if not named:
            return "goal not met: no block seen is one the goal names"
        if wrong:
            names = ", ".join(f"{b.size} {b.colour} at ({1000 * b.position[0]:.0f}, {1000 * b.position[1]:.0f}) mm"
                              for b in wrong[:3])
            return f"goal not met: {len(wrong)} of {len(cubes)} blocks not in place ({names})"
        self.feedback_message = f"{len(cubes)} blocks in place" + (f" ({taken} taken away)" if taken else "")
        return None

    def _parts(self) -> list[tuple]:
        """(layout, where) per part of the goal: ``where`` None names every block."""
        goal, lay = self.params["goal"], self.params["layout"]
        if lay is not None:
            return [(lay, None)]
        goal = goal if goal is not None else self.context.goal
        if goal is None:
            raise self.error("goal_met needs 'layout' or 'goal' (or a tree with a goal:)")
        if "event" in goal:
            event = events.get(goal["event"])
            if getattr(event, "goal_layout", None) is None:
                raise self.error(f"event {goal['event']}'s goal is not a layout goal_met can check")
            return [(event.goal_layout, None)]
        return [(part["layout"], {"top": False, **part["where"]} if part.get("where") else None)
                for part in (goal["all"] if "all" in goal else [goal])]

    def _in_the_fingers(self) -> str | None:
        """The block a pickup put in the fingers and no place put down, if the fingers still hold something."""
        holding = self.params["holding"]
        if not isinstance(holding, dict):
            return None
        arm = getattr(self.backend, "arm", None)
        is_holding = getattr(arm, "is_holding", None)
        if is_holding is not None and not is_holding():
            return None
        block = holding.get("block") or {}
        return f"{block.get('colour', '?')} {block.get('size', '?')} block"

    def _lost_after_release(self) -> bool:
        """Whether the failed fix since the last check failed only because the block it let go at its slot was
        then seen nowhere (gone from the whole view, not lost on the way): who took it is the arm's path since
        that look to judge, as for any block gone."""
        moves = self.context.moves
        return bool(moves) and moves[-1].get("vanished_at", -math.inf) >= self._last_time - 1e-9

    def _taken_away(self, blocks, seen: int, fewest: int | None = None) -> int:
        """How many blocks someone took off the table, as far as the checks can tell: the count dropped between
        two checks while the arm held nothing and its last fix had succeeded (every block it moved was put
        down where it was planned to go), and as many of the blocks gone from where the last check saw them
        stood clear of everywhere the arm went since (:func:`gone_clear_of_the_arm`) -- so the blocks gone
        were not its doing. A block the arm may have lost (a failed fix, a block still on the ``holding``
        key) or knocked off the board on its way is no such drop: it keeps the goal unmet. The one failed fix
        that is no such loss: its place let the block go at the slot and then saw it nowhere. A count rising
        again gives a taken block back (it was hidden).

        ``seen`` is the most the board may hold now, ``fewest`` the fewest, stacks of mixed sizes allowed as at
        the start (default ``seen``; they differ by a stack ambiguous in height). The drop is the certain one:
        the fewest then against the most now -- a stack taken apart loses the slack its height gave the count,
        and that is no block gone. A block hidden under a stack's top is never seen where it stood: once the arm
        has lifted the top away, what is gone from its column is judged by :func:`gone_from_under`."""
        last = getattr(self, "_last_seen", None)
        taken = getattr(self, "_taken", 0)
        now = self.clock.now()
        if last is not None:
            arm_clear = self.params["holding"] is None and (not self.after_failed_fix or self._lost_after_release())
            drop = min(last, getattr(self, "_last_fewest", last)) - seen
            hidden = gone_from_under(self, self._last_blocks, blocks, self._last_time) if arm_clear else 0
            if seen < last and drop > 0:
                if arm_clear and gone_clear_of_the_arm(self, self._last_blocks, blocks, self._last_time) \
                        + hidden >= drop:
                    taken += drop
            elif seen > last:
                taken = max(0, taken - (seen - last))
            elif hidden:  # gone from under a top the arm lifted away: lost in the slack the stack's height gave
                taken += hidden
        self._last_seen, self._last_fewest, self._taken = seen, seen if fewest is None else fewest, taken
        self._last_blocks, self._last_time = list(blocks), now
        return taken


#: m: a block seen within this of where the last check saw one of its colour and size has not gone from there
SAME_PLACE = 0.03
#: m: fingers (open) over a block and this little above its top may have moved it
FINGERS = 0.03


def last_seen(moves, block, since: float) -> tuple:
    """Where ``block`` (as the last check saw it) was last seen standing, and when: the slot a place since
    ``since`` moved it to, once its release check saw it resting there (``seen_at``) or saw it nowhere after
    letting it go there (``vanished_at``: the fingers held it until the slot, and the retreat rises straight
    off it), else where it was."""
    label = f"{block.colour} {block.size}"
    for move in reversed(moves):
        if move.get("time", -1.0) < since - 1e-9:
            break
        if move["block"] == label and np.hypot(*(np.asarray(move["from"][:2]) - block.xy)) <= SAME_PLACE:
            for seen in ("seen_at", "vanished_at"):
                if seen in move:
                    return layout.Block(block.colour, block.size, tuple(move["to"]), block.yaw), move[seen]
            break
    return block, since


def gone_clear_of_the_arm(skill_, before, now, since: float) -> int:
    """How many of the blocks seen in ``before`` (at backend time ``since``) are gone in ``now`` -- no block of
    their colour and size within :data:`SAME_PLACE` of where they stood, nor of where a move since put them
    (:func:`last_seen`) -- with no part of the arm, along every motion sent to it since each was last seen,
    coming nearer to it than the plans keep from a block (:func:`arm_kept_clear`)."""
    seen_now = [b for b in layout.as_blocks(now) if b.kind == "block"]

    def seen_at(b, xy) -> bool:
        return any((o.colour, o.size) == (b.colour, b.size) and np.hypot(*(o.xy - xy)) <= SAME_PLACE for o in seen_now)

    gone = [(b, *last_seen(skill_.context.moves, b, since)) for b in layout.as_blocks(before) if b.kind == "block"]
    gone = [(where, when) for b, where, when in gone if not seen_at(b, b.xy) and not seen_at(b, where.xy)]
    if not gone or skill_.arm is None:
        return len(gone)
    return sum(arm_kept_clear(skill_, where, when) for where, when in gone)


def arm_kept_clear(skill_, where: layout.Block, since: float) -> bool:
    """Did no part of the arm, along every motion sent to it since backend time ``since``, come nearer to the
    block ``where`` than the plans keep from a block (the clearance model:
    :func:`armbt.planning.clearance.path_collisions`), nor the fingers over it?"""
    from ..kinematics import joint_frames
    from ..planning.clearance import path_collisions
    from ..planning.params import params_for
    from .execute import swept_since

    paths = swept_since(skill_.arm, since)
    if not paths:
        return True
    model = skill_.arm.model
    Q = np.vstack(paths)
    # the clearance model leaves out the fingers (they straddle a block they grasp): the gripper point
    # over the block's footprint (as wide as the open fingers) and lower than FINGERS above its top
    grip = joint_frames(model, Q)[:, -1, :3, 3]  # the gripper frame of each sample (batched FK)
    reach = 0.5 * where.edge * math.sqrt(2.0) + 0.5 * model.gripper_max
    fingers = (np.hypot(grip[:, 0] - where.xy[0], grip[:, 1] - where.xy[1]) < reach) \
        & (grip[:, 2] < where.top + FINGERS)
    return not fingers.any() and not path_collisions(model, Q, [where], None, params_for("adaptive", None, model))


#: m: a block this close (x/y) to where a stack's top stood is in its column
IN_COLUMN = 0.02


def gone_from_under(skill_, before, now, since: float) -> int:
    """How many blocks hidden under a stack's top in ``before`` (at backend time ``since``) are certainly gone
    in ``now``, taken by someone: the arm moved that top away since (a move from where it stood, and the top
    seen now where it was put), the fewest cubes that filled the height under it then are more than the most
    that stand in its column now, no part of the arm came near the column after it let the top go, and every
    block seen now was seen before where it stands, is where a move put it, or stands in such a column (a
    block the arm knocked out from under a top lands somewhere: then none is counted)."""
    moves = [m for m in skill_.context.moves if m.get("time", -1.0) >= since - 1e-9]
    bl = layout.as_blocks(before)
    seen_now = [b for b in layout.as_blocks(now) if b.kind == "block"]
    columns = []  # (column spot, height under the lifted top, blocks gone from under it, since when to judge)
    for i, top in enumerate(bl):
        if top.kind != "block" or top.size not in layout.SIZES or not layout.is_top(bl, i):
            continue
        move = next((m for m in moves if m["block"] == f"{top.colour} {top.size}"
                     and np.hypot(*(np.asarray(m["from"][:2]) - top.xy)) <= SAME_PLACE
                     and any((o.colour, o.size) == (top.colour, top.size)
                             and np.hypot(*(np.asarray(m["to"][:2]) - o.xy)) <= SAME_PLACE for o in seen_now)), None)
        fewest = layout.blocks_under(top.position[2], top.size)
        under = int(top.level or 0) if fewest is None else fewest
        if move is None or not under:
            continue
        col = [o for o in seen_now if np.hypot(*(o.xy - top.xy)) <= IN_COLUMN]
        standing = 0
        if col:
            rest = max(col, key=lambda o: o.top)
            most = layout.blocks_under(rest.position[2], rest.size, most=True)
            standing = 1 + (int(rest.level or 0) if most is None else most)
        if under > standing:
            columns.append((top.xy, top.bottom, under - standing, move.get("seen_at", move["time"])))
    if not columns:
        return 0

    def accounted(o) -> bool:
        return (any((b.colour, b.size) == (o.colour, o.size) and np.hypot(*(b.xy - o.xy)) <= SAME_PLACE for b in bl)
                or any(m["block"] == f"{o.colour} {o.size}"
                       and np.hypot(*(np.asarray(m["to"][:2]) - o.xy)) <= SAME_PLACE for m in moves)
                or any(np.hypot(*(o.xy - xy)) <= IN_COLUMN for xy, *_ in columns))

    if skill_.arm is None or not all(accounted(o) for o in seen_now):
        return 0
    return sum(gone for xy, height, gone, when in columns if arm_kept_clear(
        skill_, layout.Block("unknown", "large", (float(xy[0]), float(xy[1]), height), 0.0), when))
