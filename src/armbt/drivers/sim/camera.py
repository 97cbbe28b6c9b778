"""The overhead RGB-D camera of the sim (like the L515 over the real board).

Rendered by PyBullet's TinyRenderer (works headless). Intrinsics are exact for the render
(PyBullet's projection, checked in tests/sim): ``fx = fy = (H/2) / tan(fovy/2)``, ``cx = W/2``,
``cy = H/2 - 1``; depth is
metric, ``z = far*near / (far - (far - near) d)``, aligned to colour by construction. Default
1280x720 with ``fx = fy = 900`` (fovy 43.6 deg) from 1.0 m above the board centre, looking straight
down with image up = world +y (image right = world +x).

Camera errors of a realism profile (``CameraConfig.realism``, a
:class:`~armbt.drivers.sim.realism.RealismDraw`) live below the :class:`Camera` interface: the frame
is rendered with the *true* intrinsics (the reported ones scaled by ``focal_scale`` and shifted by
``principal_shift``) while :attr:`SimCamera.intrinsics` and :meth:`SimCamera.info` keep reporting the
nominal ones -- as a camera whose unit differs from its data sheet. See :class:`CameraErrorModel`.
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
    #: False: a colour-only camera (a webcam): frames carry no depth
    depth: bool = True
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


class CameraErrorModel:
    """A realism draw's per-frame camera errors on a rendered (true) frame, in the order a sensor makes
    them: depth noise growing with distance squared, holes near depth edges, colour gain.

    * **holes**: of the pixels within 2 px of a depth jump > 10 mm (block sides, the board's edge, the
      arm), a fraction ``depth_holes`` reads 0 (no return), found on the noise-free depth;
    * **noise**: Gaussian, sigma = ``depth_noise_mm`` x (z / 0.6 m)^2 per pixel;
    * **gain**: R, G, B multiplied by ``colour_gains`` (rounded, clipped to 0..255).

    Every frame's draws come from ``(noise_seed, frame number)``: the same run seed gives the same
    frames, and one frame's draws do not depend on how many pixels an earlier one had.
    """

    EDGE_JUMP = 0.010  # m: a depth step this large is an edge (a real ToF sensor's mixed pixels)
    EDGE_REACH = 2  # px either side of the step
    NOISE_REFERENCE = 0.6  # m: the distance at which depth_noise_mm is the sigma

    def __init__(self, draw):
        self.draw = draw
        self.frames = 0

    def apply(self, rgb: np.ndarray, depth: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(rgb, depth) with this frame's errors: :meth:`apply_colour` and :meth:`apply_depth`."""
        return self.apply_colour(rgb), self.apply_depth(depth)

    def colour_table(self) -> np.ndarray | None:
        """The gains as a (256, 3) uint8 lookup table, a level per channel (None: all gains are 1)."""
        gains = np.asarray(self.draw.colour_gains, dtype=np.float32)
        return self.gain_table(gains) if np.any(gains != 1.0) else None

    def apply_colour(self, rgb: np.ndarray) -> np.ndarray:
        """The frame's colour with the gains (the same frame where they are all 1)."""
        import cv2

        table = self.colour_table()
        return rgb if table is None else cv2.LUT(np.ascontiguousarray(rgb), table[:, None, :])

    def apply_depth(self, depth: np.ndarray) -> np.ndarray:
        """This frame's depth errors (noise, then holes) on the renderer's float32 H x W metres; the next
        call is the next frame.

        The arithmetic is the formula of the class text, written in place (one noise buffer, no
        temporaries a frame): every operation rounds as the plain float32 expression does, so the frames
        are the same to the bit."""
        errors = self.draw.camera
        rng = np.random.default_rng([int(self.draw.noise_seed), self.frames])
        self.frames += 1
        if errors.depth_noise_mm > 0:  # (drawn first: the same noise with or without holes)
            noise = self.standard_noise(rng, depth.shape)
            out = np.divide(depth, self.NOISE_REFERENCE)  # sigma = depth_noise_mm / 1000 * (depth / 0.6) ** 2
            np.square(out, out=out)
            np.multiply(out, float(errors.depth_noise_mm) / 1000.0, out=out)
            np.multiply(out, noise, out=out)  # (sigma x noise: the product noise x sigma is, to the bit)
            np.add(out, depth, out=out)
            np.maximum(out, 1e-4, out=out)
        else:
            out = depth.astype(np.float32, copy=True)
        if errors.depth_holes > 0:
            at = np.flatnonzero(self.near_edges(depth))  # (draws only for the few % of pixels at an edge)
            hole = rng.random(len(at)) < errors.depth_holes
            out.reshape(-1)[at[hole]] = 0.0
        np.copyto(out, 0.0, where=~(depth > 0))  # no return stays no return (NaN included)
        return out

    def standard_noise(self, rng: np.random.Generator, shape) -> np.ndarray:
        """The frame's standard normal draws (float32), one a pixel, from the frame's generator."""
        return rng.standard_normal(shape, dtype=np.float32)

    @staticmethod
    def gain_table(gains) -> np.ndarray:
        """(256, 3) uint8: each level times each channel's gain (float32), rounded and clipped to 0..255."""
        levels = np.arange(256, dtype=np.float32)[:, None] * np.asarray(gains, dtype=np.float32)[None, :]
        return np.clip(np.rint(levels), 0, 255).astype(np.uint8)

    @classmethod
    def apply_gains(cls, rgb: np.ndarray, gains) -> np.ndarray:
        """Each channel times its gain, rounded and clipped to 0..255 -- as a lookup table per channel (the
        same values as the float product, a tenth of its time on a full frame)."""
        import cv2

        return cv2.LUT(np.ascontiguousarray(rgb), cls.gain_table(gains)[:, None, :])

    @classmethod
    def near_edges(cls, depth: np.ndarray) -> np.ndarray:
        """Pixels within :attr:`EDGE_REACH` px of a depth jump > :attr:`EDGE_JUMP` (or of no return): both
        pixels of a step between neighbours in a row or a column, dilated by ``EDGE_REACH - 1`` px."""
        import cv2

        jump = np.zeros(depth.shape, np.uint8)
        dx = cv2.absdiff(depth[:, 1:], depth[:, :-1]) > cls.EDGE_JUMP
        dy = cv2.absdiff(depth[1:], depth[:-1]) > cls.EDGE_JUMP
        jump[:, :-1] = dx
        jump[:, 1:] |= dx
        jump[:-1] |= dy
        jump[1:] |= dy
        k = 2 * cls.EDGE_REACH - 1
        return cv2.dilate(jump, np.ones((k, k), np.uint8)).view(bool)  # (0 or 1: a valid bool array)


class BankedNoiseErrors(CameraErrorModel):
    """The camera errors of :class:`CameraErrorModel` with the depth noise and the holes read from banks:
    the dataset camera's model (a recording's frames need the errors' distribution, not a fresh draw of
    every pixel, which costs more than rendering the frame).

    The banks are :attr:`BANK_FRAMES` frames' worth of standard normal draws and as many uniform 16-bit
    draws, from the draw's noise seed, drawn once. A frame reads each bank as a run of pixels starting
    at an offset its own generator draws (``(noise_seed, frame number)``): the noise as in
    :class:`CameraErrorModel` (N(0, sigma^2) a pixel), and a pixel near an edge is a hole where its
    uniform draw is below ``depth_holes`` x 65536. The pixels of a frame are independent; two frames may
    share draws at shifted pixels. The same seed gives the same frames. The gains are
    :class:`CameraErrorModel`'s.
    """

    #: small, so the banks stay in the processor's cache beside the frame's other buffers: banks of many
    #: frames' worth are read from main memory, which slows every pass of the frame
    BANK_FRAMES = 2
    #: the bank's seed words after the noise seed: a sequence no frame number makes
    BANK_KEY = (1, 1)
    HOLE_LEVELS = 1 << 16

    def __init__(self, draw):
        super().__init__(draw)
        self._bank: np.ndarray | None = None
        self._hole_bank: np.ndarray | None = None

    def _banks(self, n: int) -> None:
        if self._bank is None or len(self._bank) < n * self.BANK_FRAMES:
            bank_rng = np.random.default_rng([int(self.draw.noise_seed), *self.BANK_KEY])
            self._bank = bank_rng.standard_normal(n * self.BANK_FRAMES, dtype=np.float32)
            self._hole_bank = bank_rng.integers(0, self.HOLE_LEVELS, n * self.BANK_FRAMES, dtype=np.uint16)

    @staticmethod
    def _run(bank: np.ndarray, rng: np.random.Generator, shape) -> np.ndarray:
        n = math.prod(shape)
        start = int(rng.integers(0, len(bank) - n + 1))
        return bank[start:start + n].reshape(shape)

    def standard_noise(self, rng: np.random.Generator, shape) -> np.ndarray:
        """A view of the normal bank, ``shape``'s number of draws from the offset ``rng`` draws."""
        self._banks(math.prod(shape))
        return self._run(self._bank, rng, shape)

    def hole_draws(self, rng: np.random.Generator, shape) -> np.ndarray:
        """A view of the uniform bank (uint16), ``shape``'s number of draws from the offset ``rng`` draws."""
        self._banks(math.prod(shape))
        return self._run(self._hole_bank, rng, shape)

    def _frame_errors(self, depth: np.ndarray, scale: float):
        """This frame's draws on ``depth`` (the next call is the next frame), each step one OpenCV pass
        over the frame: (depth as contiguous float32, ``scale`` x sigma x noise -- None without noise --,
        and a uint8 mask, 255 where the pixel keeps its return: not a hole, not a pixel of no return)."""
        import cv2

        errors = self.draw.camera
        rng = np.random.default_rng([int(self.draw.noise_seed), self.frames])
        self.frames += 1
        depth = np.ascontiguousarray(depth, dtype=np.float32)
        term = None
        if errors.depth_noise_mm > 0:  # (its offset drawn first: the same noise with or without holes)
            noise = self.standard_noise(rng, depth.shape)
            # sigma = depth_noise_mm / 1000 * (depth / 0.6) ** 2, as one product of depth with itself
            per_m2 = scale * float(errors.depth_noise_mm) / 1000.0 / self.NOISE_REFERENCE ** 2
            term = cv2.multiply(depth, depth, scale=per_m2)
            cv2.multiply(term, noise, dst=term)
        keep = cv2.compare(depth, 0.0, cv2.CMP_GT)  # (NaN compares false: no return)
        if errors.depth_holes > 0:
            threshold = int(round(float(errors.depth_holes) * self.HOLE_LEVELS))
            holes = cv2.compare(self.hole_draws(rng, depth.shape), threshold, cv2.CMP_LT)
            holes = cv2.bitwise_and(holes, holes, mask=self.near_edges(depth).view(np.uint8))
            cv2.subtract(keep, holes, dst=keep)
        return depth, term, keep

    def apply_depth(self, depth: np.ndarray) -> np.ndarray:
        """This frame's depth errors (noise, then holes) on the renderer's float32 H x W metres; the next
        call is the next frame."""
        import cv2

        depth, term, keep = self._frame_errors(depth, 1.0)
        out = depth
        if term is not None:
            out = cv2.add(term, depth, dst=term)
            cv2.max(out, 1e-4, dst=out)
        return cv2.bitwise_and(out, out, mask=keep)  # (a fresh output is zeros outside the mask)

    def depth_levels(self, depth: np.ndarray, depth_range) -> np.ndarray:
        """This frame's depth errors on ``depth`` as :func:`grey_levels` gives the frame
        :meth:`apply_depth` makes (to a level's rounding), worked out in levels: no frame in metres."""
        import cv2

        lo, hi = (float(v) for v in depth_range)
        scale = 254.0 / (hi - lo)
        depth, term, keep = self._frame_errors(depth, scale)
        level = cv2.multiply(depth, scale) if term is None else cv2.scaleAdd(depth, scale, term)
        cv2.max(level, lo * scale, dst=level)
        grey = cv2.convertScaleAbs(level, beta=1.0 - lo * scale)  # (rounded, 255 beyond hi)
        return cv2.bitwise_and(grey, keep)


def grey_levels(depth: np.ndarray, depth_range) -> np.ndarray:
    """Metric depth -> H x W uint8 grey levels: ``depth_range`` (m) spread over 1..255 (rounded; nearer
    than its start is 1, beyond its end 255), 0 = no return (0, NaN)."""
    import cv2

    lo, hi = (float(v) for v in depth_range)
    scale = 254.0 / (hi - lo)
    level = cv2.convertScaleAbs(cv2.max(depth, lo), alpha=scale, beta=1.0 - lo * scale)
    return cv2.bitwise_and(level, cv2.compare(depth, 0.0, cv2.CMP_GT))  # (NaN compares false: no return)


def true_intrinsics(reported: Intrinsics, draw) -> Intrinsics:
    """The intrinsics a frame is really rendered with: ``reported`` scaled and shifted by ``draw``."""
    if draw is None:
        return reported
    sx, sy = (float(v) for v in draw.focal_scale)
    dx, dy = (float(v) for v in draw.principal_shift)
    return Intrinsics(width=reported.width, height=reported.height, fx=reported.fx * sx, fy=reported.fy * sy,
                      cx=reported.cx + dx, cy=reported.cy + dy)


class SimCamera(Camera):
    """The twin's overhead RGB-D camera. ``intrinsics`` are what it *reports* (nominal);
    ``true_intrinsics`` what it renders with (different only under a realism profile)."""

    def __init__(self, world, config: CameraConfig | None = None, clock=None, error_model=CameraErrorModel):
        """``error_model``: the class of the realism draw's errors (:class:`CameraErrorModel`, or the
        dataset camera's :class:`BankedNoiseErrors`)."""
        self.world = world
        self.config = config or CameraConfig()
        self.clock = clock
        self._rng = np.random.default_rng(self.config.seed)
        self._errors = error_model(self.config.realism) if self.config.realism is not None else None
        self._setup()

    def _setup(self) -> None:
        c, p = self.config, self.world.p
        if c.renderer not in RENDERERS:
            raise ValueError(f"sim camera renderer {c.renderer!r}: one of {', '.join(RENDERERS)}")
        W, H = int(c.width), int(c.height)
        f = c.fy_at_720 * H / 720.0
        fovy = math.degrees(2.0 * math.atan((H / 2.0) / f))
        self.intrinsics = Intrinsics(width=W, height=H, fx=f, fy=f, cx=W / 2.0, cy=H / 2.0 - 1.0)
        self.true_intrinsics = true_intrinsics(self.intrinsics, c.realism)
        self.view = p.computeViewMatrix(c.eye, c.target, c.up)
        self.proj = p.computeProjectionMatrixFOV(fovy, W / H, c.near, c.far)
        if c.realism is not None:
            self.proj = _off_axis(self.proj, self.intrinsics, self.true_intrinsics)
        self.world_from_camera = look_at(c.eye, c.target, c.up)
        self._raster = None

    def set_resolution(self, width: int, height: int) -> None:
        """Render at another size from now on (same field of view: fx scales with height)."""
        self.config.width, self.config.height = int(width), int(height)
        self._setup()

    def info(self) -> CameraInfo:
        return CameraInfo(intrinsics=self.intrinsics, depth_scale=0.001,
                          source="sim" if self.config.depth else "sim-rgb",
                          world_from_camera=self.world_from_camera.copy())

    def rasteriser(self):
        """The opencv renderer (built on first use), or None with the tiny renderer."""
        if self.config.renderer != "opencv":
            return None
        if self._raster is None:
            from .raster import FastRenderer

            self._raster = FastRenderer(self.world, self, light_direction=LIGHT_DIRECTION)
        return self._raster

    def render(self, poses: dict | None = None, painted: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """(rgb uint8 HxWx3, depth float32 HxW metres) of the world as it is now (or at ``poses``, a
        snapshot of the opencv renderer), noise included. ``painted``: the opencv renderer's cheaper
        frame for recordings (:meth:`~armbt.drivers.sim.raster.FastRenderer.render_painted`)."""
        c, errors = self.config, self._errors
        painted = painted and c.renderer == "opencv"
        if painted:  # (the gains go into the painting: the same frame, see render_painted)
            table = errors.colour_table() if errors is not None else None
            rgb, depth = self.rasteriser().render_painted(poses, colour_table=table)
        elif c.renderer == "opencv":
            rgb, depth = self.rasteriser().render(poses)
        else:
            rgb, depth = self._render_tiny()
        if errors is not None:
            rgb, depth = (rgb, errors.apply_depth(depth)) if painted else errors.apply(rgb, depth)
        if c.depth_noise > 0:
            depth = np.where(depth > 0, depth + self._rng.normal(0, c.depth_noise, depth.shape).astype(np.float32),
                             0).astype(np.float32)
        if c.rgb_noise > 0:
            rgb = np.clip(rgb + self._rng.normal(0, c.rgb_noise, rgb.shape), 0, 255).astype(np.uint8)
        return rgb, depth

    def render_levels(self, poses: dict | None, depth_range) -> tuple[np.ndarray, np.ndarray]:
        """The painted frame (``render(poses, painted=True)``) with its depth as :func:`grey_levels` over
        ``depth_range``: with :class:`BankedNoiseErrors` the levels come from the errors' arithmetic
        (:meth:`BankedNoiseErrors.depth_levels`), a recording's frame with fewer passes over it."""
        errors = self._errors
        if isinstance(errors, BankedNoiseErrors) and self.config.renderer == "opencv" and self.config.depth_noise <= 0:
            rgb, depth = self.rasteriser().render_painted(poses, colour_table=errors.colour_table())
            return rgb, errors.depth_levels(depth, depth_range)
        rgb, depth = self.render(poses, painted=True)
        return rgb, grey_levels(depth, depth_range)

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
        if not self.config.depth:
            depth = None
        stamp = self.clock.now() if self.clock is not None else self.world.time
        return Frame(rgb=rgb, depth=depth, intrinsics=self.intrinsics, timestamp=stamp)

    def project(self, points) -> np.ndarray:
        """World points (N, 3) -> pixel coordinates (N, 2) where the render puts them (ground truth:
        the true intrinsics)."""
        P = np.atleast_2d(np.asarray(points, dtype=float))
        T = np.linalg.inv(self.world_from_camera)
        pc = P @ T[:3, :3].T + T[:3, 3]
        k = self.true_intrinsics
        return np.stack([k.fx * pc[:, 0] / pc[:, 2] + k.cx, k.fy * pc[:, 1] / pc[:, 2] + k.cy], axis=1)


def _off_axis(proj, reported: Intrinsics, true: Intrinsics) -> tuple:
    """PyBullet's (column-major OpenGL) projection for the reported intrinsics, changed to render with
    the true ones: focal terms scaled, principal point moved (an off-axis frustum)."""
    m = list(proj)
    m[0] *= true.fx / reported.fx
    m[5] *= true.fy / reported.fy
    m[8] -= 2.0 * (true.cx - reported.cx) / reported.width
    m[9] += 2.0 * (true.cy - reported.cy) / reported.height
    return tuple(m)
