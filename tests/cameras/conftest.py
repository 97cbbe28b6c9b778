"""A fake ``pyrealsense2`` (the hardware call boundary replaced) and a fake ``cv2.VideoCapture``."""

from __future__ import annotations

import sys
import types
from types import SimpleNamespace

import numpy as np
import pytest


class FakeRealSense:
    """State of one fake librealsense installation: devices, what their streams deliver, faults.

    The colour stream is a deterministic gradient; the raw depth (device units, ``depth_scale`` metres
    each) is given at the *depth* stream's resolution, and the fake ``rs.align`` resamples it onto the
    colour grid (nearest neighbour) the way the real one re-projects it.
    """

    def __init__(self, devices=(("Intel RealSense L515", "f0000001"),), depth_scale=0.00025,
                 colour_size=(1280, 720), depth_size=(1024, 768)):
        self.devices = [SimpleNamespace(name=n, serial=s) for n, s in devices]
        self.depth_scale = depth_scale
        self.colour_size = colour_size
        self.depth_size = depth_size
        self.waits = 0  # wait_for_frames calls
        self.timeouts: list[int] = []
        self.fail_after: int | None = None  # wait_for_frames raises after this many calls (unplugged)
        self.started: list = []  # the rs.config objects passed to start
        self.stopped = 0
        self.aligned_to = []
        self.options_set = {}
        self.intrinsics = SimpleNamespace(width=colour_size[0], height=colour_size[1], fx=912.5, fy=911.0,
                                          ppx=648.25, ppy=361.75, coeffs=[0.1, -0.2, 0.001, 0.002, 0.05],
                                          model="distortion.brown_conrady")
        w, h = depth_size
        yy, xx = np.mgrid[0:h, 0:w]
        self.depth_raw = (4000 + xx + 2 * yy).astype(np.uint16)  # 1.0 m + a ramp at 0.25 mm units
        self.depth_raw[0, 0] = 0  # a pixel without return

    def colour(self, fmt: str) -> np.ndarray:
        w, h = self.colour_size
        yy, xx = np.mgrid[0:h, 0:w]
        rgb = np.stack([xx % 256, yy % 256, (xx + yy) % 256], axis=2).astype(np.uint8)
        return rgb[:, :, ::-1].copy() if fmt == "bgr8" else rgb

    def aligned_depth(self) -> np.ndarray:
        w, h = self.colour_size
        dw, dh = self.depth_size
        rows = (np.arange(h) * dh) // h
        cols = (np.arange(w) * dw) // w
        return self.depth_raw[rows][:, cols]

    # ---- the module
    def module(self) -> types.ModuleType:
        fake = self
        rs = types.ModuleType("pyrealsense2")
        rs.stream = SimpleNamespace(color="stream.color", depth="stream.depth")
        rs.format = SimpleNamespace(rgb8="rgb8", bgr8="bgr8", z16="z16")
        rs.camera_info = SimpleNamespace(name="name", serial_number="serial_number")
        rs.option = SimpleNamespace(enable_auto_exposure="enable_auto_exposure", visual_preset="visual_preset")

        class Device:
            def __init__(self, d):
                self.d = d

            def get_info(self, field):
                return {"name": self.d.name, "serial_number": self.d.serial}[field]

        class Context:
            def query_devices(self):
                return [Device(d) for d in fake.devices]

        class Config:
            def __init__(self):
                self.device = None
                self.streams = {}

            def enable_device(self, serial):
                self.device = serial

            def enable_stream(self, stream, w, h, fmt, fps):
                self.streams[stream] = (w, h, fmt, fps)

        class Sensor:
            def __init__(self, name):
                self.name = name

            def get_depth_scale(self):
                return fake.depth_scale

            def supports(self, option):
                return True

            def set_option(self, option, value):
                fake.options_set[(self.name, option)] = value

        class ProfileDevice:
            def first_depth_sensor(self):
                return Sensor("depth")

            def first_color_sensor(self):
                return Sensor("color")

        class StreamProfile:
            def as_video_stream_profile(self):
                return self

            def get_intrinsics(self):
                return fake.intrinsics

        class Profile:
            def get_device(self):
                return ProfileDevice()

            def get_stream(self, stream):
                assert stream == rs.stream.color
                return StreamProfile()

        class VideoFrame:
            def __init__(self, data, stamp):
                self.data, self.stamp = data, stamp

            def __bool__(self):
                return self.data is not None

            def get_data(self):
                return self.data

            def get_timestamp(self):
                return self.stamp

        class FrameSet:
            def __init__(self, n, fmt, aligned=False):
                self.n, self.fmt, self.aligned = n, fmt, aligned

            def get_color_frame(self):
                return VideoFrame(fake.colour(self.fmt), 1000.0 + 33.3 * self.n)

            def get_depth_frame(self):
                return VideoFrame(fake.aligned_depth() if self.aligned else fake.depth_raw, 1000.0 + 33.3 * self.n)

        class Pipeline:
            def start(self, config):
                fake.started.append(config)
                self.fmt = config.streams[rs.stream.color][2]
                return Profile()

            def wait_for_frames(self, timeout_ms=5000):
                fake.timeouts.append(timeout_ms)
                if fake.fail_after is not None and fake.waits >= fake.fail_after:
                    raise RuntimeError(f"Frame didn't arrive within {timeout_ms}")
                fake.waits += 1
                return FrameSet(fake.waits, self.fmt)

            def stop(self):
                fake.stopped += 1

        class Align:
            def __init__(self, to):
                fake.aligned_to.append(to)

            def process(self, frames):
                return FrameSet(frames.n, frames.fmt, aligned=True)

        rs.context, rs.config, rs.pipeline, rs.align = Context, Config, Pipeline, Align
        return rs


@pytest.fixture
def fake_rs(monkeypatch):
    """Install a fake ``pyrealsense2`` in ``sys.modules``; returns its :class:`FakeRealSense` state."""
    state = FakeRealSense()
    monkeypatch.setitem(sys.modules, "pyrealsense2", state.module())
    return state


class FakeVideoCapture:
    """cv2.VideoCapture stand-in: delivers BGR frames of the requested size; ``fail_after`` reads unplug it."""

    def __init__(self, opened=True, size=(640, 480), fail_after=None, honour_size=True):
        self.opened, self.size, self.fail_after, self.honour_size = opened, size, fail_after, honour_size
        self.reads = 0
        self.released = False
        self.props = {}

    def __call__(self, device):
        self.device = device
        return self

    def isOpened(self):
        return self.opened

    def set(self, prop, value):
        import cv2

        self.props[prop] = value
        if self.honour_size and prop == cv2.CAP_PROP_FRAME_WIDTH:
            self.size = (int(value), self.size[1])
        if self.honour_size and prop == cv2.CAP_PROP_FRAME_HEIGHT:
            self.size = (self.size[0], int(value))
        return True

    def read(self):
        if self.fail_after is not None and self.reads >= self.fail_after:
            return False, None
        self.reads += 1
        w, h = self.size
        img = np.zeros((h, w, 3), np.uint8)
        img[..., 0] = 200  # blue in BGR
        img[..., 2] = self.reads % 256  # red channel carries the frame number
        return True, img

    def release(self):
        self.released = True


def pytest_configure(config):
    config.addinivalue_line("markers", "hardware: needs a real camera; skipped (with the reason) when none is present")


@pytest.fixture(name="FakeVideoCapture")
def fake_video_capture_class():
    """The :class:`FakeVideoCapture` class (instances replace ``cv2.VideoCapture`` via ``capture_factory``)."""
    return FakeVideoCapture
