"""Disturbances: the table changed under a running tree, inside the twin and below the driver interface.

A person or the arm itself moves blocks while a tree runs: ``--disturb SPEC`` (repeatable) on ``armbt run``,
``eval`` and ``sweep``. The tree learns of a disturbance only through its sensors (the camera sees the moved
block, the fingers close on nothing); the scorer scores the blocks actually on the table at the end.

``SPEC`` is ``KIND[@TRIGGER][*N]`` (docs/realism.md, "Disturbances"):

=========  ============================================================================================
``knock``  a block in place (by the tree's goal; without one, a block the arm set down) is moved back
           among the unsorted ones: a free spot in the scene's start region, not in place
``shift``  the block the open gripper is arriving at slides 50-70 mm (a free spot, clear of the fingers)
``topple`` the top block of a stack (one in place if any) is set down elsewhere: a free spot in the start
           region, not in place
``steal``  a person does one block's job: a block not in place is put where the goal wants it
``add``    a new block is set on the table among the unsorted ones (a colour and size not on it, if any)
``remove`` a block (one with nothing on it) is taken off the table
=========  ============================================================================================

Triggers: ``@T`` (``@12``, ``@12.5s``: at T robot seconds), ``@grasp`` (the open gripper arrives at a block:
over it, at most 60 mm above its top) and ``@release`` (the fingers let go of a block). Without a trigger,
``shift`` waits for ``@grasp`` and every other kind for ``@release``. ``*N`` repeats it N times (1-20): copy k
of ``@T`` is armed at k*T, copy k of an event trigger at the first such event after copy k-1 applied.

A triggered disturbance is *armed*; it applies at the first check (every 25 ms of robot time) where it has a
block to act on and a free spot for it, both clear of the arm (a spot a block is set down on -- every kind but
``shift`` -- also clear of the rest of the motion the arm follows). ``@T`` stays armed until then; an event trigger
is a moment: it applies within ``EVENT_WINDOW`` (1 s) of its event -- ``shift`` at the arrival itself, ``steal``
once the arm has left the slot it would fill -- or waits for the next such event (``knock@grasp`` knocks a
placed block while the arm goes for another; when nothing is in place yet, at a later grasp). One not applied
when the run ends is reported ``not applied`` with the reason of its last try.

Every position and choice is drawn from the run's seed (one stream per spec and copy), and the checks run
at fixed physics steps, so the same tree, seed and specs give the same run.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

import numpy as np

from ... import world as wm
from ...errors import ArmbtError, UsageError, did_you_mean

KINDS = ("knock", "shift", "topple", "steal", "add", "remove")
TRIGGERS = ("grasp", "release")
DEFAULT_TRIGGER = {"shift": "grasp"}  # every other kind: "release"
MAX_REPEAT = 20
#: physics steps between checks (25 ms at 240 Hz: a gripper descending at 0.4 m/s moves 10 mm)
CHECK_STEPS = 6
#: the grasp arrival: the open gripper point within this of a block's centre in x/y and this high above its top
ARRIVE_XY = 0.02
ARRIVE_ABOVE = 0.06
#: shift: how far the block slides (m)
SHIFT_RANGE = (0.05, 0.07)
#: free gap kept between a moved block's footprint and every other footprint (the scenes' clearance)
GAP = 0.02
#: margin kept between a moved block and every arm link (m)
ARM_MARGIN = 0.02
#: and between a shifted block and the column under the fingers (their boxes are axis-aligned: wider than
#: the fingers when the hand is turned); wide enough for the hand's sway as it comes down, so the block that slid
#: away is not struck by a fingertip and flung toward the base
HAND_MARGIN = 0.015
SAMPLES = 300
#: an event-triggered disturbance applies within this long after its event (robot seconds), or waits for the next
EVENT_WINDOW = 1.0
#: robot seconds of the arm's motion ahead that a block set down keeps clear of (a person sees where it is going)
AHEAD = 1.0

_SPEC = re.compile(r"^(?P<kind>[A-Za-z_]+)(?:@(?P<trigger>[^*]+))?(?:\*(?P<count>[^*]*))?$")


@dataclass(frozen=True)
class DisturbanceSpec:
    """One ``--disturb`` argument, parsed: ``kind``, ``trigger`` (``"grasp"``, ``"release"`` or robot
    seconds) and ``count`` copies."""

    kind: str
    trigger: str | float
    count: int = 1
    text: str = ""

    def __str__(self) -> str:
        return self.text or self.kind


def parse_disturbance(text: str) -> DisturbanceSpec:
    """``"knock@release*2"`` -> a :class:`DisturbanceSpec`; a :class:`UsageError` naming the problem."""
    raw = str(text).strip()
    where = f"--disturb {raw!r}"
    m = _SPEC.match(raw.replace(" ", ""))
    if not m:
        raise UsageError(f"{where}: expected KIND[@TRIGGER][*N], e.g. knock@release*2 or shift@30 "
                         f"(kinds: {', '.join(KINDS)})")
    kind = m["kind"].lower()
    if kind not in KINDS:
        raise UsageError(f"{where}: unknown disturbance kind {m['kind']!r}{did_you_mean(kind, KINDS)} "
                         f"(known: {', '.join(KINDS)})")
    trig = m["trigger"]
    if trig is None:
        trigger: str | float = DEFAULT_TRIGGER.get(kind, "release")
    elif trig.lower() in TRIGGERS:
        trigger = trig.lower()
    else:
        number = trig[:-1] if trig.endswith("s") else trig
        try:
            trigger = float(number)
        except ValueError:
            raise UsageError(f"{where}: unknown trigger {'@' + trig!r}{did_you_mean(trig.lower(), TRIGGERS)} "
                             f"(a time in robot seconds like @30, or {', '.join('@' + t for t in TRIGGERS)})") from None
        if not math.isfinite(trigger) or trigger < 0:
            raise UsageError(f"{where}: the trigger time must be a number of robot seconds >= 0")
    count = 1
    if m["count"] is not None:
        if not m["count"].isdigit() or not 1 <= int(m["count"]) <= MAX_REPEAT:
            raise UsageError(f"{where}: *N takes a whole number from 1 to {MAX_REPEAT}, got {m['count']!r}")
        count = int(m["count"])
    return DisturbanceSpec(kind, trigger, count, raw)


def parse_disturbances(texts) -> tuple[DisturbanceSpec, ...]:
    """Every ``--disturb`` argument parsed (the first bad one raises)."""
    return tuple(parse_disturbance(t) for t in texts or ())


@dataclass
class Firing:
    """One copy of a disturbance: when it was armed and applied, which block moved where."""

    spec: str
    kind: str
    copy: int
    armed_at: float | None = None
    applied_at: float | None = None
    block: int | None = None
    label: str = ""
    before: list | None = None  # top-face centre before (m); None for an added block
    after: list | None = None  # and after; None for a removed block
    note: str = "not triggered"

    @property
    def applied(self) -> bool:
        return self.applied_at is not None

    def describe(self) -> str:
        def mm(p):
            return f"({1000 * p[0]:.0f}, {1000 * p[1]:.0f}) mm"

        if not self.applied:
            return f"{self.spec} #{self.copy}: not applied ({self.note})"
        what = {"remove": lambda: f"{self.label} taken off the table at {mm(self.before)}",
                "add": lambda: f"{self.label} set on the table at {mm(self.after)}"}.get(
            self.kind, lambda: f"{self.label} moved {mm(self.before)} -> {mm(self.after)}")()
        return f"{self.spec} #{self.copy} at {self.applied_at:.2f} s: {what}"

    def to_dict(self) -> dict:
        def r(p):
            return None if p is None else [round(float(v), 4) for v in p]

        return {"spec": self.spec, "kind": self.kind, "copy": self.copy, "applied": self.applied,
                "armed_at": None if self.armed_at is None else round(self.armed_at, 3),
                "applied_at": None if self.applied_at is None else round(self.applied_at, 3),
                "block": self.block, "label": self.label, "before": r(self.before), "after": r(self.after),
                "note": self.note, "text": self.describe()}


@dataclass
class _Copy:
    spec: DisturbanceSpec
    firing: Firing
    rng: np.random.Generator
    prev: "_Copy | None" = None  # the copy before this one of the same spec: this one arms after it applied
    armed: bool = False
    done: bool = False
    waits_for: int = 0  # event copies: the trigger count after which this copy may arm
    arm_in_the_way: bool = False  # its last try found a job to do but the arm where it is done (steal)


@dataclass
class _Seen:
    """What one check saw."""

    blocks: list
    arriving: int | None = None  # the block the open gripper arrives at
    released: list[int] = field(default_factory=list)


class Disturbances:
    """Hooked before every physics step of a :class:`~armbt.drivers.sim.world.SimWorld`; every
    ``CHECK_STEPS`` steps it watches for its triggers, arms the copies due, and applies the armed ones
    that can apply. ``goal``: the tree's goal layout (a :class:`~armbt.events.Layout` or its spec), which says
    which blocks are in place and where a block belongs; ``region``: ((x0, x1), (y0, y1)[, inside]), where the
    unsorted blocks start (``inside``: the fraction of a footprint's radius kept inside it, as the scenes do)."""

    def __init__(self, world, specs, seed: int, *, goal=None, region=None, arm=None):
        from ... import events

        self.world = world
        self.arm = arm  # the twin's arm (its motion ahead, which a person keeps out of), or None
        self._ahead: tuple[int, np.ndarray, np.ndarray] | None = None  # (step, body points, radii) of the motion ahead
        self.goal = None if goal is None else events.layout_of(goal)
        self.region = region
        self.copies: list[_Copy] = []
        for n, spec in enumerate(specs):
            prev = None
            for k in range(spec.count):
                prev = _Copy(spec, Firing(str(spec), spec.kind, k + 1), np.random.default_rng([int(seed), 30, n, k]),
                             prev=prev)
                self.copies.append(prev)
        self.events = {"grasp": 0, "release": 0}
        self._held: set[int] = set()
        self._arrived_at: int | None = None  # the block of the current arrival (one trigger per arrival)
        self._grip_z: float | None = None  # the gripper point's height at the last check
        self.set_down: set[int] = set()  # blocks the arm released (knock's candidates without a goal)
        self.fresh: list[Firing] = []  # applied since the last :meth:`take_fresh` (the trace's markers)
        world._pre_step.append(self._before_step)

    # -- the hook ---------------------------------------------------------------------------------
    def _before_step(self) -> None:
        if self.world.steps % CHECK_STEPS == 0 and not all(c.done for c in self.copies):
            self.check()

    def check(self) -> None:
        w = self.world
        seen = self._look()
        now = w.time
        for c in self.copies:
            if c.done:
                continue
            trig = c.spec.trigger
            if not c.armed and (c.prev is None or c.prev.done):
                if isinstance(trig, float):
                    c.armed = now >= trig * c.firing.copy - 1e-9
                else:
                    fired = (seen.arriving is not None) if trig == "grasp" else bool(seen.released)
                    c.armed = fired and self.events[trig] > c.waits_for
                if c.armed:
                    c.firing.armed_at, c.firing.note = now, "armed; no chance to apply"
            if (c.armed and isinstance(trig, str) and now > c.firing.armed_at + EVENT_WINDOW + 1e-9
                    and not c.arm_in_the_way):
                c.armed, c.waits_for = False, self.events[trig]  # its moment passed: the next such event
            if c.armed and self._apply(c, seen):
                c.done = True
                c.firing.applied_at = now
                self.fresh.append(c.firing)
                seen = self._look(events=False)
                for later in self.copies:  # the next copy of an event trigger waits for the next event
                    if later.prev is c and isinstance(trig, str):
                        later.waits_for = self.events[trig]

    def take_fresh(self) -> list[Firing]:
        out, self.fresh = self.fresh, []
        return out

    def report(self) -> list[dict]:
        return [c.firing.to_dict() for c in self.copies]

    # -- seeing -------------------------------------------------------------------------------------
    def _look(self, events: bool = True) -> _Seen:
        w = self.world
        blocks = [b for b in w.blocks()]
        seen = _Seen(blocks)
        if not events:
            return seen
        between = w.blocks_between_fingers()
        opening = self._opening()
        for i in self._held - between:
            if blocks[i].level is not None:
                seen.released.append(i)
                self.set_down.add(i)
        if seen.released:
            self.events["release"] += 1
        self._held = between
        grip = w.gripper_pose()[:3, 3]
        descending = self._grip_z is not None and grip[2] < self._grip_z - 0.001
        self._grip_z = float(grip[2])
        zone = None  # the block the open gripper is over, low enough to be grasping it
        if not between:
            for b in blocks:
                if (b.index not in w.removed and b.level is not None
                        and opening > b.edge + 0.004
                        and math.hypot(*(grip[:2] - b.centre[:2])) <= ARRIVE_XY
                        and b.position[2] - 0.5 * b.edge <= grip[2] <= b.position[2] + ARRIVE_ABOVE):
                    zone = b.index
                    break
        # an arrival is the gripper coming down into a block's zone (rising from a release, the open
        # gripper is over a block too); it lasts while the gripper stays in that zone
        if zone is None:
            self._arrived_at = None
        elif zone != self._arrived_at and descending:
            self._arrived_at = zone
            self.events["grasp"] += 1
            seen.arriving = zone
        return seen

    def _opening(self) -> float:
        w = self.world
        st = w.p.getJointStates(w.arm, w.finger_ids, physicsClientId=w.client)
        return float(st[0][0] + st[1][0])

    def _free_topped(self, seen: _Seen) -> list[int]:
        """Blocks on the table, at rest, with nothing on them, not held and not touching the arm."""
        w = self.world
        blocks = seen.blocks
        busy = w.blocks_touching_arm() | self._held
        out = []
        for b in blocks:
            if b.index in w.removed or b.level is None or b.index in busy:
                continue
            covered = any(o.index != b.index and o.index not in w.removed and o.level is not None
                          and o.position[2] > b.position[2] + 0.004
                          and math.hypot(*(o.centre[:2] - b.centre[:2])) < 0.5 * (o.edge + b.edge)
                          for o in blocks)
            if not covered:
                out.append(b.index)
        return out

    def _as_blocks(self, seen: _Seen, moved: int | None = None, to=None, extra=None) -> list:
        """The table as :class:`armbt.world.Block` (removed ones left out), ``moved`` at ``to`` if given."""
        out = []
        index = {}
        for b in seen.blocks:
            if b.index in self.world.removed:
                continue
            d = b.to_dict()
            if b.index == moved:
                d["position"] = [float(to[0]), float(to[1]), float(to[2])]
                d["level"] = 0 if to[2] < b.edge + 0.004 else 1
            index[b.index] = len(out)
            out.append(wm.as_block(d))
        if extra is not None:
            out.append(wm.as_block(extra))
        return out, index

    def _in_place(self, seen: _Seen, i: int) -> bool:
        if self.goal is None:
            return i in self.set_down
        bl, index = self._as_blocks(seen)
        try:
            return bool(self.goal.holds(bl, index[i]))
        except ArmbtError:
            return False

    # -- applying -----------------------------------------------------------------------------------
    def _apply(self, c: _Copy, seen: _Seen) -> bool:
        kind = c.spec.kind
        return getattr(self, f"_{kind}")(c, seen)

    def _knock(self, c: _Copy, seen: _Seen) -> bool:
        cands = [i for i in self._free_topped(seen) if self._in_place(seen, i)]
        if not cands:
            c.firing.note = "no block in place to knock"
            return False
        return self._move_somewhere(c, seen, cands, self.region, "no free spot among the unsorted blocks")

    def _topple(self, c: _Copy, seen: _Seen) -> bool:
        tops = [i for i in self._free_topped(seen) if (seen.blocks[i].level or 0) >= 1]
        if not tops:
            c.firing.note = "no stack to take the top off"
            return False
        placed = [i for i in tops if self._in_place(seen, i)]
        return self._move_somewhere(c, seen, placed or tops, self.region, "no free spot among the unsorted blocks")

    def _shift(self, c: _Copy, seen: _Seen) -> bool:
        i = seen.arriving
        if i is None:
            if c.firing.note.startswith("armed"):
                c.firing.note = "armed; waiting for the gripper to arrive at a block"
            return False
        b = seen.blocks[i]
        covered = i not in self._free_topped(seen)
        if covered:
            c.firing.note = "the block arrived at carries another"
            return False
        rng = c.rng
        for _ in range(SAMPLES // 3):
            a = rng.uniform(-math.pi, math.pi)
            d = rng.uniform(*SHIFT_RANGE)
            x, y = b.centre[0] + d * math.cos(a), b.centre[1] + d * math.sin(a)
            if self._spot_ok(seen, i, x, y, b.edge, fingers=True):
                yaw = b.yaw + rng.uniform(-0.3, 0.3)
                if not self._can_pick_up(seen, i, x, y, yaw):
                    continue
                self._teleport(c, b, x, y, yaw)
                return True
        c.firing.note = "no free spot 50-70 mm from the block, clear of the fingers, that a pickup can lift from"
        return False

    def _can_pick_up(self, seen: _Seen, i: int, x: float, y: float, yaw: float) -> bool:
        """A pickup plan (the skills' default strategy, among the other blocks) exists for block ``i`` standing
        at (x, y) turned to ``yaw``: a slid block stays a block the tree can still lift -- the IK reach of
        :func:`~armbt.events._scenes.reachable` alone accepts spots by the base where a lifted block would hit
        it."""
        from ...errors import Unreachable
        from ...planning import recipes
        from ...skills.base import STRATEGY

        bl, index = self._as_blocks(seen, moved=i, to=(x, y, seen.blocks[i].edge))
        target = wm.as_block({**bl[index[i]].to_dict(), "yaw": float(yaw)})
        others = [o for k, o in enumerate(bl) if k != index[i]]
        try:
            recipes.plan_pickup(self.world.model, target, STRATEGY.default, others)
        except Unreachable:
            return False
        return True

    def _steal(self, c: _Copy, seen: _Seen) -> bool:
        from ...events import plan_slot
        from ...planning.layout import NoSlot

        if self.goal is None:
            c.firing.note = "the tree has no goal layout to do a job of"
            return False
        if self._held:
            c.firing.note = "waiting for the fingers to be empty"
            return False
        grip = self.world.gripper_pose()[:3, 3]
        cands = [i for i in self._free_topped(seen) if not self._in_place(seen, i)
                 and math.hypot(*(seen.blocks[i].centre[:2] - grip[:2])) > 0.06]
        c.rng.shuffle(cands)
        c.arm_in_the_way = False
        for i in cands:
            b = seen.blocks[i]
            bl, index = self._as_blocks(seen)
            try:
                slot = plan_slot(bl[index[i]], self.goal, bl, model=self.world.model)
            except (NoSlot, ArmbtError):
                continue
            x, y, top = slot.position
            if not (self._arm_clear(x, y, b.edge, top) and self._out_of_the_arms_way(x, y, b.edge, top)):
                # a person waits for the arm to leave the slot (often the top of the stack it has just
                # placed on, the only one free): the event's moment lasts until then
                c.arm_in_the_way = True
                continue
            self._teleport(c, b, x, y, slot.yaw, bottom=top - b.edge)
            return True
        c.firing.note = ("waiting for the arm to leave the slot" if c.arm_in_the_way
                         else "no block out of place that the goal has a free slot for")
        return False

    def _add(self, c: _Copy, seen: _Seen) -> bool:
        w = self.world
        on_table = {(b.colour, b.size) for b in seen.blocks if b.index not in w.removed}
        sizes = sorted({b.size for b in seen.blocks}) or ["large"]
        pairs = [(col, s) for s in sizes for col in wm.COLOURS]
        # a colour and size not on the table: of the scene's sizes if any is left, else of either size
        fresh = ([p for p in pairs if p not in on_table]
                 or [(col, s) for s in sorted(wm.SIZES) for col in wm.COLOURS if (col, s) not in on_table])
        choice = fresh or pairs
        colour, size = choice[int(c.rng.integers(len(choice)))]
        edge = wm.SIZES[size]
        spot = self._free_spot(c, seen, None, edge, self.region, new=(colour, size))
        if spot is None:
            c.firing.note = "no free spot among the unsorted blocks"
            return False
        x, y = spot
        i = w.add_block(colour, size, x, y, float(c.rng.uniform(-math.pi / 4, math.pi / 4)))
        b = w.blocks()[i]
        c.firing.block, c.firing.label = i, f"{colour} {size}"
        c.firing.after = [float(v) for v in b.position]
        return True

    def _remove(self, c: _Copy, seen: _Seen) -> bool:
        # a person takes a block the arm is not at and not about to reach for
        def clear(b) -> bool:
            x, y, top = b.centre[0], b.centre[1], b.position[2]
            return self._arm_clear(x, y, b.edge, top) and self._out_of_the_arms_way(x, y, b.edge, top)

        cands = [i for i in self._free_topped(seen) if clear(seen.blocks[i])]
        if not cands:
            c.firing.note = "no block free to take away clear of the arm"
            return False
        i = int(cands[int(c.rng.integers(len(cands)))])
        b = seen.blocks[i]
        c.firing.block, c.firing.label = i, f"{b.colour} {b.size}"
        c.firing.before = [float(v) for v in b.position]
        self.world.take_away(i)
        return True

    # -- where to -------------------------------------------------------------------------------------
    def _move_somewhere(self, c: _Copy, seen: _Seen, cands: list[int], region, why: str) -> bool:
        cands = list(cands)
        c.rng.shuffle(cands)
        for i in cands:
            b = seen.blocks[i]
            spot = self._free_spot(c, seen, i, b.edge, region)
            if spot is not None:
                self._teleport(c, b, spot[0], spot[1], float(c.rng.uniform(-math.pi / 4, math.pi / 4)))
                return True
        c.firing.note = why
        return False

    def _free_spot(self, c: _Copy, seen: _Seen, i: int | None, edge: float, region, new=None):
        """A random free, reachable spot for a block of ``edge`` in ``region`` (default the board) where the
        goal does not count it in place."""
        (x0, x1), (y0, y1), *inside = region if region is not None else (wm.board().x, wm.board().y)
        m = edge * math.sqrt(0.5) * (inside[0] if inside else 0.0)  # a region the footprint lies inside
        for _ in range(SAMPLES):
            x, y = float(c.rng.uniform(x0 + m, x1 - m)), float(c.rng.uniform(y0 + m, y1 - m))
            if region is not None and region[1][0] >= 0 and y < edge * math.sqrt(0.5):
                continue  # a half-plane region: the whole footprint beyond the line
            if not self._spot_ok(seen, i, x, y, edge):
                continue
            if self.goal is not None:
                if new is not None:
                    d = {"colour": new[0], "size": new[1], "position": [x, y, edge], "yaw": 0.0, "level": 0}
                    bl, _ = self._as_blocks(seen, extra=d)
                    k = len(bl) - 1
                else:
                    bl, index = self._as_blocks(seen, moved=i, to=(x, y, edge))
                    k = index[i]
                try:
                    if self.goal.holds(bl, k):
                        continue
                except ArmbtError:
                    pass
            return x, y
        return None

    def _spot_ok(self, seen: _Seen, i: int | None, x: float, y: float, edge: float, fingers: bool = False) -> bool:
        from ...events._scenes import TAG_CLEARANCE, reachable

        r = edge * math.sqrt(0.5)
        if not (wm.on_board(x, y, r) and wm.clear_of_base(x, y, r, 0.03) and wm.clear_of_tags(x, y, r, TAG_CLEARANCE)):
            return False
        for b in seen.blocks:
            if b.index == i or b.index in self.world.removed:
                continue
            if math.hypot(b.centre[0] - x, b.centre[1] - y) < r + b.edge * math.sqrt(0.5) + GAP:
                return False
        for d in self.world.distractors():
            if math.hypot(d.position[0] - x, d.position[1] - y) < r + 0.03 + GAP:
                return False
        if not reachable(self.world.model, x, y, edge, edge):
            return False
        # a block that slides as the fingers arrive (shift) moves with the arm there; one a person sets down
        # is set down where the moving arm is not about to pass
        return self._arm_clear(x, y, edge, edge, whole_column=fingers) and (
            fingers or self._out_of_the_arms_way(x, y, edge, edge))

    def _out_of_the_arms_way(self, x: float, y: float, edge: float, top: float) -> bool:
        """No part of the arm, along the next ``AHEAD`` seconds of the motion it is following, comes within
        ``ARM_MARGIN`` of the footprint's box up to ``top`` -- a person does not set a block down in the path of
        a moving arm (the clearance model's body points and radii, :func:`armbt.planning.body.body_points`)."""
        if self.arm is None or not hasattr(self.arm, "motion_ahead"):
            return True
        if self._ahead is None or self._ahead[0] != self.world.steps:
            from ...planning.body import body_points
            from ...planning.params import RecipeParams

            Q = self.arm.motion_ahead(AHEAD)
            P, r = (body_points(self.world.model, Q, RecipeParams(), None)[:2] if len(Q)
                    else (np.zeros((0, 0, 3)), np.zeros(0)))
            self._ahead = (self.world.steps, P.reshape(-1, 3), np.tile(r, len(P)))
        _, P, r = self._ahead
        if not len(P):
            return True
        half = 0.5 * edge * math.sqrt(2.0)  # the footprint's half-diagonal: any yaw
        near = np.hypot(P[:, 0] - x, P[:, 1] - y) < half + r + ARM_MARGIN
        return not np.any(near & (P[:, 2] - r < top + ARM_MARGIN))

    def _arm_clear(self, x: float, y: float, edge: float, top: float, whole_column: bool = False) -> bool:
        """No arm link near the footprint's box (up to ``top`` + margin; ``whole_column``: the fingers at any
        height too, so the descending fingers do not land on it -- the gripper body above them stays higher
        than a block's top at a grasp)."""
        p, w = self.world.p, self.world
        hand = set(w.finger_ids) if whole_column else set()
        for link in range(-1, p.getNumJoints(w.arm, physicsClientId=w.client)):
            r = edge * math.sqrt(0.5) + (HAND_MARGIN if link in hand else ARM_MARGIN)
            lo, hi = (x - r, y - r, -0.01), (x + r, y + r, 10.0 if link in hand else top + ARM_MARGIN)
            a0, a1 = p.getAABB(w.arm, link, physicsClientId=w.client)
            if all(a0[k] < hi[k] and a1[k] > lo[k] for k in range(3)):
                return False
        return True

    def _teleport(self, c: _Copy, b, x: float, y: float, yaw: float, bottom: float = 0.0) -> None:
        w = self.world
        p = w.p
        body = w.blocks_meta[b.index][0]
        p.resetBasePositionAndOrientation(body, [x, y, bottom + b.edge / 2 + 0.0005],
                                          p.getQuaternionFromEuler([0, 0, yaw]), physicsClientId=w.client)
        p.resetBaseVelocity(body, [0, 0, 0], [0, 0, 0], physicsClientId=w.client)
        p.changeDynamics(body, -1, activationState=p.ACTIVATION_STATE_WAKE_UP, physicsClientId=w.client)
        c.firing.block, c.firing.label = b.index, f"{b.colour} {b.size}"
        c.firing.before = [float(v) for v in b.position]
        c.firing.after = [float(x), float(y), float(bottom + b.edge)]
        self.set_down.discard(b.index)


def attach_disturbances(backend, specs, seed: int, *, goal=None) -> Disturbances | None:
    """Hook ``specs`` into the sim backend's world; None when there are none.
    ``goal``: the layout the tree's goal names. The unsorted blocks' region is the scene's start region."""
    if not specs:
        return None
    world = getattr(backend, "world", None)
    if world is None:
        raise ArmbtError("--disturb changes the twin's table: it needs the sim backend")
    region = None
    rules = getattr(world.scene, "rules", None) or {}
    if rules.get("region"):
        from ...events._scenes import region_of

        reg = region_of(rules["region"])
        region = (tuple(reg.x), tuple(reg.y), reg.inside)
    return Disturbances(world, specs, seed, goal=goal, region=region, arm=getattr(backend, "arm", None))
