"""Camera extrinsics from the board's AprilTags (seed: camera calibration).

``calibrate(rgb, intrinsics)`` finds the board tags (tagStandard41h12 and tag36h11 by default) with
``pupil_apriltags``, corrects the detector's corner convention, and solves the camera pose by PnP
against the tags' known 3-D corners (IPPE for the planar start, Levenberg-Marquardt to finish). It
returns :class:`Extrinsics` -- the world <- camera transform plus the RMS reprojection error and the
tags used -- or raises :class:`CalibrationError` naming the tags it saw when fewer than 3 board tags
are visible.

Frames: world is the board frame of DOMAIN.md (+x right, +y forward, +z up, metres); camera is
OpenCV's (x right, y down, z along the optical axis).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..drivers.base import Intrinsics
from ..errors import ArmbtError, read_yaml
from .tags import BOARD_TAGS, FAMILIES, TAG_SIZE

#: pupil_apriltags reports corners ~0.4-0.5 px right/down of OpenCV's pixel-centre convention
#: (measured on synthetic and rendered tags); subtracting this removes a ~1 mm camera-centre bias.
CORNER_OFFSET_PX = 0.5
MIN_TAGS = 3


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
        return {
            "frame": "world <- camera (p_world = rotation @ p_camera + translation), metres",
            "rotation": [[float(v) for v in row] for row in self.rotation],
            "translation": [float(v) for v in self.translation],
            "reprojection_error_px": None if np.isnan(self.reprojection_error) else float(self.reprojection_error),
            "tags": [int(t) for t in self.tags],
            "family": self.family,
        }

    @classmethod
    def from_dict(cls, data: dict) -> "Extrinsics":
        try:
            rotation = np.array(data["rotation"], dtype=float).reshape(3, 3)
            translation = np.array(data["translation"], dtype=float).reshape(3)
        except (KeyError, TypeError, ValueError) as error:
            raise ArmbtError(f"extrinsics: needs 'rotation' (3x3) and 'translation' (3): {error}") from None
        err = data.get("reprojection_error_px")
        try:
            return cls(
                rotation,
                translation,
                float("nan") if err is None else float(err),
                tuple(int(t) for t in data.get("tags", ())),
                str(data.get("family", "")),
            )
        except (TypeError, ValueError, OverflowError) as error:
            raise ArmbtError(f"extrinsics: malformed reprojection_error_px or tags ({error})") from None

    def save(self, path: str | Path) -> None:
        import yaml

        Path(path).write_text(yaml.safe_dump(self.to_dict(), sort_keys=False))

    @classmethod
    def load(cls, path: str | Path) -> "Extrinsics":
        data = read_yaml(path, "extrinsics")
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
                    (refine_corners(grey, det.corners - CORNER_OFFSET_PX) if refine else det.corners - CORNER_OFFSET_PX),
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
) -> Extrinsics:
    """Solve the camera pose from the board tags in one image.

    ``tags`` maps tag id -> (x, y) centre in the world (default: :data:`armbt.vision.tags.BOARD_TAGS`).
    The family with the most board tags wins. Each tag's corner order (its rotation on the board) is
    found from the data, so textures may be laid in any of the four orientations.
    """
    import cv2

    layout = BOARD_TAGS if tags is None else tags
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

    R_cw, _ = cv2.Rodrigues(rvec)  # camera <- world
    rotation = R_cw.T
    translation = (-R_cw.T @ tvec).reshape(3)
    if translation[2] <= 0:
        raise CalibrationError("calibration put the camera below the board: check the tag layout")
    return Extrinsics(rotation, translation, rms, tuple(ids), family, per_tag)
