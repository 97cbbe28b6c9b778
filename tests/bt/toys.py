"""Toy skills and a fake in-memory backend for the tree-language tests."""

from __future__ import annotations

import numpy as np

from armbt.bt import Param, Skill, Status, skill
from armbt.drivers.base import Backend, ManualClock

LOG: list = []  # (event, node name, detail)


class FakeArm:
    def __init__(self):
        self.commands: list = []

    def halt(self):
        self.commands.append("halt")

    def execute(self, trajectory):
        self.commands.append(("execute", trajectory))

    def is_moving(self):
        return False

    def joint_positions(self):
        return np.zeros(5)


def fake_backend() -> Backend:
    return Backend(name="fake", arm=FakeArm(), clock=ManualClock())


@skill("toy_move")
class ToyMove(Skill):
    """Pretend to move to a point for `duration` seconds of backend time."""

    params = [
        Param("target", "vector", unit="m", length=3, doc="where to go"),
        Param("speed", "float", unit="m", default=0.1, range=(0.0, 0.5), doc="speed"),
        Param("duration", "float", unit="s", default=0.0, range=(0.0, None), doc="how long it takes"),
        Param("color", "choice", choices=("red", "green", "blue"), default="red", doc="colour"),
        Param("count", "int", default=1, range=(0, 10), doc="a count"),
        Param("careful", "bool", default=False, doc="a flag"),
    ]

    def initialise(self):
        super().initialise()
        self.end = self.clock.now() + self.params["duration"]
        self.arm.execute(self.params["target"])
        LOG.append(("start", self.name, self.params["target"]))

    def update(self):
        return Status.SUCCESS if self.clock.now() >= self.end - 1e-9 else Status.RUNNING

    def terminate(self, new_status):
        LOG.append(("terminate", self.name, new_status))
        super().terminate(new_status)

    def halt(self):
        LOG.append(("halt", self.name, None))


@skill("toy_detect")
class ToyDetect(Skill):
    """Write a list of blocks to the blackboard."""

    params = [Param("into", "key", writes=True, default="blocks", doc="key to write")]

    def update(self):
        self.blackboard[self.params["into"]] = [
            {"name": "b1", "xyz": [0.1, 0.2, 0.0]},
            {"name": "b2", "xyz": [0.3, 0.1, 0.0]},
        ]
        return Status.SUCCESS


@skill("toy_record")
class ToyRecord(Skill):
    """Record the value it was given (for $ref and unit tests)."""

    params = [Param("value", "any", doc="anything"), Param("length", "float", unit="m", default=0.0, doc="a length")]

    def update(self):
        LOG.append(("record", self.name, (self.params["value"], self.params["length"])))
        return Status.SUCCESS


@skill("toy_flaky")
class ToyFlaky(Skill):
    """Fail the first `failures` times it runs, then succeed."""

    params = [Param("failures", "int", default=1, doc="failures before success")]

    def configure(self):
        self.runs = 0

    def update(self):
        self.runs += 1
        LOG.append(("flaky", self.name, self.runs))
        if self.runs <= self.params["failures"]:
            return self.fail(f"attempt {self.runs} missed")
        return Status.SUCCESS


@skill("toy_counter")
class ToyCounter(Skill):
    """Increment blackboard key `key`; FAILURE once it exceeds `limit`."""

    params = [Param("key", "key", writes=True, default="n"), Param("limit", "int", default=3)]

    def update(self):
        k = self.params["key"]
        self.blackboard[k] = self.blackboard.get(k, 0) + 1
        LOG.append(("count", self.name, self.blackboard[k]))
        return Status.SUCCESS if self.blackboard[k] <= self.params["limit"] else Status.FAILURE


@skill("toy_look")
class ToyLook(Skill):
    """A look that logs whether it was asked for the whole board (``full_view``, as achieve sets on a look)."""

    params = []
    full_view = False

    def update(self):
        LOG.append(("look", self.name, self.full_view))
        return Status.SUCCESS


@skill("toy_turn")
class ToyTurn(Skill):
    """Record an angle (a typed parameter for the $ref checks)."""

    params = [Param("angle", "float", unit="rad", range=(-3.2, 3.2), doc="an angle")]

    def update(self):
        LOG.append(("turn", self.name, self.params["angle"]))
        return Status.SUCCESS


@skill("toy_emit")
class ToyEmit(Skill):
    """Write `value` to key `into` at run time (the loader cannot see what: not a `set`)."""

    params = [Param("into", "key", writes=True, default="x"), Param("value", "any", doc="what to write")]

    def update(self):
        self.blackboard[self.params["into"]] = self.params["value"]
        return Status.SUCCESS


@skill("toy_raise")
class ToyRaise(Skill):
    """A bug: update raises ValueError."""

    def update(self):
        LOG.append(("raise", self.name, None))
        raise ValueError("could not convert string to float: 'oops'")


@skill("toy_put_back")
class ToyPutBack(Skill):
    """Pretend to pick a block up and put it back where it was (what a misconfigured layout did)."""

    def update(self):
        self.context.note_move(self, "red large", (0.1, 0.2, 0.038), (0.105, 0.2, 0.038))
        return Status.SUCCESS
