"""Score a final layout by the competition rules of DOMAIN.md (assumptions: docs/events.md).

``score(event, final_blocks, initial_blocks=None)`` -> :class:`Score` with ``score``, ``max_score``
(what a perfect run on this initial layout earns), ``success`` (score == max_score) and a breakdown:
one :class:`Entry` per block and rule with the points it earned and why. Blocks are dicts or
:class:`armbt.planning.layout.Block` (ground truth from the sim: top-face centre, size, colour, yaw).
Stack membership is computed from the geometry, not from a ``level`` field.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from .errors import ArmbtError
from .planning.layout import BOARD_X, BOARD_Y, BOARD_Z_TOL, COLOURS, RAINBOW, Block, as_blocks, stack_parents

EVENTS = ("event1", "event2", "event3", "event4", "bonus")
ALIASES = {"1": "event1", "2": "event2", "3": "event3", "4": "event4", "pick_n_sort": "event1",
           "pick_n_stack": "event2", "line_em_up": "event3", "stack_em_high": "event4", "to_the_sky": "bonus"}

#: rule constants (docs/events.md)
EVENT1_POINTS = 30
EVENT2_POINTS = 30
EVENT2_HEIGHT = 3
EVENT3_POINTS = 20
LINE_TOLERANCE = 0.03
LINE_MAX_LENGTH = 0.30
TAG_TOLERANCE = 0.02
#: how far (m, in x/y) a block a tree's goal does not name may end from where it started
GOAL_KEEP_STILL = 0.015


@dataclass
class Entry:
    block: int | None  # index into the final layout (None: a rule about several blocks)
    rule: str
    points: int
    max_points: int
    reason: str
    colour: str = ""
    size: str = ""

    def to_dict(self) -> dict:
        return dict(self.__dict__)


@dataclass
class Score:
    event: str
    score: int
    max_score: int
    breakdown: list[Entry] = field(default_factory=list)
    rules: list[str] = field(default_factory=list)

    @property
    def success(self) -> bool:
        return self.score == self.max_score

    def to_dict(self) -> dict:
        return {"event": self.event, "score": self.score, "max_score": self.max_score, "success": self.success,
                "breakdown": [e.to_dict() for e in self.breakdown], "rules": list(self.rules)}


def _event(event) -> str:
    e = str(event).lower().replace("-", "_").replace("'", "").replace(" ", "_")
    e = ALIASES.get(e, e)
    if e.startswith("event") and "_" in e:
        e = e.split("_")[0]
    if e not in EVENTS:
        raise ArmbtError(f"unknown event {event!r} (known: {', '.join(EVENTS)})")
    return e


def _cubes(blocks) -> list[Block]:
    return [b for b in as_blocks(blocks) if b.kind == "block"]


def _on_board(b: Block) -> bool:
    x, y = b.position[0], b.position[1]
    return (abs(b.bottom) <= BOARD_Z_TOL and BOARD_X[0] <= x <= BOARD_X[1] and BOARD_Y[0] <= y <= BOARD_Y[1])


def columns(blocks: Sequence) -> list[list[int]]:
    """Stacks as lists of indices, bottom first, from the geometry: a column starts at a block on the
    board and continues with the (one) block standing on the top one. Blocks neither on the board nor
    on a block (tilted, leaning, fallen off) are in no column."""
    bl = as_blocks(blocks)
    parents = stack_parents(bl)
    children: dict[int, list[int]] = {}
    for i, p in enumerate(parents):
        if p is not None:
            children.setdefault(p, []).append(i)
    cols = []
    for i, b in enumerate(bl):
        if b.kind == "block" and parents[i] is None and _on_board(b):
            col = [i]
            while children.get(col[-1]):
                col.append(sorted(children[col[-1]], key=lambda j: bl[j].top)[0])
            cols.append(col)
    return cols


def _name(b: Block) -> str:
    return f"{b.size} {b.colour}"


# ---------------------------------------------------------------------------------------------
def _event1(final: list[Block], initial: list[Block]) -> Score:
    out = Score("event1", 0, EVENT1_POINTS * len(initial), rules=[
        "+30 per block resting on the board with y < 0: small blocks at x < 0, large at x > 0"])
    for i, b in enumerate(final):
        x, y = b.position[0], b.position[1]
        side_ok = (x < 0) if b.size == "small" else (x > 0)
        if not _on_board(b):
            why = "not resting on the board" if abs(b.bottom) > BOARD_Z_TOL else "off the board"
            pts = 0
        elif y >= 0:
            why, pts = f"y = {1000 * y:.0f} mm is not in the negative half-plane", 0
        elif not side_ok:
            why, pts = f"{b.size} block on the wrong side (x = {1000 * x:.0f} mm)", 0
        else:
            why, pts = "correctly placed", EVENT1_POINTS
        out.breakdown.append(Entry(i, "sorted", pts, EVENT1_POINTS, why, b.colour, b.size))
        out.score += pts
    return out


def _event2(final: list[Block], initial: list[Block]) -> Score:
    from .vision.tags import BOARD_TAGS

    n_stacks = min(len(initial) // EVENT2_HEIGHT, len(BOARD_TAGS))
    out = Score("event2", 0, EVENT2_POINTS * EVENT2_HEIGHT * n_stacks, rules=[
        f"+{EVENT2_POINTS} per block in the bottom {EVENT2_HEIGHT} of a stack at least {EVENT2_HEIGHT} high whose "
        f"bottom block is within {1000 * TAG_TOLERANCE:.0f} mm of a tag centre",
        "max: as many full stacks as blocks allow (at most one per tag)"])
    got = {}
    for col in columns(final):
        bottom = final[col[0]]
        tag = next((t for t, xy in BOARD_TAGS.items()
                    if math.hypot(bottom.position[0] - xy[0], bottom.position[1] - xy[1]) <= TAG_TOLERANCE), None)
        for k, i in enumerate(col):
            if tag is None:
                got[i] = (0, "stack not on a tag")
            elif len(col) < EVENT2_HEIGHT:
                got[i] = (0, f"stack on tag {tag} is only {len(col)} high")
            elif k >= EVENT2_HEIGHT:
                got[i] = (0, f"above the {EVENT2_HEIGHT}th block of the stack on tag {tag}")
            else:
                got[i] = (EVENT2_POINTS, f"level {k + 1} of the stack on tag {tag}")
    for i, b in enumerate(final):
        pts, why = got.get(i, (0, "in no stack (not resting on the board or a block)"))
        out.breakdown.append(Entry(i, "stacked_on_tag", pts, EVENT2_POINTS, why, b.colour, b.size))
        out.score += pts
    out.score = min(out.score, out.max_score)
    return out


def _fit_line(P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centroid and unit direction of the total-least-squares line through points (N, 2)."""
    c = P.mean(axis=0)
    if len(P) < 2:
        return c, np.array([1.0, 0.0])
    _, _, vt = np.linalg.svd(P - c)
    return c, vt[0]


def _event3(final: list[Block], initial: list[Block]) -> Score:
    out = Score("event3", 0, EVENT3_POINTS * len(initial), rules=[
        "one line per size: all blocks of that size, each resting on the board",
        f"every centre within {1000 * LINE_TOLERANCE:.0f} mm of the best-fit straight line",
        f"line length (outer faces of the end blocks along the line) < {1000 * LINE_MAX_LENGTH:.0f} mm",
        "colours in ROYGBV order along the line (either direction)",
        "no block of the other size between the line's ends within the tolerance (lines kept separate)",
        f"+{EVENT3_POINTS} per block of a line that meets all of these"])
    for size in ("large", "small"):
        idx = [i for i, b in enumerate(final) if b.size == size]
        if not idx:
            continue
        problems = []
        stacked = [i for i in idx if not _on_board(final[i])]
        if stacked:
            problems.append(f"{len(stacked)} {size} block(s) not resting on the board")
        flat = [i for i in idx if _on_board(final[i])]
        P = np.array([final[i].position[:2] for i in flat]) if flat else np.zeros((0, 2))
        far = []
        if len(flat):
            c, d = _fit_line(P)
            nrm = np.array([-d[1], d[0]])
            off = np.abs((P - c) @ nrm)
            t = (P - c) @ d
            far = [flat[k] for k in np.flatnonzero(off > LINE_TOLERANCE)]
            if far:
                problems.append(f"{len(far)} centre(s) more than {1000 * LINE_TOLERANCE:.0f} mm off the line "
                                f"(worst {1000 * off.max():.0f} mm)")
            edge = max(final[i].edge for i in flat)
            length = float(t.max() - t.min()) + edge
            if length >= LINE_MAX_LENGTH:
                problems.append(f"line is {1000 * length:.0f} mm long")
            order = [final[flat[k]].rainbow for k in np.argsort(t)]
            if not (all(a <= b for a, b in zip(order, order[1:])) or all(a >= b for a, b in zip(order, order[1:]))):
                problems.append("colours out of ROYGBV order: " + ", ".join(COLOURS[o] if o < 6 else "?" for o in order))
            for j, o in enumerate(final):
                if o.size != size and _on_board(o):
                    q = np.asarray(o.position[:2]) - c
                    if abs(q @ nrm) <= LINE_TOLERANCE and t.min() <= q @ d <= t.max():
                        problems.append(f"a {o.size} {o.colour} block stands in the {size} line")
                        break
        for i in idx:
            b = final[i]
            if problems:
                why, pts = f"{size} line: " + "; ".join(problems), 0
            else:
                why, pts = f"in a valid {size} rainbow line", EVENT3_POINTS
            out.breakdown.append(Entry(i, f"{size}_line", pts, EVENT3_POINTS, why, b.colour, size))
            out.score += pts
    return out


def _event4(final: list[Block], initial: list[Block]) -> Score:
    # max: per size, stacks of distinct colours built greedily (one of each colour in the first, ...)
    mx = 0
    for size in ("large", "small"):
        counts = {}
        for b in initial:
            if b.size == size:
                counts[b.colour] = counts.get(b.colour, 0) + 1
        layer = 1
        while True:
            n = sum(1 for v in counts.values() if v >= layer)
            if not n:
                break
            mx += 10 * n * (n + 1) // 2
            layer += 1
    out = Score("event4", 0, mx, rules=[
        "a stack counts from the bottom while every block is the bottom block's size and the colours strictly "
        "follow ROYGBV (so red, when in the stack, is at the bottom)",
        "the n-th counted block of a stack earns 10 n (a lone block on the board is the 1st of its stack)",
        "blocks above the first size/order break earn nothing"])
    got = {}
    for col in columns(final):
        size = final[col[0]].size
        prev = -1
        broken = None
        for k, i in enumerate(col):
            b = final[i]
            if broken is None and b.size != size:
                broken = f"a {b.size} block in a {size} stack"
            elif broken is None and b.rainbow <= prev:
                broken = f"{b.colour} above {COLOURS[prev] if prev < 6 else '?'} breaks ROYGBV order"
            if broken:
                got[i] = (0, broken, 10 * (k + 1))
            else:
                got[i] = (10 * (k + 1), f"block {k + 1} of a {size} rainbow stack", 10 * (k + 1))
                prev = b.rainbow
    for i, b in enumerate(final):
        pts, why, mp = got.get(i, (0, "in no stack (not resting on the board or a block)", 0))
        out.breakdown.append(Entry(i, "rainbow_stack", pts, mp, why, b.colour, b.size))
        out.score += pts
    return out


def _bonus(final: list[Block], initial: list[Block]) -> Score:
    cols = columns(final)
    best = max(cols, key=len) if cols else []
    out = Score("bonus", len(best), len(initial), rules=[
        "score = number of blocks in the tallest stack; max = every block handed in, in one stack"])
    for i, b in enumerate(final):
        inb = i in best
        out.breakdown.append(Entry(i, "tallest_stack", 1 if inb else 0, 1,
                                   f"level {best.index(i) + 1} of the tallest stack" if inb else "not in the tallest stack",
                                   b.colour, b.size))
    out.rules.append(f"tallest stack: {len(best)} blocks, top at "
                     f"{1000 * (final[best[-1]].top if best else 0.0):.0f} mm")
    return out


@dataclass
class GoalResult:
    """How a final layout meets a tree's ``goal: {layout, where}``."""

    met: bool
    placed: int  #: blocks the goal names that ended in place
    named: int  #: blocks the goal names
    problems: list[str] = field(default_factory=list)


def score_goal(goal: dict, final_blocks: Sequence, initial_blocks: Sequence) -> GoalResult:
    """Score a tree's own goal: every block ``goal["where"]`` names (in the initial layout; default all)
    must end where ``goal["layout"]`` puts it (:func:`armbt.planning.layout.in_place`), every other block
    within 15 mm of where it started. Blocks are matched by index (the twin's bodies)."""
    from .planning.layout import in_place, matches

    initial, final = as_blocks(initial_blocks), as_blocks(final_blocks)
    where = {"top": False, **(goal.get("where") or {})}
    named = [i for i in range(min(len(initial), len(final))) if matches(initial, i, where)]
    problems = []
    for i in range(min(len(initial), len(final))):
        b = final[i]
        at = f"{b.colour} {b.size} block at ({1000 * b.position[0]:.0f}, {1000 * b.position[1]:.0f}) mm"
        if i in named:
            if not in_place(final, i, goal["layout"]):
                problems.append(f"the {at} is not where the goal's layout puts it")
        else:
            moved = float(np.hypot(*(b.xy - initial[i].xy)))
            if moved > GOAL_KEEP_STILL:
                problems.append(f"the {at} moved {1000 * moved:.0f} mm, and the goal does not name it")
    placed = len(named) - sum(1 for p in problems if "not where" in p)
    if not named:  # an empty board, or a filter nothing matches: nothing was achieved
        problems.append("no block on the board is one the goal names")
    return GoalResult(not problems, placed, len(named), problems)


def score(event, final_blocks: Sequence, initial_blocks: Sequence | None = None) -> Score:
    """Score ``final_blocks`` for ``event`` (event1..event4, bonus; also 1..4 and the event names).
    ``initial_blocks`` sets ``max_score`` (default: the final layout's blocks); distractors (``kind``
    other than ``block``) are ignored."""
    e = _event(event)
    final = _cubes(final_blocks)
    initial = final if initial_blocks is None else _cubes(initial_blocks)
    return {"event1": _event1, "event2": _event2, "event3": _event3, "event4": _event4, "bonus": _bonus}[e](
        final, initial)
