"""The runner: tick a built tree at a fixed rate on the backend clock, stop, halt, summarise.

Use::

    from armbt.bt.runner import run_tree, exit_code, format_summary
    summary = run_tree("trees/event1.yaml", backend, params={"n": 3}, rate=20.0, timeout=120.0,
                       hooks=[tracer])
    print(format_summary(summary)); sys.exit(exit_code(summary))

``run_tree`` loads and validates the tree first (raising :class:`~armbt.bt.problems.TreeInvalid`
before the backend sees a single command), builds it bound to the backend, and runs a
:class:`Runner`. Each loop iteration: tick the tree once, call the per-tick hooks, stop if the tree
finished, else advance the backend clock by one period (the sim steps physics; hardware sleeps) -- or
less, to the backend time a node asked for with ``context.wake_at`` (a motion's end, a gripper's
minimum time, a settle's end), so motion never waits for the next periodic tick.

It stops on tree SUCCESS/FAILURE, SIGINT (INTERRUPTED), a :class:`~armbt.errors.DriverFault`
(FAULT), or with status ERROR: a node raised (a :class:`~armbt.bt.skill.NodeError` -- a misconfigured
node -- or any other exception, an internal fault; no composite sees it as an ordinary failure), the
``timeout`` (the robot-time cap, backend seconds) passed, or a hook called :meth:`Runner.abort` (the
:class:`~armbt.bt.watchdog.Watchdog` that ``run_tree`` adds). Unless the tree finished on its
own it is halted -- ``root.stop(INVALID)`` so every RUNNING leaf's ``terminate``/``halt`` runs -- and
the arm is told to ``halt()``.

**Hooks** (``hooks=[...]``): a plain callable is called as ``hook(runner)`` after every tick; an
object may define any of ``on_start(runner)``, ``on_tick(runner)``, ``on_end(runner, summary)``.
``on_end`` may add keys to the summary dict (e.g. ``summary["score"] = ...``): that is how later
code extends it. During a hook, ``runner.root``, ``runner.context`` (blackboard, failures),
``runner.ticks``, ``runner.clock.now()`` and ``runner.status`` describe the present tick.

**Summary** keys: ``status`` (SUCCESS | FAILURE | ERROR | INTERRUPTED | FAULT), ``reason`` (one line),
``ticks``, ``robot_seconds``, ``wall_seconds``, ``failures`` (list of ``{node, reason, where, tick,
time}`` in the order they happened: every ``Skill.fail`` and every ``timeout`` decorator firing),
``tree``, ``rate``.
"""

from __future__ import annotations

import json
import os
import signal
import threading
import time
import traceback
from typing import Any, Callable, Iterable

import py_trees
from py_trees.common import Status

from ..errors import ArmbtError, DriverFault
from .build import build
from .loader import load_tree
from .skill import Blackboard, NodeError, RunContext
from .trust import Trust
from .watchdog import STALL_SECONDS, Watchdog

SUCCESS, FAILURE, ERROR, INTERRUPTED, FAULT = "SUCCESS", "FAILURE", "ERROR", "INTERRUPTED", "FAULT"
EXIT_CODES = {SUCCESS: 0, FAILURE: 1, FAULT: 1, ERROR: 3, INTERRUPTED: 130}


class Runner:
    """Ticks ``root`` at ``rate`` Hz of backend time. See the module docstring."""

    def __init__(self, root: py_trees.behaviour.Behaviour, context: RunContext, *, rate: float = 20.0,
                 timeout: float | None = None, hooks: Iterable[Any] = (), max_ticks: int | None = None,
                 handle_sigint: bool = True, tree_name: str = ""):
        if rate <= 0:
            raise ArmbtError(f"--rate must be positive, got {rate}")
        self.root = root
        self.context = context
        self.clock = context.clock
        self.rate = float(rate)
        self.period = 1.0 / self.rate
        self.timeout = timeout
        self.max_ticks = max_ticks
        self.handle_sigint = handle_sigint
        self.tree_name = tree_name
        self.tick_hooks: list[Callable] = []
        self.start_hooks: list[Callable] = []
        self.end_hooks: list[Callable] = []
        for hook in hooks:
            self.add_hook(hook)
        self.ticks = 0
        self.status = Status.INVALID
        self._interrupted = False
        self._abort: str | None = None

    def add_hook(self, hook: Any) -> None:
        """Add a per-tick callable, or an object with on_start/on_tick/on_end methods."""
        if hasattr(hook, "on_tick") or hasattr(hook, "on_start") or hasattr(hook, "on_end"):
            if hasattr(hook, "on_start"):
                self.start_hooks.append(hook.on_start)
            if hasattr(hook, "on_tick"):
                self.tick_hooks.append(hook.on_tick)
            if hasattr(hook, "on_end"):
                self.end_hooks.append(hook.on_end)
        elif callable(hook):
            self.tick_hooks.append(hook)
        else:
            raise TypeError(f"not a hook: {hook!r}")

    def interrupt(self) -> None:
        """Ask the loop to stop before the next tick (what SIGINT does)."""
        self._interrupted = True

    def abort(self, reason: str) -> None:
        """Stop the run after this tick with status ERROR and ``reason`` (what the watchdog does)."""
        self._abort = self._abort or reason

    def tick_once(self) -> Status:
        self.context.tick = self.ticks
        self.root.tick_once()
        self.ticks += 1
        self.status = self.root.status
        for hook in self.tick_hooks:
            hook(self)
        return self.status

    def _until_next_tick(self) -> float:
        """One period, or less when a node asked to be ticked earlier (``context.wake_at``): the tick rate
        is how often the tree is looked at, not a grid that motion has to wait on. Never less than the
        clock's resolution (a sim step), so an early tick always lets something happen."""
        wake, self.context.wake = self.context.wake, None
        if wake is None:
            return self.period
        return min(self.period, max(wake - self.clock.now(), getattr(self.clock, "resolution", 0.001)))

    def run(self) -> dict:
        previous = None
        if self.handle_sigint and threading.current_thread() is threading.main_thread():
            previous = signal.signal(signal.SIGINT, lambda *_: self.interrupt())
        # each node's one-time setup (py_trees' ``setup``: a look's tag detector) before the robot clock starts,
        # not in the middle of a tick that a real arm spends standing still
        self.root.setup_with_descendants()
        wall0 = time.perf_counter()
        robot0 = self.clock.now()
        status, reason = FAILURE, ""
        try:
            for hook in self.start_hooks:
                hook(self)
            while True:
                if self._interrupted:
                    status, reason = INTERRUPTED, "interrupted (SIGINT)"
                    break
                result = self.tick_once()
                if self._abort is not None:
                    status, reason = ERROR, self._abort
                    self._log_failure("runner", reason, "")
                    break
                if result == Status.SUCCESS:
                    status, reason = SUCCESS, "tree succeeded"
                    break
                if result == Status.FAILURE:
                    status, reason = FAILURE, "tree failed"
                    break
                if self._interrupted:
                    status, reason = INTERRUPTED, "interrupted (SIGINT)"
                    break
                if self.max_ticks is not None and self.ticks >= self.max_ticks:
                    status, reason = FAILURE, f"stopped after {self.max_ticks} ticks"
                    break
                self.clock.advance(self._until_next_tick())
                if self.timeout is not None and self.clock.now() - robot0 >= self.timeout - 1e-9:
                    status, reason = ERROR, f"watchdog: the robot-time cap of {self.timeout:g} s was reached"
                    self._log_failure("runner", reason, "")
                    break
        except KeyboardInterrupt:
            status, reason = INTERRUPTED, "interrupted (KeyboardInterrupt)"
        except DriverFault as error:
            status, reason = FAULT, f"driver fault: {error}"
            self._log_failure(_tip_name(self.root), reason, "")
        except Exception as error:  # a NodeError, or anything else a node raised: never an ordinary FAILURE
            status = ERROR
            node = _culprit(error) or self.root.tip() or self.root
            where = getattr(node, "where", "")
            reason = f"{node.name}{f' [{where}]' if where else ''}: {_describe(error)}"
            self._log_failure(node.name, _describe(error), where)
        finally:
            if previous is not None:
                signal.signal(signal.SIGINT, previous)
        if status not in (SUCCESS,) and self.root.status == Status.RUNNING or status in (INTERRUPTED, FAULT, ERROR):
            self.halt()
        if status == FAILURE and not self.context.failures:
            node = _failed_node(self.root)
            self._log_failure(node.name, "returned FAILURE", getattr(node, "where", ""))
        summary = {
            "status": status,
            "reason": reason,
            "tree": self.tree_name,
            "ticks": self.ticks,
            "rate": self.rate,
            "robot_seconds": round(self.clock.now() - robot0, 9),
            "wall_seconds": round(time.perf_counter() - wall0, 6),
            "failures": list(self.context.failures),
        }
        for hook in self.end_hooks:
            hook(self, summary)
        return summary

    def _log_failure(self, node: str, reason: str, where: str) -> None:
        self.context.failures.append({"node": node, "reason": reason, "where": where,
                                      "tick": self.ticks, "time": self.clock.now()})

    def halt(self) -> None:
        """Stop the tree (every RUNNING leaf's terminate runs) and halt the arm."""
        try:
            self.root.stop(Status.INVALID)
        finally:
            backend = self.context.backend
            arm = getattr(backend, "arm", None)
            if arm is not None:
                try:
                    arm.halt()
                except Exception:  # the arm may be what faulted; the tree is stopped either way
                    pass


def _culprit(error: BaseException) -> py_trees.behaviour.Behaviour | None:
    """The innermost tree node on the way the exception came (the leaf whose update raised)."""
    node, tb = None, error.__traceback__
    while tb is not None:
        candidate = tb.tb_frame.f_locals.get("self")
        if isinstance(candidate, py_trees.behaviour.Behaviour):
            node = candidate
        tb = tb.tb_next
    return node


def _describe(error: BaseException) -> str:
    """One line: a NodeError's or ArmbtError's message; for anything else (a bug) its type and where it was raised."""
    if isinstance(error, (NodeError, ArmbtError)):
        return str(error)
    frames = traceback.extract_tb(error.__traceback__)
    origin = f" (raised at {os.path.basename(frames[-1].filename)}:{frames[-1].lineno})" if frames else ""
    return f"internal error: {type(error).__name__}: {error}{origin}"


def _failed_node(node: py_trees.behaviour.Behaviour) -> py_trees.behaviour.Behaviour:
    """The node whose own verdict made the tree fail: follow FAILURE down (the current child first)
    and stop where no child failed -- an ``inverter`` over a success is blamed, not the success."""
    while True:
        children = getattr(node, "children", None) or ([node.decorated] if hasattr(node, "decorated") else [])
        current = getattr(node, "current_child", None)
        failed = [c for c in children if c.status == Status.FAILURE]
        if not failed:
            return node
        node = current if current in failed else failed[-1]


def _tip_name(root: py_trees.behaviour.Behaviour) -> str:
    tip = root.tip()
    return tip.name if tip is not None else root.name


def run_tree(tree_file: str, backend: Any, params: dict | None = None, rate: float = 20.0,
             timeout: float | None = None, hooks: Iterable[Any] = (), registry=None,
             blackboard: dict | None = None, max_ticks: int | None = None, handle_sigint: bool = True,
             allow_imports: bool = False, skills=(), stall: float | None = STALL_SECONDS,
             inputs: dict | None = None) -> dict:
    """Load + validate ``tree_file`` (raises TreeInvalid before touching ``backend``), build, run.

    ``allow_imports=True`` is the consent to import (run) the Python modules the tree names in ``imports:``;
    without it only installed, trusted (config) or already imported modules are used (:mod:`armbt.bt.trust`).
    ``skills``: more modules to import (consented), like ``armbt run --skills``. ``inputs``: values for the
    tree's ``inputs:`` (checked; the blackboard starts with them). A :class:`~armbt.bt.watchdog.Watchdog`
    watches the run (``stall``: its no-change time, None = off).
    """
    spec = load_tree(tree_file, params, registry, dict(inputs or {}), trust=Trust.for_run(allow_imports, skills))
    context = RunContext(backend=backend, blackboard=Blackboard({**(blackboard or {}), **spec.inputs}),
                         goal=spec.goal)
    root = build(spec, context)
    hooks = [Watchdog(stall), *hooks]
    runner = Runner(root, context, rate=rate, timeout=timeout, hooks=hooks, max_ticks=max_ticks,
                    handle_sigint=handle_sigint, tree_name=spec.name)
    return runner.run()


def exit_code(summary: dict) -> int:
    """0 success, 3 error (a misconfigured node, an internal fault, the watchdog), 130 interrupted, 1 otherwise."""
    return EXIT_CODES.get(summary["status"], 1)


def format_summary(summary: dict) -> str:
    """The one-screen summary the CLI prints."""
    lines = [
        f"result:        {summary['status']} ({summary.get('reason', '')})",
        f"ticks:         {summary['ticks']} at {summary.get('rate', 0):g} Hz",
        f"robot seconds: {summary['robot_seconds']:.3f}",
        f"wall seconds:  {summary['wall_seconds']:.3f}",
    ]
    known = {"status", "reason", "ticks", "rate", "robot_seconds", "wall_seconds", "failures", "tree"}
    for key, value in summary.items():
        if key not in known:
            lines.append(f"{key + ':':<15}{value}" if len(key) < 14 else f"{key}: {value}")
    failures = summary.get("failures") or []
    if failures:
        lines.append(f"failures:      {len(failures)}")
        # one line per distinct failure (a selector's first branch finding nothing each round is one line)
        counts: dict[tuple, int] = {}
        for f in failures:
            key = (f["node"], f.get("where") or "", f["reason"])
            counts[key] = counts.get(key, 0) + 1
        for (node, where, reason), n in list(counts.items())[-10:]:
            where = f" [{where}]" if where else ""
            lines.append(f"  - {node}{where}: {reason}" + (f" ({n} times)" if n > 1 else ""))
    return "\n".join(lines)


def write_json_summary(summary: dict, path: str) -> None:
    with open(path, "w", encoding="utf-8") as handle:
        json.dump(summary, handle, indent=2, default=str)
        handle.write("\n")
