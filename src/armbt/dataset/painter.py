"""The recorder's painter: a process of its own that turns the frames grabbed at their instants into the
episode's videos, beside the run.

A run records in two halves. At each frame time the recorder *grabs* what a frame needs -- in the
twin, the bodies' poses (:meth:`~armbt.drivers.sim.raster.FastRenderer.snapshot`, a few kB, packed in
one array); on
hardware, the camera's colour and depth -- and sends it down a pipe. The painter *develops* it
(renders the twin's frame from the poses, or resizes the hardware's) with its depth as grey levels,
encodes both videos and counts the pixel levels for the statistics. Rendering and encoding are most of
a recording's cost; in a process of their own they run on another core without holding the run's
interpreter lock, and the run steps on as it would without recording.

The twin's dataset camera reaches the painter as a copy without its PyBullet world: rendering from a
snapshot makes no PyBullet call (``render_painted``'s contract), so the copy needs none; when bodies
come or go the recorder sends the renderer again. Frames arrive and are developed in order, each video
has one encoder thread: the same run gives the same files.

One painter serves every episode a process records (its imports are paid once); it ends with the
process that started it.
"""

from __future__ import annotations

import atexit
import io
import pickle
import time
import traceback
from pathlib import Path

import numpy as np

from . import stats as feature_stats

#: depth is stored as grey levels 0..255 spanning this range (m); 0 = no return
DEPTH_RANGE_M = (0.5, 1.3)


def depth_levels(depth: np.ndarray) -> np.ndarray:
    """Metric depth -> H x W uint8 grey levels: ``DEPTH_RANGE_M`` spread over 1..255, 0 = no return."""
    from ..drivers.sim.camera import grey_levels

    return grey_levels(depth, DEPTH_RANGE_M)


class Resize:
    """Develops a hardware camera's frame: (rgb, depth as grey levels or None) at the dataset's size."""

    def __init__(self, size):
        self.size = tuple(size)

    def develop(self, frame):
        import cv2

        rgb, depth = frame
        if rgb.shape[1::-1] != self.size:
            rgb = cv2.resize(rgb, self.size, interpolation=cv2.INTER_AREA)
            depth = None if depth is None else cv2.resize(depth, self.size, interpolation=cv2.INTER_NEAREST)
        return rgb, None if depth is None else depth_levels(depth)


def packed_poses(poses: dict) -> tuple[tuple, np.ndarray]:
    """A pose snapshot (``(body, link) -> (position, rotation)``) as its keys and one float64 array, a row
    per key (the position, then the rotation's rows): one array to send a frame, not two per part."""
    keys = tuple(poses)
    rows = np.empty((len(keys), 12))
    if keys:  # (two gathers, not a row at a time: this runs in the run's thread at every frame)
        rows[:, :3] = [poses[key][0] for key in keys]
        rows[:, 3:] = np.reshape([poses[key][1] for key in keys], (len(keys), 9))
    return keys, rows


def unpacked_poses(packed: tuple[tuple, np.ndarray]) -> dict:
    """The snapshot :func:`packed_poses` packed, the same values."""
    keys, rows = packed
    return {key: (row[:3], row[3:].reshape(3, 3)) for key, row in zip(keys, rows)}


class SimDeveloper:
    """Develops the twin's frame from a packed pose snapshot (:func:`packed_poses`): the dataset camera's
    painted frame, its errors included, with the depth as grey levels (``render_levels``)."""

    def __init__(self, camera):
        self.camera = camera

    def develop(self, packed):
        return self.camera.render_levels(unpacked_poses(packed), DEPTH_RANGE_M)

    def replace_renderer(self, raster) -> None:
        """The renderer again, after the scene's bodies changed (its camera is this one)."""
        raster.camera = self.camera
        self.camera._raster = raster


def detached(obj, leave_out) -> bytes:
    """``obj`` pickled with every object in ``leave_out`` (a PyBullet world, a clock) replaced by None."""
    gone = {id(o) for o in leave_out if o is not None}

    class _Pickler(pickle.Pickler):
        def persistent_id(self, o):
            return "gone" if id(o) in gone else None

    buffer = io.BytesIO()
    _Pickler(buffer, protocol=pickle.HIGHEST_PROTOCOL).dump(obj)
    return buffer.getvalue()


class _Unpickler(pickle.Unpickler):
    def persistent_load(self, pid):
        return None


def _loads(data: bytes):
    return _Unpickler(io.BytesIO(data)).load()


class _Episode:
    """The painter's side of one episode: the videos being written and the level counts."""

    def __init__(self, developer, keys: list[str], paths: dict, size, fps: int):
        from .video import VideoWriter

        self.developer, self.keys = developer, keys
        self.videos = {key: VideoWriter(paths[key], *size, fps) for key in keys}
        self.histograms = {key: [] for key in keys}
        self.cpu = time.process_time()

    def develop(self, grabbed) -> None:
        rgb, level = self.developer.develop(grabbed)
        colour = self.keys[0]
        self.videos[colour].write(rgb)
        self.histograms[colour].append(feature_stats.channel_histogram(feature_stats.downsample(rgb)))
        if len(self.keys) > 1:
            self.videos[self.keys[1]].write_grey(level)
            self.histograms[self.keys[1]].append(feature_stats.channel_histogram(feature_stats.downsample(level)))

    def finish(self) -> dict:
        for writer in self.videos.values():
            writer.close()
        return {"histograms": self.histograms, "info": {key: w.info for key, w in self.videos.items()},
                "frames": {key: w.frames for key, w in self.videos.items()}, "cpu": time.process_time() - self.cpu}


def _serve(conn) -> None:
    """The painter's loop: (kind, payload) messages, in order, until the pipe closes."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the run's to handle: it ends the episode
    episode, error = None, None
    while True:
        try:
            kind, payload = pickle.loads(conn.recv_bytes())
        except (EOFError, OSError):
            return
        if kind == "quit":
            return
        if kind == "end":
            result = {"error": error}
            if episode is not None:
                try:
                    result.update(episode.finish())
                except Exception:  # noqa: BLE001 -- reported to the recorder
                    result["error"] = result["error"] or traceback.format_exc()
            conn.send_bytes(pickle.dumps(result, protocol=pickle.HIGHEST_PROTOCOL))
            episode, error = None, None
            continue
        if error is not None:
            continue  # the episode failed already: drain until its end
        try:
            if kind == "start":
                developer, keys, paths, size, fps = payload
                episode = _Episode(_loads(developer), keys, paths, size, fps)
            elif kind == "renderer":
                episode.developer.replace_renderer(_loads(payload))
            elif kind == "frame":
                episode.develop(payload)
        except Exception:  # noqa: BLE001 -- reported at the episode's end
            error = traceback.format_exc()


class Painter:
    """The recorder's handle on the painter process (see the module text): a fresh interpreter running
    this module (not a fork, not the caller's ``__main__`` again), spoken to over a socket pair."""

    def __init__(self):
        import socket
        import subprocess
        import sys
        from multiprocessing.connection import Connection

        ours, theirs = socket.socketpair()
        self.process = subprocess.Popen([sys.executable, "-m", "armbt.dataset.painter", str(theirs.fileno())],
                                        pass_fds=[theirs.fileno()], stdin=subprocess.DEVNULL)
        theirs.close()
        self.conn = Connection(ours.detach())

    def _send(self, kind: str, payload=None) -> None:
        self.conn.send_bytes(pickle.dumps((kind, payload), protocol=pickle.HIGHEST_PROTOCOL))

    def start(self, developer: bytes, keys: list[str], paths: dict[str, Path], size, fps: int) -> None:
        self._send("start", (developer, list(keys), {k: str(p) for k, p in paths.items()}, tuple(size), int(fps)))

    def renderer(self, raster: bytes) -> None:
        self._send("renderer", raster)

    def frame(self, grabbed) -> None:
        self._send("frame", grabbed)

    def end(self) -> dict:
        """Finish the episode: its videos closed; returns the level counts, the videos' info and the
        painter's CPU seconds. Raises what went wrong in the painter."""
        self._send("end")
        try:
            result = pickle.loads(self.conn.recv_bytes())
        except EOFError:
            raise RuntimeError("the dataset painter process ended unexpectedly") from None
        if result["error"]:
            raise RuntimeError(f"the dataset painter failed:\n{result['error']}")
        return result

    def alive(self) -> bool:
        return self.process.poll() is None

    def close(self) -> None:
        try:
            self._send("quit")
        except OSError:
            pass
        self.conn.close()
        try:
            self.process.wait(timeout=5)
        except Exception:  # noqa: BLE001 -- a painter that does not end is ended
            self.process.kill()


_PAINTER: Painter | None = None


def painter() -> Painter:
    """This process's painter (started on first use, again if it died)."""
    global _PAINTER
    if _PAINTER is None or not _PAINTER.alive():
        _PAINTER = Painter()
        atexit.register(_PAINTER.close)
    return _PAINTER


if __name__ == "__main__":
    import sys
    from multiprocessing.connection import Connection

    import cv2

    # one thread: the painter has the core the run leaves free; OpenCV's pool would spread a frame's
    # conversions onto the run's core too
    cv2.setNumThreads(1)
    _serve(Connection(int(sys.argv[1])))
