"""Intel RealSense RGB-D camera (the L515 over the board; D4xx work too) on ``pyrealsense2``.

``pyrealsense2`` is an optional extra (``pip install 'armbt[realsense]'``); it is imported only when a
:class:`RealSenseCamera` is opened, so the rest of armbt never needs it.

The module has two halves:

* **pure conversion** (:func:`depth_to_metres`, :func:`colour_to_rgb`, :func:`intrinsics_from_rs`,
  :func:`camera_info_from_rs`, :func:`frame_from_arrays`): numpy arrays and plain attributes in, armbt types
  out. No device, testable on synthetic arrays.
* **the hardware boundary** (:class:`RealSenseCamera`): find the device, start colour + depth streams
  from the config (``armbt/data/realsense.yaml``), read the depth scale and the colour intrinsics from the
  device, align depth to colour with ``rs.align``, throw away the auto-exposure settle frames, and wait
  for every frame with a timeout -- an unplugged camera raises :class:`~armbt.errors.DriverFault`, it does
  not hang the run.
"""

from __future__ import annotations

import copy
import time
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from ...errors import ArmbtError, DriverFault
from ...yamlio import load_yaml
from ..base import Camera, Frame, Intrinsics
from ..camera_info import CameraInfo

MISSING_EXTRA = ("the realsense camera needs pyrealsense2, which is an optional extra: "
                 "pip install 'armbt[realsense]'")
NO_DEVICE = ("no RealSense device found: is the camera plugged into a USB 3 port (and not opened by "
             "another program such as realsense-viewer)? On Linux the udev rules from librealsense are needed")


# ----------------------------------------------------------------------------------------- config

def default_config() -> dict:
    """The packaged stream settings (``armbt/data/realsense.yaml``) as a dict."""
    text = resources.files("armbt").joinpath("data/realsense.yaml").read_text()
    return load_yaml(text, source="armbt/data/realsense.yaml")


def load_config(source: str | Path | dict | None = None) -> dict:
    """Stream settings: the packaged defaults, overridden key by key by a YAML file or a dict."""
    cfg = default_config()
    if source is None:
        return cfg
    if isinstance(source, dict):
        data, where = source, "<config>"
    else:
        where = str(source)
        data = load_yaml(source, what="RealSense config")
    if not isinstance(data, dict):
        raise ArmbtError(f"{where}: a RealSense config is a YAML mapping (color, depth, settle_frames, ...)")
    unknown = set(data) - set(cfg)
    if unknown:
        raise ArmbtError(f"{where}: unknown RealSense config keys {sorted(unknown)} (known: {sorted(cfg)})")
    for key, value in data.items():
        if isinstance(cfg.get(key), dict) and isinstance(value, dict):
            merged = copy.deepcopy(cfg[key])
            merged.update(value)
            cfg[key] = merged
        else:
            cfg[key] = value
    if cfg.get("align_to", "color") != "color":
        raise ArmbtError(f"{where}: align_to must be 'color' (armbt's depth is aligned to the colour image)")
    for stream in ("color", "depth"):
        if not isinstance(cfg[stream], dict):
            raise ArmbtError(f"{where}: {stream} is a mapping (width, height, fps, ...)")
        for k in ("width", "height", "fps"):
            if not isinstance(cfg[stream].get(k), int) or cfg[stream][k] <= 0:
                raise ArmbtError(f"{where}: {stream}.{k} must be a positive integer")
    if cfg["color"].get("format", "rgb8") not in ("rgb8", "bgr8"):
        raise ArmbtError(f"{where}: color.format must be rgb8 or bgr8")
    return cfg


# -------------------------------------------------------------------------------- pure conversion

def depth_to_metres(raw: np.ndarray, depth_scale: float) -> np.ndarray:
    """Raw z16 depth (device units) -> float32 metres; 0 stays 0 (no return)."""
    raw = np.asarray(raw)
    if raw.ndim != 2:
        raise ArmbtError(f"a depth image is (H, W), got shape {raw.shape}")
    if not depth_scale > 0:
        raise ArmbtError(f"depth scale must be positive, got {depth_scale}")
    return (raw.astype(np.float32) * np.float32(depth_scale)).astype(np.float32)


def colour_to_rgb(image: np.ndarray, fmt: str = "rgb8") -> np.ndarray:
    """A colour stream buffer (H, W, 3) uint8 in ``fmt`` -> a contiguous RGB copy."""
    image = np.asarray(image)
    if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
        raise ArmbtError(f"a colour image is (H, W, 3) uint8, got {image.shape} {image.dtype}")
    if fmt == "bgr8":
        image = image[:, :, ::-1]
    elif fmt != "rgb8":
        raise ArmbtError(f"unsupported colour format {fmt!r} (rgb8 or bgr8)")
    return np.ascontiguousarray(image)


def intrinsics_from_rs(intr: Any) -> Intrinsics:
    """``rs.intrinsics`` (width, height, fx, fy, ppx, ppy) -> :class:`Intrinsics`."""
    return Intrinsics(width=int(intr.width), height=int(intr.height), fx=float(intr.fx), fy=float(intr.fy),
                      cx=float(intr.ppx), cy=float(intr.ppy))


def camera_info_from_rs(intr: Any, depth_scale: float, *, device_name: str = "", serial: str = "",
                        aligned: bool = True) -> CameraInfo:
    """Colour intrinsics + depth scale of a device -> the camera-info record (``source: l515`` etc.).

    RealSense's ``brown_conrady`` coefficients are OpenCV's (k1, k2, p1, p2, k3); other models are kept
    in ``extra['distortion_model']`` so a reader can tell. The depth scale written is the PNG's
    (0.001: a recording stores millimetres), the device's own goes to ``extra['device_depth_scale']``.
    """
    coeffs = tuple(float(c) for c in (list(getattr(intr, "coeffs", ())) + [0.0] * 5)[:5])
    model = getattr(intr, "model", None)
    model_name = str(model).split(".")[-1] if model is not None else "none"
    source = _source_name(device_name)
    extra = {"distortion_model": model_name, "device_depth_scale": float(depth_scale)}
    if device_name:
        extra["device"] = device_name
    if serial:
        extra["serial"] = str(serial)
    return CameraInfo(intrinsics=intrinsics_from_rs(intr), distortion=coeffs, depth_scale=0.001,
                      depth_aligned=bool(aligned), source=source, extra=extra)


def _source_name(device_name: str) -> str:
    for token in str(device_name).split():
        if token.upper().startswith(("L5", "D4", "D5")):
            return token.lower()
    return "realsense"


def frame_from_arrays(colour: np.ndarray, depth_raw: np.ndarray, intrinsics: Intrinsics, depth_scale: float,
                      timestamp: float, colour_format: str = "rgb8") -> Frame:
    """One aligned colour + raw depth pair -> a :class:`Frame` (RGB uint8, depth float32 metres).

    Refuses a depth image that is not aligned to the colour one (different size) or a colour image
    whose size disagrees with the intrinsics.
    """
    rgb = colour_to_rgb(colour, colour_format)
    depth = depth_to_metres(depth_raw, depth_scale)
    if depth.shape != rgb.shape[:2]:
        raise ArmbtError(f"depth {depth.shape[1]}x{depth.shape[0]} is not aligned to colour "
                         f"{rgb.shape[1]}x{rgb.shape[0]}")
    if (rgb.shape[1], rgb.shape[0]) != (intrinsics.width, intrinsics.height):
        raise ArmbtError(f"colour image is {rgb.shape[1]}x{rgb.shape[0]} but the intrinsics say "
                         f"{intrinsics.width}x{intrinsics.height}")
    return Frame(rgb=rgb, depth=depth, intrinsics=intrinsics, timestamp=float(timestamp))


# --------------------------------------------------------------------------- the hardware boundary

def import_pyrealsense2():
    """The ``pyrealsense2`` module, or an :class:`ArmbtError` that says how to install it."""
    try:
        import pyrealsense2 as rs  # noqa: PLC0415
    except ImportError:
        raise ArmbtError(MISSING_EXTRA) from None
    if not hasattr(rs, "pipeline"):  # the package nests the module on some platforms
        rs = getattr(rs, "pyrealsense2", rs)
    return rs


def list_devices() -> list[dict]:
    """Connected RealSense devices as ``{"name", "serial"}`` dicts (needs the extra)."""
    rs = import_pyrealsense2()
    out = []
    for dev in rs.context().query_devices():
        out.append({"name": _info(rs, dev, "name"), "serial": _info(rs, dev, "serial_number")})
    return out


def _info(rs, dev, field: str) -> str:
    try:
        return str(dev.get_info(getattr(rs.camera_info, field)))
    except Exception:  # noqa: BLE001 -- a device that cannot report a field still counts
        return ""


class RealSenseCamera(Camera):
    """Colour + depth aligned to colour from a RealSense device.

    ``config``: a path or dict overriding ``armbt/data/realsense.yaml``; ``serial`` picks one device;
    ``clock`` (the backend's) stamps frames -- without it frames carry seconds since the camera opened.
    The device timestamp (ms, the camera's own clock) of the last frame is ``last_device_timestamp``.
    """

    def __init__(self, config: str | Path | dict | None = None, *, serial: str | None = None, clock=None):
        self.config = load_config(config)
        if serial:
            self.config["serial"] = str(serial)
        self.clock = clock
        self._rs = rs = import_pyrealsense2()
        self._t0 = time.monotonic()
        self.last_device_timestamp: float | None = None
        self._pipeline = None
        self.timeout_ms = int(self.config.get("timeout_ms", 2000))

        devices = list_devices()
        if not devices:
            raise ArmbtError(NO_DEVICE)
        wanted = self.config.get("serial")
        if wanted:
            match = [d for d in devices if d["serial"] == str(wanted)]
            if not match:
                found = ", ".join(f"{d['name']} {d['serial']}" for d in devices)
                raise ArmbtError(f"no RealSense with serial {wanted} (found: {found})")
            device = match[0]
        else:
            device = devices[0]

        c, d = self.config["color"], self.config["depth"]
        rs_config = rs.config()
        if device["serial"]:
            rs_config.enable_device(device["serial"])
        rs_config.enable_stream(rs.stream.color, c["width"], c["height"], getattr(rs.format, c.get("format", "rgb8")),
                                c["fps"])
        rs_config.enable_stream(rs.stream.depth, d["width"], d["height"], getattr(rs.format, d.get("format", "z16")),
                                d["fps"])
        pipeline = rs.pipeline()
        try:
            profile = pipeline.start(rs_config)
        except RuntimeError as error:
            raise ArmbtError(f"cannot start the RealSense {device['name']} {device['serial']} with colour "
                             f"{c['width']}x{c['height']}@{c['fps']} and depth {d['width']}x{d['height']}@{d['fps']}: "
                             f"{error} (check the modes in the camera config)") from None
        self._pipeline = pipeline
        try:
            dev = profile.get_device()
            self._apply_options(dev, self.config.get("options") or {})
            self.depth_scale = float(dev.first_depth_sensor().get_depth_scale())
            stream = profile.get_stream(rs.stream.color).as_video_stream_profile()
            rs_intr = stream.get_intrinsics()
            self.intrinsics = intrinsics_from_rs(rs_intr)
            self._info = camera_info_from_rs(rs_intr, self.depth_scale, device_name=device["name"],
                                             serial=device["serial"], aligned=True)
            self._align = rs.align(rs.stream.color)
            for _ in range(int(self.config.get("settle_frames", 0))):
                self._wait()
        except BaseException:
            self.close()
            raise

    def _apply_options(self, dev, options: dict) -> None:
        rs = self._rs
        sensors = {"depth": dev.first_depth_sensor()}
        try:
            sensors["color"] = dev.first_color_sensor()
        except (RuntimeError, AttributeError):
            pass
        for sensor_name, opts in options.items():
            if not opts:
                continue
            sensor = sensors.get(sensor_name)
            if sensor is None:
                raise ArmbtError(f"RealSense config options: no {sensor_name!r} sensor (depth or color)")
            for name, value in opts.items():
                option = getattr(rs.option, name, None)
                if option is None:
                    raise ArmbtError(f"RealSense config options: unknown option {name!r}")
                if sensor.supports(option):
                    sensor.set_option(option, float(value))

    def _wait(self):
        try:
            return self._pipeline.wait_for_frames(self.timeout_ms)
        except RuntimeError as error:
            raise DriverFault(f"the RealSense sent no frame within {self.timeout_ms} ms (unplugged or USB "
                              f"bandwidth lost?): {error}") from None

    def info(self) -> CameraInfo:
        return copy.deepcopy(self._info)

    def capture(self) -> Frame:
        if self._pipeline is None:
            raise DriverFault("the RealSense camera is closed")
        frames = self._wait()
        try:
            aligned = self._align.process(frames)
            colour, depth = aligned.get_color_frame(), aligned.get_depth_frame()
        except RuntimeError as error:
            raise DriverFault(f"RealSense frame alignment failed: {error}") from None
        if not colour or not depth:
            raise DriverFault("the RealSense delivered a frame set without colour or depth")
        self.last_device_timestamp = float(colour.get_timestamp())
        stamp = self.clock.now() if self.clock is not None else time.monotonic() - self._t0
        return frame_from_arrays(np.asanyarray(colour.get_data()), np.asanyarray(depth.get_data()),
                                 self.intrinsics, self.depth_scale, stamp,
                                 self.config["color"].get("format", "rgb8"))

    def close(self) -> None:
        pipeline, self._pipeline = self._pipeline, None
        if pipeline is not None:
            try:
                pipeline.stop()
            except RuntimeError:
                pass
