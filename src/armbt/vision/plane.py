"""The board plane measured in the depth image, independent of the intrinsics and of the tag pose.

A plane seen by a depth camera satisfies ``1/d = A u + B v + C`` in *pixel* coordinates (``d``: depth
along the optical axis): for pinhole intrinsics ``K``, a camera point is ``P = d K^-1 (u, v, 1)`` and
the plane ``n . P = h`` gives ``1/d = (n . K^-1 (u, v, 1)) / h``, affine in ``(u, v)``. So the fit needs
no intrinsics, and the height of any pixel above the board follows from its depth alone,
``height = h (1 - d / d_plane(u, v))`` -- an error in fx, fy, cx or cy changes ``h`` (the plane's
distance from the camera, through ``K``) by a second-order amount only. That is why block heights come
from here rather than from the tag pose (which an intrinsics error of 1 % moves by 10 mm at 1 m).

The fit is a least-squares fit of ``1/d`` (its noise is about constant when the depth noise grows with
distance squared, as a time-of-flight sensor's does), trimmed iteratively to the board's own pixels:
blocks, the arm and holes (depth 0, "no return": unknown, never used) drop out.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core import Intrinsics

MIN_POINTS = 200


@dataclass(frozen=True)
class BoardPlane:
    """``1/d = a u + b v + c`` over the board (full-image pixel coordinates), with the fit's residual
    spread ``sigma`` (metres of depth, robust) and the number of board pixels it used."""

    a: float
    b: float
    c: float
    sigma: float
    points: int

    def depth_at(self, u, v) -> np.ndarray:
        """Depth (m) of the board plane at pixels ``(u, v)``."""
        return 1.0 / (self.a * np.asarray(u, dtype=float) + self.b * np.asarray(v, dtype=float) + self.c)

    def inverse_depth(self, u, v) -> np.ndarray:
        return self.a * np.asarray(u, dtype=float) + self.b * np.asarray(v, dtype=float) + self.c

    def in_camera(self, intrinsics: Intrinsics) -> tuple[np.ndarray, float]:
        """``(n, h)``: the plane ``n . P = h`` in the camera frame of ``intrinsics`` (``n`` a unit
        vector pointing away from the camera, ``h`` the camera's distance from the board, metres)."""
        k = intrinsics
        w = np.array([self.a * k.fx, self.b * k.fy, self.a * k.cx + self.b * k.cy + self.c])
        h = 1.0 / float(np.linalg.norm(w))
        return w * h, h

    def height_scale(self, intrinsics: Intrinsics, rows: np.ndarray, cols: np.ndarray) -> tuple[np.ndarray, float]:
        """``(s, h)`` with ``height = depth * s + h`` above the board for the pixel grid ``rows x cols``
        (``s`` is ``(len(rows), len(cols))`` float32): the same form as heights from a camera pose."""
        _, h = self.in_camera(intrinsics)
        w = (self.a * np.asarray(cols, dtype=np.float64))[None, :] + (self.b * np.asarray(rows, dtype=np.float64)
                                                                      + self.c)[:, None]
        return (-h * w).astype(np.float32), h


def fit_board_plane(depth: np.ndarray, candidates: np.ndarray, origin: tuple[int, int] = (0, 0), step: int = 1,
                    iterations: int = 5, floor: float = 0.002) -> BoardPlane | None:
    """Fit the board plane to ``depth`` where ``candidates`` (a mask of the same shape: board pixels that
    are not obviously something else) holds and the depth is known (> 0). ``origin`` (row, col) and
    ``step`` place the arrays in the full image (a crop, subsampled). Each pass keeps the pixels within
    ``max(3 sigma, floor)`` of the previous fit (sigma: the median absolute deviation of the depth
    residuals, scaled). None when fewer than :data:`MIN_POINTS` pixels remain."""
    ok = candidates & (depth > 0)
    rows, cols = np.nonzero(ok)
    if len(rows) < MIN_POINTS:
        return None
    d = depth[rows, cols].astype(np.float64)
    u = origin[1] + step * cols.astype(np.float64)
    v = origin[0] + step * rows.astype(np.float64)
    A = np.column_stack([u, v, np.ones_like(u)])
    y = 1.0 / d
    # start from the level plane at the median depth (the board is most of the candidates; what stands
    # on it is nearer, and a least-squares start would lean towards it)
    middle = float(np.median(d))
    spread = 1.4826 * float(np.median(np.abs(d - middle)))
    keep = np.abs(d - middle) < max(3.0 * spread, floor)
    coef, sigma = None, spread
    for _ in range(iterations):
        if keep.sum() < MIN_POINTS:
            return None
        coef = np.linalg.lstsq(A[keep], y[keep], rcond=None)[0]
        resid = d - 1.0 / (A @ coef)
        sigma = 1.4826 * float(np.median(np.abs(resid[keep] - np.median(resid[keep]))))
        new = np.abs(resid) < max(3.0 * sigma, floor)
        if np.array_equal(new, keep):
            break
        keep = new
    if coef is None or keep.sum() < MIN_POINTS:
        return None
    # 1/d of a noisy depth is biased high by (sigma/d)^2 (Jensen): 0.3 mm at 1 m for 16 mm of noise
    coef = coef / (1.0 + (sigma / float(np.median(d[keep]))) ** 2)
    return BoardPlane(float(coef[0]), float(coef[1]), float(coef[2]), sigma, int(keep.sum()))
