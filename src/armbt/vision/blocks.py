"""Block detection from one aligned RGB-D frame (seed: BlockDetector).

Pipeline (vectorised; only the board region of interest is processed):

1. **Board ROI.** The board rectangle is projected into the image with the extrinsics; everything
   outside it is ignored. Per-pixel viewing rays for that crop are cached per camera.
2. **Height mask** (at half resolution): the height above the board of every pixel from its depth and
   the **board plane fitted in that depth** (:mod:`armbt.vision.plane`: ``z = depth * a(u, v) + h``,
   which an intrinsics error does not move; the tag pose is the fallback when the depth shows no
   board); pixels higher than ``min_height`` and lower than ``max_height`` and saturated enough to be
   a block colour are candidates. That drops the board, the tags (flat) and the grey/black arm.
   Depth 0 (no return: sensor holes along depth edges) is *unknown*: such a pixel takes the height of
   its nearest measured neighbour and never counts as something higher next to a block.
3. **Regions.** Connected components of the mask; each is revisited at full resolution, split by
   colour class (``armbt/data/colours.yaml``), and cut to its **top face**: pixels within three times
   the face's own height noise of its height (2 mm to ``top_tol``), the heights median-filtered more
   the noisier the sensor measures on the board, the cut's one-pixel gaps and spurs closed and opened.
4. **Measure** the top face on the plane ``z = z_top``: yaw (minimum-area rectangle, then line fits to
   the four sides), the rectangle through the median outline pixel of each side (noise-proof, where a
   minimum-area rectangle follows every spur), its centre, the share of it the face fills, and how
   far its colour outline away from the camera departs from a circle (a disc's does not).
5. **Classify**: a cube has a square top of 25 mm or 38 mm whose height is a sum of block sizes;
   anything else coloured and raised (a wrong size or height, a poor fill, round) is a distractor. Stack
   level (as in ``armbt scene --json``): the number of blocks below the top face (0 = on the board).
6. **Account** for every coloured, raised region: what is neither a block, nor a distractor, nor the
   side of a stack under a detected block is :attr:`Detection.unexplained` (with the reason it was
   not measured), so "no blocks" never silently hides a board that has something on it.

World frame: docs/domain.md's board frame. Yaw is folded into (-pi/4, pi/4] (a cube's top looks the same
every quarter turn).

The parts live beside this module: :mod:`.colours` (the colour table), :mod:`.roi` (the board in the frame,
colour regions), :mod:`.heights` (step 2), :mod:`.faces` (steps 4 and 5), :mod:`.colour_only` (no depth),
:mod:`.detection` (what is found); this module is the pipeline (steps 3 and 6, and the classification).
"""

from __future__ import annotations

import math

import numpy as np

from ..core import Intrinsics
from ..errors import ArmbtError
from ..world import COLOURS, SIZES, board
from .calibration import Extrinsics
from .colour_only import COLOUR_ONLY_TOP, detect_colour_only
from .colours import BLOCK_COLOURS, ColourTable, default_colours
from .detection import Detection, Distractor, SeenBlock, Unexplained
from .faces import (
    coverage,
    far_outline_residual,
    level_from_height,
    looks_round,
    mask_contour,
    rectangle,
    refine_yaw,
    whole_face,
)
from .heights import Heights, fill_unknown, smooth
from .roi import Geometry, class_components, geometry, regions, saturated_mask2, small_face_px

#: m: how much higher than a face its surroundings must be for the face to count as occluded (see _measure)
OCCLUDER_RISE = 0.02


# ----------------------------------------------------------------------------------- detection


def _check_inputs(rgb, depth, intr: Intrinsics):
    rgb = np.asarray(rgb)
    if rgb.ndim != 3 or rgb.shape[2] < 3 or rgb.dtype != np.uint8:
        raise ArmbtError(f"rgb must be an (H, W, 3) uint8 image, got {rgb.shape} {rgb.dtype}")
    if (rgb.shape[1], rgb.shape[0]) != (intr.width, intr.height):
        raise ArmbtError(
            f"image is {rgb.shape[1]}x{rgb.shape[0]} but the camera info says {intr.width}x{intr.height}"
        )
    if depth is None:
        return rgb[..., :3], None
    depth = np.asarray(depth)
    if depth.shape != rgb.shape[:2]:
        raise ArmbtError(
            f"depth image is {depth.shape[1]}x{depth.shape[0]} but the colour image is {rgb.shape[1]}x{rgb.shape[0]}"
        )
    if depth.dtype != np.float32:
        depth = depth.astype(np.float32)
    return rgb[..., :3], depth


def detect(
    rgb: np.ndarray,
    depth: np.ndarray | None,
    intrinsics: Intrinsics,
    extrinsics: Extrinsics,
    colours: ColourTable | None = None,
    min_height: float = 0.012,
    max_height: float = 0.30,  # a 6-high large stack's top is at 228 mm, the bonus tower's higher
    top_tol: float = 0.010,
    size_tol: float = 0.0055,
    min_fill: float = 0.85,
) -> Detection:
    """Blocks, distractors, unexplained foreground and per-region statistics. See :func:`detect_blocks`.
    The intrinsics calibration refined (``extrinsics.intrinsics``) replace ``intrinsics``. With
    ``depth=None`` the colour-only estimate of :func:`detect_colour_only` (``min_height``/``max_height``/
    ``top_tol`` are unused there)."""

    intrinsics = extrinsics.camera_intrinsics(intrinsics)  # refined by calibration, if it did
    rgb, depth = _check_inputs(rgb, depth, intrinsics)
    table = colours or default_colours()
    if depth is None:
        # the volume up to the highest top the estimate reads: a stack's top near the board's far edge projects
        # past it, and a top cut by the board's outline is no square
        g = geometry(intrinsics, extrinsics, top=COLOUR_ONLY_TOP)
        return detect_colour_only(rgb, g, table, size_tol=size_tol, min_fill=min_fill)
    g = geometry(intrinsics, extrinsics, top=max_height)  # with depth: heights are measured, see the whole volume
    y0, y1, x0, x1 = g.roi
    out = Detection()
    sat2 = saturated_mask2(rgb, g, table)
    heights = Heights.measure(depth, intrinsics, g, sat2, out.notes)

    # --- stage 1: half-resolution candidate mask over the ROI
    d2 = depth[y0:y1:2, x0:x1:2]
    z2 = smooth(heights.z(d2, y0, y1, x0, x1, 2), heights.median_passes - 1)
    mask2 = (z2 > min_height) & (z2 < max_height) & (d2 > 0) & sat2

    min_px = 0.15 * small_face_px(g)
    rejected = []  # (colour, component mask, z, origin, reason): measured but neither block nor distractor
    # each half-resolution median pass rounds a region's corners by up to 4 full-resolution pixels
    grow = 1 + 4 * (heights.median_passes - 1)
    for (ry0, ry1, rx0, rx1), hsv, cls, reg in regions(rgb, g, table, mask2, min_px, grow):
        # --- stage 2: the region at full resolution, cut to the height band
        sl = (slice(y0 + ry0, y0 + ry1), slice(x0 + rx0, x0 + rx1))
        d = depth[sl]
        known = d > 0
        z_raw = heights.z(d, y0 + ry0, y0 + ry1, x0 + rx0, x0 + rx1, 1)
        z = smooth(fill_unknown(z_raw, known), heights.median_passes)
        # a pixel without a depth return is unknown, not as low as the board its neighbours' filling may give it:
        # it keeps its colour's say (depth holes lie along a block's edges and took its corners with them)
        reg &= ((z > min_height) & (z < max_height)) | ~known
        measured = False
        for colour, whole in class_components(reg, cls, table, min_px):
            for comp, z_comp in _one_top_each(whole, z_raw, known, heights.median_passes, top_tol, min_px):
                measured = True
                reason = _measure(
                    out, comp, z_comp, z, z_raw, known, hsv, g, heights, (ry0, rx0), colour,
                    top_tol=top_tol, size_tol=size_tol, min_fill=min_fill,
                )
                if reason:
                    rejected.append((colour, comp, z, (ry0, rx0), reason))
        if not measured and reg.sum() >= min_px:
            rejected.append((None, reg, z, (ry0, rx0), "colour unknown"))
    # what is left of a lower block in a stack (its visible sides) is not a distractor, nor unexplained
    out.distractors = [dis for dis in out.distractors
                       if not _under_a_block(dis.position, out.blocks) and not _a_blocks_side(dis, out.blocks)]
    out.distractors = [dis for dis in out.distractors if not _on_the_arms_base(dis.position)]
    for colour, comp, z, origin, reason in rejected:
        item = _unexplained(comp, z, g, heights, origin, colour, reason)
        if not (_under_a_block(item.position, out.blocks) or _near_a_distractor(item.position, out.distractors)
                or _on_the_arms_base(item.position)):
            out.unexplained.append(item)
    return out


def _on_the_arms_base(position: np.ndarray) -> bool:
    """Centred over the arm's base (no block stands there): the arm itself. Dark, it can pass for a block
    colour under a colour gain error (it can read as a 57 x 52 mm blue region 104 mm high, "occluded", and
    fail every goal check)."""
    x0, x1, y0, y1 = board().base_box
    return bool(x0 <= position[0] <= x1 and y0 <= position[1] <= y1)


def _under_a_block(position: np.ndarray, blocks: list[SeenBlock]) -> bool:
    """A block's top is above ``position`` and close enough for it to be a lower block's sides."""
    return any(
        b.position[2] > position[2] + 0.01
        and np.hypot(*(b.position[:2] - position[:2])) < SIZES[b.size] * 0.75 + 0.005
        for b in blocks
    )


#: m: a same-colour strip narrower than this beside a block is that block's side face, not an object (no
#: distractor of the events is thinner than 20 mm)
SIDE_STRIP = 0.008


def _a_blocks_side(dis: Distractor, blocks: list[SeenBlock]) -> bool:
    """``dis`` is a thin strip of a block's colour along it: the block's own side face, cut from its top by
    a shaded edge (harsh realism, two blocks 11 mm apart: up to three such strips per frame), not an object."""
    return bool(dis.extent) and dis.extent[1] < SIDE_STRIP and any(
        b.colour == dis.colour and np.hypot(*(b.position[:2] - dis.position[:2])) < SIZES[b.size] * 0.75 + 0.01
        for b in blocks
    )


def _near_a_distractor(position: np.ndarray, distractors: list[Distractor]) -> bool:
    return any(np.hypot(*(d.position[:2] - position[:2])) < 0.03 for d in distractors)


def _unexplained(comp, z, g: Geometry, heights: Heights, origin, colour, reason) -> Unexplained:
    ys, xs = np.nonzero(comp)
    ry0, rx0 = origin
    height = float(np.median(z[comp]))
    pts = heights.xy(ry0 + ys, rx0 + xs, height)
    pix = g.pixel_size * (g.t[2] - height * heights.to_tag) / g.t[2]
    centre = pts.mean(axis=0)
    return Unexplained(np.array([centre[0], centre[1], height]), colour, reason, len(ys) * pix * pix,
                       mask_contour(comp, ry0 + g.roi[0], rx0 + g.roi[2]))


def _one_top_each(comp, z_raw, known, passes: int, top_tol: float, min_px: float):
    """Split one colour component into one piece per top face: yields ``(piece, its heights)``.

    Two blocks of one colour side by side, a few millimetres apart, are one colour component -- their facing
    sides join them in the image -- and measured as one they read as an 87 x 36 mm distractor (two large
    yellow blocks at the tree's 11 mm gap under ``typical``). Their tops are apart: the pixels of
    the component within ``top_tol`` of its top height form one connected piece per face. Each piece of at
    least ``min_px`` claims the component's pixels nearest to it (its own sides); a single face yields the
    component unchanged. The heights are each piece's own, smoothed without the board's: corners stay square."""
    import cv2

    z = smooth(fill_unknown(z_raw, known & comp), passes)
    z_top = float(np.percentile(z[comp], 90))
    top = (comp & (np.abs(z - z_top) < top_tol)).astype(np.uint8)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(top, connectivity=8)
    faces = [k for k in range(1, n) if stats[k, 4] >= min_px]
    if len(faces) < 2:
        yield comp, z
        return
    # nearest face for every pixel: the distance to each face, the smallest wins
    dist = np.stack([cv2.distanceTransform((labels != k).astype(np.uint8), cv2.DIST_L2, 3) for k in faces])
    nearest = np.argmin(dist, axis=0)
    for i in range(len(faces)):
        piece = comp & (nearest == i)
        yield piece, smooth(fill_unknown(z_raw, known & piece), passes)

def _measure(out: Detection, comp, z, z_around, z_raw, known, hsv, g: Geometry, heights: Heights, origin, colour,
             top_tol, size_tol, min_fill) -> str:
    """Measure one colour component's top face into ``out`` (a block or a distractor); returns "" then,
    else the reason it could not be measured. ``z``: the component's heights (smoothed from its own
    pixels), ``z_around``: the region's, ``z_raw``: as measured, ``known``: where the depth was measured."""
    import cv2

    zc = z[comp]
    z_top = float(np.percentile(zc, 90))
    top = comp & (np.abs(z - z_top) < top_tol)
    if top.sum() < 12:
        return "no top face"
    zt = z[top]
    z_top = float(np.median(zt))
    # tighten the cut to the face's own depth noise (keeps the upper band of side faces out)
    sigma = 1.4826 * float(np.median(np.abs(zt - z_top)))
    tol = float(np.clip(3.0 * sigma, 0.002, top_tol))
    top = whole_face(comp & (np.abs(z - z_top) < tol), comp)
    if top.sum() < 12:
        return "no top face"
    # depth holes sit on depth edges, the face's outline among them: a pixel there without a return, within 2 px
    # of the face, is the face's (its filled height came from a side below; harsh realism cut one side of a small
    # face 2 mm short and its fill to 0.83)
    top |= cv2.dilate(top.astype(np.uint8), np.ones((5, 5), np.uint8)).astype(bool) & comp & ~known
    # the face's height from every measured pixel of its interior, unsmoothed: the band's edge pixels
    # lean towards the side faces below, smoothing reaches them from a small face's middle, and a median
    # of only the pixels the band let in would be truncated by it
    outline, _ = cv2.findContours(top.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    solid = cv2.drawContours(np.zeros(top.shape, np.uint8), outline, -1, 1, thickness=-1)
    core = cv2.erode(solid, np.ones((5, 5), np.uint8)).astype(bool) & comp & known
    if core.sum() >= 12:
        z_top = float(np.median(z_raw[core]))
    ys, xs = np.nonzero(top)
    ry0, rx0 = origin
    pts = heights.xy(ry0 + ys, rx0 + xs, z_top)  # world xy on the plane z = z_top
    centre = pts.mean(axis=0)
    rang = cv2.minAreaRect((pts * 1000.0).astype(np.float32))[2]
    pix = g.pixel_size * (g.t[2] - z_top * heights.to_tag) / g.t[2] * 1000.0  # mm per pixel at this height
    yaw = refine_yaw(pts, centre, math.radians(rang), top, ys, xs)
    centre, (rw, rh) = rectangle(pts, centre, yaw, top, ys, xs, pix / 1000.0)
    cys, cxs = np.nonzero(comp)
    coloured = heights.xy(ry0 + cys, rx0 + cxs, z_top)
    # the share of the rectangle the colour covers, not the depth band: harsh depth noise can bite 2 x 8 mm out
    # of a small cube's band (fill 0.85: a distractor), and the colour there is the face's all the
    # same (side faces lie outside the top's rectangle, towards the camera's foot point)
    fill = coverage(coloured, centre, yaw, (rw, rh), pix / 1000.0)
    outline_residual = far_outline_residual(coloured, centre, g.t[:2], max(rw, rh) / 2)
    rw, rh = rw * 1000.0, rh * 1000.0
    edge = 0.5 * (rw + rh) / 1000.0
    stats = {
        "colour": colour,
        "hsv_median": [int(v) for v in np.median(hsv[top], axis=0)],
        "hsv_p10": [int(v) for v in np.percentile(hsv[top], 10, axis=0)],
        "hsv_p90": [int(v) for v in np.percentile(hsv[top], 90, axis=0)],
        "pixels": int(len(pts)),
        "z_top": z_top,
        "edge_mm": (rw, rh),
        "fill": fill,
        "outline_residual": outline_residual,
    }
    out.regions.append(stats)
    contour = mask_contour(top, ry0 + g.roi[0], rx0 + g.roi[2])
    position = np.array([centre[0], centre[1], z_top])
    # occluded by something higher right next to it: a lower block partly under another (measured
    # depth only: a pixel without a return is unknown, not higher). Higher means by more than
    # OCCLUDER_RISE: what rests on a block is a block's height (25 mm) above its top, while the top edge of a
    # large block 11 mm from a small one, 13 mm higher, touches the small one's ring once depth noise has
    # been smoothed (typical realism, the board's far side): a lower bound would call a placed block occluded
    ring = cv2.dilate(comp.astype(np.uint8), np.ones((5, 5), np.uint8)).astype(bool) & ~comp & known
    if np.count_nonzero(ring & (z_around > z_top + OCCLUDER_RISE)) > max(6, 0.05 * np.count_nonzero(ring)):
        stats["rejected"] = "occluded"
        return "occluded"

    size_name = min(SIZES, key=lambda k: abs(SIZES[k] - edge))
    size = SIZES[size_name]
    problems = []
    if colour not in BLOCK_COLOURS:
        problems.append("colour")
    cube_sized = abs(max(rw, rh) / 1000.0 - size) <= size_tol and abs(min(rw, rh) / 1000.0 - size) <= size_tol
    if not cube_sized:
        problems.append(f"size {max(rw, rh):.0f}x{min(rw, rh):.0f} mm")
    if fill < min_fill:
        problems.append(f"fill {fill:.2f}")
    elif looks_round(outline_residual):
        problems.append(f"round (outline {outline_residual:.3f} off a circle)")
    level, herr = level_from_height(z_top - size, size)
    if herr > 0.008:
        problems.append(f"height {z_top * 1000:.0f} mm")
    if problems:
        stats["rejected"] = ", ".join(problems)
        out.distractors.append(Distractor(position, colour, ", ".join(problems), contour,
                                          (max(rw, rh) / 1000, min(rw, rh) / 1000), cube_sized and colour in COLOURS))
        return ""
    conf = float(
        np.clip(1.0 - abs(edge - size) / size_tol * 0.3 - max(0.0, 0.97 - fill) * 2 - herr / 0.008 * 0.3, 0.05, 1.0)
    )
    stats["yaw_deg"] = math.degrees(yaw)
    out.blocks.append(
        SeenBlock(colour, size_name, position, yaw, int(level), conf, contour, edge, tuple(stats["hsv_median"]))
    )
    return ""


def detect_blocks(
    rgb: np.ndarray,
    depth: np.ndarray,
    intrinsics: Intrinsics,
    extrinsics: Extrinsics,
    colours: ColourTable | None = None,
    **options,
) -> list[SeenBlock]:
    """The cubes on the board, top faces only (a stack is its top block with ``level`` = the blocks
    below it, the scene JSON's convention). ``depth`` is float metres along the optical axis, aligned to
    ``rgb``; ``colours`` a :class:`ColourTable` (default: the packaged YAML). ``options`` go to :func:`detect`
    (``min_height``, ``max_height``, ``top_tol``, ``size_tol``, ``min_fill``). Distractors and
    per-region statistics: call :func:`detect`.
    """
    return detect(rgb, depth, intrinsics, extrinsics, colours, **options).blocks
