"""Fixtures for the tracer tests: a fake arm on a ManualClock and a small hand-built py_trees tree."""

from __future__ import annotations

import numpy as np
import py_trees
import pytest
from py_trees.common import Status

from armbt.drivers.base import Arm, Backend, ManualClock
from armbt.model import ArmModel


class FakeArm(Arm):
    """Moves its joints linearly toward a target at a fixed rate of the backend clock."""

    def __init__(self, clock: ManualClock):
        self.model = ArmModel.rx200()
        self.clock = clock
        self.q = np.zeros(5)
        self.q0 = self.q.copy()
        self.target = self.q.copy()
        self.t0 = 0.0
        self.duration = 0.0
        self.opening = self.model.gripper_max
        self.reads = 0

    def joint_positions(self):
        self.reads += 1
        if self.duration <= 0:
            return self.target.copy()
        w = min(1.0, (self.clock.now() - self.t0) / self.duration)
        return self.q0 + w * (self.target - self.q0)

    def joint_velocities(self):
        return np.zeros(5)

    def move_to(self, target, duration):
        self.q0 = self.joint_positions()
        self.target = np.asarray(target, dtype=float)
        self.t0 = self.clock.now()
        self.duration = float(duration)

    def execute(self, trajectory):
        self.move_to(trajectory.final, trajectory.duration)

    def is_moving(self):
        return self.clock.now() - self.t0 < self.duration

    def halt(self):
        self.target = self.joint_positions()
        self.duration = 0.0

    def set_torque(self, enabled):
        pass

    def open_gripper(self):
        self.opening = self.model.gripper_max

    def close_gripper(self):
        self.opening = 0.038

    def gripper_opening(self):
        return self.opening

    def is_holding(self):
        return self.opening > self.model.gripper_min + 0.002


class Move(py_trees.behaviour.Behaviour):
    """A skill-like leaf: starts a joint move in initialise, RUNNING while moving."""

    def __init__(self, name, arm, target, duration=0.2, fail_with=None, grip=None):
        super().__init__(name)
        self.arm, self.target, self.duration = arm, np.asarray(target, dtype=float), duration
        self.fail_with, self.grip = fail_with, grip
        self.failure_reason = None
        self.skill_name = name.split("_")[0]

    def initialise(self):
        self.failure_reason = None
        self.arm.move_to(self.target, self.duration)

    def update(self):
        if self.arm.is_moving():
            return Status.RUNNING
        if self.grip == "close":
            self.arm.close_gripper()
        elif self.grip == "open":
            self.arm.open_gripper()
        if self.fail_with:
            self.failure_reason = self.fail_with
            return Status.FAILURE
        return Status.SUCCESS


Q_PICK = np.array([0.4, 0.5, -0.3, -1.2, 0.0])
Q_PLACE = np.array([-0.6, 0.4, -0.2, -1.3, 0.2])


@pytest.fixture
def backend():
    clock = ManualClock()
    return Backend(name="fake", arm=FakeArm(clock), clock=clock)


def make_tree(arm, fail_place: str | None = None):
    return py_trees.composites.Sequence("event", memory=True, children=[
        Move("home", arm, np.zeros(5), 0.1),
        Move("pickup", arm, Q_PICK, 0.3, grip="close"),
        Move("place", arm, Q_PLACE, 0.3, grip="open", fail_with=fail_place),
    ])


def drive(tracer, root, backend, period=0.02, max_ticks=200):
    """Tick like the runner: tick, trace, stop when done, else advance the clock."""
    tick = 0
    while tick < max_ticks:
        root.tick_once()
        tracer.on_tick(tick, backend.clock.now(), root, backend)
        if root.status in (Status.SUCCESS, Status.FAILURE):
            break
        backend.clock.advance(period)
        tick += 1
    return tick + 1
