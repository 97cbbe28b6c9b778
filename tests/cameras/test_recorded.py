"""Recorded camera: frames -> disk -> replay gives identical arrays and intrinsics; hold / loop / stop;
directories written by other tools; the twin's frames replayed and detected like live ones."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
import yaml

from armbt.cli import main
from armbt.drivers.base import Frame, Intrinsics, ManualClock
from armbt.drivers.camera_info import CameraInfo, depth_to_png16, png16_to_depth, write_camera_info
from armbt.drivers.cameras import FrameWriter, RecordedCamera, open_camera, record
from armbt.errors import ArmbtError

K = Intrinsics(width=64, height=48, fx=55.0, fy=54.5, cx=31.5, cy=23.25)


def synthetic_frames(n=3, depth=True, seed=0):
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        rgb = rng.integers(0, 256, (K.height, K.width, 3), dtype=np.uint8)
        d = None
        if depth:
            d = rng.uniform(0.3, 1.2, (K.height, K.width)).astype(np.float32)
            d[rng.random(d.shape) < 0.05] = 0.0  # holes
        out.append(Frame(rgb=rgb, depth=d, intrinsics=K, timestamp=0.25 * i))
    return out


def quantised(depth, scale=0.001):
    return png16_to_depth(depth_to_png16(depth, scale), scale)


def test_round_trip_is_identical(tmp_path):
    frames = synthetic_frames()
    info = CameraInfo(intrinsics=K, distortion=(0.1, 0.0, 0.0, 0.0, 0.0), source="test", extra={"note": "x"})
    w = FrameWriter(tmp_path / "rec", info)
    for f in frames:
        w.write(f)
    cam = RecordedCamera(tmp_path / "rec")
    assert len(cam) == 3 and cam.intrinsics == K
    back = cam.info()
    assert back.distortion == info.distortion and back.source == "test" and back.extra == {"note": "x"}
    for f in frames:
        g = cam.capture()
        assert g.intrinsics == K and g.timestamp == f.timestamp
        assert g.rgb.dtype == np.uint8 and np.array_equal(g.rgb, f.rgb)
        assert g.depth.dtype == np.float32
        assert np.array_equal(g.depth, quantised(f.depth))  # bit-identical to what was stored
        assert np.max(np.abs(g.depth - f.depth)) <= 0.0005 + 1e-7  # within half a millimetre of live
        assert np.array_equal(g.depth == 0, f.depth == 0)  # holes stay holes


def test_files_are_the_documented_format(tmp_path):
    f = synthetic_frames(1)[0]
    record(_ListCamera([f]), tmp_path)
    rgb = cv2.imread(str(tmp_path / "000000_rgb.png"), cv2.IMREAD_UNCHANGED)
    assert rgb.shape == (48, 64, 3) and np.array_equal(rgb[:, :, ::-1], f.rgb)  # PNG stores BGR
    raw = cv2.imread(str(tmp_path / "000000_depth.png"), cv2.IMREAD_UNCHANGED)
    assert raw.dtype == np.uint16 and np.array_equal(raw, np.rint(f.depth * 1000).astype(np.uint16))  # mm
    index = yaml.safe_load((tmp_path / "frames.yaml").read_text())
    assert index == {"frames": [{"rgb": "000000_rgb.png", "depth": "000000_depth.png", "timestamp": 0.0}]}
    info = yaml.safe_load((tmp_path / "camera_info.yaml").read_text())
    assert info["width"] == 64 and info["fx"] == 55.0 and info["depth_scale"] == 0.001


class _ListCamera:
    def __init__(self, frames):
        self.frames = list(frames)
        self.intrinsics = frames[0].intrinsics

    def capture(self):
        return self.frames.pop(0)


def test_colour_only_frames(tmp_path):
    frames = synthetic_frames(2, depth=False)
    record(_ListCamera(frames), tmp_path, count=2)
    cam = open_camera(f"recorded:{tmp_path}")
    g = cam.capture()
    assert g.depth is None and np.array_equal(g.rgb, frames[0].rgb)
    assert not list(tmp_path.glob("*_depth.png"))


def test_hold_loop_stop(tmp_path):
    frames = synthetic_frames(2)
    record(_ListCamera(frames), tmp_path, count=2)
    marks = [f.rgb[0, 0].tolist() for f in frames]

    hold = open_camera(f"recorded:{tmp_path}")  # hold is the default
    assert [hold.capture().rgb[0, 0].tolist() for _ in range(4)] == [marks[0], marks[1], marks[1], marks[1]]
    loop = open_camera(f"recorded:{tmp_path}:loop")
    assert [loop.capture().rgb[0, 0].tolist() for _ in range(5)] == [marks[0], marks[1]] * 2 + [marks[0]]
    assert loop.last_index == 0
    stop = open_camera(f"recorded:{tmp_path}:stop")
    stop.capture(), stop.capture()
    with pytest.raises(ArmbtError, match="all 2 frames replayed"):
        stop.capture()
    stop.rewind()
    assert stop.capture().rgb[0, 0].tolist() == marks[0]


def test_captures_are_independent_copies(tmp_path):
    record(_ListCamera(synthetic_frames(1)), tmp_path)
    cam = RecordedCamera(tmp_path)
    a = cam.capture()
    a.rgb[:] = 0
    a.depth[:] = 0
    b = cam.capture()  # held frame, from the cache
    assert b.rgb.any() and b.depth.any()


def test_backend_clock_stamps_replayed_frames(tmp_path):
    record(_ListCamera(synthetic_frames(2)), tmp_path, count=2)
    clock = ManualClock(10.0)
    cam = open_camera(f"recorded:{tmp_path}", clock=clock)
    assert cam.capture().timestamp == 10.0
    clock.advance(0.5)
    assert cam.capture().timestamp == 10.5


def test_directory_without_index_replays_by_name(tmp_path):
    """Frames saved one by one (e.g. `armbt scene --image --depth --camera-info`) replay too."""
    frames = synthetic_frames(2)
    write_camera_info(tmp_path / "camera_info.yaml", CameraInfo(intrinsics=K))
    for i, f in enumerate(frames):
        cv2.imwrite(str(tmp_path / f"shot{i}.png"), f.rgb[:, :, ::-1])
        cv2.imwrite(str(tmp_path / f"shot{i}_depth.png"), depth_to_png16(f.depth))
    cam = RecordedCamera(tmp_path)
    assert len(cam) == 2
    for f in frames:
        g = cam.capture()
        assert np.array_equal(g.rgb, f.rgb) and np.array_equal(g.depth, quantised(f.depth))


def test_errors_are_clear(tmp_path):
    with pytest.raises(ArmbtError, match="no recording at"):
        open_camera(f"recorded:{tmp_path / 'nowhere'}")
    with pytest.raises(ArmbtError, match="has no camera_info.yaml"):
        open_camera(f"recorded:{tmp_path}")
    write_camera_info(tmp_path / "camera_info.yaml", CameraInfo(intrinsics=K))
    with pytest.raises(ArmbtError, match="holds no frames"):
        open_camera(f"recorded:{tmp_path}")
    (tmp_path / "frames.yaml").write_text("frames:\n  - {rgb: gone.png}\n")
    with pytest.raises(ArmbtError, match="gone.png is missing"):
        open_camera(f"recorded:{tmp_path}")
    other = tmp_path / "wrong_size"
    write_camera_info(other / "camera_info.yaml", CameraInfo(intrinsics=K)) if other.mkdir() is None else None
    cv2.imwrite(str(other / "a_rgb.png"), np.zeros((10, 10, 3), np.uint8))
    with pytest.raises(ArmbtError, match="is 10x10 but the camera info says 64x48"):
        RecordedCamera(other).capture()


def test_writer_refuses_to_clobber(tmp_path):
    record(_ListCamera(synthetic_frames(1)), tmp_path)
    with pytest.raises(ArmbtError, match="already holds a recording"):
        FrameWriter(tmp_path)
    record(_ListCamera(synthetic_frames(1, seed=5)), tmp_path, overwrite=True)
    assert len(RecordedCamera(tmp_path)) == 1


def test_writer_refuses_changed_intrinsics(tmp_path):
    f = synthetic_frames(1)[0]
    w = FrameWriter(tmp_path)
    w.write(f)
    other = Frame(rgb=f.rgb, depth=f.depth, intrinsics=Intrinsics(64, 48, 1.0, 1.0, 1.0, 1.0), timestamp=1.0)
    with pytest.raises(ArmbtError, match="camera info says"):
        w.write(other)


def test_capture_cli_copies_a_recording(tmp_path):
    frames = synthetic_frames(3)
    record(_ListCamera(frames), tmp_path / "a", count=3)
    assert main(["capture", "--camera", f"recorded:{tmp_path / 'a'}", "--out", str(tmp_path / "b"),
                 "--count", "3", "-q"]) == 0
    a, b = RecordedCamera(tmp_path / "a"), RecordedCamera(tmp_path / "b")
    for _ in range(3):
        fa, fb = a.capture(), b.capture()
        assert np.array_equal(fa.rgb, fb.rgb) and np.array_equal(fa.depth, fb.depth) and fa.timestamp == fb.timestamp
    assert main(["capture", "--camera", f"recorded:{tmp_path / 'a'}", "--out", str(tmp_path / "b")]) == 1


def test_capture_cli_usage_errors(tmp_path, capsys):
    assert main(["capture", "--camera", "kinect", "--out", str(tmp_path)]) == 2
    assert "unknown camera 'kinect'" in capsys.readouterr().err
    assert main(["capture", "--camera", "uvc", "--out", str(tmp_path), "--count", "0"]) == 2
    assert main(["capture", "--camera", "uvc", "--out", str(tmp_path), "--scene", "event1-l1"]) == 2
    assert "--scene and --seed are for --camera sim" in capsys.readouterr().err


# ------------------------------------------------------------------------------------ the twin

sim = pytest.importorskip("armbt.drivers.sim", reason="the PyBullet twin is not importable")


@pytest.mark.sim
def test_twin_frames_round_trip_through_capture(tmp_path):
    out = tmp_path / "twin"
    assert main(["capture", "--camera", "sim", "--scene", "event1-l2", "--seed", "4", "--out", str(out),
                 "--count", "2", "--interval", "0.25", "-q"]) == 0
    live = sim.open_sim("event1-l2", seed=4)
    try:
        lf = live.camera.capture()
        info = live.camera.info()
    finally:
        live.close()
    cam = open_camera(f"recorded:{out}")
    rf = cam.capture()
    assert cam.intrinsics == info.intrinsics == rf.intrinsics
    assert np.array_equal(cam.info().world_from_camera, info.world_from_camera)
    assert cam.info().source == "sim"
    assert np.array_equal(rf.rgb, lf.rgb)  # the twin is deterministic and PNG is lossless
    assert np.array_equal(rf.depth, quantised(lf.depth))
    assert np.max(np.abs(rf.depth - lf.depth)) <= 0.0005 + 1e-6
    assert [e["timestamp"] for e in cam.entries] == [0.0, 0.25]


DETECT_CHILD = r"""
import json, os, sys
import numpy as np
from armbt.drivers.cameras import open_camera, record
from armbt.drivers.sim import open_sim
from armbt.vision.blocks import detect_blocks
from armbt.vision.calibration import calibrate

out = sys.argv[1]
backend = open_sim("event1-l2", seed=7)
cam = open_camera("sim", backend)
assert cam is backend.camera  # the backend's own camera, same world
record(cam, out, count=1)
live = cam.capture()
backend.close()
replay = open_camera("recorded:" + out).capture()

def blocks(frame):
    ext = calibrate(frame.rgb, frame.intrinsics)
    return [[b.colour, b.size, int(b.level), [float(v) for v in b.position]]
            for b in detect_blocks(frame.rgb, frame.depth, frame.intrinsics, ext)]

print(json.dumps({"live": blocks(live), "replay": blocks(replay)}), flush=True)
os._exit(0)  # skip interpreter teardown: see the note in the test
"""


@pytest.mark.sim
def test_detect_on_replayed_twin_frames_matches_live(tmp_path):
    """Calibrate + detect on a live twin frame and on its replay give the same blocks.

    Runs in a child process that leaves with os._exit: in this environment a process that has run the
    twin and then the AprilTag calibration sometimes aborts in interpreter teardown ("corrupted size vs.
    prev_size", after all work is done), which would take the whole pytest run down with it.
    """
    import json
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-c", DETECT_CHILD, str(tmp_path / "rec")], capture_output=True,
                          text=True, timeout=240)
    assert proc.returncode == 0, proc.stderr[-2000:]
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    a, b = sorted(result["live"]), sorted(result["replay"])
    assert len(a) == len(b) == 6
    for x, y in zip(a, b):
        assert x[:3] == y[:3]  # colour, size, level
        assert np.allclose(x[3], y[3], atol=0.002)  # positions: only depth's mm quantisation differs
