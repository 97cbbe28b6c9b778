"""The layouts no single event owns (``free``, ``stack``, ``row``) and the functions that take a layout as a tree
writes it: :func:`layout_of`, :func:`plan_slot`, :func:`in_place`, and the block filters with ``misplaced``.

A layout spec is one key naming the layout with its options (``{by_size: {gap: 0.011}}``), a bare name
(``rainbow_stacks``) or ``{kind: stack, at: ...}``. Every slot choice is a function of its inputs only:
candidates are generated on a fixed grid and tried in a fixed order, so the same blocks give the same slot,
and a slot is returned only if a vertical place there (and its approach point) is within the arm's joint
limits; :class:`~armbt.planning.layout.NoSlot` says why when none is.
"""

from __future__ import annotations

import math
from typing import Iterable, Mapping, Sequence

import numpy as np

from ..errors import ArmbtError
from ..model import ArmModel
from ..planning import layout as geo
from ..planning.layout import NoSlot
from ..world import BOARD_Z_TOL, SIZES, Block, Slot, as_block, as_blocks
from ._base import LAYOUTS, Layout, layout, not_a_goal

#: where the generic stack goes without ``at``
DEFAULT_STACK = [(0.14, -0.11)]


@layout
class Free(Layout):
    """``free: {near: [x, y], region: ..., pitch, reserved}`` -- the nearest free spot (unstacking)."""

    kind = "free"
    options = {"near": "xy", "region": "region", "pitch": "pitch", "reserved": "reserved"}
    goal = False

    def slot(self, b, blocks, *, model, approach_offset, reserved):
        opts = self.opts
        return geo.find_free_spot(b, blocks, model=model, near=opts.get("near"), region=opts.get("region"),
                                  pitch=float(opts.get("pitch", 0.025)), approach_offset=approach_offset,
                                  reserved=[(tuple(r[0]), float(r[1])) for r in opts.get("reserved", ())])


@layout
class Stack(Layout):
    """``stack: {at: [[x, y], ...], height: N}`` -- on the first of these spots whose stack is under N high
    (any colours; a large block never on a small one), if the place is reachable."""

    kind = "stack"
    options = {"at": "spots", "height": "height"}

    @property
    def spots(self) -> list[tuple[float, float]]:
        return geo.spots(self.opts.get("at", DEFAULT_STACK))

    def slot(self, b, blocks, *, model, approach_offset, reserved):
        spots, height = self.spots, int(self.opts.get("height", 100))
        for k, xy, col in geo.stack_candidates(blocks, b, spots, height):
            slot = geo.stack_slot(blocks, b, xy, model, approach_offset, "stack",
                                  f"stack {k + 1}, level {geo.column_height(col) + 1}")
            if slot is not None:
                return slot
        raise NoSlot(f"no stack (at {spots}, {height} high) can take the {b.size} {b.colour} block"
                     f"{self._why_not(b, blocks, spots, height)}")

    @staticmethod
    def _why_not(b, blocks, spots, height: int) -> str:
        """Why every stack refused ``b``, when one reason covers them all (else nothing)."""
        cols = [[c for c in geo.column_at(blocks, xy) if geo.index_of([c], b) is None] for xy in spots]
        if b.size == "large" and all(col and col[-1].size == "small" for col in cols):
            return ": a small block tops every stack, and a large block never goes on a small one"
        if all(geo.column_height(col) >= height for col in cols):
            return f": every stack is {height} high"
        if all(col and geo.column_height(col) < height and not (col[-1].size == "small" and b.size == "large")
               for col in cols):
            return ": a place on top of every stack is out of the arm's reach for a vertical place"
        return ""

    def holds(self, blocks, i):
        return geo.stacked_on(blocks, i, self.spots)


#: where a row starts without ``at``, and which way it runs
DEFAULT_ROW = {"at": (0.20, -0.05), "direction": (0.0, 1.0), "pitch": 0.045}


@layout
class Row(Layout):
    """``row: {at: [x, y], direction: [dx, dy], pitch: P}`` -- a straight row on the board, any colours,
    any count: a block goes to the first free place at ``at + k * pitch * direction`` (k = 0, 1, ...), and
    is in place resting on the board within ``PLACED_TOLERANCE`` of one of the row's places."""

    kind = "row"
    options = {"at": "xy", "direction": "direction", "pitch": "pitch"}

    def _line(self) -> tuple[np.ndarray, np.ndarray, float]:
        o = {**DEFAULT_ROW, **self.opts}
        d = np.asarray(o["direction"], float)
        return np.asarray(o["at"], float), d / np.linalg.norm(d), float(o["pitch"])

    def slot(self, b, blocks, *, model, approach_offset, reserved):
        origin, d, pitch = self._line()
        yaw = math.atan2(d[1], d[0])
        me = geo.index_of(blocks, b)
        others = [o for i, o in enumerate(as_blocks(blocks)) if i != me]
        for k in range(len(others) + 1):  # as many places as blocks: one of them is free
            xy = origin + k * pitch * d
            if any(geo.footprint_distance(xy, b.edge, yaw, o.xy, o.edge, o.yaw) < 0.004 for o in others):
                continue
            if any(geo.footprint_distance(xy, b.edge, yaw, tuple(r[0]), float(r[1]), 0.0) < 0.004 for r in reserved):
                continue
            if not geo.vertical_place_ok(model, xy, 0.0, b.edge, approach_offset):
                raise NoSlot(f"row place {k + 1} ({xy[0]:.3f}, {xy[1]:.3f}) is out of reach for a vertical place "
                             f"(the places before it are taken)")
            return Slot(position=(float(xy[0]), float(xy[1]), b.edge), support_height=0.0, yaw=yaw, level=0,
                        layout="row", note=f"row, place {k + 1}")
        raise NoSlot(f"no free place in the row for the {b.size} {b.colour} block")  # pragma: no cover

    def holds(self, blocks, i):
        b = blocks[i]
        if b.level != 0 or abs(b.bottom) > BOARD_Z_TOL:
            return False
        origin, d, pitch = self._line()
        t = float((b.xy - origin) @ d)
        k = min(max(0, round(t / pitch)), len(blocks) - 1)  # the places slot() may give
        return float(np.linalg.norm(b.xy - (origin + k * pitch * d))) <= geo.PLACED_TOLERANCE


def _kind(spec) -> tuple[str, dict]:
    if isinstance(spec, str):
        return spec, {}
    if isinstance(spec, Mapping) and len(spec) == 1:
        (k, v), = spec.items()
        return k, dict(v or {})
    if isinstance(spec, Mapping) and "kind" in spec:
        d = dict(spec)
        return d.pop("kind"), d
    raise ArmbtError(f"layout {spec!r}: one key naming the layout ({', '.join(LAYOUTS)}) with its options")


def layout_of(spec) -> Layout:
    """The :class:`Layout` a tree's layout spec names (a Layout is returned as is)."""
    if isinstance(spec, Layout):
        return spec
    kind, opts = _kind(spec)
    if kind not in LAYOUTS:
        raise ArmbtError(f"unknown layout {kind!r} (known: {', '.join(LAYOUTS)})")
    return LAYOUTS[kind](opts)


def plan_slot(block, spec, blocks: Sequence, *, model: ArmModel | None = None, approach_offset: float = 0.03,
              reserved: Iterable = ()) -> Slot:
    """Where ``block`` goes under the layout ``spec``, given every block now on the board (``blocks``, which
    may include ``block`` itself). Raises :class:`NoSlot` with the reason when nothing fits.

    ``reserved``: (xy, edge) footprints to keep clear as if taken (e.g. spots a caller found unplaceable).
    Each layout's class documents its options (``armbt schema`` lists them).
    """
    b = as_block(block)
    lay = layout_of(spec)
    if b.size not in SIZES:
        raise NoSlot(f"block of unknown size {b.size!r}")
    return lay.slot(b, blocks, model=model or ArmModel.rx200(), approach_offset=approach_offset,
                    reserved=list(reserved))


def in_place(blocks: Sequence, i: int, spec) -> bool:
    """Is block ``i`` where the layout ``spec`` puts blocks like it? A block knocked off its stack or out of
    its line is not, so a tree that loops over the blocks not in place (``where: {misplaced: LAYOUT}``)
    picks it up again."""
    bl = as_blocks(blocks)
    lay = layout_of(spec)
    if bl[i].size not in SIZES:
        return False
    return lay.holds(bl, i)


def resolve_where(where: Mapping | None) -> dict:
    """A ``where`` filter with its ``misplaced`` layout spec resolved to the :class:`Layout`."""
    where = dict(where or {})
    if where.get("misplaced") is not None:
        lay = layout_of(where["misplaced"])
        if not lay.goal:
            raise not_a_goal(lay.kind)
        where["misplaced"] = _Sized(lay)
    return where


class _Sized:
    """A layout as the ``misplaced`` filter asks it: a block of unknown size is never in place."""

    def __init__(self, lay: Layout):
        self.layout = lay

    def holds(self, blocks, i) -> bool:
        return blocks[i].size in SIZES and self.layout.holds(blocks, i)


def matches(blocks: Sequence, i: int, where: Mapping | None) -> bool:
    return geo.matches(blocks, i, resolve_where(where))


def filter_blocks(blocks: Sequence, where: Mapping | None = None, order_by: str = "distance") -> list[Block]:
    """:func:`armbt.planning.layout.filter_blocks`; with ``misplaced``, the blocks its layout wants moved
    first (``first``: in the way of where others go, e.g. a wrong block on a stack's site) come first."""
    where = resolve_where(where)
    hits = geo.filter_blocks(blocks, where, order_by)
    lay = getattr(where.get("misplaced"), "layout", None)
    if lay is not None and hasattr(lay, "first") and hits:
        bl = as_blocks(blocks)
        ahead = {geo.index_of(bl, b) for b in hits if lay.first(bl, geo.index_of(bl, b))}
        hits.sort(key=lambda b: geo.index_of(bl, b) not in ahead)  # stable: the order within each group stays
    return hits


def select_block(blocks: Sequence, where: Mapping | None = None, order_by: str = "distance") -> Block | None:
    hits = filter_blocks(blocks, where, order_by)
    return hits[0] if hits else None


def unstack_targets(blocks: Sequence, where: Mapping | None = None) -> list[Block]:
    return geo.unstack_targets(blocks, resolve_where(where))
