"""Event 3, line 'em up: one straight line per size, colours in ROYGBV order."""

from __future__ import annotations

import math
from collections import Counter

import numpy as np

from ..planning import layout as geo
from ..planning.layout import NoSlot
from ..world import BOARD_Z_TOL, COLOURS, RAINBOW, SIZES, Slot, as_blocks
from ._base import Entry, Event, Layout, Score, layout, rests_on_board

POINTS = 20
#: how far (m) a centre may be from the best-fit line, and how long a line may be
LINE_TOLERANCE = 0.03
LINE_MAX_LENGTH = 0.30
DEFAULT_LINES = {
    # red's centre, unit direction along the line, pitch between centres (6 blocks < 30 cm)
    "large": {"origin": (0.09, -0.105), "direction": (1.0, 0.0), "pitch": 0.050},
    "small": {"origin": (-0.09, -0.105), "direction": (-1.0, 0.0), "pitch": 0.042},
}


@layout
class RainbowLines(Layout):
    """``rainbow_lines: {large: {origin, direction, pitch}, small: {...}, pitch}`` -- the blocks of a size in
    ROYGBV order at origin + i * pitch * direction, i = 0, 1, ... (a repeated colour takes consecutive places,
    a missing one none); large and small lines apart. A line that would not fit the event's 300 mm at its pitch
    (seven large blocks) is packed (:func:`packed_line`: closer, in two rows, from the same origin). A block is in
    place resting on the board within ``PLACED_TOLERANCE`` of its colour's slot (a colour outside ROYGBV has none)
    -- and in a packed line leaving every other slot free (:func:`taken_within`)."""

    kind = "rainbow_lines"
    options = {"large": "line_spec", "small": "line_spec", "pitch": "pitch"}

    def line(self, size: str, blocks) -> tuple[list[tuple[str, np.ndarray]], np.ndarray, float | None]:
        """The places of ``size``'s line: ([(colour, centre)] in line order, unit direction, the least gap
        between neighbouring places' footprints when the line is packed, else None). One place per block of
        that size and a rainbow colour in ``blocks``, in ROYGBV order (a repeated colour takes consecutive places,
        a missing one none), ``pitch`` apart along the line -- or packed (:func:`packed_line`) when the line
        would not fit :data:`LINE_MAX_LENGTH` at its pitch (seven large blocks)."""
        opts = self.opts
        spec = dict(DEFAULT_LINES[size])
        spec.update(opts.get(size) or {})
        if "pitch" in opts and "pitch" not in (opts.get(size) or {}):
            spec["pitch"] = float(opts["pitch"])
        d = np.asarray(spec["direction"], float)
        d = d / np.linalg.norm(d)
        counts = Counter(o.colour for o in as_blocks(blocks)
                         if o.kind == "block" and o.size == size and o.colour in RAINBOW)
        colours = [c for c in COLOURS for _ in range(counts[c])]
        origin, pitch = np.asarray(spec["origin"], float), float(spec["pitch"])
        edge = SIZES[size]
        if (len(colours) - 1) * pitch + edge < LINE_MAX_LENGTH - LINE_LENGTH_MARGIN:
            return [(c, origin + k * pitch * d) for k, c in enumerate(colours)], d, None
        places = packed_line(origin, d, edge, len(colours))
        gap = min(geo.footprint_distance(p, edge, 0.0, q, edge, 0.0) for p, q in zip(places, places[1:]))
        return list(zip(colours, places)), d, gap

    def slot(self, b, blocks, *, model, approach_offset, reserved):
        if b.colour not in RAINBOW:
            raise NoSlot(f"block colour {b.colour!r} has no place in a rainbow line")
        bl = as_blocks(blocks)
        me = geo.index_of(bl, b)
        places, d, gap = self.line(b.size, bl if me is not None else [*bl, b])
        yaw = math.atan2(d[1], d[0])
        taken = None
        clear = taken_within(gap)
        at_a_place = [any(float(np.linalg.norm(o.xy - xy)) <= geo.PLACED_TOLERANCE for _c, xy in places) for o in bl]
        for xy in [xy for c, xy in places if c == b.colour]:
            taken = next((o for i, o in enumerate(bl)
                          if i != me and (geo.footprint_distance(xy, b.edge, yaw, o.xy, o.edge, o.yaw) <
                                          (SAME_COLOUR_APART if _alike(o, b) and not at_a_place[i] else clear))),
                         None)
            if taken is None:
                break
        if taken is not None:
            raise NoSlot(f"rainbow-line slot ({xy[0]:.3f}, {xy[1]:.3f}) of the {b.size} {b.colour} block is "
                         f"taken by a {taken.size} {taken.colour} block")
        if not geo.vertical_place_ok(model, xy, 0.0, b.edge, approach_offset):
            raise NoSlot(f"rainbow-line slot ({xy[0]:.3f}, {xy[1]:.3f}) is out of reach for a vertical place")
        return Slot(position=(float(xy[0]), float(xy[1]), b.edge), support_height=0.0, yaw=yaw, level=0,
                    layout="rainbow_lines", note=f"{b.size} line, position {RAINBOW[b.colour] + 1} ({b.colour})")

    def holds(self, blocks, i):
        b = blocks[i]
        if not (b.colour in RAINBOW and b.level == 0 and abs(b.bottom) <= BOARD_Z_TOL):
            return False
        places, d, gap = self.line(b.size, blocks)
        mine = [xy for c, xy in places if c == b.colour]
        if not any(float(np.linalg.norm(b.xy - xy)) <= geo.PLACED_TOLERANCE for xy in mine):
            return False
        if gap is None:
            return True
        # a packed line: a block in place leaves every other place free (its neighbour's slot is not taken)
        yaw = math.atan2(d[1], d[0])
        clear = taken_within(gap)
        near = min(mine, key=lambda xy: float(np.linalg.norm(b.xy - xy)))
        return all(geo.footprint_distance(xy, b.edge, yaw, b.xy, b.edge, b.yaw) >= clear
                   for _c, xy in places if xy is not near)


#: m: a block nearer than this to a line's slot takes it (the open fingers and a landing offset need the room)
TAKEN_GAP = 0.004
#: m: a block of the held one's colour and size, off the line's places, nearer than this to a slot takes it: two
#: such cubes side by side 6.5 mm apart were seen as one region of twice a cube's size (a distractor), and neither
#: block (the detector parts them at 11 mm: :func:`armbt.vision.blocks._one_top_each`). A packed line's own
#: neighbours stand corner to corner, no face beside a face, and are told apart. Only a line's fixed places need
#: it: a free spot keeps :data:`~armbt.planning.layout.SLOT_GAP` (20 mm) from every block already.
SAME_COLOUR_APART = 0.012
#: m: how far under :data:`LINE_MAX_LENGTH` a packed line keeps (room for the end blocks' landing offsets: the
#: scorer measures the blocks where they are)
LINE_LENGTH_MARGIN = 0.003
#: m: the gap between a packed line's two rows
ROW_GAP = 0.006


def packed_line(origin, d, edge: float, n: int) -> list[np.ndarray]:
    """The places of a line of ``n`` blocks of ``edge`` too many for its pitch: from ``origin`` along ``d``, spread
    so the outer faces of the end blocks are :data:`LINE_MAX_LENGTH` - :data:`LINE_LENGTH_MARGIN` apart, every
    second place a row further from the arm's base (``edge`` + :data:`ROW_GAP` across the line). Neighbours then
    stand corner to corner: seven large blocks fit the event's 300 mm with a gap the held block and the fingers
    pass on either side (in one straight row they would be 5 mm apart), every centre within
    :data:`LINE_TOLERANCE` of the best-fit line (the second row, three of seven places, is 25 mm off it)."""
    pitch = (LINE_MAX_LENGTH - LINE_LENGTH_MARGIN - edge) / (n - 1)
    across = np.array([-d[1], d[0]])
    if float(np.asarray(origin, float) @ across) < 0.0:  # the second row away from the base (at 0, 0)
        across = -across
    row = edge + ROW_GAP
    return [np.asarray(origin, float) + k * pitch * d + (k % 2) * row * across for k in range(n)]


def _alike(a, b) -> bool:
    return a.kind == "block" and a.colour == b.colour and a.size == b.size


def taken_within(gap: float | None) -> float:
    """m: how near another block's footprint may come to a slot before it takes it: :data:`TAKEN_GAP`, or in
    a line packed ``gap`` apart half that gap (a neighbour that holds its place, within the other half, leaves
    the slot free)."""
    return TAKEN_GAP if gap is None else min(TAKEN_GAP, 0.5 * gap)


def fit_line(P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centroid and unit direction of the total-least-squares line through points (N, 2)."""
    c = P.mean(axis=0)
    if len(P) < 2:
        return c, np.array([1.0, 0.0])
    _, _, vt = np.linalg.svd(P - c)
    return c, vt[0]


def score(final, initial) -> Score:
    out = Score("event3", 0, POINTS * len(initial), rules=[
        "one line per size: all blocks of that size, each resting on the board",
        f"every centre within {1000 * LINE_TOLERANCE:.0f} mm of the best-fit straight line",
        f"line length (outer faces of the end blocks along the line) < {1000 * LINE_MAX_LENGTH:.0f} mm",
        "colours in ROYGBV order along the line (either direction)",
        "no block of the other size between the line's ends within the tolerance (lines kept separate)",
        f"+{POINTS} per block of a line that meets all of these"])
    for size in ("large", "small"):
        idx = [i for i, b in enumerate(final) if b.size == size]
        if not idx:
            continue
        problems = []
        stacked = [i for i in idx if not rests_on_board(final[i])]
        if stacked:
            problems.append(f"{len(stacked)} {size} block(s) not resting on the board")
        flat = [i for i in idx if rests_on_board(final[i])]
        P = np.array([final[i].position[:2] for i in flat]) if flat else np.zeros((0, 2))
        far = []
        if len(flat):
            c, d = fit_line(P)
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
                problems.append("colours out of ROYGBV order: "
                                + ", ".join(COLOURS[o] if o < 6 else "?" for o in order))
            for o in final:
                if o.size != size and rests_on_board(o):
                    q = np.asarray(o.position[:2]) - c
                    if abs(q @ nrm) <= LINE_TOLERANCE and t.min() <= q @ d <= t.max():
                        problems.append(f"a {o.size} {o.colour} block stands in the {size} line")
                        break
        for i in idx:
            b = final[i]
            if problems:
                why, pts = f"{size} line: " + "; ".join(problems), 0
            else:
                why, pts = f"in a valid {size} rainbow line", POINTS
            out.breakdown.append(Entry(i, f"{size}_line", pts, POINTS, why, b.colour, size))
            out.score += pts
    return out


EVENT = Event.from_data(__file__, score)
