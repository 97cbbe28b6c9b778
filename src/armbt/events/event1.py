"""Event 1, pick 'n sort: every block to the negative half-plane, small ones left (x < 0), large right."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ..planning import layout as geo
from ..planning.layout import NoSlot
from ..world import BOARD_Z_TOL, board
from ._base import Entry, Event, Layout, Score, layout, rests_on_board

POINTS = 30
def default_by_size(size: str) -> dict:
    """Where blocks of ``size`` go: the grid origin a slot is searched from (the board's ``sort_origins``) and
    the region it must lie in (its side of the negative half-plane, 20 mm off the y axis; the board's edges
    and the footprint's distance from y = 0 are kept by the slot search itself)."""
    desk = board()
    region = (desk.x[0], -0.02, desk.y[0], 0.0) if size == "small" else (0.02, desk.x[1], desk.y[0], 0.0)
    return {"origin": desk.sort_origins[size], "region": region}


def _side_ok(b) -> bool:
    return (b.position[0] < 0.0) if b.size == "small" else (b.position[0] > 0.0)


@layout
class BySize(Layout):
    """``by_size: {large: {origin: [x, y], region: [xmin, xmax, ymin, ymax]}, small: {...}, pitch, gap}`` --
    also ``{large: [x, y], small: [x, y]}`` (origins only); the nearest free grid spot to the origin, ``gap``
    (default 20 mm) clear of every other footprint. A block is in place resting on the board in the
    negative half-plane, small at x < 0, large at x > 0 (the event 1 rule)."""

    kind = "by_size"
    options = {"large": "size_spec", "small": "size_spec", "pitch": "pitch", "gap": "gap"}

    def slot(self, b, blocks, *, model, approach_offset, reserved):
        opts = self.opts
        spec = default_by_size(b.size)
        mine = opts.get(b.size)
        if isinstance(mine, dict):
            spec.update(mine)
        elif mine is not None:
            spec["origin"] = tuple(mine)  # [x, y] (a z is ignored: the search is on the board)
        pitch = float(opts.get("pitch", board().slot_pitch))
        gap = float(opts.get("gap", geo.SLOT_GAP))
        side = "left (x < 0)" if b.size == "small" else "right (x > 0)"
        # the whole footprint in the negative half-plane, not just the centre: a block centred on the
        # line was scored outside it and picked again
        xmin, xmax, ymin, ymax = spec["region"]
        region = (xmin, xmax, ymin, min(ymax, -(0.5 * b.edge + 0.01)))
        def find(avoid):
            return geo.find_free_spot(b, blocks, model=model, near=spec["origin"], region=region, gap=gap,
                                      reserved=reserved, pitch=pitch, approach_offset=approach_offset,
                                      layout="by_size", avoid=avoid)

        # on an arm whose gripper has a body beside its jaws, a spot within its reach of a block still to be
        # sorted is taken only when no other is free: the body, coming down on that block later, would strike
        # the one put there (an input near the y = 0 line boxed in by the sorted blocks beside it); with a
        # colour-only camera, a spot whose block would look joined to one of its own colour likewise
        to_sort, same_colour = self._to_sort(blocks, b, model), self._same_colour(blocks, b, model, gap)
        slot = None
        tries = [to_sort + same_colour] + ([to_sort] if same_colour else []) + ([[]] if to_sort else [])
        for avoid in tries:
            try:
                slot = find(avoid)
                break
            except NoSlot:
                continue
        if slot is None:
            raise NoSlot(f"no free reachable spot for the {b.size} {b.colour} block on the {side} side of the "
                         "negative half-plane")
        return replace(slot, note=f"{b.size} block to the {side}, negative half-plane")

    def _to_sort(self, blocks, b, model) -> list:
        """(xy, reach) of every block but ``b`` not in place, reach the gripper body's
        (:func:`~armbt.planning.layout.body_reach`); none on an arm without a body."""
        reach = geo.body_reach(model)
        if reach is None:
            return []
        bl = geo.as_blocks(blocks)
        me = geo.index_of(bl, b)
        return [(o.xy, reach) for i, o in enumerate(bl) if i != me and o.kind == "block" and not self.holds(bl, i)]

    @staticmethod
    def _same_colour(blocks, b, model, gap) -> list:
        """(xy, r) of every other block of ``b``'s colour when the arm's camera has no depth (its arm file's
        ``camera: depth: false``): a colour-only camera sees a cube with the sides it shows, which reach about
        edge x R / (h - edge) past its footprint (R: its distance from the point under the camera, h: the
        camera's height), and two cubes of one colour whose images touch are one region it cannot split;
        r keeps ``gap`` between those images. None with a depth camera."""
        cam = getattr(model, "camera", None) or {}
        if cam.get("depth", True) or not cam.get("eye"):
            return []
        eye = np.asarray(cam["eye"], float)
        bl = geo.as_blocks(blocks)
        me = geo.index_of(bl, b)
        out = []
        for i, o in enumerate(bl):
            if i == me or o.kind != "block" or o.colour != b.colour:
                continue
            edge = max(o.edge, b.edge)
            side = edge * (math.hypot(*(o.xy - eye[:2])) + edge) / (eye[2] - edge)
            out.append((o.xy, 0.5 * (o.edge + b.edge) + gap + side))
        return out

    def holds(self, blocks, i):
        b = blocks[i]
        return b.level == 0 and abs(b.bottom) <= BOARD_Z_TOL and b.position[1] < 0.0 and _side_ok(b)


def score(final, initial) -> Score:
    out = Score("event1", 0, POINTS * len(initial), rules=[
        f"+{POINTS} per block resting on the board with y < 0: small blocks at x < 0, large at x > 0"])
    for i, b in enumerate(final):
        x, y = b.position[0], b.position[1]
        if not rests_on_board(b):
            why = "not resting on the board" if abs(b.bottom) > BOARD_Z_TOL else "off the board"
            pts = 0
        elif y >= 0:
            why, pts = f"y = {1000 * y:.0f} mm is not in the negative half-plane", 0
        elif not _side_ok(b):
            why, pts = f"{b.size} block on the wrong side (x = {1000 * x:.0f} mm)", 0
        else:
            why, pts = "correctly placed", POINTS
        out.breakdown.append(Entry(i, "sorted", pts, POINTS, why, b.colour, b.size))
        out.score += pts
    return out


EVENT = Event.from_data(__file__, score)
