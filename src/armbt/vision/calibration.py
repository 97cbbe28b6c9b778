"""Camera extrinsics from the board's AprilTags (seed: camera calibration).

``calibrate(rgb, intrinsics)`` finds the board tags (tagStandard41h12 and tag36h11 by default) with
``pupil_apriltags``, corrects the detector's corner convention, and solves the camera pose by PnP
against the tags' known 3-D corners (IPPE for the planar start, Levenberg-Marquardt to finish). It
returns :class:`Extrinsics` -- the world <- camera transform plus the RMS reprojection error and the
tags used -- or raises :class:`CalibrationError` with the reason: fewer than 3 board tags visible (it
names the tags it saw), tags that do not fit one camera (reprojection error), or a board the depth
image puts elsewhere than the tags do.

**Depth check.** Given the aligned depth image, the board plane is fitted in depth
(:mod:`armbt.vision.plane`) and compared with the tag pose at every tag corner. A focal length 1 %
off moves the PnP camera 10 mm along its axis while fitting the tags just as well; the depth plane
does not move. When the two disagree by more than :data:`DEPTH_AGREEMENT` (or the tags fit the
reported intrinsics worse than :data:`FIT_REPROJECTION_PX`: fx and fy in the wrong ratio) the focal lengths are
refined -- fx, fy and the pose together, fitting the tag corners' pixels and their depths -- and the
refined :class:`~armbt.drivers.base.Intrinsics` are returned in ``Extrinsics.intrinsics`` (detection
uses them). The principal point is left as reported: seen square-on, a board cannot tell a shifted
principal point from a camera moved sideways (neither changes a depth), and what is left of it is
small -- a point ``h`` above the board lands ``h * shift / f`` off (0.2 mm for a 38 mm block and 4 px).
A real RealSense reports its own factory intrinsics (``drivers/cameras/realsense.py``), which usually agree;
a camera-info file with nominal values is what this catches.

Frames: world is the board frame of docs/domain.md (+x right, +y forward, +z up, metres); camera is
OpenCV's (x right, y down, z along the optical axis).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import world as _world
from ..core import Intrinsics
from ..errors import ArmbtError
from ..world import TAG_SIZE
from ..yamlio import PHYSICAL, load_yaml
from .tags import FAMILIES

#: pupil_apriltags reports corners ~0.4-0.5 px right/down of OpenCV's pixel-centre convention
#: (measured on synthetic and rendered tags); subtracting this removes a ~1 mm camera-centre bias.
CORNER_OFFSET_PX = 0.5
MIN_TAGS = 3
#: tag pose and depth plane agree when no tag corner's depth differs by more than this (m) ...
DEPTH_AGREEMENT = 0.003
#: ... and the tags fit the reported intrinsics when their RMS reprojection error is below this (px);
#: else the focal lengths are refined (fx and fy apart: an aspect error shows in the tags alone)
FIT_REPROJECTION_PX = 0.5
#: after refining the intrinsics they must agree to this (m), else the calibration fails
DEPTH_TOLERANCE = 0.005
#: RMS reprojection error of the tag corners (px) beyond which the tags do not fit one camera
MAX_REPROJECTION_PX = 2.0
#: the largest relative focal-length change a refinement may make
MAX_FOCAL_CHANGE = 0.08


class CalibrationError(ArmbtError):
    """Too few board tags, or a pose that does not fit them."""


@dataclass(frozen=True)
class Extrinsics:
    """The camera pose: ``rotation`` (3x3) and ``translation`` (3,) map camera points to world,
    ``p_world = rotation @ p_camera + translation`` (so ``translation`` is the camera centre).
    """

    rotation: np.ndarray
    translation: np.ndarray
    reprojection_error: float = float("nan")  # RMS over all used corners, pixels
    tags: tuple[int, ...] = ()
    family: str = ""
    per_tag_error: dict = field(default_factory=dict)  # tag id -> RMS px
    #: the intrinsics the pose was solved with when calibration refined them (None: the camera's own)
    intrinsics: Intrinsics | None = None
    #: largest |tag-pose depth - depth-plane depth| over the tag corners, metres (NaN: no depth given)
    depth_mismatch: float = float("nan")
    #: what calibration did beyond PnP, one line (e.g. "refined fx x1.0101, fy x1.0099: ...")
    note: str = ""

    @property
    def matrix(self) -> np.ndarray:
        """4x4 world <- camera."""
        m = np.eye(4)
        m[:3, :3] = self.rotation
        m[:3, 3] = self.translation
        return m

    @classmethod
    def from_matrix(cls, m: np.ndarray, **kw) -> "Extrinsics":
        m = np.asarray(m, dtype=float)
        return cls(m[:3, :3].copy(), m[:3, 3].copy(), **kw)

    def camera_intrinsics(self, reported: Intrinsics) -> Intrinsics:
        """The intrinsics to measure with: those calibration refined (same image size), else ``reported``."""
        k = self.intrinsics
        return k if k is not None and (k.width, k.height) == (reported.width, reported.height) else reported

    def world_to_camera(self, points: np.ndarray) -> np.ndarray:
        p = np.asarray(points, dtype=float)
        return (p - self.translation) @ self.rotation

    def camera_to_world(self, points: np.ndarray) -> np.ndarray:
        p = np.asarray(points, dtype=float)
        return p @ self.rotation.T + self.translation

    def project(self, points: np.ndarray, intrinsics: Intrinsics) -> np.ndarray:
        """World points (N, 3) -> pixel coordinates (N, 2) (OpenCV convention: pixel centres at integers)."""
        pc = self.world_to_camera(np.atleast_2d(points))
        uv = pc[:, :2] / pc[:, 2:3]
        return uv * [intrinsics.fx, intrinsics.fy] + [intrinsics.cx, intrinsics.cy]

    def to_dict(self) -> dict:
        d = {
            "frame": "world <- camera (p_world = rotation @ p_camera + translation), metres",
            "rotation": [[float(v) for v in row] for row in self.rotation],
            "translation": [float(v) for v in self.translation],
            "reprojection_error_px": None if np.isnan(self.reprojection_error) else float(self.reprojection_error),
            "tags": [int(t) for t in self.tags],
            "family": self.family,
        }
        if not np.isnan(self.depth_mismatch):
            d["depth_mismatch_m"] = float(self.depth_mismatch)
        if self.intrinsics is not None:
            k = self.intrinsics
            d["intrinsics"] = {"width": int(k.width), "height": int(k.height), "fx": float(k.fx), "fy": float(k.fy),
                               "cx": float(k.cx), "cy": float(k.cy)}
        if self.note:
            d["note"] = self.note
        return d

    @classmethod
    def from_dict(cls, data: dict) -> "Extrinsics":
        try:
            rotation = np.array(data["rotation"], dtype=float).reshape(3, 3)
            translation = np.array(data["translation"], dtype=float).reshape(3)
        except (KeyError, TypeError, ValueError) as error:
            raise ArmbtError(f"extrinsics: needs 'rotation' (3x3) and 'translation' (3): {error}") from None
        err = data.get("reprojection_error_px")
        intrinsics = None
        if data.get("intrinsics") is not None:
            try:
                k = data["intrinsics"]
                intrinsics = Intrinsics(int(k["width"]), int(k["height"]), float(k["fx"]), float(k["fy"]),
                                        float(k["cx"]), float(k["cy"]))
            except (KeyError, TypeError, ValueError) as error:
                raise ArmbtError(f"extrinsics: 'intrinsics' needs width, height, fx, fy, cx, cy: {error}") from None
        mismatch = data.get("depth_mismatch_m")
        try:
            return cls(
                rotation,
                translation,
                float("nan") if err is None else float(err),
                tuple(int(t) for t in data.get("tags", ())),
                str(data.get("family", "")),
                intrinsics=intrinsics,
                depth_mismatch=float("nan") if mismatch is None else float(mismatch),
                note=str(data.get("note", "")),
            )
        except (TypeError, ValueError, OverflowError) as error:
            raise ArmbtError(
                f"extrinsics: malformed reprojection_error_px, depth_mismatch_m or tags ({error})"
            ) from None

    def save(self, path: str | Path) -> None:
        import yaml

        Path(path).write_text(yaml.safe_dump(self.to_dict(), sort_keys=False))

    @classmethod
    def load(cls, path: str | Path) -> "Extrinsics":
        data = load_yaml(path, what="extrinsics", limits=PHYSICAL)
        if not isinstance(data, dict):
            raise ArmbtError(f"extrinsics {path}: expected a mapping")
        return cls.from_dict(data)


@dataclass(frozen=True)
class TagDetection:
    family: str
    tag_id: int
    corners: np.ndarray  # (4, 2) px, OpenCV convention, detector order (counter-clockwise on screen)
    decision_margin: float
    hamming: int


_DETECTORS: dict = {}


def _forget_detectors() -> None:
    """At interpreter exit, let the OS reclaim the detectors instead of their ``__del__``.

    pupil_apriltags' ``Detector.__del__`` calls ``apriltag_detector_destroy``, which segfaults when it
    runs during interpreter shutdown after pybullet has been used in the same process (seen in the
    test suite: every test passed, then the process died with SIGSEGV in ``__del__``). Clearing the
    pointer makes ``__del__`` a no-op; the memory goes back with the process.
    """
    for detector in _DETECTORS.values():
        detector.tag_detector_ptr = None
    _DETECTORS.clear()


def prepare() -> None:
    """Build the tag detectors now: the first one costs ~0.7 s (the library's import and each family's tables)."""
    for family in FAMILIES:
        _detector(family)


def _detector(family: str):
    if family not in _DETECTORS:
        import atexit

        import pupil_apriltags

        if not _DETECTORS:
            atexit.register(_forget_detectors)
        _DETECTORS[family] = pupil_apriltags.Detector(
            families=family, nthreads=2, quad_decimate=1.0, quad_sigma=0.0, refine_edges=True, decode_sharpening=0.25
        )
    return _DETECTORS[family]


def _grey(image: np.ndarray) -> np.ndarray:
    import cv2

    image = np.asarray(image)
    if image.ndim == 2:
        grey = image
    elif image.ndim == 3 and image.shape[2] in (3, 4):
        grey = cv2.cvtColor(np.ascontiguousarray(image[..., :3]), cv2.COLOR_RGB2GRAY)
    else:
        raise CalibrationError(f"expected an RGB or grey image, got shape {image.shape}")
    if grey.dtype != np.uint8:
        raise CalibrationError(f"expected a uint8 image, got {grey.dtype}")
    return np.ascontiguousarray(grey)


def detect_tags(
    rgb: np.ndarray, families: tuple[str, ...] = FAMILIES, max_hamming: int = 1, refine: bool = True
) -> list[TagDetection]:
    """All AprilTags of ``families`` in the image (any id), corners in OpenCV pixel convention,
    refined by :func:`refine_corners` unless ``refine`` is false."""
    grey = _grey(rgb)
    found = []
    for family in families:
        for det in _detector(family).detect(grey):
            if det.hamming > max_hamming:
                continue
            found.append(
                TagDetection(
                    family,
                    int(det.tag_id),
                    (
                        refine_corners(grey, det.corners - CORNER_OFFSET_PX)
                        if refine
                        else det.corners - CORNER_OFFSET_PX
                    ),
                    float(det.decision_margin),
                    int(det.hamming),
                )
            )
    return found


def refine_corners(grey: np.ndarray, corners: np.ndarray, reach: float = 2.0, step: float = 0.25) -> np.ndarray:
    """Sub-pixel tag corners: along each of the quad's 4 edges, find where the intensity profile
    across the edge crosses the mid-level between its dark and light sides (bilinear samples), fit a
    line to those points and intersect neighbouring lines. ``corners`` (4, 2) OpenCV px. Falls back
    to the input if an edge gives too few points."""
    import cv2

    c = np.asarray(corners, dtype=np.float64)
    centre = c.mean(axis=0)
    offsets = np.arange(-reach, reach + 1e-9, step)
    lines = []
    for k in range(4):
        a, b = c[k], c[(k + 1) % 4]
        length = float(np.linalg.norm(b - a))
        if length < 6:
            return c
        d = (b - a) / length
        n = np.array([-d[1], d[0]])
        if np.dot(centre - a, n) > 0:
            n = -n  # outward normal
        s = np.linspace(0.2, 0.8, max(int(length * 0.6), 4))
        pts = a + np.outer(s * length, d)  # (m, 2) along the edge
        samp = pts[:, None, :] + offsets[None, :, None] * n  # (m, q, 2)
        prof = cv2.remap(
            grey, samp[..., 0].astype(np.float32), samp[..., 1].astype(np.float32), cv2.INTER_LINEAR
        ).astype(np.float64)
        lo, hi = prof[:, 0], prof[:, -1]
        mid = 0.5 * (lo + hi)
        sign = np.sign(hi - lo)[:, None]
        above = (prof - mid[:, None]) * sign > 0
        # first index where the profile passes the mid-level
        j = np.argmax(above, axis=1)
        ok = (j > 0) & (np.abs(hi - lo) > 20)
        j = np.clip(j, 1, len(offsets) - 1)
        rows = np.arange(len(j))
        p0, p1 = prof[rows, j - 1], prof[rows, j]
        frac = np.where(np.abs(p1 - p0) > 1e-9, (mid - p0) / np.where(np.abs(p1 - p0) > 1e-9, p1 - p0, 1), 0.5)
        off = offsets[j - 1] + np.clip(frac, 0, 1) * step
        edge_pts = pts + off[:, None] * n
        edge_pts = edge_pts[ok]
        if len(edge_pts) < 4:
            return c
        mean = edge_pts.mean(axis=0)
        _, _, vt = np.linalg.svd(edge_pts - mean)
        lines.append((mean, vt[0]))
    out = np.empty_like(c)
    for k in range(4):
        (p, u), (q, v) = lines[k - 1], lines[k]  # corner k joins edge k-1 and edge k
        A = np.array([u, -v]).T
        if abs(np.linalg.det(A)) < 1e-6:
            return c
        ts = np.linalg.solve(A, q - p)
        out[k] = p + ts[0] * u
    if np.max(np.abs(out - c)) > 2.0:
        return c
    return out


def tag_corners_world(center: tuple[float, float], size: float = TAG_SIZE) -> np.ndarray:
    """The 4 corners (x, y, 0) of an upright tag in the detector's order: a tag drawn with its image
    rows running towards -y gives bottom-left, bottom-right, top-right, top-left (counter-clockwise
    seen from above)."""
    cx, cy = center
    h = size / 2.0
    return np.array([[cx - h, cy - h, 0.0], [cx + h, cy - h, 0.0], [cx + h, cy + h, 0.0], [cx - h, cy + h, 0.0]])


def _solve(obj: np.ndarray, img: np.ndarray, K: np.ndarray):
    import cv2

    obj = np.ascontiguousarray(obj, dtype=np.float64)
    img = np.ascontiguousarray(img, dtype=np.float64)
    ok, rvec, tvec = cv2.solvePnP(obj, img, K, None, flags=cv2.SOLVEPNP_IPPE)
    if not ok:
        return None
    rvec, tvec = cv2.solvePnPRefineLM(obj, img, K, None, rvec, tvec)
    proj, _ = cv2.projectPoints(obj, rvec, tvec, K, None)
    residual = proj.reshape(-1, 2) - img
    return rvec, tvec, residual


def calibrate(
    rgb: np.ndarray,
    intrinsics: Intrinsics,
    tags: dict[int, tuple[float, float]] | None = None,
    tag_size: float = TAG_SIZE,
    families: tuple[str, ...] = FAMILIES,
    min_tags: int = MIN_TAGS,
    refine: bool = True,
    depth: np.ndarray | None = None,
    max_reprojection_px: float = MAX_REPROJECTION_PX,
    refine_focal: bool = False,
) -> Extrinsics:
    """Solve the camera pose from the board tags in one image.

    ``tags`` maps tag id -> (x, y) centre in the world (default: the run's board's, :func:`armbt.world.board`).
    The family with the most board tags wins. Each tag's corner order (its rotation on the board) is
    found from the data, so textures may be laid in any of the four orientations. ``depth`` (float
    metres, aligned to ``rgb``; 0 = no return) turns on the depth check of the module docstring: the
    intrinsics are refined when tags and depth disagree, and the calibration fails if they still do.
    A reprojection error above ``max_reprojection_px`` (RMS) fails it too. ``refine_focal`` refines the
    focal lengths from the depth even when tags and depth agree within :data:`DEPTH_AGREEMENT`, keeping the
    result if it brings them closer: the arm calibration's marker, 50-200 mm above the board, moves by a
    fraction of a millimetre per 0.1 % of focal error, which leaves the tags and the board's depth within 3 mm.
    """
    import cv2

    layout = _world.board().tags if tags is None else tags
    found = detect_tags(rgb, families, refine=refine)
    by_family: dict[str, dict[int, TagDetection]] = {}
    for det in found:
        if det.tag_id in layout:
            best = by_family.setdefault(det.family, {}).get(det.tag_id)
            if best is None or det.decision_margin > best.decision_margin:
                by_family[det.family][det.tag_id] = det
    family, board = max(by_family.items(), key=lambda kv: len(kv[1]), default=("", {}))
    if len(board) < min_tags:
        seen = ", ".join(f"{d.family}:{d.tag_id}" for d in found) or "none"
        wanted = ", ".join(str(t) for t in sorted(layout))
        raise CalibrationError(
            f"found {len(board)} of the board tags {wanted} (need {min_tags}); tags seen: {seen}"
        )
    K = intrinsics.matrix
    ids = sorted(board)
    img_pts = np.concatenate([board[i].corners for i in ids])
    world = {i: tag_corners_world(layout[i], tag_size) for i in ids}

    # Hypotheses for the corner order (tag rotation on the board, and mirrored textures): keep the best.
    best = None
    for reverse in (False, True):
        for shift in range(4):
            order = np.roll(np.arange(4)[::-1] if reverse else np.arange(4), shift)
            obj = np.concatenate([world[i][order] for i in ids])
            sol = _solve(obj, img_pts, K)
            if sol is None:
                continue
            rms = float(np.sqrt(np.mean(np.sum(sol[2] ** 2, axis=1))))
            if best is None or rms < best[0]:
                best = (rms, order, sol)
    if best is None:
        raise CalibrationError("PnP failed on the detected tags")
    rms, order, (rvec, tvec, _) = best

    # Per tag, re-pick the rotation closest to the global solution (tags laid in mixed orientations).
    objs = []
    for i in ids:
        cands = [np.roll(order, s) for s in range(4)]
        proj = [cv2.projectPoints(world[i][c], rvec, tvec, K, None)[0].reshape(-1, 2) for c in cands]
        k = int(np.argmin([np.sum((p - board[i].corners) ** 2) for p in proj]))
        objs.append(world[i][cands[k]])
    obj = np.concatenate(objs)
    rvec, tvec, residual = _solve(obj, img_pts, K)
    err = np.sum(residual**2, axis=1)
    per_tag = {i: float(np.sqrt(np.mean(err[4 * k : 4 * k + 4]))) for k, i in enumerate(ids)}
    rms = float(np.sqrt(np.mean(err)))

    refined, mismatch, note = None, float("nan"), ""
    if depth is not None:
        check = _DepthCheck(depth, intrinsics, obj, img_pts, ids)
        mismatch = check.mismatch(rvec, tvec, K)
        if mismatch > DEPTH_AGREEMENT or rms > FIT_REPROJECTION_PX or refine_focal:
            new, rvec2, tvec2 = check.refine(rvec, tvec)
            K2 = new.matrix
            residual = cv2.projectPoints(obj, rvec2, tvec2, K2, None)[0].reshape(-1, 2) - img_pts
            err2 = np.sum(residual**2, axis=1)
            rms2, mismatch2 = float(np.sqrt(np.mean(err2))), check.mismatch(rvec2, tvec2, K2)
            # adopted only when it fixes what called for it (tags that are merely blurred stay as they are)
            if (mismatch > DEPTH_AGREEMENT and mismatch2 < mismatch / 2) or (
                rms > FIT_REPROJECTION_PX and rms2 < 0.8 * rms
            ) or (refine_focal and mismatch2 < mismatch and rms2 <= max(rms, FIT_REPROJECTION_PX)):
                note = (
                    f"tags and depth disagreed by {1000 * mismatch:.1f} mm, reprojection {rms:.2f} px: refined "
                    f"fx x{new.fx / intrinsics.fx:.4f}, fy x{new.fy / intrinsics.fy:.4f} (now {1000 * mismatch2:.1f} "
                    f"mm, {rms2:.2f} px)"
                )
                _check_refinement(intrinsics, new, mismatch, mismatch2)
                refined, rvec, tvec, K, rms, mismatch = new, rvec2, tvec2, K2, rms2, mismatch2
                per_tag = {i: float(np.sqrt(np.mean(err2[4 * k : 4 * k + 4]))) for k, i in enumerate(ids)}
        if mismatch > DEPTH_TOLERANCE:
            _check_refinement(intrinsics, refined or intrinsics, mismatch, mismatch)
    if rms > max_reprojection_px:
        raise CalibrationError(
            f"the tags do not fit one camera: reprojection error {rms:.2f} px RMS (at most {max_reprojection_px:g}); "
            + _odd_tag_out(obj, img_pts, ids, K, max_reprojection_px))

    R_cw, _ = cv2.Rodrigues(rvec)  # camera <- world
    rotation = R_cw.T
    translation = (-R_cw.T @ tvec).reshape(3)
    if translation[2] <= 0:
        raise CalibrationError("calibration put the camera below the board: check the tag layout")
    return Extrinsics(rotation, translation, rms, tuple(ids), family, per_tag, intrinsics=refined,
                      depth_mismatch=mismatch, note=note)


def _odd_tag_out(obj: np.ndarray, img: np.ndarray, ids, K: np.ndarray, max_rms: float) -> str:
    """Why the tags do not fit: the one tag without which the others fit (moved, or misplaced in the
    layout), else the image or the intrinsics."""
    without = {}
    for k, tag in enumerate(ids if len(ids) > MIN_TAGS else ()):
        keep = np.ones(len(img), bool)
        keep[4 * k : 4 * k + 4] = False
        sol = _solve(obj[keep], img[keep], K)
        if sol is not None:
            without[tag] = float(np.sqrt(np.mean(np.sum(sol[2] ** 2, axis=1))))
    odd = min(without, key=without.get, default=None)
    if odd is not None and without[odd] <= max_rms / 2:
        return (f"tag {odd} does not fit the others ({without[odd]:.2f} px without it): it moved, or the tag layout "
                f"puts it elsewhere")
    return "the image is distorted, or the intrinsics are wrong"


def _check_refinement(reported: Intrinsics, refined: Intrinsics, before: float, after: float) -> None:
    """Fail when the refined intrinsics are implausible or still leave tags and depth apart."""
    change = max(abs(refined.fx / reported.fx - 1.0), abs(refined.fy / reported.fy - 1.0))
    if after > DEPTH_TOLERANCE or change > MAX_FOCAL_CHANGE:
        raise CalibrationError(
            f"the board by depth and by the tags disagree by {1000 * before:.1f} mm at the tag corners, and "
            f"{1000 * after:.1f} mm after refining the focal length by {100 * change:.1f} % (at most "
            f"{100 * MAX_FOCAL_CHANGE:g} %): is the depth aligned to colour, its depth scale right, the board flat?")


class _DepthCheck:
    """The tag corners against the board plane fitted in depth (see the module docstring)."""

    SIGMA_PX = 0.25  # corner noise, px
    SIGMA_DEPTH = 0.0005  # plane depth at a corner, m (the fit averages thousands of pixels)
    PRIOR_FOCAL = 0.05  # relative: keeps a badly conditioned view near the reported focal lengths

    def __init__(self, depth: np.ndarray, intrinsics: Intrinsics, obj: np.ndarray, img: np.ndarray, ids):
        from .plane import fit_board_plane

        depth = np.asarray(depth, dtype=np.float32)
        if depth.shape != (intrinsics.height, intrinsics.width):
            raise CalibrationError(f"depth image is {depth.shape[1]}x{depth.shape[0]} but the camera info says "
                                   f"{intrinsics.width}x{intrinsics.height}")
        self.intrinsics, self.obj, self.img = intrinsics, obj, img
        # the board: the tags' bounding quadrilateral grown by half, subsampled; the fit trims what is not board
        step = 4
        hull = img.reshape(-1, 4, 2).mean(axis=1)
        centre = hull.mean(axis=0)
        quad = centre + 1.5 * (hull - centre)
        import cv2

        mask = np.zeros(depth.shape, np.uint8)
        cv2.fillConvexPoly(mask, cv2.convexHull(np.round(quad).astype(np.int32)), 1)
        sub = (mask[::step, ::step] > 0)
        self.plane = fit_board_plane(depth[::step, ::step], sub, step=step)
        if self.plane is None:
            known = int(np.count_nonzero(depth[::step, ::step][sub] > 0))
            raise CalibrationError(f"the depth image shows no board plane around tags {', '.join(map(str, ids))} "
                                   f"({known} of {int(sub.sum())} sampled pixels have depth)")
        self.corner_depth = self.plane.depth_at(img[:, 0], img[:, 1])

    def mismatch(self, rvec, tvec, K) -> float:
        """Largest |tag-pose depth - plane depth| over the corners (m)."""
        return float(np.max(np.abs(self._z(rvec, tvec) - self.corner_depth)))

    def _z(self, rvec, tvec) -> np.ndarray:
        import cv2

        R, _ = cv2.Rodrigues(np.asarray(rvec, dtype=np.float64))
        return (self.obj @ R.T + np.asarray(tvec, dtype=np.float64).reshape(3))[:, 2]

    def _residuals(self, p: np.ndarray) -> np.ndarray:
        import cv2

        k = self.intrinsics
        K = np.array([[p[6], 0.0, k.cx], [0.0, p[7], k.cy], [0.0, 0.0, 1.0]])
        proj = cv2.projectPoints(self.obj, p[:3], p[3:6], K, None)[0].reshape(-1, 2)
        return np.concatenate([
            ((proj - self.img) / self.SIGMA_PX).ravel(),
            (self._z(p[:3], p[3:6]) - self.corner_depth) / self.SIGMA_DEPTH,
            [(p[6] / k.fx - 1.0) / self.PRIOR_FOCAL, (p[7] / k.fy - 1.0) / self.PRIOR_FOCAL],
        ])

    def refine(self, rvec, tvec, iterations: int = 30):
        """Levenberg-Marquardt over the pose and fx, fy: (refined Intrinsics, rvec, tvec)."""
        k = self.intrinsics
        # start from the depth's distance: scale the focal lengths so the PnP distance matches it
        ratio = float(np.median(self.corner_depth / self._z(rvec, tvec)))
        p = np.concatenate([np.ravel(rvec), np.ravel(tvec) * ratio, [k.fx * ratio, k.fy * ratio]])
        steps = np.array([1e-6] * 6 + [1e-3 * k.fx, 1e-3 * k.fy])
        r = self._residuals(p)
        cost, lam = float(r @ r), 1e-3
        for _ in range(iterations):
            J = np.empty((len(r), len(p)))
            for j in range(len(p)):
                dp = np.zeros_like(p)
                dp[j] = steps[j]
                J[:, j] = (self._residuals(p + dp) - self._residuals(p - dp)) / (2 * steps[j])
            A, g = J.T @ J, J.T @ r
            improved = False
            for _ in range(10):
                delta = np.linalg.solve(A + lam * np.diag(np.diag(A)), -g)
                r_new = self._residuals(p + delta)
                if float(r_new @ r_new) < cost:
                    p, r, cost, lam, improved = p + delta, r_new, float(r_new @ r_new), lam * 0.3, True
                    break
                lam *= 10.0
            if not improved or np.max(np.abs(delta) / steps) < 1e-3:
                break
        refined = Intrinsics(k.width, k.height, float(p[6]), float(p[7]), k.cx, k.cy)
        return refined, p[:3].reshape(3, 1), p[3:6].reshape(3, 1)
