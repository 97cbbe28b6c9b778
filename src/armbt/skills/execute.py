"""Running a motion plan without blocking the tree: one step per state, polled every tick.

A :class:`PlanExecution` walks a :class:`armbt.planning.recipes.Plan` (or any list of steps with
``q``, ``gripper``, ``cartesian``, ``settle``, ``xyz``, ``psi``): for each step it sends one joint
trajectory (a straight Cartesian line when the step asks for it), waits until the arm stops, applies
the gripper action and waits for the fingers, then waits ``settle`` seconds of backend time. ``poll``
returns ``None`` while running, ``"done"`` at the end, or raises :class:`MotionFailed`.
"""

from __future__ import annotations

import numpy as np

from ..errors import ArmbtError
from ..planning import trajectory

#: the gripper needs this long of backend time at least before its state is read
GRIPPER_MIN_TIME = 0.25
#: and gives up waiting for the fingers after this long
GRIPPER_MAX_TIME = 2.0


class MotionFailed(ArmbtError):
    """A step could not be executed (unreachable line, a limit the trajectory check refused)."""


def step_trajectory(model, q_from, step, speed: float = 1.0):
    """The joint trajectory into ``step``: straight when asked and possible, else a joint move."""
    q_to = np.asarray(step.q, dtype=float)
    if getattr(step, "cartesian", False) and getattr(step, "xyz", None) is not None:
        psi = step.psi if step.psi is not None else -np.pi / 2
        try:
            line = trajectory.line(model, q_from, step.xyz, psi=psi)
        except ArmbtError:
            line = None
        # the line's last IK solution may differ from the planned q in the wrist roll; finish at q
        if line is not None:
            if np.abs(line.final - q_to).max() > 1e-6:
                tail = trajectory.move(model, line.final, q_to, speed=speed)
                return trajectory.concatenate([line, tail])
            return line
    return trajectory.move(model, q_from, q_to, speed=speed)


class PlanExecution:
    """Executes steps on ``arm`` against ``clock``; see the module docstring."""

    def __init__(self, arm, clock, steps, speed: float = 1.0):
        self.arm = arm
        self.clock = clock
        self.steps = list(steps)
        self.speed = speed
        self.index = -1
        self.phase = "idle"
        self.phase_started = 0.0
        self.current = None

    @property
    def step_name(self) -> str:
        return self.current.name if self.current is not None else ""

    def start(self) -> None:
        self.index = -1
        self._next_step()

    def _next_step(self) -> None:
        self.index += 1
        if self.index >= len(self.steps):
            self.phase = "done"
            self.current = None
            return
        self.current = self.steps[self.index]
        traj = step_trajectory(self.arm.model, self.arm.joint_positions(), self.current, self.speed)
        self.arm.execute(traj)
        self._enter("move")

    def _enter(self, phase: str) -> None:
        self.phase = phase
        self.phase_started = self.clock.now()

    def poll(self) -> str | None:
        """Advance as far as the present moment allows; ``"done"`` when every step has finished."""
        while True:
            now = self.clock.now()
            if self.phase == "done":
                return "done"
            if self.phase == "move":
                if self.arm.is_moving():
                    return None
                action = getattr(self.current, "gripper", None)
                if action == "open":
                    self.arm.open_gripper()
                elif action == "close":
                    self.arm.close_gripper()
                self._enter("gripper" if action else "settle")
                continue
            if self.phase == "gripper":
                elapsed = now - self.phase_started
                if elapsed < GRIPPER_MIN_TIME or (self.arm.is_moving() and elapsed < GRIPPER_MAX_TIME):
                    return None
                self._enter("settle")
                continue
            if self.phase == "settle":
                if now - self.phase_started < getattr(self.current, "settle", 0.0) - 1e-9:
                    return None
                self._next_step()
                continue
            return None

    def stop(self) -> None:
        if self.phase not in ("idle", "done"):
            self.arm.halt()
        self.phase = "idle"
