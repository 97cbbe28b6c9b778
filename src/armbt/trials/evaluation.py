"""Many trials of one tree over randomised scenes: ``armbt eval`` (and later ``armbt sweep``).

A :class:`Trial` is (tree, scene, seed, params): its outcome depends on nothing else, so any executor
gives the same per-seed results. :func:`run_one` runs a trial in a fresh sim and returns a small,
JSON-friendly result; :class:`LocalExecutor` runs trials in worker processes and yields results as
they finish; :func:`aggregate` turns results into the report (success rate, scores, robot seconds,
failures by reason) and :func:`format_table` prints it.
"""

from __future__ import annotations

import math
import multiprocessing
import os
import re
import sys
import time
from collections import Counter
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import asdict, dataclass, field
from typing import Callable, Iterable, Iterator

import numpy as np


@dataclass(frozen=True)
class Trial:
    tree: str
    scene: str
    seed: int
    params: dict = field(default_factory=dict)
    realism: str = "ideal"  # the twin's realism profile (a name or a profile file)
    arm_calibration: str | None = None  # a calibrate-arm file, or "auto" (calibrate this trial's arm first)
    allow_imports: bool = False  #: the user's consent to import the tree's modules (``--allow-imports``)
    arm: str = "rx200"  #: the arm model (a shipped name or a model YAML)
    disturb: tuple[str, ...] = ()  #: ``--disturb`` specs (:mod:`armbt.drivers.sim.disturbances`)
    camera: str | None = None  #: the twin's camera: ``sim`` (RGB-D), ``sim-rgb`` (colour only), None (the arm's)

    def key(self) -> tuple:
        return (self.tree, self.scene, self.seed, tuple(sorted((k, repr(v)) for k, v in self.params.items())),
                self.realism, self.arm_calibration, self.arm, self.disturb, self.camera)


#: test-only fault injection, ``SEEDS:MODE[:DIR]`` (several joined by ``;``): for a trial whose seed is in
#: the comma-separated SEEDS, ``run_one`` kills its own process (``os._exit``) -- MODE ``always``: on every
#: attempt, ``once``: on the first attempt only (a marker file per seed in DIR remembers it). Unset: no effect.
FAULT_ENV = "ARMBT_EVAL_FAULT"


def _inject_fault(trial: Trial) -> None:
    spec = os.environ.get(FAULT_ENV)
    if not spec:
        return
    for entry in filter(None, spec.split(";")):
        seeds, mode, *rest = entry.split(":", 2)
        if str(trial.seed) not in seeds.split(","):
            continue
        if mode == "once":
            try:
                os.close(os.open(os.path.join(rest[0], f"fault-{trial.seed}"), os.O_CREAT | os.O_EXCL | os.O_WRONLY))
            except FileExistsError:
                continue
        os._exit(17)


def run_one(trial: Trial) -> dict:
    """Run one trial in a fresh sim (no tracer, no SIGINT handler) and keep what the report needs."""
    from ..model import ArmModel
    from .run import run_trial

    _inject_fault(trial)
    start = time.perf_counter()
    options = {"realism": trial.realism, "model": ArmModel.named(trial.arm)}
    summary = run_trial(trial.tree, scene=trial.scene, seed=trial.seed, params=dict(trial.params),
                        handle_sigint=False, backend_options=options,
                        arm_calibration=trial.arm_calibration, allow_imports=trial.allow_imports,
                        disturb=trial.disturb, camera=trial.camera)
    summary.pop("final_blocks", None)
    failures = summary.get("failures") or []
    return {
        "seed": trial.seed,
        "scene": trial.scene,
        "params": dict(trial.params),
        "status": summary["status"],
        "success": bool(summary.get("success", summary["status"] == "SUCCESS")),
        "goal_met": summary.get("goal_met"),
        # what the report judges success by: the event's rules, the tree's goal, or its status
        **{k: summary[k] for k in ("event", "goal") if summary.get(k) is not None},
        "score": summary.get("score"),
        "max_score": summary.get("max_score"),
        "robot_seconds": summary["robot_seconds"],
        "wall_seconds": time.perf_counter() - start,
        "time_limit_s": summary.get("time_limit_s"),
        "retries": summary.get("retries", 0),
        "unintended_contacts": summary.get("unintended_contacts"),
        "drops": summary.get("drops"),
        "failures": [{"node": f["node"], "reason": f["reason"]} for f in failures],
        "reason": summary.get("reason", ""),
        **({"disturbances": summary["disturbances"]} if "disturbances" in summary else {}),
    }


def _worker_init() -> None:
    # workers ignore Ctrl-C: the parent decides what to cancel and still writes the partial report
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


def error_result(trial: Trial, error: str, attempts: int | None = None) -> dict:
    """The result of a trial that never produced one (its worker died, ...): an infrastructure error."""
    result = {"seed": trial.seed, "scene": trial.scene, "params": dict(trial.params),
              "status": "ERROR", "success": False, "infrastructure_error": error,
              "robot_seconds": 0.0, "wall_seconds": 0.0, "failures": [], "score": None,
              "max_score": None, "retries": 0}
    if attempts is not None:
        result["attempts"] = attempts
    return result


class LocalExecutor:
    """A pool of worker processes; ``run(trials)`` yields each result as soon as it is done."""

    def __init__(self, workers: int | None = None):
        self.workers = max(1, workers or os.cpu_count() or 1)

    def run(self, trials: Iterable[Trial]) -> Iterator[dict]:
        trials = list(trials)
        if self.workers == 1:
            for trial in trials:
                yield run_one(trial)
            return
        context = multiprocessing.get_context("spawn")  # no pybullet state inherited from the parent
        pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=context, initializer=_worker_init)
        futures = {pool.submit(run_one, t): t for t in trials}
        try:
            pending = set(futures)
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for future in done:
                    error = future.exception()
                    if error is not None:
                        yield error_result(futures[future], repr(error))
                    else:
                        yield future.result()
        finally:
            for future in futures:
                future.cancel()
            pool.shutdown(wait=True, cancel_futures=True)


class Progress:
    """A one-line progress bar on stderr (only when it is a terminal, else a line every 10%)."""

    def __init__(self, total: int, label: str = "trials", stream=sys.stderr):
        self.total, self.label, self.stream = total, label, stream
        self.done = self.ok = 0
        self.start = time.perf_counter()
        self.tty = hasattr(stream, "isatty") and stream.isatty()
        self._last_decile = -1

    def update(self, result: dict) -> None:
        self.done += 1
        self.ok += bool(result.get("success"))
        elapsed = time.perf_counter() - self.start
        eta = elapsed / self.done * (self.total - self.done)
        width = 30
        filled = int(width * self.done / max(1, self.total))
        text = (f"[{'#' * filled}{'.' * (width - filled)}] {self.done}/{self.total} {self.label}, "
                f"{self.ok} succeeded, {elapsed:.0f} s, ~{eta:.0f} s left")
        if self.tty:
            self.stream.write("\r" + text)
            if self.done == self.total:
                self.stream.write("\n")
            self.stream.flush()
        elif (decile := 10 * self.done // max(1, self.total)) != self._last_decile:
            self._last_decile = decile
            self.stream.write(text + "\n")
            self.stream.flush()


def _reason_class(reason: str) -> str:
    """Group failure reasons: numbers and colours vary from trial to trial."""
    text = re.sub(r"-?\d+(\.\d+)?", "N", reason)
    return re.sub(r"\b(red|orange|yellow|green|blue|violet|pink)\b", "C", text)


def aggregate(results: list[dict]) -> dict:
    """The report: per-trial results plus the summary statistics, computed in seed order (trials finish in
    any order; a mean summed in finishing order differs in its last bit between two runs of the same seeds)."""
    results = sorted(results, key=lambda r: r["seed"])
    n = len(results)
    # a tree's own ERROR (a misconfigured node, the watchdog) is a task result; only a trial that never
    # produced a result is an infrastructure error
    task = [r for r in results if "infrastructure_error" not in r]
    robot = np.array([r["robot_seconds"] for r in task]) if task else np.zeros(0)
    wall = np.array([r["wall_seconds"] for r in task]) if task else np.zeros(0)
    scores = [r["score"] for r in task if r.get("score") is not None]
    reasons = Counter()
    for r in task:
        for f in r["failures"]:
            reasons[f"{f['node']}: {_reason_class(f['reason'])}"] += 1
        if not r["success"] and not r["failures"]:
            reasons[f"(no failure recorded): {r.get('reason', '')}"] += 1
    pct = lambda a, q: float(np.percentile(a, q)) if len(a) else math.nan  # noqa: E731
    return {
        "trials": n,
        "infrastructure_errors": n - len(task),
        "infrastructure_retries": sum(max(0, r.get("attempts", 1) - 1) for r in results),
        "success_rate": (sum(r["success"] for r in task) / len(task)) if task else 0.0,
        # the tree said SUCCESS but the scorer found its goal unmet: on a real arm nobody would know
        "false_successes": sum(1 for r in task if r["status"] == "SUCCESS" and r.get("goal_met") is False),
        "score_mean": float(np.mean(scores)) if scores else None,
        "score_min": min(scores) if scores else None,
        "max_score_mean": float(np.mean([r["max_score"] for r in task if r.get("max_score") is not None]))
        if scores else None,
        "robot_seconds_mean": float(robot.mean()) if len(robot) else math.nan,
        "robot_seconds_p95": pct(robot, 95),
        "wall_seconds_mean": float(wall.mean()) if len(wall) else math.nan,
        "within_time_limit": sum(1 for r in task if r.get("time_limit_s") is None
                                 or r["robot_seconds"] <= r["time_limit_s"]),
        "unintended_contacts": sum(r.get("unintended_contacts") or 0 for r in task),
        "drops": sum(r.get("drops") or 0 for r in task),
        "failures_by_reason": dict(reasons.most_common()),
        **_disturbance_counts(task),
        # what success was judged by: an event's rules, the tree's goal, or (a tree without one) its status
        "scored_by": "event" if any(r.get("event") for r in task) else "goal" if any(
            str(r.get("goal", "")).startswith(("met", "not met")) for r in task) else "none" if task else "event",
        "timed": any(r.get("time_limit_s") is not None for r in task) or not task,
        "results": results,
    }


def _disturbance_counts(results: list[dict]) -> dict:
    """How many disturbances the trials asked for and how many applied (none asked: nothing)."""
    fired = [f for r in results for f in r.get("disturbances", ())]
    if not fired:
        return {}
    missed = Counter(f"{f['spec']}: {_reason_class(f['note'])}" for f in fired if not f["applied"])
    return {"disturbances": len(fired), "disturbances_applied": sum(f["applied"] for f in fired),
            "disturbances_not_applied": dict(missed.most_common())}


def format_table(report: dict, title: str = "") -> str:
    lines = [title] if title else []
    lines += [
        f"trials:               {report['trials']} ({report['infrastructure_errors']} infrastructure errors"
        + (f", {report['infrastructure_retries']} retried after a lost worker" if report.get("infrastructure_retries")
           else "") + ")",
        f"{_success_label(report)} {100 * report['success_rate']:.1f} %",
        f"false successes:      {report.get('false_successes', 0)} (tree SUCCESS with its goal unmet)",
        f"score mean / min:     {_fmt(report['score_mean'])} / {_fmt(report['score_min'])}"
        f" (max {_fmt(report['max_score_mean'])})",
        f"robot seconds:        mean {report['robot_seconds_mean']:.1f}, p95 {report['robot_seconds_p95']:.1f}",
        f"within time limit:    {report['within_time_limit']} of {report['trials']}" if report.get("timed", True)
        else "within time limit:    - (no event: no time limit)",
        f"wall seconds / trial: {report['wall_seconds_mean']:.1f}",
        f"unintended contacts:  {report['unintended_contacts']} (arm with a block it was not handling)",
        f"blocks dropped:       {report.get('drops', 0)} (slipped from the fingers in transit)",
    ]
    if report.get("disturbances"):
        lines.append(f"disturbances:         {report['disturbances_applied']} of {report['disturbances']} applied")
        for reason, count in report["disturbances_not_applied"].items():
            lines.append(f"  {count:4d}  not applied: {reason}")
    if report["failures_by_reason"]:
        # a node's FAILURE a selector moved past counts too: a tree that succeeded may list some
        lines.append("failures by reason (every node's FAILURE, those the tree got past too):")
        for reason, count in report["failures_by_reason"].items():
            lines.append(f"  {count:4d}  {reason}")
    return "\n".join(lines)


def _success_label(report: dict) -> str:
    """What success means in this report: the event's full score, the tree's goal, or (no goal) its status."""
    return {"event": "success (full score):", "goal": "success (goal met):  ",
            "none": "success (no goal):   "}[report.get("scored_by", "event")]


def _fmt(v) -> str:
    return "-" if v is None else (f"{v:.1f}" if isinstance(v, float) else str(v))


def evaluate(trials: list[Trial], executor, progress: Callable[[dict], None] | None = None) -> tuple[dict, bool]:
    """Run every trial; returns (report, interrupted). Ctrl-C stops early with a partial report."""
    results: list[dict] = []
    interrupted = False
    stream = executor.run(trials)
    try:
        for result in stream:
            results.append(result)
            if progress:
                progress(result)
    except KeyboardInterrupt:
        interrupted = True
        close = getattr(stream, "close", None)
        if close:
            close()
    report = aggregate(results)
    report["interrupted"] = interrupted
    report["trials_planned"] = len(trials)
    return report, interrupted


__all__ = [
    "Trial",
    "run_one",
    "error_result",
    "LocalExecutor",
    "Progress",
    "aggregate",
    "format_table",
    "evaluate",
    "asdict",
]
