"""armbt's own behaviours: clock-driven ``timeout`` and ``wait``/``delay``, ``repeat_until_failure``,
``while``/``until``, and the built-in leaves (``success``, ``failure``, ``running``, ``set``, ``check``).

Everything time-based reads the run's :class:`~armbt.drivers.base.Clock` -- never ``time.time()`` or
``time.monotonic()`` (py_trees' own ``Timeout``/``Timer`` do, which is wrong in a simulator that runs
faster than real time).
"""

from __future__ import annotations

import typing

import py_trees
from py_trees.common import Status

from .skill import Param, RunContext, Skill, skill


class Timeout(py_trees.decorators.Decorator):
    """FAILURE if the child has not finished ``seconds`` after it started (backend clock); the
    running child is halted."""

    def __init__(self, name: str, child: py_trees.behaviour.Behaviour, seconds: float, context: RunContext, where: str = ""):
        super().__init__(name=name, child=child)
        self.seconds = seconds
        self.context = context
        self.where = where
        self.deadline = 0.0

    def initialise(self) -> None:
        self.deadline = self.context.clock.now() + self.seconds

    def update(self) -> Status:
        child = self.decorated.status
        if child in (Status.SUCCESS, Status.FAILURE):
            return child
        if self.context.clock.now() >= self.deadline - 1e-12:
            reason = f"timed out after {self.seconds:g} s"
            self.feedback_message = reason
            self.context.record_failure(self, reason)
            return Status.FAILURE
        return Status.RUNNING


class Wait(py_trees.behaviour.Behaviour):
    """Leaf: RUNNING until ``seconds`` of backend time have passed since it started, then SUCCESS."""

    def __init__(self, name: str, seconds: float, context: RunContext, where: str = ""):
        super().__init__(name=name)
        self.seconds = seconds
        self.context = context
        self.where = where
        self.deadline = 0.0

    def initialise(self) -> None:
        self.deadline = self.context.clock.now() + self.seconds

    def update(self) -> Status:
        return Status.SUCCESS if self.context.clock.now() >= self.deadline - 1e-12 else Status.RUNNING


class Delay(py_trees.decorators.Decorator):
    """RUNNING for ``seconds`` of backend time (child untouched), then ticks the child and returns its status."""

    def __init__(self, name: str, child: py_trees.behaviour.Behaviour, seconds: float, context: RunContext, where: str = ""):
        super().__init__(name=name, child=child)
        self.seconds = seconds
        self.context = context
        self.where = where
        self.deadline = 0.0

    def initialise(self) -> None:
        self.deadline = self.context.clock.now() + self.seconds

    def tick(self) -> typing.Iterator[py_trees.behaviour.Behaviour]:
        if self.status != Status.RUNNING:
            self.initialise()
        if self.context.clock.now() >= self.deadline - 1e-12:
            yield from self.decorated.tick()
            new_status = self.decorated.status
        else:
            new_status = Status.RUNNING
        if new_status != Status.RUNNING:
            self.stop(new_status)
        self.status = new_status
        yield self

    def update(self) -> Status:  # not used: tick() decides
        return self.decorated.status


class RepeatUntilFailure(py_trees.decorators.Decorator):
    """Run the child again each time it succeeds; when it fails, return SUCCESS ("loop while there is work")."""

    def update(self) -> Status:
        child = self.decorated.status
        if child == Status.FAILURE:
            return Status.SUCCESS
        return Status.RUNNING


class Once(py_trees.decorators.Decorator):
    """Tick the child until it finishes once; afterwards return that result without ticking it again."""

    def __init__(self, name: str, child: py_trees.behaviour.Behaviour):
        super().__init__(name=name, child=child)
        self.final: Status | None = None

    def tick(self) -> typing.Iterator[py_trees.behaviour.Behaviour]:
        if self.final is not None:
            self.status = self.final
            yield self
            return
        yield from super().tick()

    def update(self) -> Status:
        child = self.decorated.status
        if child in (Status.SUCCESS, Status.FAILURE):
            self.final = child
        return child


class While(py_trees.composites.Composite):
    """``while``/``until`` loop over two children: [condition, body].

    Each iteration ticks the condition to completion; if it holds (SUCCESS for ``while``, FAILURE for
    ``until``) the body runs to completion, then the next iteration starts on the next tick. When the
    condition no longer holds the loop returns SUCCESS; a failing body makes the loop FAILURE.
    """

    def __init__(self, name: str, condition: py_trees.behaviour.Behaviour, body: py_trees.behaviour.Behaviour, until: bool = False):
        super().__init__(name=name, children=[condition, body])
        self.until = until
        self.in_body = False

    def initialise(self) -> None:
        self.in_body = False

    def tick(self) -> typing.Iterator[py_trees.behaviour.Behaviour]:
        if self.status != Status.RUNNING:
            self.initialise()
        condition, body = self.children
        new_status = Status.RUNNING
        if not self.in_body:
            self.current_child = condition
            yield from condition.tick()
            if condition.status in (Status.SUCCESS, Status.FAILURE):
                holds = (condition.status == Status.SUCCESS) != self.until
                if holds:
                    self.in_body = True
                else:
                    new_status = Status.SUCCESS
        if self.in_body and new_status == Status.RUNNING:
            self.current_child = body
            yield from body.tick()
            if body.status == Status.FAILURE:
                new_status = Status.FAILURE
            elif body.status == Status.SUCCESS:
                self.in_body = False  # next iteration on the next tick
        if new_status != Status.RUNNING:
            self.stop(new_status)
        self.status = new_status
        yield self


# ------------------------------------------------------------------------------------------ builtin leaves


@skill("success")
class Succeed(Skill):
    """Always SUCCESS."""

    def update(self) -> Status:
        return Status.SUCCESS


@skill("failure")
class Fail(Skill):
    """Always FAILURE, with an optional reason."""

    params = [Param("reason", "str", default="failure node", doc="reason shown in the summary")]

    def update(self) -> Status:
        return self.fail(self.params["reason"])


@skill("running")
class Running(Skill):
    """Always RUNNING (never finishes; useful under timeout or parallel)."""

    def update(self) -> Status:
        return Status.RUNNING


@skill("set")
class SetKey(Skill):
    """Write a value to a blackboard key, then SUCCESS."""

    params = [
        Param("key", "key", writes=True, doc="blackboard key to write"),
        Param("value", "any", default=True, doc="value to write (may be a $ref)"),
    ]

    def update(self) -> Status:
        self.blackboard[self.params["key"]] = self.params["value"]
        return Status.SUCCESS


@skill("check")
class Check(Skill):
    """Condition: SUCCESS if a blackboard key is set and truthy (or equals ``equals``), else FAILURE."""

    params = [
        Param("key", "str", doc="blackboard key to test (may be unset: then FAILURE)"),
        Param("equals", "any", default=None, doc="value to compare with (default: test truthiness)"),
    ]

    def update(self) -> Status:
        key = self.params["key"]
        if key not in self.blackboard:
            return Status.FAILURE
        value = self.blackboard[key]
        expected = self.params["equals"]
        ok = bool(value) if expected is None else value == expected
        return Status.SUCCESS if ok else Status.FAILURE
