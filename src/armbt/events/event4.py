"""Event 4, stack 'em high: one stack per size, colours in ROYGBV order from the bottom."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ..planning import layout as geo
from ..planning.layout import NoSlot
from ..world import COLOURS
from ._base import Entry, Event, Layout, Score, columns, layout

#: the stack spots of each size: the first takes one block of every colour; the k-th, the k-th copies of
#: the colours that have that many (the scorer's greedy stacks: a second orange is a stack of its own)
DEFAULT_STACKS = {"large": [(0.14, -0.11), (0.20, -0.06)], "small": [(-0.14, -0.11), (-0.20, -0.06)]}
#: m: a block this close to a stack's spot is in its column (the scorer's stacking tolerance and then some)
COLUMN = 0.02
#: m: a block this close to a stack's spot stands where the stack grows; a spot out of the way keeps this from it
SITE = 0.06
#: m: a block whose top is this far below another's is under it
STEP = 0.01


@layout
class RainbowStacks(Layout):
    """``rainbow_stacks: {large: [[x, y], ...], small: [...]}`` -- on the first stack of its size whose top
    colour comes before this one in ROYGBV (or an empty stack spot). A block is in place in a column on
    one of its size's spots. The first spot takes one block of each colour; a later one, a colour the stack
    before it has already (a repeated colour's second block starts the second stack), as the scorer counts."""

    kind = "rainbow_stacks"
    options = {"large": "spots", "small": "spots"}
    one_size_stacks = True  # a rainbow stack is of one size (holds() asks it of every block in it)

    def spots(self, size: str) -> list[tuple[float, float]]:
        return geo.spots(self.opts.get(size, DEFAULT_STACKS[size]))

    def _column(self, bl, xy) -> list[int]:
        """Indices of the blocks seen in the column over the spot ``xy``, bottom first."""
        col = [j for j, o in enumerate(bl) if o.kind == "block" and math.hypot(*(o.xy - np.asarray(xy))) <= COLUMN]
        return sorted(col, key=lambda j: bl[j].top)

    def _has(self, bl, xy, rank: int, but: int | None = None) -> bool:
        """Does the column over the spot ``xy`` hold a block of the colour ``rank`` (other than block ``but``)?
        Seen in it, or under its top when as many blocks of its size fill the height under the top as colours
        come before it in ROYGBV (a rainbow stack then holds every one of them: a camera sees only the top).
        The count is from the top's height, not the detector's level: under depth noise a level can read one
        off, a height of one-size cubes cannot."""
        col = [j for j in self._column(bl, xy) if j != but]
        if any(bl[j].rainbow == rank for j in col):
            return True
        if not col:
            return False
        top = bl[col[-1]]
        under = geo.blocks_under(top.top, top.size, one_size=True)
        return rank < top.rainbow == (top.level if under is None else under)

    def _missing(self, bl, b, col, low: int, k: int = 0) -> bool:
        """A block of ``b``'s size that the ``k``-th stack of that size is to take below ``b``: seen in no stack
        of that size (nor in the column ``col``), its colour between ``low`` (a rainbow index) and ``b``'s in
        ROYGBV, and every stack before this one holding its colour already. Until it is in, ``b`` cannot be
        stacked (or stay) there. (A block on another stack is that stack's to keep or give up.)"""
        spots = self.spots(b.size)
        earlier = spots[:k]
        stacked = set(col).union(*(self._column(bl, xy) for xy in spots))
        return any(o.kind == "block" and o.size == b.size and j not in stacked and low < o.rainbow < b.rainbow
                   and not (o.xy == b.xy).all() and all(self._has(bl, xy, o.rainbow) for xy in earlier)
                   for j, o in enumerate(bl))

    def _stack_takes(self, bl, b, k: int, but: int | None = None) -> bool:
        """May ``b`` stand on the ``k``-th stack of its size? The first takes every colour; each later one a
        colour the stack before it holds already (a repeated colour's next block)."""
        return k == 0 or self._has(bl, self.spots(b.size)[k - 1], b.rainbow, but)

    def slot(self, b, blocks, *, model, approach_offset, reserved):
        spots = self.spots(b.size)
        bl = geo.as_blocks(blocks)

        me = geo.index_of(bl, b)

        def fits(k, col):
            if not self._stack_takes(bl, b, k, me):
                return False
            if col and not (col[-1].size == b.size and col[-1].rainbow < b.rainbow):
                return False
            idx = [geo.index_of(bl, c) for c in col]
            return not self._missing(bl, b, idx, col[-1].rainbow if col else -1, k)

        for k, xy, col in geo.stack_candidates(blocks, b, spots, fits=fits):
            slot = geo.stack_slot(blocks, b, xy, model, approach_offset, "rainbow_stacks",
                                  f"{b.size} rainbow stack {k + 1}, level {geo.column_height(col) + 1}")
            if slot is not None:
                return slot
        if self._in_the_way(b):  # on a stack site or on another block: off to a free spot, out of the way
            every = self.spots("large") + self.spots("small")
            spot = geo.find_free_spot(b, blocks, model=model, approach_offset=approach_offset, layout="rainbow_stacks",
                                      reserved=list(reserved) + [(xy, SITE) for xy in every])
            return replace(spot, note=f"out of the way of the {b.size} rainbow stack")
        raise NoSlot(f"no {b.size} rainbow stack can take the {b.colour} block (stacks at {spots})")

    def _in_the_way(self, b) -> bool:
        """Stands on a stack site (either size's) or on another block: where a stack is to grow."""
        every = self.spots("large") + self.spots("small")
        return b.level > 0 or any(math.hypot(*(b.xy - np.asarray(xy))) <= SITE for xy in every)

    def holds(self, blocks, i):
        """In a column on one of its size's spots, on blocks of its size in ROYGBV order, with no block of its
        size seen elsewhere that belongs below it (a stack whose base was moved, a layer knocked out of it:
        what stands above the gap is not in place until the gap is filled)."""
        bl = geo.as_blocks(blocks)
        b = bl[i]
        if not geo.stacked_on(bl, i, self.spots(b.size)):
            return False
        spots = self.spots(b.size)
        k = min(range(len(spots)), key=lambda n: math.hypot(*(b.xy - np.asarray(spots[n]))))
        col = self._column(bl, spots[k])
        below = [j for j in col if bl[j].top < b.top - STEP]
        chain = [bl[j] for j in below] + [b]
        if any(c.size != b.size for c in chain) or any(c.rainbow >= d.rainbow for c, d in zip(chain, chain[1:])):
            return False
        return self._stack_takes(bl, b, k, i) and not self._missing(bl, b, col, -1, k)

    def first(self, blocks, i) -> bool:
        """Misplaced on a stack site: moved before any other block (the stack cannot grow past it)."""
        bl = geo.as_blocks(blocks)
        b = bl[i]
        every = self.spots("large") + self.spots("small")
        return any(math.hypot(*(b.xy - np.asarray(xy))) <= SITE for xy in every)


def score(final, initial) -> Score:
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


EVENT = Event.from_data(__file__, score)
