"""Locate the gripper's calibration marker (a flat magenta square stuck on top of the gripper) in 3-D.

Used by ``armbt calibrate-arm``. The measurement is built to survive the camera's own errors:

* the marker's **height** is its distance from the board plane fitted in the *depth image* around it
  (a ring of board pixels), so neither a camera pose that PnP put a few mm too high nor a focal-length
  error of 1-2 % biases it (both scale lateral camera coordinates, barely a plane distance);
* its **x, y** come from the marker's pixel centroid back-projected onto the horizontal plane at that
  height through the tag calibration -- near the board the tags pin that mapping down whatever the
  focal length, so the lateral error stays a fraction of a millimetre at the heights calibration uses;
* pixels with no depth (0) are ignored, never read as "far".
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ..errors import ArmbtError

#: the marker's colour (RGB) and size: the sim attaches exactly this; on the real arm, print it
MARKER_RGB = (230, 40, 200)
MARKER_SIZE = 0.024  # m, edge of the square
MIN_PIXELS = 30


class MarkerNotFound(ArmbtError):
    """The camera does not see the gripper marker (out of view, covered, or not attached)."""


@dataclass(frozen=True)
class MarkerObservation:
    position: np.ndarray  # world (3,), the marker's top-face centre
    pixels: int
    board_rms: float  # m, RMS of the board-plane fit around the marker


def marker_mask(rgb: np.ndarray) -> np.ndarray:
    """Pixels of the marker's magenta (hue far from every block colour, saturated, bright)."""
    hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV)
    h, s, v = hsv[..., 0].astype(int), hsv[..., 1], hsv[..., 2]
    # OpenCV hue 0-180: magenta ~150-160; pink blocks are pale (low saturation), violet sits near 130
    mask = (h >= 143) & (h <= 168) & (s >= 120) & (v >= 90)
    mask = mask.astype(np.uint8)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    if n <= 1:
        return np.zeros(mask.shape, dtype=bool)
    biggest = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    return labels == biggest


def _back_project(us, vs, z, intrinsics) -> np.ndarray:
    return np.stack([(us - intrinsics.cx) * z / intrinsics.fx, (vs - intrinsics.cy) * z / intrinsics.fy, z], axis=1)


def locate_marker(rgb: np.ndarray, depth: np.ndarray, intrinsics, extrinsics) -> MarkerObservation:
    """The marker's top-face centre in world coordinates (see the module doc for how)."""
    mask = marker_mask(rgb)
    count = int(mask.sum())
    if count < MIN_PIXELS:
        raise MarkerNotFound(f"the gripper marker is not in view ({count} magenta pixels)")
    # the marker's own pixels, away from its edges (depth edges carry holes and mixed returns)
    inner = cv2.erode(mask.astype(np.uint8), np.ones((5, 5), np.uint8)).astype(bool)
    vs, us = np.nonzero(inner if inner.sum() >= MIN_PIXELS // 3 else mask)
    z = depth[vs, us]
    ok = z > 0
    if ok.sum() < 10:
        raise MarkerNotFound("no depth on the gripper marker")
    # a marker partly hidden (by the arm above it) has a centroid that is not its centre: refuse it
    expected = (MARKER_SIZE * intrinsics.fx / float(np.median(z[ok]))) ** 2
    if count < 0.7 * expected:
        raise MarkerNotFound(f"the gripper marker is partly hidden ({count} of about {expected:.0f} pixels)")
    top = _back_project(us[ok].astype(float), vs[ok].astype(float), z[ok].astype(float), intrinsics)
    # a ring of board around the marker: far enough out to clear the gripper's own body (its shadow in depth)
    size = int(np.sqrt(count))
    ring = cv2.dilate(mask.astype(np.uint8), np.ones((9 * size // 2, 9 * size // 2), np.uint8)).astype(bool)
    ring &= ~cv2.dilate(mask.astype(np.uint8), np.ones((3 * size, 3 * size), np.uint8)).astype(bool)
    bv, bu = np.nonzero(ring)
    bz = depth[bv, bu]
    board = _back_project(bu.astype(float), bv.astype(float), bz.astype(float), intrinsics)[bz > 0]
    plane, rms = _board_plane(board, extrinsics)
    normal, offset = plane[:3], plane[3]
    height = float(np.median(top @ normal - offset))  # the normal points from the board towards the camera
    centre_u, centre_v = float(np.mean(np.nonzero(mask)[1])), float(np.mean(np.nonzero(mask)[0]))
    ray = np.array([(centre_u - intrinsics.cx) / intrinsics.fx, (centre_v - intrinsics.cy) / intrinsics.fy, 1.0])
    R, t = np.asarray(extrinsics.rotation), np.asarray(extrinsics.translation)
    direction = R @ ray
    s = (height - t[2]) / direction[2]
    xy = (t + s * direction)[:2]
    return MarkerObservation(position=np.array([xy[0], xy[1], height]), pixels=count, board_rms=rms)


def _board_plane(points: np.ndarray, extrinsics) -> tuple[np.ndarray, float]:
    """Least-squares plane (n, d) with n.p = d, n towards the camera, of board points in camera coordinates.

    The tag calibration says roughly where the board is (within the few mm a focal-length error moves the
    camera): ring points more than 15 mm from that plane (the arm, a block) are not board. The plane is then
    fitted to the rest in depth alone (:func:`_plane_along_rays`), and its tilt must agree with the tags'."""
    R, t = np.asarray(extrinsics.rotation), np.asarray(extrinsics.translation)
    n0 = R.T @ np.array([0.0, 0.0, 1.0])  # the board's up in camera coordinates: towards the camera
    d0 = float(n0 @ (R.T @ (np.zeros(3) - t)))  # the world origin (on the board) in camera coordinates
    keep = np.abs(points @ n0 - d0) < 0.015
    if keep.sum() < 50:
        raise MarkerNotFound("too little board around the gripper marker to fit the board plane")
    for _ in range(3):
        n, d = _plane_along_rays(points[keep])
        residual = points @ n - d
        keep = np.abs(residual) < max(0.003, 3.0 * np.std(residual[keep]))
    rms = float(np.sqrt(np.mean(residual[keep] ** 2)))
    if float(n @ n0) < np.cos(np.radians(5.0)):
        raise MarkerNotFound("the board plane in depth disagrees with the tag calibration by more than 5 deg")
    return np.append(n, d), rms


def _plane_along_rays(points: np.ndarray) -> tuple[np.ndarray, float]:
    """The plane (n towards the camera, d: n.p = d) through camera-frame points whose error is along their
    viewing rays -- a depth sensor's -- by least squares *in depth*.

    On a plane, a pixel's depth is ``z = 1 / (w . ray)`` with ``ray = (x/z, y/z, 1)`` (the pixel's, free of
    the depth noise) and ``w = n / d``: Gauss-Newton on the depth residuals from the linear fit of ``1/z``. A
    total-least-squares plane (SVD) is the wrong estimator here: it takes depth noise along oblique rays for
    spread and tilts the plane, and the marker, a few centimetres beside the ring's centre once projected,
    read 0.2 mm low under typical depth noise (0.13 deg of wrist offset in the arm calibration); the linear
    fit alone, weighted by the noisy depths, read 0.25 mm high."""
    z = points[:, 2]
    rays = points / z[:, None]
    w, *_ = np.linalg.lstsq(rays, 1.0 / z, rcond=None)
    for _ in range(4):
        s_ = rays @ w
        J = -rays / (s_ ** 2)[:, None]  # d(1 / (w . ray)) / dw
        step, *_ = np.linalg.lstsq(J, z - 1.0 / s_, rcond=None)
        w = w + step
    norm = float(np.linalg.norm(w))
    return -w / norm, -1.0 / norm
