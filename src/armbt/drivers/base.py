"""The one interface every backend implements: :class:`Arm`, :class:`Camera`, :class:`Clock`.

Skills, the runner and the tracer see only these classes; nothing above ``armbt.drivers`` imports
pybullet or dynamixel_sdk. Joint angles are in the *model's* sign convention (the seed's: see
``armbt.model``), in radians; lengths in metres; times in seconds of the backend clock.

A backend is bundled as :class:`Backend` (arm + camera + clock + optional ground truth), which
``armbt.drivers.open_backend(name, ...)`` builds.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..model import ArmModel


class Clock(abc.ABC):
    """Backend time. In the sim ``advance`` steps physics; on hardware it sleeps until the deadline."""

    @abc.abstractmethod
    def now(self) -> float:
        """Seconds since the backend started."""

    @abc.abstractmethod
    def advance(self, dt: float) -> None:
        """Let ``dt`` seconds of backend time pass (the runner calls this between ticks)."""


class ManualClock(Clock):
    """A clock that moves only when told to: for tests and for backends without their own time."""

    def __init__(self, start: float = 0.0):
        self._now = float(start)

    def now(self) -> float:
        return self._now

    def advance(self, dt: float) -> None:
        if dt < 0:
            raise ValueError("time cannot go backwards")
        self._now += dt


class RealClock(Clock):
    """Wall-clock time for hardware backends: ``advance(dt)`` sleeps until the next deadline.

    Deadlines accumulate (``t0 + sum(dt)``), so a runner ticking at a fixed rate does not drift when
    its own work takes part of each period. If the caller falls more than ``max_lag`` seconds behind
    (a long blocking call), the schedule restarts from now instead of firing a burst of late ticks.
    ``sleep`` is injectable for tests.
    """

    def __init__(self, max_lag: float = 0.5, sleep=None):
        import time as _time

        self._time = _time
        self._sleep = sleep or _time.sleep
        self._t0 = _time.monotonic()
        self._deadline = 0.0
        self.max_lag = max_lag
        self.overruns = 0  # advances that found the deadline already past

    def now(self) -> float:
        return self._time.monotonic() - self._t0

    def advance(self, dt: float) -> None:
        if dt < 0:
            raise ValueError("time cannot go backwards")
        now = self.now()
        if now - self._deadline > self.max_lag:
            self._deadline = now
        self._deadline += dt
        wait = self._deadline - self.now()
        if wait > 0:
            self._sleep(wait)
        else:
            self.overruns += 1


@dataclass
class JointTrajectory:
    """Joint positions over time: ``positions[k]`` (one column per joint, rad) at ``times[k]`` seconds after start.

    ``times[0] == 0``. Backends interpolate linearly between samples; generators in
    ``armbt.planning`` sample densely enough that this is exact for practical purposes.
    ``gripper`` optionally carries a gripper command to issue when the motion ends.
    """

    times: np.ndarray
    positions: np.ndarray

    def __post_init__(self) -> None:
        self.times = np.asarray(self.times, dtype=float)
        self.positions = np.atleast_2d(np.asarray(self.positions, dtype=float))
        if self.times.ndim != 1 or len(self.times) != len(self.positions):
            raise ValueError("times and positions must have the same length")
        if len(self.times) and self.times[0] != 0.0:
            raise ValueError("a trajectory starts at t = 0")
        if np.any(np.diff(self.times) < 0):
            raise ValueError("trajectory times must not decrease")

    @property
    def duration(self) -> float:
        return float(self.times[-1]) if len(self.times) else 0.0

    @property
    def final(self) -> np.ndarray:
        return self.positions[-1]

    def sample(self, t: float) -> np.ndarray:
        """Joint positions at time ``t`` (clamped to the ends)."""
        if t <= 0.0:
            return self.positions[0].copy()
        if t >= self.duration:
            return self.positions[-1].copy()
        k = int(np.searchsorted(self.times, t, side="right")) - 1
        t0, t1 = self.times[k], self.times[k + 1]
        w = 0.0 if t1 == t0 else (t - t0) / (t1 - t0)
        return (1.0 - w) * self.positions[k] + w * self.positions[k + 1]


class Arm(abc.ABC):
    """An arm (the joints of its ``model``) with a parallel gripper.

    Motion commands are non-blocking: ``execute`` starts a trajectory and returns; the caller polls
    ``is_moving`` between ticks while the backend clock advances. ``halt`` stops wherever the arm is
    and holds that position. Implementations refuse (raise :class:`armbt.errors.ArmbtError`) a
    trajectory that leaves the joint limits -- they never clamp silently.
    """

    model: ArmModel

    @abc.abstractmethod
    def joint_positions(self) -> np.ndarray:
        """Present joint angles (n,), rad, model convention."""

    @abc.abstractmethod
    def joint_velocities(self) -> np.ndarray:
        """Present joint velocities (n,), rad/s."""

    @abc.abstractmethod
    def execute(self, trajectory: JointTrajectory) -> None:
        """Start following ``trajectory`` (its first sample should be the present position)."""

    @abc.abstractmethod
    def is_moving(self) -> bool:
        """True while a trajectory or a gripper motion is still under way."""

    @abc.abstractmethod
    def halt(self) -> None:
        """Stop all motion now and hold the present position."""

    @abc.abstractmethod
    def set_torque(self, enabled: bool) -> None:
        """Torque on (holds position) or off (limp: for teaching by hand)."""

    @abc.abstractmethod
    def open_gripper(self) -> None:
        """Start opening the gripper fully (non-blocking)."""

    @abc.abstractmethod
    def close_gripper(self) -> None:
        """Start closing the gripper with the grasp effort (non-blocking)."""

    @abc.abstractmethod
    def gripper_opening(self) -> float:
        """Distance between the fingers, metres."""

    @abc.abstractmethod
    def is_holding(self) -> bool:
        """True if the closed gripper stopped on an object (opening well above fully closed)."""

    def close(self) -> None:
        """Release the backend's resources (port, physics client)."""


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics of a colour image (depth is aligned to it)."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    @property
    def matrix(self) -> np.ndarray:
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])


@dataclass
class Frame:
    """One camera capture: ``rgb`` (H, W, 3) uint8, ``depth`` (H, W) float32 metres (0 = no return)."""

    rgb: np.ndarray
    depth: np.ndarray | None
    intrinsics: Intrinsics
    timestamp: float


class Camera(abc.ABC):
    """An RGB-D (or RGB-only) camera looking at the board."""

    intrinsics: Intrinsics

    @abc.abstractmethod
    def capture(self) -> Frame:
        """Take one frame now (backend time stamps it)."""

    def close(self) -> None:
        """Release the device."""


@dataclass
class Backend:
    """What a run needs from the world: an arm, a camera (may be None), a clock.

    ``world`` is backend-specific extra access -- the sim puts its ground truth there (block poses,
    contact counts) for scoring and tests; hardware leaves it None. ``options`` records how it was made.
    """

    name: str
    arm: Arm
    clock: Clock
    camera: Camera | None = None
    world: Any = None
    options: dict = field(default_factory=dict)

    def close(self) -> None:
        for part in (self.camera, self.arm):
            if part is not None:
                part.close()
