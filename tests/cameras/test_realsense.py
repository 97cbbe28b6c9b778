"""RealSense backend: conversion on synthetic frames, the device boundary through a fake pyrealsense2,
the missing-extra / no-device / unplugged messages, and hardware tests that need a real device."""

from __future__ import annotations

import sys
from types import SimpleNamespace

import numpy as np
import pytest

from armbt.cli import main
from armbt.drivers.base import Intrinsics, ManualClock
from armbt.drivers.camera_info import read_camera_info, write_camera_info
from armbt.drivers.cameras import open_camera
from armbt.drivers.cameras import realsense as rsmod
from armbt.errors import ArmbtError, DriverFault

# ------------------------------------------------------------------------------ pure conversion

def test_depth_to_metres_uses_the_device_scale():
    raw = np.array([[0, 4000], [1, 65535]], np.uint16)
    d = rsmod.depth_to_metres(raw, 0.00025)  # the L515's unit: 0.25 mm
    assert d.dtype == np.float32
    assert d[0, 0] == 0.0  # no return stays 0
    assert d[0, 1] == pytest.approx(1.0)
    assert d[1, 0] == pytest.approx(0.00025)
    assert d[1, 1] == pytest.approx(65535 * 0.00025)
    assert rsmod.depth_to_metres(raw, 0.001)[0, 1] == pytest.approx(4.0)  # D4xx: mm


def test_depth_to_metres_rejects_bad_input():
    with pytest.raises(ArmbtError):
        rsmod.depth_to_metres(np.zeros((2, 2, 1), np.uint16), 0.001)
    with pytest.raises(ArmbtError):
        rsmod.depth_to_metres(np.zeros((2, 2), np.uint16), 0.0)


def test_colour_to_rgb_converts_bgr_and_copies():
    bgr = np.zeros((2, 3, 3), np.uint8)
    bgr[..., 0] = 255  # blue
    rgb = rsmod.colour_to_rgb(bgr, "bgr8")
    assert rgb[0, 0].tolist() == [0, 0, 255] and rgb.flags["C_CONTIGUOUS"]
    assert rsmod.colour_to_rgb(bgr, "rgb8")[0, 0].tolist() == [255, 0, 0]
    with pytest.raises(ArmbtError):
        rsmod.colour_to_rgb(bgr, "yuyv")


def test_intrinsics_and_camera_info_from_the_device_record(tmp_path):
    intr = SimpleNamespace(width=1280, height=720, fx=912.5, fy=911.0, ppx=648.25, ppy=361.75,
                           coeffs=[0.1, -0.2, 0.001, 0.002, 0.05], model="distortion.brown_conrady")
    k = rsmod.intrinsics_from_rs(intr)
    assert k == Intrinsics(1280, 720, 912.5, 911.0, 648.25, 361.75)
    info = rsmod.camera_info_from_rs(intr, 0.00025, device_name="Intel RealSense L515", serial="f001")
    assert info.source == "l515" and info.depth_aligned
    assert info.distortion == (0.1, -0.2, 0.001, 0.002, 0.05)
    assert info.depth_scale == 0.001  # the recording's PNG scale (mm), not the device's
    assert info.extra["device_depth_scale"] == 0.00025 and info.extra["distortion_model"] == "brown_conrady"
    # it is the shared camera-info format: written and read back unchanged
    write_camera_info(tmp_path / "cam.yaml", info)
    back = read_camera_info(tmp_path / "cam.yaml")
    assert back.intrinsics == k and back.distortion == info.distortion and back.extra == info.extra


def test_frame_from_arrays_checks_alignment():
    k = Intrinsics(4, 3, 1.0, 1.0, 2.0, 1.0)
    rgb = np.zeros((3, 4, 3), np.uint8)
    f = rsmod.frame_from_arrays(rgb, np.full((3, 4), 2000, np.uint16), k, 0.0005, 1.5)
    assert f.depth.dtype == np.float32 and np.allclose(f.depth, 1.0) and f.timestamp == 1.5
    with pytest.raises(ArmbtError, match="not aligned"):
        rsmod.frame_from_arrays(rgb, np.zeros((4, 4), np.uint16), k, 0.001, 0.0)
    with pytest.raises(ArmbtError, match="intrinsics"):
        rsmod.frame_from_arrays(np.zeros((6, 8, 3), np.uint8), np.zeros((6, 8), np.uint16), k, 0.001, 0.0)


def test_config_defaults_and_overrides(tmp_path):
    cfg = rsmod.load_config()
    assert (cfg["color"]["width"], cfg["color"]["height"]) == (1280, 720)
    assert cfg["align_to"] == "color" and cfg["settle_frames"] > 0 and cfg["timeout_ms"] > 0
    over = rsmod.load_config({"depth": {"width": 640, "height": 480}, "settle_frames": 3})
    assert over["depth"]["width"] == 640 and over["depth"]["fps"] == 30 and over["settle_frames"] == 3
    (tmp_path / "bad.yaml").write_text("colour: {width: 1}\n")
    with pytest.raises(ArmbtError, match="unknown RealSense config keys"):
        rsmod.load_config(tmp_path / "bad.yaml")
    with pytest.raises(ArmbtError, match="positive integer"):
        rsmod.load_config({"color": {"width": 0}})
    with pytest.raises(ArmbtError, match="align_to"):
        rsmod.load_config({"align_to": "depth"})


# --------------------------------------------------------------- the device through a fake module

def test_camera_reads_intrinsics_scale_and_aligns(fake_rs):
    clock = ManualClock(2.0)
    cam = open_camera("realsense", clock=clock, config={"settle_frames": 5, "timeout_ms": 750})
    try:
        cfg = fake_rs.started[0]
        assert cfg.device == "f0000001"
        assert cfg.streams["stream.color"] == (1280, 720, "rgb8", 30)
        assert cfg.streams["stream.depth"] == (1024, 768, "z16", 30)
        assert fake_rs.aligned_to == ["stream.color"]
        assert fake_rs.waits == 5  # the settle frames were thrown away
        assert cam.depth_scale == 0.00025
        assert cam.intrinsics == Intrinsics(1280, 720, 912.5, 911.0, 648.25, 361.75)
        frame = cam.capture()
        assert fake_rs.waits == 6 and set(fake_rs.timeouts) == {750}
        assert frame.rgb.shape == (720, 1280, 3) and frame.rgb.dtype == np.uint8
        assert np.array_equal(frame.rgb, fake_rs.colour("rgb8"))
        assert frame.depth.shape == (720, 1280) and frame.depth.dtype == np.float32
        assert np.allclose(frame.depth, fake_rs.aligned_depth().astype(np.float32) * np.float32(0.00025))
        assert frame.depth[0, 0] == 0.0
        assert frame.timestamp == 2.0 and frame.intrinsics == cam.intrinsics
        assert cam.last_device_timestamp == pytest.approx(1000.0 + 33.3 * 6)
        info = cam.info()
        assert info.source == "l515" and info.extra["serial"] == "f0000001"
        assert fake_rs.options_set[("color", "enable_auto_exposure")] == 1.0
    finally:
        cam.close()
    assert fake_rs.stopped == 1
    cam.close()  # twice is fine
    assert fake_rs.stopped == 1


def test_bgr_stream_is_converted(fake_rs):
    cam = open_camera("realsense", config={"color": {"format": "bgr8"}, "settle_frames": 0})
    try:
        assert np.array_equal(cam.capture().rgb, fake_rs.colour("rgb8"))
    finally:
        cam.close()


def test_serial_selects_the_device(fake_rs):
    fake_rs.devices.append(SimpleNamespace(name="Intel RealSense D435", serial="d435x"))
    cam = open_camera("realsense:d435x", config={"settle_frames": 0})
    cam.close()
    assert fake_rs.started[-1].device == "d435x"
    with pytest.raises(ArmbtError, match=r"no RealSense with serial nope \(found: Intel RealSense L515 f0000001"):
        open_camera("realsense:nope")


def test_unplugged_mid_run_raises_instead_of_hanging(fake_rs):
    cam = open_camera("realsense", config={"settle_frames": 2, "timeout_ms": 100})
    cam.capture()
    fake_rs.fail_after = fake_rs.waits  # the cable comes out
    with pytest.raises(DriverFault, match="no frame within 100 ms"):
        cam.capture()
    assert fake_rs.timeouts[-1] == 100
    cam.close()
    with pytest.raises(DriverFault, match="closed"):
        cam.capture()


def test_unplugged_during_settle_stops_the_pipeline(fake_rs):
    fake_rs.fail_after = 1
    with pytest.raises(DriverFault):
        open_camera("realsense", config={"settle_frames": 3})
    assert fake_rs.stopped == 1


def test_no_device_message(fake_rs):
    fake_rs.devices.clear()
    with pytest.raises(ArmbtError) as info:
        open_camera("realsense")
    assert str(info.value) == rsmod.NO_DEVICE
    assert "no RealSense device found" in str(info.value)


def test_missing_extra_message(monkeypatch):
    monkeypatch.setitem(sys.modules, "pyrealsense2", None)  # import raises ImportError
    with pytest.raises(ArmbtError) as info:
        open_camera("realsense")
    assert "pip install 'armbt[realsense]'" in str(info.value)


def test_missing_extra_from_the_cli_is_one_line(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "pyrealsense2", None)
    assert main(["capture", "--camera", "realsense", "--out", str(tmp_path / "rec")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"armbt capture: error: {rsmod.MISSING_EXTRA}"]


def test_capture_cli_records_the_fake_device(fake_rs, tmp_path):
    out = tmp_path / "rec"
    assert main(["capture", "--camera", "realsense", "--out", str(out), "--count", "2", "-q"]) == 0
    replay = open_camera(f"recorded:{out}")
    f = replay.capture()
    assert replay.info().source == "l515" and replay.intrinsics == Intrinsics(1280, 720, 912.5, 911.0, 648.25, 361.75)
    assert np.array_equal(f.rgb, fake_rs.colour("rgb8"))
    # stored in mm: within half a millimetre of the device's 0.25 mm units
    live = fake_rs.aligned_depth().astype(np.float32) * np.float32(0.00025)
    assert np.max(np.abs(f.depth - live)) <= 0.0005 + 1e-6


# ------------------------------------------------------------------------------- real hardware

def _real_device_or_skip():
    try:
        import pyrealsense2  # noqa: F401
    except ImportError:
        pytest.skip("pyrealsense2 is not installed (pip install 'armbt[realsense]')")
    try:
        devices = rsmod.list_devices()
    except Exception as error:  # noqa: BLE001
        pytest.skip(f"cannot query RealSense devices: {error}")
    if not devices:
        pytest.skip("no RealSense device connected")
    return devices


@pytest.mark.hardware
def test_hardware_capture_is_aligned_and_metric():
    _real_device_or_skip()
    cam = open_camera("realsense")
    try:
        frame = cam.capture()
        k = cam.intrinsics
        assert frame.rgb.shape == (k.height, k.width, 3) and frame.depth.shape == (k.height, k.width)
        valid = frame.depth[frame.depth > 0]
        assert valid.size > 0.5 * frame.depth.size
        assert 0.2 < float(np.median(valid)) < 3.0  # a tabletop, metres
        assert 600 < k.fx < 1200 and 0.3 * k.width < k.cx < 0.7 * k.width
    finally:
        cam.close()


@pytest.mark.hardware
def test_hardware_capture_cli_round_trip(tmp_path):
    _real_device_or_skip()
    assert main(["capture", "--camera", "realsense", "--out", str(tmp_path / "rec"), "--count", "3", "-q"]) == 0
    assert len(open_camera(f"recorded:{tmp_path / 'rec'}")) == 3
