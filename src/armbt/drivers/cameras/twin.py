"""``--camera twin:PATH``: the RGB-D camera of the twin behind ``armbt emulate --link PATH --twin SCENE``.

The emulator serves it on the Unix socket ``PATH.camera`` (protocol: :mod:`armbt.drivers.twin_emulator`).
Frames are stamped with the run's clock when one is given (like any live camera), else with the twin's time.
"""

from __future__ import annotations

import json
import socket

import numpy as np

from ...errors import ArmbtError
from ..base import Camera, Frame, Intrinsics
from ..camera_info import CameraInfo

TIMEOUT = 10.0  # s a frame may take (render + transfer); a dead emulator ends the run instead of hanging it


class TwinCamera(Camera):
    def __init__(self, port_path: str, *, clock=None):
        from ..twin_emulator import camera_socket  # noqa: PLC0415

        self.path = camera_socket(port_path)
        self.clock = clock
        self._sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        self._sock.settimeout(TIMEOUT)
        try:
            self._sock.connect(self.path)
        except OSError as error:
            self._sock.close()
            raise ArmbtError(f"no twin camera at {self.path} ({error.strerror or error}): start "
                             f"`armbt emulate --link {port_path} --twin SCENE` first") from None
        self._in = self._sock.makefile("rb")
        info = self._ask(b"info")
        self.intrinsics = Intrinsics(width=int(info["width"]), height=int(info["height"]), fx=float(info["fx"]),
                                     fy=float(info["fy"]), cx=float(info["cx"]), cy=float(info["cy"]))
        self._info = CameraInfo(intrinsics=self.intrinsics, depth_scale=float(info.get("depth_scale", 0.001)),
                                source=str(info.get("source", "twin")))

    def _ask(self, what: bytes) -> dict:
        try:
            self._sock.sendall(what + b"\n")
            line = self._in.readline()
        except OSError as error:
            raise ArmbtError(f"twin camera {self.path}: {error.strerror or error}") from None
        if not line:
            raise ArmbtError(f"twin camera {self.path}: the emulator closed the connection")
        head = json.loads(line)
        if "error" in head:
            raise ArmbtError(f"twin camera {self.path}: {head['error']}")
        return head

    def _read(self, n: int) -> bytes:
        try:
            data = self._in.read(n)
        except OSError as error:
            raise ArmbtError(f"twin camera {self.path}: {error.strerror or error}") from None
        if data is None or len(data) != n:
            raise ArmbtError(f"twin camera {self.path}: the emulator closed the connection mid-frame")
        return data

    def info(self) -> CameraInfo:
        return self._info

    def capture(self) -> Frame:
        head = self._ask(b"frame")
        h, w = int(head["height"]), int(head["width"])
        rgb = np.frombuffer(self._read(int(head["rgb"])), dtype=np.uint8).reshape(h, w, 3).copy()
        n = int(head["depth"])  # 0: the twin's camera is colour only (a webcam): no depth, as the real one
        depth = np.frombuffer(self._read(n), dtype=np.float32).reshape(h, w).copy() if n else None
        stamp = self.clock.now() if self.clock is not None else float(head["timestamp"])
        return Frame(rgb=rgb, depth=depth, intrinsics=self.intrinsics, timestamp=stamp)

    def close(self) -> None:
        try:
            self._in.close()
        finally:
            self._sock.close()
