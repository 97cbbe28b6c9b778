"""Event 4, stack 'em high: one stack per size, colours in ROYGBV order from the bottom."""

from __future__ import annotations

from ..planning import layout as geo
from ..planning.layout import NoSlot
from ..world import COLOURS
from ._base import Entry, Event, Layout, Score, columns, layout

DEFAULT_STACKS = {"large": [(0.14, -0.11)], "small": [(-0.14, -0.11)]}


@layout
class RainbowStacks(Layout):
    """``rainbow_stacks: {large: [[x, y], ...], small: [...]}`` -- on the first stack of its size whose top
    colour comes before this one in ROYGBV (or an empty stack spot). A block is in place in a column on
    one of its size's spots."""

    kind = "rainbow_stacks"
    options = {"large": "spots", "small": "spots"}
    one_size_stacks = True  # a rainbow stack is of one size (holds() asks it of every block in it)

    def spots(self, size: str) -> list[tuple[float, float]]:
        return geo.spots(self.opts.get(size, DEFAULT_STACKS[size]))

    def slot(self, b, blocks, *, model, approach_offset, reserved):
        spots = self.spots(b.size)

        def fits(col):
            return not col or (col[-1].size == b.size and col[-1].rainbow < b.rainbow)

        for k, xy, col in geo.stack_candidates(blocks, b, spots, fits=fits):
            slot = geo.stack_slot(blocks, b, xy, model, approach_offset, "rainbow_stacks",
                                  f"{b.size} rainbow stack {k + 1}, level {geo.column_height(col) + 1}")
            if slot is not None:
                return slot
        raise NoSlot(f"no {b.size} rainbow stack can take the {b.colour} block (stacks at {spots})")

    def holds(self, blocks, i):
        return geo.stacked_on(blocks, i, self.spots(blocks[i].size))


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
