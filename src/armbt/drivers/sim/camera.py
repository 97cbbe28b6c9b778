"""The overhead RGB-D camera of the sim (like the L515 over the real board).

Rendered by PyBullet's TinyRenderer (works headless). Intrinsics are exact for the render
(DESIGN.md, verified): ``fx = fy = (H/2) / tan(fovy/2)``, ``cx = W/2``, ``cy = H/2 - 1``; depth is
metric, ``z = far*near / (far - (far - near) d)``, aligned to colour by construction. Default
1280x720 with ``fx = fy = 900`` (fovy 43.6 deg) from 1.0 m above the board centre, looking straight
down with image up = world +y (image right = world +x).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

import numpy as np

from ..base import Camera, Frame, Intrinsics
from ..camera_info import CameraInfo


LIGHT_DIRECTION = (0.4, -0.3, 1.0)
RENDERERS = ("opencv", "tiny")
DEFAULT_RENDERER = "opencv"


@dataclass
class CameraConfig:
    width: int = 1280
    height: int = 720
    fy_at_720: float = 900.0  # focal length for a 720-row image; scales with height (same field of view)
    eye: tuple[float, float, float] = (0.0, 0.15, 1.0)
    target: tuple[float, float, float] = (0.0, 0.15, 0.0)
    up: tuple[float, float, float] = (0.0, 1.0, 0.0)
    near: float = 0.1
    far: float = 2.5
    depth_noise: float = 0.0  # metres, std dev of Gaussian noise on depth
    rgb_noise: float = 0.0  # std dev of Gaussian noise on 0-255 colour
    seed: int = 0
    shadows: bool = False  # tiny renderer only
    #: this run's camera errors (a :class:`~armbt.drivers.sim.realism.RealismDraw`), None = ideal
    realism: object = None
    #: "opencv" (numpy/OpenCV rasteriser, raster.py, ~100x faster) or "tiny" (PyBullet's TinyRenderer);
    #: the default can be overridden with the ARMBT_SIM_RENDERER environment variable
    renderer: str = field(default_factory=lambda: os.environ.get("ARMBT_SIM_RENDERER", DEFAULT_RENDERER))

    @property
    def fovy_deg(self) -> float:
        return math.degrees(2.0 * math.atan(360.0 / self.fy_at_720))


def look_at(eye, target, up) -> np.ndarray:
    """world_from_camera (4x4) in the OpenCV convention: x right, y down, z forward."""
    eye, target, up = (np.asarray(v, dtype=float) for v in (eye, target, up))
    z = target - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, up)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, y, z, eye
    return T


class SimCamera(Camera):
    def __init__(self, world, config: CameraConfig | None = None, clock=None):
        self.world = world
        self.config = config or CameraConfig()
        self.clock = clock
        self._rng = np.random.default_rng(self.config.seed)
        self._setup()

    def _setup(self) -> None:
        c, p = self.config, self.world.p
        if c.renderer not in RENDERERS:
            raise ValueError(f"sim camera renderer {c.renderer!r}: one of {', '.join(RENDERERS)}")
        W, H = int(c.width), int(c.height)
        f = c.fy_at_720 * H / 720.0
        fovy = math.degrees(2.0 * math.atan((H / 2.0) / f))
        self.intrinsics = Intrinsics(width=W, height=H, fx=f, fy=f, cx=W / 2.0, cy=H / 2.0 - 1.0)
        self.view = p.computeViewMatrix(c.eye, c.target, c.up)
        self.proj = p.computeProjectionMatrixFOV(fovy, W / H, c.near, c.far)
        self.world_from_camera = look_at(c.eye, c.target, c.up)
        self._raster = None

    def set_resolution(self, width: int, height: int) -> None:
        """Render at another size from now on (same field of view: fx scales with height)."""
        self.config.width, self.config.height = int(width), int(height)
        self._setup()

    def info(self) -> CameraInfo:
        return CameraInfo(intrinsics=self.intrinsics, depth_scale=0.001, source="sim",
                          world_from_camera=self.world_from_camera.copy())

    def render(self) -> tuple[np.ndarray, np.ndarray]:
        """(rgb uint8 HxWx3, depth float32 HxW metres) of the world as it is now, noise included."""
        c = self.config
        if c.renderer == "opencv":
            if self._raster is None:
                from .raster import FastRenderer

                self._raster = FastRenderer(self.world, self, light_direction=LIGHT_DIRECTION)
            rgb, depth = self._raster.render()
        else:
            rgb, depth = self._render_tiny()
        if c.depth_noise > 0:
            depth = np.where(depth > 0, depth + self._rng.normal(0, c.depth_noise, depth.shape).astype(np.float32),
                             0).astype(np.float32)
        if c.rgb_noise > 0:
            rgb = np.clip(rgb + self._rng.normal(0, c.rgb_noise, rgb.shape), 0, 255).astype(np.uint8)
        return rgb, depth

    def _render_tiny(self) -> tuple[np.ndarray, np.ndarray]:
        c, p = self.config, self.world.p
        W, H = self.intrinsics.width, self.intrinsics.height
        _, _, rgba, zbuf, _ = p.getCameraImage(
            W, H, self.view, self.proj, shadow=int(c.shadows), lightDirection=list(LIGHT_DIRECTION),
            renderer=p.ER_TINY_RENDERER, flags=p.ER_NO_SEGMENTATION_MASK, physicsClientId=self.world.client)
        rgb = np.asarray(rgba, dtype=np.uint8).reshape(H, W, 4)[:, :, :3].copy()
        d = np.asarray(zbuf, dtype=np.float32).reshape(H, W)
        near, far = c.near, c.far
        depth = (far * near / (far - (far - near) * d)).astype(np.float32)
        depth[d >= 1.0] = 0.0  # nothing within range
        return rgb, depth

    def capture(self) -> Frame:
        rgb, depth = self.render()
        stamp = self.clock.now() if self.clock is not None else self.world.time
        return Frame(rgb=rgb, depth=depth, intrinsics=self.intrinsics, timestamp=stamp)

    def project(self, points) -> np.ndarray:
        """World points (N, 3) -> pixel coordinates (N, 2) with the reported intrinsics (ground truth)."""
        P = np.atleast_2d(np.asarray(points, dtype=float))
        T = np.linalg.inv(self.world_from_camera)
        pc = P @ T[:3, :3].T + T[:3, 3]
        k = self.intrinsics
        return np.stack([k.fx * pc[:, 0] / pc[:, 2] + k.cx, k.fy * pc[:, 1] / pc[:, 2] + k.cy], axis=1)
