"""Colour pairs (not a competition event; the example of adding one): every block beside the other block
of its colour, each pair resting on the board in the negative half-plane."""

from __future__ import annotations

import math

from ..planning import layout as geo
from ..planning.layout import NoSlot
from ..world import Block
from ._base import Entry, Event, Layout, Score, layout, rests_on_board

POINTS = 20
#: two blocks are side by side when their centres are at most this far apart beyond one edge
BESIDE = 0.03
#: the free gap a block keeps from its partner, and the room a pair's first block keeps around it
GAP = 0.011
ROOM = 0.075
ORIGIN = (0.20, -0.11)


def _parked(b: Block) -> bool:
    return rests_on_board(b) and b.position[1] < 0.0


def _beside(a: Block, b: Block) -> bool:
    return math.dist(a.position[:2], b.position[:2]) <= max(a.edge, b.edge) + BESIDE


@layout
class ColourPairs(Layout):
    """``colour_pairs: {origin: [x, y], gap}`` -- beside the block of the same colour already in the negative
    half-plane (``gap`` clear of it), else the free spot nearest ``origin`` with room for its partner. A
    block is in place resting on the board in the negative half-plane beside a block of its colour."""

    kind = "colour_pairs"
    options = {"origin": "xy", "gap": "gap"}

    def slot(self, b, blocks, *, model, approach_offset, reserved):
        bl = geo.as_blocks(blocks)
        me = geo.index_of(bl, b)
        half = (-0.48, 0.48, -0.175, -(0.5 * b.edge + 0.01))  # the whole footprint in y < 0
        partners = [o for i, o in enumerate(bl) if i != me and o.kind == "block" and o.colour == b.colour
                    and _parked(o) and not any(_beside(o, p) for j, p in enumerate(bl)
                                               if j not in (i, me) and p.colour == o.colour)]
        try:
            if partners:
                p = partners[0]
                x, y = p.position[:2]
                region = (x - 0.08, x + 0.08, y - 0.08, min(y + 0.08, half[3]))
                slot = geo.find_free_spot(b, bl, model=model, near=(x, y), region=region, pitch=0.005,
                                          gap=float(self.opts.get("gap", GAP)), reserved=reserved,
                                          approach_offset=approach_offset, layout=self.kind)
                if _beside(p, Block(b.colour, b.size, slot.position)):
                    return slot
                raise NoSlot(f"no free spot beside the {p.size} {p.colour} block")
            return geo.find_free_spot(b, bl, model=model, near=self.opts.get("origin", ORIGIN), region=half,
                                      gap=ROOM, reserved=reserved, approach_offset=approach_offset,
                                      layout=self.kind)
        except NoSlot as error:
            raise NoSlot(f"colour pairs: {error} for the {b.size} {b.colour} block") from None

    def holds(self, blocks, i):
        b = blocks[i]
        return _parked(b) and any(j != i and o.kind == "block" and o.colour == b.colour and _parked(o)
                                  and _beside(b, o) for j, o in enumerate(blocks))


def score(final, initial) -> Score:
    counts: dict[str, int] = {}
    for b in initial:
        counts[b.colour] = counts.get(b.colour, 0) + 1
    out = Score("pairs", 0, POINTS * sum(2 * (n // 2) for n in counts.values()), rules=[
        f"+{POINTS} per block resting on the board with y < 0 whose centre is within its edge + "
        f"{1000 * BESIDE:.0f} mm of a block of its colour (the colour_pairs layout's rule)",
        "max: every block that has a partner of its colour"])
    pairs = ColourPairs()
    for i, b in enumerate(final):
        ok = pairs.holds(final, i)
        why = "beside its partner" if ok else ("not resting on the board in y < 0" if not _parked(b)
                                               else "no block of its colour beside it")
        out.breakdown.append(Entry(i, "paired", POINTS if ok else 0, POINTS, why, b.colour, b.size))
        out.score += POINTS if ok else 0
    out.score = min(out.score, out.max_score)
    return out


EVENT = Event.from_data(__file__, score)
