"""Colour pairs (not a competition event; the example of adding one): every block beside the other block
of its colour, each pair resting on the board in the negative half-plane."""

from __future__ import annotations

import math

from ..planning import layout as geo
from ..planning.layout import NoSlot, Slot
from ..world import Block
from ._base import Entry, Event, Layout, Score, layout, rests_on_board

POINTS = 20
#: two blocks are side by side when their centres are at most this far apart beyond one edge
BESIDE = 0.04
#: the free gap a block keeps from its partner (at 11 mm the camera sees two same-colour blocks as one), and
#: the room a pair's first block keeps around it (its partner and that gap on one side)
GAP = 0.02
ROOM = 0.085
ORIGIN = (0.20, -0.11)
#: where pairs go in x: right of the base, then left of it -- never in front of it, where the camera sees a
#: block next to the higher base and arm (the detector calls it occluded)
SIDES = ((0.12, 0.48), (-0.48, -0.12))


def _parked(b: Block) -> bool:
    return rests_on_board(b) and b.position[1] < 0.0


#: how far inside the "beside" rule a planned spot must be: a block lands a millimetre or two from its slot and
#: the camera sees it a millimetre or two from where it is. A spot planned 77 mm from its partner (the rule
#: allows 78) can be seen at 77.4 mm, "in place", while the truth is 78.8 mm: the tree's check passes and the
#: scorer's fails. Five millimetres: the landing and the camera's error together, at typical p95
SLOT_MARGIN = 0.005


def _beside(a: Block, b: Block, margin: float = 0.0) -> bool:
    return math.dist(a.position[:2], b.position[:2]) <= max(a.edge, b.edge) + BESIDE - margin


def _waiting(bl, me) -> list[Block]:
    """The blocks parked in the negative half-plane with no block of their colour beside them (``me``, the
    block being planned, aside) and one of their colour still to come: each a pair's first, waiting for its
    partner."""
    return [o for i, o in enumerate(bl) if i != me and o.kind == "block" and _parked(o)
            and not any(_beside(o, q) for j, q in enumerate(bl) if j not in (i, me) and q.colour == o.colour)
            and _unpaired_of_colour(bl, o.colour, (i,))]


def _unpaired_of_colour(bl, colour, aside) -> bool:
    """Whether a block of ``colour`` (those in ``aside`` aside) is not yet beside a partner."""
    return any(j not in aside and o.kind == "block" and o.colour == colour and not _paired(bl, j)
               for j, o in enumerate(bl))


@layout
class ColourPairs(Layout):
    """``colour_pairs: {origin: [x, y], gap}`` -- beside the block of the same colour already in the negative
    half-plane (``gap`` clear of it), else the free spot nearest ``origin`` with room for its partner. A
    block is in place resting on the board in the negative half-plane beside a block of its colour, or
    there with none of its colour left to pair with."""

    kind = "colour_pairs"
    options = {"origin": "xy", "gap": "gap"}

    def slot(self, b, blocks, *, model, approach_offset, reserved):
        bl = geo.as_blocks(blocks)
        me = geo.index_of(bl, b)
        top = -(0.5 * b.edge + 0.01)  # the whole footprint in y < 0
        waiting = _waiting(bl, me)
        partners = [o for o in waiting if o.colour == b.colour]
        options = dict(model=model, reserved=list(reserved), approach_offset=approach_offset, layout=self.kind)
        if partners:
            p = partners[0]
            x, y = p.position[:2]
            lo, hi = next((s for s in SIDES if s[0] <= x <= s[1]), (-0.48, 0.48))
            region = (max(x - 0.08, lo), min(x + 0.08, hi), y - 0.08, min(y + 0.08, top))
            # the other colours' first blocks still waiting for their partners keep their room: a partner put
            # into it can leave the waiting block no spot beside it (one at the edge of its side of the board
            # has only one side free). Without that room if need be.
            room = [(o.position[:2], o.edge + 2 * (ROOM - GAP)) for o in waiting if o.colour != b.colour]
            for keep in (room, []):
                try:
                    slot = geo.find_free_spot(b, bl, near=(x, y), region=region, pitch=0.005,
                                              gap=float(self.opts.get("gap", GAP)),
                                              **{**options, "reserved": [*options["reserved"], *keep]})
                except NoSlot:
                    continue
                if _beside(p, Block(b.colour, b.size, slot.position), margin=SLOT_MARGIN):
                    return slot
            raise NoSlot(f"colour pairs: no free spot beside the {p.size} {p.colour} block")
        if not _unpaired_of_colour(bl, b.colour, (me,)):
            return self._lone_spot(b, bl, waiting, top, options)
        for lo, hi in SIDES:
            try:
                return geo.find_free_spot(b, bl, near=self.opts.get("origin", ORIGIN), region=(lo, hi, -0.175, top),
                                          gap=ROOM, **options)
            except NoSlot:
                continue
        raise NoSlot(f"colour pairs: no free spot with room for a pair for the {b.size} {b.colour} block")

    def _lone_spot(self, b, bl, waiting, top, options) -> Slot:
        """A spot in the negative half-plane for a block no other of its colour will join (a colour added
        alone, the partner of a block taken away, the third of a colour): it needs no room for a partner,
        and it keeps out of the room of the pairs' first blocks still waiting, if it can."""
        room = [(o.position[:2], o.edge + 2 * (ROOM - GAP)) for o in waiting]
        for keep in (room, []):
            for lo, hi in SIDES:
                try:
                    return geo.find_free_spot(b, bl, near=self.opts.get("origin", ORIGIN),
                                              region=(lo, hi, -0.175, top), gap=float(self.opts.get("gap", GAP)),
                                              **{**options, "reserved": [*options["reserved"], *keep]})
                except NoSlot:
                    continue
        raise NoSlot(f"colour pairs: no free spot for the {b.size} {b.colour} block in y < 0")

    def holds(self, blocks, i):
        """Parked beside a block of its colour -- or parked with no block of its colour left to pair with (a
        colour added alone, the partner of a block taken away, the third of a colour): nothing can make it
        a pair, so the tree leaves it. Such a block earns no points (:func:`score`)."""
        b = blocks[i]
        if not _parked(b):
            return False
        same = [j for j, o in enumerate(blocks) if j != i and o.kind == "block" and o.colour == b.colour]
        return any(_beside(b, blocks[j]) for j in same if _parked(blocks[j])) or all(
            _paired(blocks, j) for j in same)


def _paired(blocks, i) -> bool:
    """Parked beside another parked block of its colour: the one rule that earns points."""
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
        "max: every block that has a partner of its colour (a lone block, or the third of a colour, is left "
        "where it is parked and earns nothing)"])
    earned: dict[str, int] = {}
    for i, b in enumerate(final):
        # a colour earns for at most its pairs' blocks: a third block beside a pair adds nothing
        ok = _paired(final, i) and earned.get(b.colour, 0) < 2 * (counts.get(b.colour, 0) // 2)
        earned[b.colour] = earned.get(b.colour, 0) + ok
        why = ("beside its partner" if ok else "not resting on the board in y < 0" if not _parked(b)
               else "no partner of its colour" if counts.get(b.colour, 0) < 2
               else "beside a pair of its colour already scored" if _paired(final, i)
               else "no block of its colour beside it")
        out.breakdown.append(Entry(i, "paired", POINTS if ok else 0, POINTS, why, b.colour, b.size))
        out.score += POINTS if ok else 0
    return out


EVENT = Event.from_data(__file__, score)
