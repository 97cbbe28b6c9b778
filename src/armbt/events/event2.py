"""Event 2, pick 'n stack: stacks three high on the board tags."""

from __future__ import annotations

import math

import numpy as np

from ..planning import layout as geo
from ..planning.layout import NoSlot
from ..world import board
from ._base import Entry, Event, Layout, Score, columns, layout

POINTS = 30
HEIGHT = 3
#: how far (m) a stack's bottom block may be from a tag centre
TAG_TOLERANCE = 0.02


@layout
class StackOnTags(Layout):
    """``stack_on_tags: {tags: [1, 2, 3, 4], height: 3}`` -- the tag whose stack is started and not full
    first (a large block never goes on a small one), else the nearest empty tag. A block is in place in a
    column on one of the tags."""

    kind = "stack_on_tags"
    options = {"tags": "tags", "height": "height"}

    def slot(self, b, blocks, *, model, approach_offset, reserved):
        BOARD_TAGS = board().tags
        tags = list(self.opts.get("tags", sorted(BOARD_TAGS)))
        height = int(self.opts.get("height", HEIGHT))
        # nearest tags first; the board's tags are mirror pairs (1/2, 3/4), equally far to the last bit, so
        # the tag number orders each pair
        tags.sort(key=lambda t: (math.hypot(*BOARD_TAGS[t]), t))
        found = geo.stack_candidates(blocks, b, [BOARD_TAGS[t] for t in tags], height)
        started = [tags[k] for k, _, col in found if col]
        empty = [tags[k] for k, _, col in found if not col]
        # an empty tag with a block still to move beside it last: a stack there would stand where the
        # gripper's body comes down on that block (a stable sort: nearest first otherwise)
        empty.sort(key=lambda t: _crowded(blocks, b, BOARD_TAGS[t], BOARD_TAGS.values(), model))
        for t in started + empty:
            slot = geo.stack_slot(blocks, b, BOARD_TAGS[t], model, approach_offset, "stack_on_tags",
                                  f"stack on tag {t}")
            if slot is not None:
                return slot
        raise NoSlot(f"no tag stack (tags {tags}, {height} high) can take the {b.size} {b.colour} block")

    def holds(self, blocks, i):
        BOARD_TAGS = board().tags
        return geo.stacked_on(blocks, i, [BOARD_TAGS[t] for t in self.opts.get("tags", sorted(BOARD_TAGS))])


def _crowded(blocks, b, xy, tags, model) -> bool:
    """Whether a block other than ``b``, not in a column on a tag, stands within the reach of a gripper's
    body coming down on it from a stack at ``xy`` (the arm's ``recipe: gripper_body``; none without one)."""
    reach = geo.body_reach(model)
    if reach is None:
        return False
    placed = [np.asarray(c.position) for t in tags for c in geo.column_at(blocks, t)]
    for o in geo.as_blocks(blocks):
        here = np.asarray(o.position)
        if o.kind != "block" or (b.id is not None and o.id == b.id) or np.linalg.norm(here - b.position) <= 0.002 \
                or any(np.linalg.norm(here - c) <= 0.002 for c in placed):
            continue
        if math.hypot(o.position[0] - xy[0], o.position[1] - xy[1]) < reach:
            return True
    return False


def score(final, initial) -> Score:
    BOARD_TAGS = board().tags
    n_stacks = min(len(initial) // HEIGHT, len(BOARD_TAGS))
    out = Score("event2", 0, POINTS * HEIGHT * n_stacks, rules=[
        f"+{POINTS} per block in the bottom {HEIGHT} of a stack at least {HEIGHT} high whose "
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
            elif len(col) < HEIGHT:
                got[i] = (0, f"stack on tag {tag} is only {len(col)} high")
            elif k >= HEIGHT:
                got[i] = (0, f"above the {HEIGHT}th block of the stack on tag {tag}")
            else:
                got[i] = (POINTS, f"level {k + 1} of the stack on tag {tag}")
    for i, b in enumerate(final):
        pts, why = got.get(i, (0, "in no stack (not resting on the board or a block)"))
        out.breakdown.append(Entry(i, "stacked_on_tag", pts, POINTS, why, b.colour, b.size))
        out.score += pts
    out.score = min(out.score, out.max_score)
    return out


EVENT = Event.from_data(__file__, score)
