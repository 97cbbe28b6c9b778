"""One camera's frames of one episode as an MP4 file, encoded as they arrive (PyAV).

The encoder settings are LeRobot's recording defaults where they matter to a reader -- ``yuv420p``,
a keyframe every 2 frames (``g=2``: a random-access reader decodes at most one extra frame) -- with
H.264 (libx264, its fastest preset) as the codec: every FFmpeg build decodes it, and one encoder thread
with a fixed preset makes the same frames give the same bytes on every run. The quantiser is constant
(30, the number LeRobot gives its constant quality): a fixed quantiser spares the encoder the rate
control's look at every frame, a tenth of its time, for about the quality of LeRobot's ``crf=30``.
Frame ``i`` has the presentation time ``i / fps`` exactly (time base ``1/fps``), which is where LeRobot
looks for it.
"""

from __future__ import annotations

from fractions import Fraction
from pathlib import Path

import numpy as np

CODEC = "libx264"
PIXEL_FORMAT = "yuv420p"
GOP = 2
QP = 30
PRESET = "ultrafast"
#: grey level -> luma: what the grey (g, g, g) is in video-range BT.601 YUV, so a decoder gives back g
GREY_LUMA = np.round(16 + 219 * np.arange(256) / 255).astype(np.uint8)


def _av():
    try:
        import av
    except ImportError as error:  # the optional extra is missing
        from ..errors import UsageError

        raise UsageError("recording a dataset needs PyAV and pyarrow: pip install 'armbt[dataset]'") from error
    return av


class VideoWriter:
    """``write(rgb)`` appends a frame (H x W x 3 uint8); ``close()`` flushes the encoder and the file.

    H.264 with 4:2:0 chroma wants even sizes: frames are written at the size given here, which
    :func:`even_size` rounds down to even numbers.
    """

    def __init__(self, path: str | Path, width: int, height: int, fps: int):
        av = _av()
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.width, self.height, self.fps = int(width), int(height), int(fps)
        # the container's metadata carries no wall-clock time or file name: the same frames, the same bytes
        self._container = av.open(str(self.path), mode="w", format="mp4",
                                  container_options={"movflags": "+faststart"})
        stream = self._container.add_stream(CODEC, rate=self.fps)
        stream.width, stream.height = self.width, self.height
        stream.pix_fmt = PIXEL_FORMAT
        stream.time_base = Fraction(1, self.fps)
        stream.codec_context.time_base = Fraction(1, self.fps)
        stream.thread_count = 1
        stream.options = {"g": str(GOP), "qp": str(QP), "preset": PRESET, "threads": "1"}
        self._stream = stream
        # one picture in OpenCV's I420 layout (Y rows, then U's, then V's) and one frame over its memory,
        # written into for every picture: the encoder copies a picture in before encode() returns (one
        # thread, no lookahead), so the next one can take its place
        self._yuv = np.empty((self.height * 3 // 2, self.width), dtype=np.uint8)
        self._frame = av.VideoFrame.from_numpy_buffer(self._yuv, format=PIXEL_FORMAT)
        self._grey = False  # whether the picture's chroma is the neutral grey's already
        self.frames = 0

    def write(self, rgb: np.ndarray) -> None:
        import cv2

        # OpenCV's I420 conversion (BT.601, video range: what a decoder assumes) is twice as fast as swscale's
        cv2.cvtColor(np.ascontiguousarray(rgb[: self.height, : self.width]), cv2.COLOR_RGB2YUV_I420, dst=self._yuv)
        self._grey = False
        self._encode()

    def write_grey(self, level: np.ndarray) -> None:
        """Append an H x W uint8 grey frame: its luma from :data:`GREY_LUMA`, the chroma neutral (a decoder
        gives the grey back as R = G = B), without building the three-channel frame first."""
        import cv2

        cv2.LUT(np.ascontiguousarray(level[: self.height, : self.width]), GREY_LUMA, dst=self._yuv[: self.height])
        if not self._grey:
            self._yuv[self.height:] = 128
            self._grey = True
        self._encode()

    def _encode(self) -> None:
        frame = self._frame
        frame.pts = self.frames
        frame.time_base = Fraction(1, self.fps)
        for packet in self._stream.encode(frame):
            self._container.mux(packet)
        self.frames += 1

    def close(self) -> None:
        if self._container is None:
            return
        for packet in self._stream.encode():
            self._container.mux(packet)
        self._container.close()
        self._container = None

    @property
    def info(self) -> dict:
        """The ``info`` LeRobot keeps for a video feature in ``meta/info.json``."""
        return {"video.height": self.height, "video.width": self.width, "video.codec": "h264",
                "video.pix_fmt": PIXEL_FORMAT, "video.is_depth_map": False, "video.fps": self.fps,
                "video.channels": 3, "has_audio": False}


def even_size(width: int, height: int) -> tuple[int, int]:
    """The largest even width and height not above the ones given (what 4:2:0 chroma needs)."""
    return int(width) // 2 * 2, int(height) // 2 * 2


def read_frames(path: str | Path):
    """Every frame of an MP4 file as (pts seconds, H x W x 3 uint8), in order (for readers and tests)."""
    av = _av()
    with av.open(str(path)) as container:
        stream = container.streams.video[0]
        for frame in container.decode(stream):
            yield float(frame.pts * frame.time_base), frame.to_ndarray(format="rgb24")
