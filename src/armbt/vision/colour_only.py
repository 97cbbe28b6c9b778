"""Block detection without depth (a colour-only camera): a block rests on the board or tops a stack of cubes of
its size (see :func:`detect_colour_only`)."""

from __future__ import annotations

import math

import numpy as np

from ..world import SIZES
from .colours import BLOCK_COLOURS, ColourTable
from .detection import Detection, Distractor, SeenBlock
from .faces import mask_contour, refine_yaw
from .roi import Geometry, class_components, regions, saturated_mask2, small_face_px

#: the stack levels a colour-only estimate weighs: a cube on the board, or on one or two cubes of its own size
#: (event 2's stacks are three high and one size each: large ones first, then the small)
STACK_LEVELS = 2
#: m: the highest top face the estimate reads (a large cube on two): the volume its region of interest covers
COLOUR_ONLY_TOP = (STACK_LEVELS + 1) * SIZES["large"]
#: m: how much better a stacked hypothesis must fit than the cube on the board to be taken (a cube on the board
#: read one level up misfits by ~2 mm, a stack's top read on the board by ~3 mm; sizes drawn 0.5 mm off)
STACK_MARGIN = 0.001
#: m: the least change of a size's apparent edge from one level to the next for its stacked hypotheses to be
#: weighed at all: the edge the fit measures runs up to ~1 mm over (anti-aliased outlines), so levels closer
#: than this are not told apart (700 mm under the SO-101's webcam a 38 mm cube changes 2.3 mm a level, a 25 mm
#: one 1.0 mm; 1 m under the RX200's camera a 38 mm one 1.6 mm): such a stack's top stays on the board, flagged
#: uncertain, and the count of the cubes seen falls short rather than a stack reading higher than it stands
STACK_RESOLUTION = 0.002
#: m: the least shift of a stack's near outline from one level to the next for the outline to tell its level
#: (:func:`_silhouette_level`): a level up, the bottom face's image moves R s / t_z nearer the camera's foot
#: point (R: the top's distance from it), ~6 mm for a 25 mm cube on the SO-101's tags 700 mm under its
#: webcam; nearer the foot point the sides vanish and the top face's size alone is left
SILHOUETTE_RESOLUTION = 0.003
#: the share of one level's band (the outline's change from one level to the next) by which the best level's
#: outline must misfit less than every other level's to be taken
SILHOUETTE_MARGIN = 0.4
#: the most a stack's outline may misfit the region, as a share of its area (a one-colour stack's sides, a
#: cube or two placed a few mm off the one under it, the region's anti-aliased rim: 20 % measured)
SILHOUETTE_MISFIT = 0.25
#: rad: the turns of a region's own yaw a stack's outline is also tried at where it fits none at that yaw: the
#: region's bounding rectangle takes in the sides of the cubes under the top, each placed at its own yaw and a
#: few mm off the one under it (measured: a two-high stack of small cubes whose region's yaw is 9 deg off its top's)
SILHOUETTE_TURNS = tuple(math.radians(d) for d in (-3, 3, -6, 6, -9, 9, -12, 12))
#: (size class, edge, level): the top face at (level + 1) x edge
_FLAT_HYPOTHESES = tuple((name, size, level) for name, size in SIZES.items() for level in range(STACK_LEVELS + 1))


def detect_colour_only(
    rgb: np.ndarray, g: Geometry, table: ColourTable, size_tol: float, min_fill: float
) -> Detection:
    """Colour-only estimate: a block rests on the board (level 0) or tops a stack of cubes of its size.

    A colour region's pixels are rays. Intersected with the plane of an assumed top face
    (z = 38 mm for a large cube, z = 25 mm for a small one), the region is the top face (true size) plus
    the visible side faces, which in that plane lie between the top face and the bottom face's image, a
    copy of the top face shrunk by k = (t_z - h) / t_z towards the camera's foot point. So along each of
    the face's axes the edge *farther* from the foot point is the top face's own edge, and the extent E
    of the region gives the top face's edge s = (E - (1 - k) F) / k (F: far edge's distance from the foot
    point; s = E when the face straddles it). The size class is the hypothesis whose measured edge
    matches its own assumed size; the centre is the far edges minus half that size.

    A stack's top is nearer the camera: its face at z = (n + 1) s looks bigger on the plane of a cube on the
    board, and its sides end at its own bottom, z = n s (a shrink k = (t_z - h) / (t_z - n s)), or on the
    board when the cubes below share its colour. Each size is also fitted one and two cubes up
    (:data:`STACK_LEVELS`); a stacked fit better by :data:`STACK_MARGIN` gives the block that level and height,
    its lower cubes' slivers then explained (the later count reads the cubes under it from the height, as
    for a depth camera's top faces). Where a level changes the face's size too little, the whole stack's
    outline still tells it (:func:`_silhouette_level`): the cubes below show their sides between the top face
    and the board, each level's a band as deep as the top's parallax.

    A region that fits neither (too big: a stack of one colour, two touching cubes) becomes a block
    flagged ``uncertain``; so does a cube touching a sliver of another colour (a lower block's sides:
    it is probably on a stack). Shapes far from a square (aspect, fill) are distractors.
    """
    out = Detection()
    min_px = 0.15 * small_face_px(g)
    for (ry0, _ry1, rx0, _rx1), hsv, cls, reg in regions(rgb, g, table, saturated_mask2(rgb, g, table), min_px):
        found, fragments = [], 0
        for colour, comp in class_components(reg, cls, table, 12):
            if comp.sum() < min_px:
                fragments += int(comp.sum())
                continue
            item = _measure_flat(out, comp, hsv, g, (ry0, rx0), colour, size_tol, min_fill, reg)
            if item is None:
                fragments += int(comp.sum())
            else:
                found.append(item)
        blocks = [b for b in found if isinstance(b, SeenBlock)]
        for b in blocks:
            # other coloured pixels touching this cube that are not cubes themselves: a lower block's sides?
            # (a stack's top fitted as one explains them)
            if b.level == 0 and fragments + sum(1 for d in found if isinstance(d, Distractor)) > 0:
                b.uncertain = True
                b.confidence = min(b.confidence, 0.3)
        for item in found:
            if isinstance(item, SeenBlock):
                out.blocks.append(item)
            elif not blocks or item.extent[0] > 1.5 * SIZES["large"]:
                out.distractors.append(item)
    return out


def _measure_flat(out: Detection, comp, hsv, g: Geometry, origin, colour, size_tol, min_fill, region=None):
    """One colour component without depth: a :class:`SeenBlock`, a :class:`Distractor`, or None (too few pixels).
    ``region``: every coloured pixel connected to it (the cubes under a stack's top among them)."""
    import cv2

    ys, xs = np.nonzero(comp)
    if len(ys) < 12:
        return None
    ry0, rx0 = origin
    dirs = g.dir[ry0 + ys, rx0 + xs].astype(np.float64)
    tz = float(g.t[2])
    fits = []
    for name, size, level in _FLAT_HYPOTHESES:
        fits.append(_fit_at(comp, ys, xs, dirs, g, name, size, (level + 1) * size, level))
    best = min((f for f in fits if f["level"] == 0), key=lambda f: f["err"])
    # one level up a face of edge s nears the camera by s: it looks s / (t_z - 2 s) bigger
    resolved = [f for f in fits if f["level"] > 0 and f["fill"] >= min_fill
                and f["size"] ** 2 / (tz - 2 * f["size"]) >= STACK_RESOLUTION]
    stacked = min(resolved, key=lambda f: f["err"], default=None)
    if stacked is not None and stacked["err"] + STACK_MARGIN < best["err"]:
        best = stacked
    if region is not None:
        read = _silhouette_level([f for f in fits if f["level"] == 0], region, g, origin)
        if read is not None:
            name, h, level, _ambiguous, turn = read
            best = next((f for f in fits if f["name"] == name and f["level"] == level and not turn), None) \
                or _fit_at(comp, ys, xs, dirs, g, name, SIZES[name], h, level, turn)
    # the region is a stack's outline (cubes under the top): no disc, nothing hiding it
    outlined = region is not None and read is not None and read[2] > 0
    name, size, h, pts, pix = best["name"], best["size"], best["h"], best["pts"], best["pix"]
    edges = best["edges"]
    aspect = max(edges) / max(min(edges), 1e-9)
    extent = (max(best["extent"]), min(best["extent"]))
    stats = {
        "colour": colour,
        "hsv_median": [int(v) for v in np.median(hsv[comp], axis=0)],
        "hsv_p10": [int(v) for v in np.percentile(hsv[comp], 10, axis=0)],
        "hsv_p90": [int(v) for v in np.percentile(hsv[comp], 90, axis=0)],
        "pixels": int(len(pts)),
        "z_top": h,
        "z_assumed": True,
        "edge_mm": tuple(1000.0 * e for e in edges),
        "fill": best["fill"],
        "rect_fill": best["rect_fill"],
        "fit_mm": {f["name"] + (f"@{f['level']}" if f["level"] else ""): [round(1000.0 * e, 1) for e in f["edges"]]
                   for f in fits},
    }
    out.regions.append(stats)
    position = np.array([best["centre"][0], best["centre"][1], h])
    # the top face: the region's pixels inside the fitted square (for drawing)
    c, s_ = math.cos(best["yaw"]), math.sin(best["yaw"])
    local = (pts - best["centre"]) @ np.array([[c, -s_], [s_, c]])
    inside = np.all(np.abs(local) <= size / 2 + pix, axis=1)
    top = np.zeros(comp.shape, bool)
    top[ys[inside], xs[inside]] = True
    contour = mask_contour(top if inside.sum() >= 12 else comp, ry0 + g.roi[0], rx0 + g.roi[2])
    # a top face is evenly lit: darker pixels well inside it are side faces of something on top of it
    core = np.all(np.abs(local) <= size / 2 - 2.5 * pix, axis=1)
    v = hsv[ys, xs, 2].astype(np.float32)
    v_top = float(np.median(v[inside])) if inside.any() else float(np.median(v))
    shaded = float(np.mean(v[core] < 0.85 * v_top)) if core.sum() >= 12 else 0.0
    stats["shaded"] = shaded
    # a misfit touching something dark and grey (the arm; a tag's black is harmless to a good fit):
    # partly hidden, cannot be measured
    ring = cv2.dilate(comp.astype(np.uint8), np.ones((5, 5), np.uint8)).astype(bool) & ~comp
    dark = ring & (hsv[..., 2] < 60) & (hsv[..., 1] < 90)
    misfit = best["err"] > size_tol or best["fill"] < min_fill
    if misfit and not outlined and np.count_nonzero(dark) > max(6, 0.05 * np.count_nonzero(ring)):
        stats["rejected"] = "occluded"
        return None

    problems = []
    if colour not in BLOCK_COLOURS:
        problems.append("colour")
    if aspect > 1.35:
        problems.append(f"shape {1000 * max(edges):.0f}x{1000 * min(edges):.0f} mm")
    if best["fill"] < 0.75:
        problems.append(f"fill {best['fill']:.2f}")
    elif best["rect_fill"] < 0.85 and not outlined:
        problems.append(f"round (fills {best['rect_fill']:.2f} of its rectangle)")
    if max(edges) < 0.6 * SIZES["small"] or min(edges) > 1.6 * SIZES["large"]:
        problems.append(f"size {1000 * max(edges):.0f}x{1000 * min(edges):.0f} mm")
    if problems:
        stats["rejected"] = ", ".join(problems)
        return Distractor(position, colour, ", ".join(problems), contour, extent)
    uncertain = best["err"] > size_tol or best["fill"] < min_fill or shaded > 0.04 or (outlined and read[3])
    if uncertain:
        stats["uncertain"] = (f"edges {1000 * edges[0]:.0f}x{1000 * edges[1]:.0f} mm at z = {1000 * h:.0f} mm, "
                              f"fill {best['fill']:.2f}, shaded {shaded:.2f}")
    conf = float(np.clip(0.9 - best["err"] / size_tol * 0.3 - max(0.0, 0.97 - best["fill"]) * 2, 0.05, 0.9))
    if uncertain:
        conf = min(conf, 0.3)
    stats["yaw_deg"] = math.degrees(best["yaw"])
    median_hsv = tuple(stats["hsv_median"])
    return SeenBlock(colour, name, position, best["yaw"], best["level"], conf, contour, float(np.mean(edges)),
                     median_hsv, uncertain)


def _fit_flat(pts: np.ndarray, foot: np.ndarray, yaw: float, size: float, h: float, tz: float, pix: float,
              bottom: float = 0.0) -> dict:
    """Top face of an assumed size at height ``h`` from a region's plane points (see
    :func:`detect_colour_only`), its sides seen down to z = ``bottom``: centre, measured edges, fit error
    and fill."""
    import cv2

    k = (tz - h) / (tz - bottom)
    c, s = math.cos(yaw), math.sin(yaw)
    rot = np.array([[c, -s], [s, c]])  # columns: the face's axes in world xy
    local = (pts - foot) @ rot  # coordinates along the face's axes, origin at the camera's foot point
    lo = local.min(axis=0) - pix / 2
    hi = local.max(axis=0) + pix / 2
    extent = hi - lo
    mid = 0.5 * (lo + hi)
    centre_local, edges = np.zeros(2), np.zeros(2)
    for a in range(2):
        far = hi[a] if mid[a] >= 0 else -lo[a]  # the far edge's distance from the foot point
        e = (extent[a] - (1 - k) * far) / k
        if e > far:  # the face straddles the foot point: the whole extent is top face
            e = extent[a]
        edges[a] = e
        centre_local[a] = far - size / 2 if mid[a] >= 0 else -(far - size / 2)
    # the region's expected outline: hull of the top face and the bottom face's image
    corners = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) * size / 2 + centre_local
    hull = cv2.convexHull(np.vstack([corners, k * corners]).astype(np.float32) * 1000.0)
    area = float(cv2.contourArea(hull)) / 1e6
    fill = len(pts) * pix * pix / max(area, 1e-12)
    fill = min(fill, 1.0 / max(fill, 1e-9))  # too many pixels is as bad as too few
    err = float(np.max(np.abs(edges - size)))
    return dict(centre=foot + rot @ centre_local, edges=edges, err=err, fill=fill, yaw=yaw, extent=extent)


def _fit_at(comp, ys, xs, dirs, g: Geometry, name: str, size: float, h: float, level: int, turn: float = 0.0) -> dict:
    """One hypothesis: the component's top face of edge ``size`` at height ``h``, ``level`` cubes under it, its yaw
    the region's own turned by ``turn``."""
    import cv2

    tz = float(g.t[2])
    pts = g.t[:2] + ((h - tz) / dirs[:, 2])[:, None] * dirs[:, :2]  # world xy on the plane z = h
    pix = g.pixel_size * (tz - h) / tz  # metres per pixel at this height
    (_, _), (rw, rh), ang = cv2.minAreaRect((pts * 1000.0).astype(np.float32))
    yaw = refine_yaw(pts, pts.mean(axis=0), math.radians(ang), comp, ys, xs) + turn
    # sides to its own bottom (cubes of other colours below) or to the board (one colour all the way down)
    fit = min((_fit_flat(pts, g.t[:2], yaw, size, h, tz, pix, bottom) for bottom in {h - size, 0.0}),
              key=lambda f: f["err"])
    # a cube's outline (top face + sides) nearly fills its bounding rectangle; a disc fills ~80 %
    rect_fill = len(pts) * pix * pix / max((rw / 1000.0 + pix) * (rh / 1000.0 + pix), 1e-12)
    fit.update(name=name, size=size, h=h, level=level, pts=pts, pix=pix, rect_fill=rect_fill)
    return fit


#: m: the grid the stack outlines of :func:`_silhouette_level` are drawn on, in the board's plane
_OUTLINE_CELL = 0.0005


def _stack_hypotheses(size: float) -> list[tuple[float, ...]]:
    """The edges of the cubes under a top cube of edge ``size``: none, or up to :data:`STACK_LEVELS` of any
    size, bottom first (a stack of one size, or a small cube on large ones and the like)."""
    out: list[tuple[float, ...]] = [()]
    for _ in range(STACK_LEVELS):
        out += [below + (s,) for below in out if len(below) == len(out[-1]) for s in SIZES.values()]
    return [below + (size,) for below in dict.fromkeys(out)]


def _silhouette_level(fits0: list[dict], region: np.ndarray, g: Geometry, origin):
    """(size class, top height, cubes under it) of the stack whose whole outline matches the coloured region,
    from each size's fit of the top face on the board (its centre and yaw); None where no outline stands out.

    On the board's plane a cube's outline is the hull of its bottom face's image and its top face's, each
    grown from the camera's foot point by t_z / (t_z - z); a stack's is the union of its cubes' (each under
    the top face's centre). The top face's image is the same whatever the height (it is what the camera
    sees); the higher the top, the further the cubes under it reach towards the foot point (and the smaller
    a top face that image is). The region's pixels inside the widest outline are compared with each stack's,
    of either top size: those outside it, and its own area they leave empty, are its misfit. Where none fits
    within :data:`SILHOUETTE_MISFIT` at the region's own yaw, the top face is tried turned by each of
    :data:`SILHOUETTE_TURNS` (its far edges fitted again) and the turn that fits best is kept. Those that misfit
    less than :data:`SILHOUETTE_MARGIN` of the area where their outlines differ more than the best are not told
    apart from it: all of one size and one size each, the lowest is taken (flagged as such); else None.
    Returns (size class, top height, cubes under it, whether another height fitted alike, the turn)."""
    def share(tried) -> float:  # the best-fitting stack's misfit, a share of its area
        k = int(np.argmin(tried[2]))
        return float(tried[2][k] / tried[3][k])

    tz = float(g.t[2])
    turn, fitted = 0.0, _outline_misfits(fits0, region, g, origin)
    if share(fitted) > SILHOUETTE_MISFIT:
        for t in SILHOUETTE_TURNS:
            turned = [dict(f, **_fit_flat(f["pts"], g.t[:2], f["yaw"] + t, f["size"], f["h"], tz, f["pix"]))
                      for f in fits0]
            tried = _outline_misfits(turned, region, g, origin)
            if share(tried) < share(fitted):
                turn, fitted = t, tried
    stacks, masks, misfit, areas, cell_area = fitted
    best = int(np.argmin(misfit))
    if misfit[best] > SILHOUETTE_MISFIT * areas[best]:
        return None  # nothing like a stack's outline (a neighbour touching it, a hidden part)
    # the stacks not told apart from the best: its band against each is too thin or not clearly emptier
    close = [k for k in range(len(stacks)) if k == best or (lambda band: band < SILHOUETTE_RESOLUTION
             * stacks[best][1][-1] or misfit[k] - misfit[best] < SILHOUETTE_MARGIN * band)(
             np.count_nonzero(masks[best] ^ masks[k]) * cell_area)]
    if len({stacks[k][0] for k in close}) > 1 or any(e != stacks[k][1][-1] for k in close for e in stacks[k][1]):
        # another top size, or a stack of mixed sizes: the top face's ring on a larger cube, partly hidden and
        # shaded, fits the outlines of more than one height as well (measured: a small cube on a large one read
        # a level high)
        return None
    # of one size's stacks that fit alike, the lowest: a stack never reads higher than it stands
    low = min(close, key=lambda k: len(stacks[k][1]))
    name, edges = stacks[low]
    return name, float(sum(edges)), len(edges) - 1, len(close) > 1, turn


def _outline_misfits(fits0: list[dict], region: np.ndarray, g: Geometry, origin):
    """Every stack of :func:`_stack_hypotheses` under each of ``fits0``'s top faces (see
    :func:`_silhouette_level`): ((size class, edges bottom first) each, their outline masks, misfits, areas, m^2
    per mask cell)."""
    import cv2

    ry0, rx0 = origin
    ys, xs = np.nonzero(region)
    dirs = g.dir[ry0 + ys, rx0 + xs].astype(np.float64)
    tz = float(g.t[2])
    foot = g.t[:2]
    pts0 = foot - (tz / dirs[:, 2])[:, None] * dirs[:, :2]  # each pixel's ray on the board plane z = 0
    stacks, outlines = [], []
    for fit0 in fits0:
        size = fit0["size"]
        # the top face's image on the board plane, whatever height it is at
        c, s_ = math.cos(fit0["yaw"]), math.sin(fit0["yaw"])
        unit = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) / 2 @ np.array([[c, s_], [-s_, c]])
        top_image = foot + (fit0["centre"] + size * unit - foot) * tz / (tz - fit0["h"])
        for edges in _stack_hypotheses(size):
            h = float(sum(edges))
            centre = foot + (top_image.mean(axis=0) - foot) * (tz - h) / tz  # the top face's centre, z = h
            cubes, z = [], 0.0
            for e in edges:
                lo, hi = (foot + (centre + e * unit - foot) * tz / (tz - zz) for zz in (z, z + e))
                cubes.append(np.vstack([lo, hi]))
                z += e
            stacks.append((fit0["name"], edges))
            outlines.append(cubes)
    every = np.vstack([p for cubes in outlines for p in cubes])
    origin0 = every.min(axis=0) - 2 * _OUTLINE_CELL
    shape = tuple(int(v) for v in np.ceil((every.max(axis=0) + 2 * _OUTLINE_CELL - origin0) / _OUTLINE_CELL))[::-1]
    masks = []
    for cubes in outlines:
        m = np.zeros(shape, np.uint8)
        for p in cubes:
            cv2.fillConvexPoly(m, cv2.convexHull(np.round((p - origin0) / _OUTLINE_CELL).astype(np.int32)), 1)
        masks.append(m.astype(bool))
    cells = np.round((pts0 - origin0) / _OUTLINE_CELL).astype(int)
    ok = (cells[:, 0] >= 0) & (cells[:, 0] < shape[1]) & (cells[:, 1] >= 0) & (cells[:, 1] < shape[0])
    cells = cells[ok]
    inside = np.array([m[cells[:, 1], cells[:, 0]] for m in masks])  # (stacks, pixels)
    anywhere = inside.any(axis=0)
    pix_area, cell_area = g.pixel_size ** 2, _OUTLINE_CELL ** 2
    areas = np.array([np.count_nonzero(m) * cell_area for m in masks])
    seen = inside.sum(axis=1) * pix_area
    misfit = (anywhere & ~inside).sum(axis=1) * pix_area + np.maximum(0.0, areas - seen)
    return stacks, masks, misfit, areas, cell_area


def _in_convex(pts: np.ndarray, hull: np.ndarray) -> np.ndarray:
    """Which of the points lie inside the convex polygon ``hull`` (vertices in order, either turn)."""
    edges = np.roll(hull, -1, axis=0) - hull
    rel = pts[:, None, :] - hull[None, :, :]
    cross = edges[None, :, 0] * rel[..., 1] - edges[None, :, 1] * rel[..., 0]
    return np.all(cross >= 0, axis=1) | np.all(cross <= 0, axis=1)
