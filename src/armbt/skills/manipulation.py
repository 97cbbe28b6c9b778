"""Moving blocks: ``pickup``, ``place`` and ``unstack`` (seed §V) as non-blocking tree leaves.

Each plans with :mod:`armbt.planning.recipes` in ``initialise`` (strategy ``seed`` = the report's fixed
recipe, ``adaptive`` = only the hops the scene needs), is RUNNING while the arm moves, and checks the
outcome: a pickup that closed on nothing fails with "grasp closed on nothing" (after lifting clear, so a
retry starts from a safe pose); a ``place`` or ``unstack`` whose block does not rest where it was put fails
once its retreat has cleared the camera's view (:mod:`.verify`); an unreachable block fails with the
planner's reason.
"""

from __future__ import annotations

import numpy as np
from py_trees.common import Status

from .. import events
from ..bt import Param, Ref, skill
from ..bt.skill import NodeError
from ..bt.vocabulary import check_region, check_where
from ..errors import ArmbtError
from ..planning import layout, recipes
from ..planning.plans import Step
from ..planning.sight import camera_centre, hides_any, look_aside
from .base import (
    ACCEL,
    CLOSE_MARGIN,
    DISTRACTORS,
    LINE_SPEED,
    SPEED,
    STRATEGY,
    UNEXPLAINED,
    MotionSkill,
    named_pose,
    near,
)
from .verify import ReleaseCheck

HOLDING_KEY = "holding"
BLOCKS = Param("blocks", "any", default=Ref("blocks", optional=True), holds="blocks",
               doc="the blocks on the board to avoid (default: $blocks if set)")
HOVER = Param("hover_height", "float", unit="m", default=None, range=(0.05, 0.30),
              doc="highest hop above the board (default: the strategy's, seed 300 mm); also caps the "
                  "adaptive transit hops and the over-the-base point (event 2: stay below 30 cm)")


def _recipe_params(skill_) -> dict | None:
    """RecipeParams overrides from the skill's parameters (None: the strategy's defaults)."""
    h = skill_.params["hover_height"]
    if h is None:
        return None
    base = recipes.params_for(skill_.params["strategy"], model=skill_.arm.model)
    return {"hover_height": float(h), "over_base_height": min(base.over_base_height, float(h)),
            "transit_heights": tuple(t for t in base.transit_heights if t <= float(h) + 1e-9) or (float(h),)}


def _params(skill_) -> recipes.RecipeParams:
    """The RecipeParams a skill's plans were made with."""
    return recipes.params_for(skill_.params["strategy"], _recipe_params(skill_), skill_.arm.model)


def obstacles(blocks, distractors=(), exclude=()) -> list:
    """Blocks and distractors as planning obstacles, minus the blocks at the ``exclude`` points (top-face
    centres within 10 mm): what every planning skill avoids."""
    out = []
    for b in list(blocks) + [_distractor(d) for d in distractors]:
        blk = layout.as_block(b)
        if any(np.hypot(*(blk.xy - np.asarray(p[:2]))) < 0.01 and abs(blk.top - p[2]) < 0.01 for p in exclude):
            continue
        out.append(blk)
    return out


def skill_obstacles(skill_, exclude=()) -> list:
    """:func:`obstacles` of a skill's ``blocks`` and ``distractors`` parameters."""
    return obstacles(skill_.params["blocks"] or [], skill_.params["distractors"] or [], exclude)


def _distractor(d: dict) -> dict:
    # a distractor's top face height is its position z; treat its footprint as a 45 mm square
    return {"colour": d.get("colour", "unknown"), "size": "large", "position": d["position"], "yaw": 0.0,
            "level": 0, "kind": "distractor", "footprint": 0.045, "height": float(d["position"][2])}


def standing_footprints(skill_) -> list:
    """(xy, edge) of what else stands on the board -- the skill's ``distractors`` and ``unexplained``
    foreground -- for a free-spot search to keep its gap from: a block the camera could not measure (the
    arm hid most of it) is still there, and a block put down on it would land on top of it."""
    out = []
    for key in ("distractors", "unexplained"):
        for d in skill_.params.get(key) or []:
            f = _distractor(d)
            out.append((tuple(f["position"][:2]), f["footprint"]))
    return out


#: m: how much wider than the block between them the finger joints read: the pads' inner faces sit inside the
#: finger positions (the RX200 class closes to 30 mm, a 22 mm pad gap; its twin reads 46 mm on a 38 mm block)
GRASP_READING = 0.008
#: m: a square grasp reads within this of the block's edge + GRASP_READING (a block pinched by a corner or
#: an edge, slid half out of the hand as the fingers closed, reads narrower; one pushed ahead of a pad, wider)
GRASP_TOLERANCE = 0.004
#: m: fingers within this of fully closed hold nothing. Closed on nothing they read closed to a fraction of a
#: millimetre (the twin: to the micrometre; a real RX200: under 1 mm), while a small block squeezed between the
#: pads reads 1.3 mm up and more (a 24.5 mm block of the typical size spread, its edges pressed into the pads)
CLOSED_MARGIN = 0.001


#: s: how long a pickup waits for fingers reading off the block's size to come to rest before it judges them
SETTLE_WAIT = 0.6
#: m: two readings this close, SETTLE_STEP apart, are fingers at rest
SETTLE_STILL = 0.0005
SETTLE_STEP = 0.05
#: what :func:`grasp_problem` says of fingers off the block's size that may still be moving
UNSETTLED = "unsettled"


def grasp_problem(arm, block, settled: bool = True) -> str | None:
    """Why the fingers do not hold ``block`` after a close (None: they do). The opening is compared with the
    block's size: a square grasp reads its edge + GRASP_READING, within :data:`GRASP_TOLERANCE`; one turned
    between the fingers up to its diagonal (held, if not square). A grasp on nothing (the block slid away as
    the gripper arrived) or on an edge of it is found here, at the pickup, not later at the release with the
    block left behind on the way. ``settled``: the fingers are at rest (else a reading off the block's size
    is :data:`UNSETTLED`: look again a moment later)."""
    opening = arm.gripper_opening()
    name = f"{block.colour} {block.size} block"
    reading = getattr(arm.model, "grasp_reading", GRASP_READING)
    expect = block.edge + reading
    if not arm.is_holding() or opening <= arm.model.gripper_min + CLOSED_MARGIN:
        return f"grasp closed on nothing: the fingers closed to {1000 * opening:.0f} mm on the {name}"
    if not settled:  # fingers still closing pass through the block's size on their way to nothing
        return UNSETTLED
    if abs(opening - expect) <= GRASP_TOLERANCE:
        return None
    if expect < opening <= block.edge * 2 ** 0.5 + reading + GRASP_TOLERANCE:
        return None  # turned between the fingers: held across, not square
    return (f"grasp closed on nothing: the fingers read {1000 * opening:.0f} mm, not the {1000 * expect:.0f} mm "
            f"of the {name} between them (an edge of it at most: it slid as they closed)")


def _slot(value) -> layout.Slot:
    if isinstance(value, layout.Slot):
        return value
    if isinstance(value, dict) and "position" in value:
        keys = ("position", "support_height", "yaw", "level", "layout", "note")
        slot = {k: value[k] for k in keys if k in value}
        slot.setdefault("support_height", 0.0)
        slot["position"] = tuple(float(v) for v in slot["position"])
        return layout.Slot(**slot)
    raise NodeError(f"place: 'at' must be a slot from plan_slot or {{position: [x, y, z]}}, got {value!r}")


@skill("pickup")
class Pickup(MotionSkill):
    """Grasp a block and lift it (seed §V-A); FAILURE when unreachable or the grasp missed."""

    params = [
        Param("block", "any", holds="block", doc="the block to pick (e.g. $target from select_block)"),
        STRATEGY, BLOCKS, DISTRACTORS, SPEED, LINE_SPEED, ACCEL, CLOSE_MARGIN, HOVER,
        Param("into", "key", writes=True, default=HOLDING_KEY, holds="held", doc="blackboard key for what is held"),
    ]

    hands_over = True

    def plan(self):
        self.block = layout.as_block(self.params["block"])
        held = self.blackboard.get(self.params["into"])
        if isinstance(held, dict) and self.arm.is_holding():
            # the recipe opens the fingers on the way: the block in them would fall from wherever the arm is
            block = held.get("block") or {}
            raise ArmbtError(f"the gripper still holds the {block.get('colour', '?')} {block.get('size', '?')} "
                             "block: it must be put down before another is picked up")
        obstacles = skill_obstacles(self, exclude=[self.block.position])
        self.scene = (obstacles + [self.block], None, _params(self))  # the block is in the way until grasped
        start, prefix = self.resting_joints(), []
        if near(start, named_pose(self.arm.model, "park")):
            # the park pose's elbow hangs low behind the base: turning the waist there sweeps it through
            # what stands around the base, which the plans' link radii do not see -- home first
            home = named_pose(self.arm.model, "home")
            start, prefix = home, [Step("unpark", home)]
        self.recipe = recipes.plan_pickup(self.arm.model, self.block, self.params["strategy"], obstacles,
                                          start_q=start, params=_recipe_params(self))
        recipes.blend_where_clear(self.arm.model, self.recipe, obstacles + [self.block], carried=[self.block],
                                  speed=self._speed(), line_speed=self._line_speed(), accel=self._accel(),
                                  params=_params(self))
        return prefix + self.recipe.steps

    def initialise(self) -> None:
        self.reading = None  # the fingers before the verdict: (opening, when read, when the wait began)
        super().initialise()

    def update(self) -> Status:
        # one reading of the fingers SETTLE_STEP before the pickup hands the arm over: the same at the hand-over
        # is fingers at rest, judged at once (a grasp on nothing passes through the block's size as it closes)
        ex = getattr(self, "execution", None)
        if self.reading is None and ex is not None and ex.phase == "move" and ex.handing_over_at is not None:
            due = ex.handing_over_at - SETTLE_STEP
            if self.clock.now() >= due - 1e-9:
                self.reading = (self.arm.gripper_opening(), self.clock.now(), self.clock.now())
            else:
                self.context.wake_at(due)
        return super().update()

    def finish(self) -> Status:
        now, opening = self.clock.now(), self.arm.gripper_opening()
        r = self.reading  # (opening, when read, when the wait began)
        settled = r is not None and ((now - r[1] >= SETTLE_STEP - 1e-9 and abs(opening - r[0]) <= SETTLE_STILL)
                                     or now - r[2] >= SETTLE_WAIT - 1e-9)
        problem = grasp_problem(self.arm, self.block, settled=settled)
        if problem == UNSETTLED:
            if self.reading is None or now - self.reading[1] >= SETTLE_STEP - 1e-9:
                self.reading = (opening, now, self.reading[2] if self.reading else now)
            self.context.wake_at(self.reading[1] + SETTLE_STEP)
            self.feedback_message = f"fingers at {1000 * opening:.0f} mm: waiting for them to come to rest"
            return Status.RUNNING
        if problem is not None:
            self.arm.open_gripper()  # whatever the fingers caught goes back down where it was, not on the way
            return self.fail(problem)
        self.blackboard[self.params["into"]] = {"block": self.block.to_dict(), "held": self.recipe.held}
        return Status.SUCCESS


@skill("place")
class Place(MotionSkill):
    """Put the held block down at a slot, square to the board, release, retreat (seed §V-B).

    With a camera pose known (``calibration``), a retreat that leaves the arm in the camera's sight line
    to a block (the one just placed, as a rule) goes on, without stopping, to a pose a short move aside
    that hides none: the look that follows every place then needs no move of its own."""

    params = [
        Param("at", "any", holds="slot", doc="where: a slot from plan_slot (e.g. $slot) or {position: [x, y, z_top]}"),
        STRATEGY, BLOCKS, DISTRACTORS, SPEED, LINE_SPEED, ACCEL, HOVER,
        Param("holding", "key", default=HOLDING_KEY, holds="held", doc="blackboard key of what the gripper holds"),
        Param("calibration", "any", default=Ref("camera_extrinsics", optional=True), holds="extrinsics",
              doc="the camera pose (default: $camera_extrinsics if set): end the retreat out of its view"),
    ]

    hands_over = True

    def _at(self):
        return self.params["at"]

    def plan(self):
        self.slot = slot = _slot(self._at())
        held = self.blackboard.get(self.params["holding"])
        exclude = [held["block"]["position"]] if held else []
        obstacles = skill_obstacles(self, exclude=exclude)
        self.recipe = recipes.plan_place(self.arm.model, slot, strategy=self.params["strategy"],
                                         held=held["held"] if held else None, obstacles=obstacles,
                                         start_q=self.resting_joints(), params=_recipe_params(self))
        self.scene = (obstacles, self.recipe.held, _params(self))
        # once released, the block stands in the way of a corner after the release (the seed strategy's retreat
        # into its hop over the base is blended): carried until then, an obstacle after
        placed = [layout.Block(held["block"]["colour"], held["block"]["size"], tuple(slot.position),
                               float(slot.yaw or 0.0))] if held else []
        self.sight = obstacles + placed  # what the camera must see once the arm has let go
        self._out_of_view(self.sight)
        recipes.blend_where_clear(self.arm.model, self.recipe, obstacles + placed, carried=placed,
                                  speed=self._speed(), line_speed=self._line_speed(), accel=self._accel(),
                                  params=_params(self))
        return self.recipe.steps

    def _out_of_view(self, blocks) -> None:
        """Append the "clear view" step when the retreat's end hides a block from the camera."""
        camera = camera_centre(self.params["calibration"])
        if camera is None or not self.recipe.steps:
            return
        end = np.asarray(self.recipe.steps[-1].q, dtype=float)
        if not hides_any(self.arm.model, end, camera, blocks):
            return
        view = look_aside(self.arm.model, end, camera, blocks)
        if view is not None:
            self.recipe.steps.append(Step("clear view", view))

    def initialise(self) -> None:
        self.release = None
        super().initialise()

    def finish(self) -> Status:
        if self.release is None:  # the fingers have just let go
            held = self.blackboard.pop(self.params["holding"], None)
            if not held:
                return Status.SUCCESS
            block = held["block"]  # for the watchdog: a block put back where it was picked up is no progress
            self.context.note_move(self, f"{block['colour']} {block['size']}", block["position"], self.slot.position)
            self.release = ReleaseCheck(self, block["colour"], block["size"], self.slot, self.params["calibration"],
                                        self.sight, move=self.context.moves[-1])
        return self.release.status()


@skill("set_down")
class SetDown(Place):
    """Put the block the fingers hold down on a free spot -- the nearest to where it was picked up that a
    place plan exists for -- release, retreat, and check it rests there (as ``place``). SUCCESS at once,
    without moving, when the fingers hold nothing.

    What ``achieve`` does after a fix that failed with a block still in the fingers (its slot gone since
    it was picked up, its place blocked): the block goes back on the table, never falls from the air
    when the next pickup opens the fingers, and the next look plans from every block."""

    params = [p for p in Place.params if p.name not in ("at", "holding")] + [
        # written, not only read: the key is cleared once the block is down (and a tree may hold nothing yet)
        Param("holding", "key", default=HOLDING_KEY, holds="held", writes=True,
              doc="blackboard key of what the gripper holds (cleared once the block is down)"),
        Param("region", "any", default=None, check=check_region,
              doc="where the free spot may be (default: anywhere on the board)"),
        Param("gap", "float", unit="m", default=layout.SLOT_GAP, range=(0.0, 0.2),
              doc="free gap kept around the spot (more: room for the gripper bar when it is picked again)"),
        UNEXPLAINED,
    ]

    def initialise(self) -> None:
        held = self.blackboard.get(self.params["holding"])
        self.nothing_held = not isinstance(held, dict) or self.arm is None or not self.arm.is_holding()
        if self.nothing_held:
            self.blackboard.pop(self.params["holding"], None)  # a block that slipped out is not held any more
            return
        super().initialise()

    def update(self) -> Status:
        if self.nothing_held:
            self.feedback_message = "nothing in the fingers"
            return Status.SUCCESS
        return super().update()

    def plan(self):
        held = self.blackboard.get(self.params["holding"])
        block = layout.as_block(held["block"])
        blocks = self.params["blocks"] or []
        model = self.arm.model
        exclude = [held["block"]["position"]]
        obstacles = skill_obstacles(self, exclude=exclude)
        try:
            slot, _plan = recipes.first_placeable(
                lambda reserved: layout.find_free_spot(block, blocks, model=model, near=block.xy,
                                                       region=self.params["region"], gap=float(self.params["gap"]),
                                                       reserved=reserved),
                lambda spot: recipes.plan_place(model, spot, strategy=self.params["strategy"], held=held["held"],
                                                obstacles=obstacles, start_q=self.resting_joints(),
                                                params=_recipe_params(self)),
                tries=12, reserved=standing_footprints(self))
        except ArmbtError as error:
            raise ArmbtError(f"no free spot to set the {block.colour} {block.size} block down on: {error}") from None
        self.params_at = slot
        return super().plan()

    def _at(self):
        return self.params_at


@skill("unstack")
class Unstack(MotionSkill):
    """Move the highest stacked block matching ``where`` to the nearest free spot; FAILURE if none is stacked.

    Loop it (``repeat_until_failure`` over ``detect`` + ``unstack``) to take every stack apart.
    """

    params = [
        BLOCKS,
        DISTRACTORS,
        STRATEGY,
        SPEED,
        LINE_SPEED,
        ACCEL,
        CLOSE_MARGIN,
        HOVER,
        Param(
            "where", "dict", default=None, check=check_where, doc="only stacks matching this filter (see select_block)"
        ),
        Param(
            "region",
            "any",
            default=None,
            check=check_region,
            doc="where the free spots may be (default: anywhere on the board)",
        ),
        Param(
            "gap",
            "float",
            unit="m",
            default=layout.SLOT_GAP,
            range=(0.0, 0.2),
            doc="free gap kept around the new spot (more: room for the gripper bar when it is picked again)",
        ),
        UNEXPLAINED,  # the new spot keeps its gap from it too
        Param("calibration", "any", default=Ref("camera_extrinsics", optional=True), holds="extrinsics",
              doc="the camera pose (default: $camera_extrinsics if set): check where the block came to rest"),
        Param("into", "key", writes=True, default="slot", holds="slot",
              doc="blackboard key for the spot the block went to (a detect after it keeps the arm from hiding it)"),
    ]

    hands_over = True

    def plan(self):
        blocks = self.params["blocks"] or []
        targets = events.unstack_targets(blocks, self.params["where"])
        if not targets:
            raise ArmbtError("nothing is stacked")
        self.block = targets[0]
        model = self.arm.model
        obstacles = skill_obstacles(self, exclude=[self.block.position])
        self.scene = (obstacles + [self.block], None, _params(self))
        pick = recipes.plan_pickup(model, self.block, self.params["strategy"], obstacles,
                                   start_q=self.resting_joints(), params=_recipe_params(self))
        # the camera never sees the blocks under the top one: once it is lifted away, the column below
        # stays, as wide as a large block for all we know -- keep the new spot and the place clear of it
        column = layout.Block(colour="unknown", size="large", position=(*self.block.position[:2], self.block.bottom),
                              yaw=self.block.yaw, level=max(0, self.block.level - 1))
        try:  # the nearest free spot a place plan exists for
            _spot, put = recipes.first_placeable(
                lambda reserved: layout.find_free_spot(self.block, blocks, model=model, region=self.params["region"],
                                                       gap=float(self.params["gap"]), reserved=reserved),
                lambda spot: recipes.plan_place(model, spot, strategy=self.params["strategy"], held=pick.held,
                                                obstacles=obstacles + [column], start_q=pick.end_q,
                                                params=_recipe_params(self)),
                tries=12, reserved=[(column.xy, column.edge * 2 ** 0.5), *standing_footprints(self)])
        except ArmbtError as error:
            raise ArmbtError(
                f"no spot to unstack the {self.block.colour} {self.block.size} block onto: {error}"
            ) from None
        recipes.blend_where_clear(model, pick, obstacles + [self.block], carried=[self.block], speed=self._speed(),
                                  line_speed=self._line_speed(), accel=self._accel(), params=_params(self))
        recipes.blend_where_clear(model, put, obstacles + [column], speed=self._speed(),
                                  line_speed=self._line_speed(), accel=self._accel(), params=_params(self))
        self.grasp_index = len(pick.steps)
        self.spot = _spot
        self.sight = obstacles + [column]  # what the camera must see once the arm has let go (and the block)
        self.stops = (self.grasp_index - 1,)  # the arm stops after the lift: update checks the grasp there
        return list(pick.steps) + list(put.steps)

    def update(self) -> Status:
        # the grasp is checked once the pickup half has finished, before the place half runs
        if getattr(self, "execution", None) is not None and self.execution.index == self.grasp_index \
                and not getattr(self, "grasp_checked", False):
            self.grasp_checked = True
            problem = grasp_problem(self.arm, self.block)  # the arm has stopped after the lift: fingers at rest
            if problem is not None:
                self.execution.stop()
                self.arm.open_gripper()
                return self.fail(f"unstacking: {problem}")
        return super().update()

    def initialise(self) -> None:
        self.grasp_checked = False
        self.release = None
        super().initialise()

    def finish(self) -> Status:
        if self.release is None:  # the fingers have just let go at the new spot
            self.blackboard[self.params["into"]] = self.spot
            moved = layout.Block(self.block.colour, self.block.size, tuple(self.spot.position),
                                 float(self.spot.yaw or 0.0))
            self.context.note_move(self, f"{self.block.colour} {self.block.size}", self.block.position,
                                   self.spot.position)
            self.release = ReleaseCheck(self, self.block.colour, self.block.size, self.spot,
                                        self.params["calibration"], self.sight + [moved], prefix="unstacking",
                                        move=self.context.moves[-1])
        return self.release.status()

