"""Webcam backend through a fake cv2.VideoCapture, the camera spec parser, and open_camera with a backend."""

from __future__ import annotations

import glob

import numpy as np
import pytest

from armbt.drivers.base import Backend, Intrinsics, ManualClock
from armbt.drivers.camera_info import CameraInfo, write_camera_info
from armbt.drivers.cameras import default_camera_spec, open_camera, parse_spec
from armbt.drivers.cameras.uvc import UVCCamera, guessed_intrinsics
from armbt.errors import ArmbtError, DriverFault, UsageError


def test_uvc_colour_only_with_guessed_intrinsics(FakeVideoCapture):
    fake = FakeVideoCapture()
    cam = UVCCamera(0, width=320, height=240, warmup_frames=3, clock=ManualClock(4.0), capture_factory=fake)
    assert fake.reads == 3  # warm-up frames thrown away
    f = cam.capture()
    assert f.depth is None and f.timestamp == 4.0
    assert f.rgb.shape == (240, 320, 3) and f.rgb[0, 0].tolist() == [4, 0, 200]  # BGR -> RGB
    info = cam.info()
    assert info.source == "uvc" and info.extra["intrinsics_guessed"] is True and not info.depth_aligned
    assert cam.intrinsics == guessed_intrinsics(320, 240)
    assert cam.intrinsics.fx == pytest.approx(160 / np.tan(np.radians(30)))
    cam.close()
    assert fake.released


def test_uvc_uses_given_camera_info(tmp_path, FakeVideoCapture):
    k = Intrinsics(640, 480, 610.0, 611.0, 322.0, 239.0)
    write_camera_info(tmp_path / "cam.yaml", CameraInfo(intrinsics=k, source="logitech", distortion=(0.05, 0, 0, 0, 0)))
    cam = UVCCamera(1, width=640, height=480, camera_info=tmp_path / "cam.yaml", capture_factory=FakeVideoCapture())
    assert cam.intrinsics == k and cam.info().source == "logitech" and cam.info().extra["device"] == "1"
    with pytest.raises(ArmbtError, match="delivers 320x240 but the camera info is for 640x480"):
        UVCCamera(1, width=320, height=240, camera_info=tmp_path / "cam.yaml", capture_factory=FakeVideoCapture())


def test_uvc_delivered_size_wins(FakeVideoCapture):
    cam = UVCCamera(0, width=1280, height=720, capture_factory=FakeVideoCapture(size=(640, 480), honour_size=False))
    assert (cam.intrinsics.width, cam.intrinsics.height) == (640, 480)


def test_uvc_errors(FakeVideoCapture):
    with pytest.raises(ArmbtError, match="no webcam at 3"):
        UVCCamera(3, capture_factory=FakeVideoCapture(opened=False))
    fake = FakeVideoCapture(fail_after=6)
    cam = UVCCamera(0, warmup_frames=5, capture_factory=fake)
    cam.capture()
    with pytest.raises(DriverFault, match="returned no frame"):
        cam.capture()
    cam.close()
    with pytest.raises(DriverFault, match="closed"):
        cam.capture()
    with pytest.raises(DriverFault):  # dies during warm-up: released, not leaked
        UVCCamera(0, capture_factory=(dead := FakeVideoCapture(fail_after=0)))
    assert dead.released


@pytest.mark.hardware
def test_hardware_webcam():
    devices = sorted(glob.glob("/dev/video*"))
    if not devices:
        pytest.skip("no webcam (/dev/video*) present")
    try:
        cam = open_camera("uvc:0")
    except ArmbtError as error:
        pytest.skip(f"webcam present but not usable: {error}")
    try:
        f = cam.capture()
        assert f.depth is None and f.rgb.shape == (cam.intrinsics.height, cam.intrinsics.width, 3)
    finally:
        cam.close()


# ------------------------------------------------------------------------------------- specs

@pytest.mark.parametrize("spec, parsed", [
    ("realsense", ("realsense", None, None)),
    ("realsense:f0000001", ("realsense", "f0000001", None)),
    ("uvc", ("uvc", None, None)),
    ("uvc:2", ("uvc", "2", None)),
    ("uvc:/dev/video4", ("uvc", "/dev/video4", None)),
    ("sim", ("sim", None, None)),
    ("recorded:frames", ("recorded", "frames", None)),
    ("recorded:/tmp/a/b:loop", ("recorded", "/tmp/a/b", "loop")),
    ("recorded:frames:hold", ("recorded", "frames", "hold")),
    ("Recorded:x:stop", ("recorded", "x", "stop")),
])
def test_parse_spec(spec, parsed):
    assert parse_spec(spec) == parsed


@pytest.mark.parametrize("spec", ["", "kinect", "recorded", "recorded:", "recorded::loop"])
def test_parse_spec_rejects(spec):
    with pytest.raises(UsageError):
        parse_spec(spec)


def test_default_camera_per_backend():
    assert default_camera_spec("sim") == "sim"
    assert default_camera_spec("rx200") == "realsense"


def test_sim_camera_needs_the_sim_backend():
    class _NoArm:
        pass

    rx = Backend(name="rx200", arm=_NoArm(), clock=ManualClock())
    with pytest.raises(ArmbtError, match="with the rx200 backend use realsense, uvc or recorded:DIR"):
        open_camera("sim", rx)


def test_backend_clock_is_used(tmp_path):
    from armbt.drivers.base import Frame
    from armbt.drivers.cameras import record

    k = Intrinsics(8, 6, 5.0, 5.0, 4.0, 3.0)
    frame = Frame(rgb=np.zeros((6, 8, 3), np.uint8), depth=np.ones((6, 8), np.float32), intrinsics=k, timestamp=9.0)

    class One:
        intrinsics = k

        def capture(self):
            return frame

    record(One(), tmp_path)
    rx = Backend(name="rx200", arm=None, clock=ManualClock(3.0))
    assert open_camera(f"recorded:{tmp_path}", rx).capture().timestamp == 3.0
    assert open_camera(f"recorded:{tmp_path}").capture().timestamp == 9.0


@pytest.mark.sim
def test_sim_spec_without_backend_owns_its_twin():
    pytest.importorskip("pybullet")
    cam = open_camera("sim", scene="event1-l1", seed=2, width=320, height=180)
    try:
        f = cam.capture()
        assert f.rgb.shape == (180, 320, 3) and f.depth.shape == (180, 320)
        assert cam.info().source == "sim" and cam.info().world_from_camera is not None
    finally:
        cam.close()
    cam.close()


def test_attach_camera_replaces_and_closes(tmp_path, monkeypatch):
    import sys

    from armbt.drivers.base import Frame
    from armbt.drivers.cameras import attach_camera, record

    k = Intrinsics(8, 6, 5.0, 5.0, 4.0, 3.0)
    frame = Frame(rgb=np.zeros((6, 8, 3), np.uint8), depth=None, intrinsics=k, timestamp=0.0)

    class One:
        intrinsics = k
        closed = False

        def capture(self):
            return frame

        def close(self):
            self.closed = True

    record(One(), tmp_path)
    old = One()
    backend = Backend(name="rx200", arm=None, clock=ManualClock(1.0), camera=old)
    cam = attach_camera(backend, f"recorded:{tmp_path}")
    assert backend.camera is cam and old.closed and cam.capture().timestamp == 1.0
    monkeypatch.setitem(sys.modules, "pyrealsense2", None)
    with pytest.raises(ArmbtError, match="armbt\\[realsense\\]"):
        attach_camera(Backend(name="rx200", arm=None, clock=ManualClock()))  # default for rx200: realsense


@pytest.mark.sim
def test_attach_camera_to_the_sim_keeps_its_own():
    sim = pytest.importorskip("armbt.drivers.sim")
    from armbt.drivers.cameras import attach_camera

    backend = sim.open_sim("event1-l1", seed=0, width=320, height=180)
    try:
        own = backend.camera
        assert attach_camera(backend) is own and backend.camera is own
    finally:
        backend.close()
