"""Any webcam through OpenCV's ``VideoCapture``: colour only (``Frame.depth`` is None).

A webcam does not know its own intrinsics. Pass a camera-info YAML (``camera_info=``, the same format a
recording has, e.g. from an OpenCV chessboard calibration) for metric work; without one the camera
*guesses* a pinhole with a 60 deg horizontal field of view, centred, and says so in ``info().extra``
(``intrinsics_guessed: true``) -- good enough to look at, not to measure.

What colour-only cannot do (depth-less detection): see docs/cameras.md, "uvc".
"""

from __future__ import annotations

import copy
import math
import time
from pathlib import Path

import numpy as np

from ...errors import ArmbtError, DriverFault
from ..base import Camera, Frame, Intrinsics
from ..camera_info import CameraInfo, read_camera_info

GUESSED_HFOV_DEG = 60.0


def guessed_intrinsics(width: int, height: int, hfov_deg: float = GUESSED_HFOV_DEG) -> Intrinsics:
    f = (width / 2.0) / math.tan(math.radians(hfov_deg) / 2.0)
    return Intrinsics(width=int(width), height=int(height), fx=f, fy=f, cx=(width - 1) / 2.0, cy=(height - 1) / 2.0)


def bgr_to_rgb(image: np.ndarray) -> np.ndarray:
    """An OpenCV capture buffer (BGR, or grey) -> contiguous RGB uint8."""
    image = np.asarray(image)
    if image.ndim == 2:
        image = np.repeat(image[:, :, None], 3, axis=2)
    if image.ndim != 3 or image.shape[2] not in (3, 4) or image.dtype != np.uint8:
        raise DriverFault(f"the webcam delivered an unexpected image {image.shape} {image.dtype}")
    return np.ascontiguousarray(image[:, :, 2::-1])


class UVCCamera(Camera):
    """``device``: an index (0, 1, ...) or a path (``/dev/video2``, a video file).

    ``width``/``height``/``fps`` are requested from the device (a webcam may pick another mode: the
    delivered size wins, and a ``camera_info`` of another size is refused). ``warmup_frames`` are thrown
    away so auto-exposure settles. ``capture_factory`` replaces ``cv2.VideoCapture`` in tests.
    """

    def __init__(self, device: int | str = 0, *, width: int | None = 1280, height: int | None = 720,
                 fps: float | None = None, camera_info: str | Path | CameraInfo | None = None,
                 warmup_frames: int = 5, clock=None, capture_factory=None):
        import cv2  # noqa: PLC0415

        self.device = device
        self.clock = clock
        self._t0 = time.monotonic()
        factory = capture_factory or cv2.VideoCapture
        cap = factory(device)
        if cap is None or not cap.isOpened():
            raise ArmbtError(f"no webcam at {device!r} (cv2.VideoCapture could not open it; "
                             "list devices with `v4l2-ctl --list-devices`)")
        self._cap = cap
        if width:
            cap.set(cv2.CAP_PROP_FRAME_WIDTH, int(width))
        if height:
            cap.set(cv2.CAP_PROP_FRAME_HEIGHT, int(height))
        if fps:
            cap.set(cv2.CAP_PROP_FPS, float(fps))
        try:
            first = self._read()
            for _ in range(max(int(warmup_frames) - 1, 0)):
                first = self._read()
            h, w = first.shape[:2]
            if camera_info is not None:
                info = camera_info if isinstance(camera_info, CameraInfo) else read_camera_info(camera_info)
                k = info.intrinsics
                if (k.width, k.height) != (w, h):
                    raise ArmbtError(f"the webcam delivers {w}x{h} but the camera info is for "
                                     f"{k.width}x{k.height}")
                info = copy.deepcopy(info)
            else:
                info = CameraInfo(intrinsics=guessed_intrinsics(w, h), depth_scale=0.001, depth_aligned=False,
                                  source="uvc", extra={"intrinsics_guessed": True})
            info.extra.setdefault("device", str(device))
        except BaseException:
            self.close()
            raise
        self._info = info
        self.intrinsics = info.intrinsics

    def _read(self) -> np.ndarray:
        ok, image = self._cap.read()
        if not ok or image is None:
            raise DriverFault(f"the webcam {self.device!r} returned no frame (unplugged?)")
        return bgr_to_rgb(image)

    def info(self) -> CameraInfo:
        return copy.deepcopy(self._info)

    def capture(self) -> Frame:
        if self._cap is None:
            raise DriverFault("the webcam is closed")
        rgb = self._read()
        k = self.intrinsics
        if (rgb.shape[1], rgb.shape[0]) != (k.width, k.height):
            raise DriverFault(f"the webcam changed its image size to {rgb.shape[1]}x{rgb.shape[0]}")
        stamp = self.clock.now() if self.clock is not None else time.monotonic() - self._t0
        return Frame(rgb=rgb, depth=None, intrinsics=k, timestamp=stamp)

    def close(self) -> None:
        cap, self._cap = getattr(self, "_cap", None), None
        if cap is not None:
            cap.release()
