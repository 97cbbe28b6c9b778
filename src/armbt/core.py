"""Core value types every layer shares: the backend :class:`Clock`, a :class:`JointTrajectory`, camera
:class:`Intrinsics` and a captured :class:`Frame`.

They depend on nothing in armbt, so drivers, vision, planning and the tree runner all import them from
here without reaching into one another (``armbt.drivers.base`` re-exports them for backends).
"""

from __future__ import annotations

import abc
from dataclasses import dataclass

import numpy as np


class Clock(abc.ABC):
    """Backend time. In the sim ``advance`` steps physics; on hardware it sleeps until the deadline."""

    #: the shortest ``advance`` that lets anything happen (s): the sim's physics step; the runner never
    #: asks for less when a node wants to be ticked early
    resolution: float = 0.001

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
