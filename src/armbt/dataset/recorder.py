"""Record a run as one LeRobot episode: frames on the robot clock at a fixed rate.

:class:`EpisodeRecorder` is a runner hook. When the tree starts it puts a :class:`SamplingClock` in
front of the runner's clock; every time robot time reaches the next frame time ``k / fps`` (from the
tree's start) it takes one frame:

* ``observation.state`` -- the joints as the encoders report them (``Arm.joint_positions``) and the
  gripper opening, read at that instant;
* ``action`` -- what the arm is told at that instant: the joints the trajectory being followed
  commands (``Arm.commanded_joints`` where a backend has it, else the joints as read) and the
  gripper's commanded opening;
* one colour image per camera (``observation.images.<name>``), plus the depth image as a second video
  where the camera has depth (``observation.images.<name>_depth``, grey levels, see
  :data:`~armbt.dataset.painter.DEPTH_RANGE_M`).

Joint values are degrees and the gripper 0 (closed) .. 100 (open), named ``<joint>.pos`` after the
arm file's joint names -- LeRobot's own convention for its arms (``shoulder_pan.pos`` ... for the
SO-101); where the arm file maps joints to servos, each angle takes the servo's sign, so the values
are the ones LeRobot's driver of that arm reports.

In the twin the images come from a camera of their own at the dataset's size (the run camera's pose
and errors; its noise drawn apart from the run camera's; frames painted face by face, the renderer's
cheaper mode, which differs from the exact frame the tree sees only along edges), so recording changes
nothing the tree sees:
a recorded run is tick for tick the run without recording. On hardware they are the run camera's
frames. Frames are stamped ``k / fps`` whatever the machine's speed: the dataset of a seed is the same
on every machine.

At a frame's instant the recorder only reads the state and grabs what the frame's images need (the
twin's body poses, or the hardware camera's frame); rendering, encoding and the pixel statistics happen
in the painter process beside the run (:mod:`armbt.dataset.painter`).
"""

from __future__ import annotations

import dataclasses
import pickle
import tempfile
from pathlib import Path

import numpy as np

from ..core import Clock
from . import painter as painting
from . import stats as feature_stats
from .lerobot_v3 import Episode
from .video import even_size

DEFAULT_FPS = 30
DEFAULT_SIZE = (640, 480)
CAMERA_NAME = "overhead"


def joint_feature_names(model) -> list[str]:
    return [f"{name}.pos" for name in model.joint_names] + ["gripper.pos"]


def joint_signs(model) -> np.ndarray:
    """Per joint, the sign that turns the model's angle into the servo-side angle LeRobot's driver reports:
    the ``sign`` of the joint's servo in the shipped arm file's ``servos:`` section, +1 where it has none."""
    from ..model import ARMS_DIR
    from ..yamlio import load_yaml

    path = ARMS_DIR / f"{model.name}.yaml"
    data = load_yaml(str(path), what="arm model") if path.is_file() else {}
    servos = data.get("servos") if isinstance(data, dict) else None
    joints = servos.get("joints", {}) if isinstance(servos, dict) else {}
    return np.array([float((joints.get(name) or {}).get("sign", 1)) for name in model.joint_names])


class SamplingClock(Clock):
    """A clock in front of another: ``advance(dt)`` goes forward in pieces that end at each frame time it
    crosses and calls ``sample()`` there. The pieces add up to ``dt``, so the backend steps as it would."""

    def __init__(self, inner: Clock, fps: float, sample):
        self.inner, self.period, self.sample = inner, 1.0 / float(fps), sample
        self.resolution = getattr(inner, "resolution", 0.001)
        self.t0 = inner.now()
        self.virtual = self.t0  # where the inner clock has been told to be
        self.frames = 0

    def now(self) -> float:
        return self.inner.now()

    def take(self) -> None:
        self.sample(self.frames)
        self.frames += 1

    def advance(self, dt: float) -> None:
        end = self.virtual + dt
        while True:
            due = self.t0 + self.frames * self.period
            if due > end + 1e-12:
                break
            if due > self.virtual:
                self.inner.advance(due - self.virtual)
                self.virtual = due
            self.take()
        if end > self.virtual:
            self.inner.advance(end - self.virtual)
        self.virtual = end


class _SimGrabber:
    """The twin's dataset camera: the run camera's pose and errors (the depth noise read from a bank:
    :class:`~armbt.drivers.sim.camera.BankedNoiseErrors`) at the dataset's size. ``grab`` takes the
    bodies' poses at the frame's instant; the painter renders them with a copy of this camera."""

    def __init__(self, backend, size):
        from ..drivers.sim.camera import BankedNoiseErrors, SimCamera

        config = dataclasses.replace(backend.camera.config, width=size[0], height=size[1])
        self.camera = SimCamera(backend.world, config, backend.clock, error_model=BankedNoiseErrors)
        self.raster = self.camera.rasteriser()
        # the parts and the background's parameters, from the world (the painter's copy has none); the
        # background itself is drawn by the painter, beside the run
        self.raster.prepare()
        self.world_parts = (backend.world, backend.clock)
        self.bodies: frozenset | None = None

    def developer(self) -> bytes:
        return painting.detached(painting.SimDeveloper(self.camera), self.world_parts)

    def grab(self, painter):
        poses = self.raster.snapshot()
        bodies = frozenset(poses)
        if self.bodies is not None and bodies != self.bodies:  # bodies came or went: the renderer has new parts
            painter.renderer(painting.detached(self.raster, (*self.world_parts, self.camera)))
        self.bodies = bodies
        return painting.packed_poses(poses)


class _CameraGrabber:
    """A hardware camera: ``grab`` is its frame; the painter resizes it to the dataset's size."""

    def __init__(self, backend, size):
        self.camera, self.size = backend.camera, size

    def developer(self) -> bytes:
        return pickle.dumps(painting.Resize(self.size))

    def grab(self, painter):
        frame = self.camera.capture()
        return frame.rgb, frame.depth


def camera_has_depth(camera) -> bool:
    """Whether a camera's frames carry depth: the twin's says so in its config (``sim-rgb``: no), a
    hardware camera in its first frame."""
    config = getattr(camera, "config", None)
    if config is not None and hasattr(config, "depth"):
        return bool(config.depth)
    return camera.capture().depth is not None


class EpisodeRecorder:
    """Runner hook that records the run (see the module text). After the run, :meth:`episode` gives the
    :class:`~armbt.dataset.lerobot_v3.Episode` to append, with its videos in a temporary folder."""

    def __init__(self, *, fps: int = DEFAULT_FPS, size: tuple[int, int] = DEFAULT_SIZE, task: str = "",
                 cameras: bool = True, depth: bool = True, workdir: str | Path | None = None):
        self.fps, self.size, self.task = int(fps), even_size(*size), task
        self.want_cameras, self.want_depth = cameras, depth
        self.parent_dir = workdir
        self.workdir: Path | None = None  # made when the run starts
        self.state: list[np.ndarray] = []
        self.action: list[np.ndarray] = []
        self.video_paths: dict[str, Path] = {}
        self.video_info: dict[str, dict] = {}
        #: camera key -> per frame, its downsampled pixels' level counts (stats.channel_histogram)
        self.histograms: dict[str, list[np.ndarray]] = {}
        self.painter_cpu = 0.0  # the painter's CPU seconds for this episode
        self.grabber = None
        self.painter: painting.Painter | None = None
        self.clock: SamplingClock | None = None
        if cameras:
            painting.painter()  # started now, its imports done while the backend opens

    # -- features ------------------------------------------------------------------------------
    def features(self, backend) -> dict:
        """The robot's features in ``info.json`` shape, for this backend's arm and camera."""
        model = backend.arm.model
        names = joint_feature_names(model)
        out = {"observation.state": {"dtype": "float32", "shape": [len(names)], "names": names},
               "action": {"dtype": "float32", "shape": [len(names)], "names": names}}
        for key in self._camera_keys(backend):
            out[key] = {"dtype": "video", "shape": [self.size[1], self.size[0], 3],
                        "names": ["height", "width", "channels"]}
        return out

    def _camera_keys(self, backend) -> list[str]:
        if not self.want_cameras or backend.camera is None:
            return []
        keys = [f"observation.images.{CAMERA_NAME}"]
        if self.want_depth and camera_has_depth(backend.camera):
            keys.append(f"observation.images.{CAMERA_NAME}_depth")
        return keys

    # -- runner hook ---------------------------------------------------------------------------
    def on_start(self, runner) -> None:
        backend = runner.context.backend
        self.arm, self.model = backend.arm, backend.arm.model
        self.signs = joint_signs(self.model)
        self.keys = self._camera_keys(backend)
        self.feature_spec = self.features(backend)
        self.workdir = Path(tempfile.mkdtemp(prefix="armbt-episode-", dir=self.parent_dir))
        if self.keys:
            from ..drivers.sim.camera import SimCamera
            from .video import _av

            _av()  # (the painter writes the videos: PyAV missing is said here, in one line)
            twin = backend.world is not None and isinstance(backend.camera, SimCamera)
            self.grabber = (_SimGrabber if twin else _CameraGrabber)(backend, self.size)
            self.video_paths = {key: self.workdir / f"{key}.mp4" for key in self.keys}
            self.painter = painting.painter()
            self.painter.start(self.grabber.developer(), self.keys, self.video_paths, self.size, self.fps)
        self.clock = SamplingClock(runner.clock, self.fps, self._sample)
        runner.clock = self.clock
        self.clock.take()

    def on_end(self, runner, summary: dict) -> None:
        if self.clock is not None:
            runner.clock = self.clock.inner
        if self.painter is not None:
            painter, self.painter = self.painter, None
            result = painter.end()
            self.histograms, self.video_info, self.painter_cpu = result["histograms"], result["info"], result["cpu"]

    # -- one frame -----------------------------------------------------------------------------
    def _gripper_percent(self, opening: float) -> float:
        lo, hi = self.model.gripper_min, self.model.gripper_max
        return min(max((float(opening) - lo) / (hi - lo), 0.0), 1.0) * 100.0

    def _row(self, q, gripper: float) -> np.ndarray:
        """One frame's joints in degrees (with the servos' signs), then the gripper percent."""
        row = np.empty(len(self.signs) + 1)
        np.multiply(np.degrees(np.asarray(q, dtype=float)), self.signs, out=row[:-1])
        row[-1] = gripper
        return row

    def _sample(self, k: int) -> None:
        arm = self.arm
        q = arm.joint_positions()
        commanded = getattr(arm, "commanded_joints", None)
        q_cmd = commanded() if commanded is not None else q
        target = getattr(arm, "gripper_target", None)
        opening = arm.gripper_opening()
        self.state.append(self._row(q, self._gripper_percent(opening)))
        self.action.append(self._row(q_cmd, self._gripper_percent(opening if target is None else target)))
        if self.painter is not None:
            self.painter.frame(self.grabber.grab(self.painter))

    def episode(self, extras: dict | None = None) -> Episode:
        n = len(self.state)
        picks = feature_stats.sample_indices(n)
        image_stats = {key: feature_stats.image_stats([counts[i] for i in picks])
                       for key, counts in self.histograms.items() if counts}
        return Episode(task=self.task,
                       vectors={"observation.state": np.array(self.state, dtype=np.float32),
                                "action": np.array(self.action, dtype=np.float32)},
                       videos=dict(self.video_paths), video_info=dict(self.video_info),
                       image_stats=image_stats, extras=dict(extras or {}))


def task_text(doc: str | None, fallback: str) -> str:
    """A tree's task for the dataset: the first sentence of its ``doc`` (else ``fallback``)."""
    text = " ".join((doc or "").split())
    if not text:
        return fallback
    end = text.find(". ")
    return text if end < 0 else text[: end + 1]


def extras_of(summary: dict, arm: str) -> dict:
    """The per-episode extras of a run's summary."""
    success = bool(summary.get("success", summary["status"] == "SUCCESS"))
    goal_met = summary.get("goal_met")
    score = summary.get("score")
    return {"scene": summary.get("scene"), "seed": summary.get("seed"), "realism": summary.get("realism"),
            "arm": arm, "status": summary["status"], "success": success,
            "false_success": bool(summary["status"] == "SUCCESS" and goal_met is False),
            "score": None if score is None else float(score),
            "max_score": None if summary.get("max_score") is None else float(summary["max_score"]),
            "robot_seconds": float(summary["robot_seconds"]),
            "disturbances": summary.get("disturbances") or []}


