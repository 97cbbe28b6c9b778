"""Task time against a lower bound: how far a tree's robot seconds are from what the arm could do.

    python benchmarks/task_time.py [--levels event1-l2 event4-l1] [--seeds 10] [--seed-start 0]
                                   [--param strategy=adaptive] [--trees DIR] [--json out.json]
                                   [--compare before.json]

Runs each level's tree (``trees/<event>.yaml``) in the ideal twin for every seed and records what the run
itself did: every block it picked up (the grasp step's joints, psi, roll, the block's height) and every
place (the release step's), in order. The **bound** for that run:

* from the previous release pose (the run's start pose for the first block) to the grasp -- a rest-to-rest
  move, each joint at its own minimum time (trapezoid at the model's velocity and acceleration limits),
  the slowest joint deciding;
* close the fingers from fully open onto the block at the sim's finger speed;
* lift one block height, move to one block height over the slot, lower to the release: one move through
  those via points without stopping, each joint at its own minimum time (it stops only where it turns);
* open the fingers fully again;
* vision free (no look, no park).

Beside it: the run's **actual** robot seconds (the runner's clock from the first tick to the last) and the
ratio, plus where the actual time went (robot seconds inside each skill kind). ``--compare`` prints a
saved run's actual seconds (``--json`` of an earlier run) as the *before* column.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

from armbt.drivers.sim.arm import GRIPPER_SPEED
from armbt.kinematics import ik
from armbt.model import ArmModel

ROOT = Path(__file__).resolve().parent.parent
LIMITS = {"event1-l2": 1.5, "event2-l2": 1.5}  # the target ratio; 2.0 elsewhere


def rest_to_rest(d: float, v: float, a: float) -> float:
    """Minimum time to move one joint by ``d`` from rest to rest under |v| <= v, |a| <= a."""
    d = abs(d)
    return d / v + v / a if d > v * v / a else 2.0 * math.sqrt(d / a)


def joint_time_through(values, v: float, a: float) -> float:
    """Minimum time for one joint to visit ``values`` in order, starting and ending at rest.

    Between turning points the joint never needs to stop (a via point on a monotone stretch is passed
    at speed), at a turning point it must: the sum of rest-to-rest times over the monotone stretches."""
    x = [float(values[0])]
    for val in values[1:]:
        val = float(val)
        if abs(val - x[-1]) < 1e-12:
            continue
        if len(x) >= 2 and (val - x[-1]) * (x[-1] - x[-2]) > 0:
            x[-1] = val  # same direction: the earlier point is a via point passed at speed
        else:
            x.append(val)
    return sum(rest_to_rest(b - c, v, a) for c, b in zip(x[:-1], x[1:]))


def move_time_through(model: ArmModel, qs) -> float:
    """The slowest joint's :func:`joint_time_through` (joints unsynchronised: a lower bound)."""
    qs = np.asarray(qs, float)
    return max(joint_time_through(qs[:, j], model.velocity_limits[j], model.accel_limits[j]) for j in range(5))


def _raised(model, q, xyz, psi, roll, dz) -> np.ndarray:
    """Joints with the gripper point ``dz`` above ``xyz`` at the same psi and roll, nearest ``q``."""
    sols = ik(model, np.asarray(xyz, float) + [0.0, 0.0, dz], [psi], roll=roll if roll is not None else 0.0)
    valid = np.flatnonzero(sols.valid)
    if not len(valid):
        return np.asarray(q, float)  # out of reach one block higher: the bound simply skips the via point
    cand = sols.q[valid]
    return cand[int(np.argmin(np.abs(cand - q).max(axis=1)))]


def gripper_time(model, edge: float) -> float:
    """One finger stroke between fully open and ``edge`` at the sim's finger speed (each finger half)."""
    return max(model.gripper_max - edge, 0.0) / 2.0 / GRIPPER_SPEED


def lower_bound(model: ArmModel, start_q, events) -> dict:
    """The bound (module doc) of a run's pick/place ``events`` [(kind, step, edge)], in seconds."""
    total, moves, grip = 0.0, 0.0, 0.0
    prev = np.asarray(start_q, float)
    grasp = None
    for kind, step, edge in events:
        if kind == "grasp":
            moves += move_time_through(model, [prev, step.q])
            grip += gripper_time(model, edge)
            grasp = (step, edge)
        elif kind == "release" and grasp is not None:
            g, e = grasp
            lift = _raised(model, g.q, g.xyz, g.psi, g.roll, e)
            over = _raised(model, step.q, step.xyz, step.psi, step.roll, e)
            moves += move_time_through(model, [g.q, lift, over, step.q])
            grip += gripper_time(model, e)
            prev = np.asarray(step.q, float)
            grasp = None
    total = moves + grip
    return {"bound": total, "bound_moves": moves, "bound_gripper": grip}


class Recorder:
    """Records the run's grasps and releases (from the motion skills that succeeded) and the robot seconds
    spent in each skill kind. Installed around the motion skills' ``update`` for one run."""

    def __init__(self):
        self.events: list = []
        self.spent: dict[str, float] = defaultdict(float)
        self.phases: dict[str, float] = defaultdict(float)
        self.start_q = None
        self._last_edge = 0.038

    def on_start(self, runner):
        self.start_q = np.asarray(runner.context.backend.arm.joint_positions(), float).copy()

    def install(self):
        from armbt.skills.base import MotionSkill

        recorder = self
        original_init, original_update = MotionSkill.initialise, MotionSkill.update

        def initialise(skill):
            skill._bench_t0 = skill.clock.now()
            original_init(skill)

        def update(skill):
            status = original_update(skill)
            if status.name != "RUNNING":
                recorder.spent[skill.skill_name] += skill.clock.now() - skill._bench_t0
                skill._bench_t0 = skill.clock.now()
                if status.name == "SUCCESS" and skill.execution is not None:
                    recorder._note(skill)
            return status

        from armbt.skills.execute import PlanExecution

        original_enter = PlanExecution._enter

        def enter(execution, phase):
            # robot seconds per executor phase: arm moving, waiting for the fingers, settling
            if getattr(execution, "_bench_phase", None) is not None:
                recorder.phases[execution._bench_phase] += execution.clock.now() - execution._bench_since
            execution._bench_phase, execution._bench_since = phase, execution.clock.now()
            original_enter(execution, phase)

        MotionSkill.initialise, MotionSkill.update, PlanExecution._enter = initialise, update, enter
        return lambda: (setattr(MotionSkill, "initialise", original_init),
                        setattr(MotionSkill, "update", original_update),
                        setattr(PlanExecution, "_enter", original_enter))

    def _note(self, skill):
        block = getattr(skill, "block", None)
        for step in skill.execution.steps:
            if step.name == "grasp" and step.gripper == "close":
                self._last_edge = float(block.height) if block is not None else self._last_edge
                self.events.append(("grasp", step, self._last_edge))
            elif step.name == "release" and step.gripper == "open":
                self.events.append(("release", step, self._last_edge))


def run_level(level: str, seed: int, params: dict, trees: Path = ROOT / "trees") -> dict:
    from armbt.trials.run import run_trial

    recorder = Recorder()
    uninstall = recorder.install()
    try:
        tree = Path(trees) / f"{level.split('-')[0]}.yaml"
        t0 = time.perf_counter()
        summary = run_trial(str(tree), scene=level, seed=seed, params=dict(params), handle_sigint=False,
                            hooks=[recorder])
        wall = time.perf_counter() - t0
    finally:
        uninstall()
    model = ArmModel.rx200()
    bound = lower_bound(model, recorder.start_q, recorder.events)
    actual = float(summary["robot_seconds"])
    return {"level": level, "seed": seed, "actual": actual, **bound,
            "ratio": actual / bound["bound"] if bound["bound"] > 0 else float("nan"),
            "blocks": sum(1 for e in recorder.events if e[0] == "release"),
            "success": bool(summary.get("success", summary["status"] == "SUCCESS")),
            "contacts": summary.get("unintended_contacts"), "drops": summary.get("drops"),
            "time_limit_s": summary.get("time_limit_s"), "spent": dict(recorder.spent),
            "phases": {k: v for k, v in recorder.phases.items() if k in ("move", "gripper", "settle")}, "wall": wall}


def _seed_list(text: str) -> list[int]:
    return [int(s) for s in text.split(",")]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--levels", nargs="+", default=["event1-l2", "event4-l1"])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--seed-start", type=int, default=0)
    ap.add_argument("--param", "-p", action="append", default=[], help="tree param override NAME=VALUE")
    ap.add_argument("--trees", default=str(ROOT / "trees"), help="folder of the <event>.yaml trees (default: trees/)")
    ap.add_argument("--json", help="write every row as JSON")
    ap.add_argument("--compare", help="a --json file of an earlier run: its actual seconds as 'before'")
    args = ap.parse_args(argv)
    params = {}
    for item in args.param:
        name, _, value = item.partition("=")
        params[name] = value
    before = {}
    if args.compare:
        for row in json.loads(Path(args.compare).read_text()):
            before[(row["level"], row["seed"])] = row
    rows = []
    print(f"{'level':<11} {'seed':>4} {'blocks':>6} {'bound':>6} {'before':>7} {'actual':>7} {'ratio':>6} "
          f"{'ok':>3} {'cont':>4} {'drop':>4}  where the time went (robot s)", flush=True)
    for level in args.levels:
        for seed in range(args.seed_start, args.seed_start + args.seeds):
            row = run_level(level, seed, params, Path(args.trees))
            rows.append(row)
            b = before.get((level, seed))
            spent = ", ".join(f"{k} {v:.1f}" for k, v in sorted(row["spent"].items(), key=lambda kv: -kv[1]))
            spent += " | " + ", ".join(f"{k} {v:.1f}" for k, v in row["phases"].items())
            print(f"{level:<11} {seed:>4} {row['blocks']:>6} {row['bound']:>6.1f} "
                  f"{b['actual'] if b else float('nan'):>7.1f} {row['actual']:>7.1f} {row['ratio']:>6.2f} "
                  f"{'y' if row['success'] else 'N':>3} {row['contacts']:>4} {row['drops']:>4}  {spent}", flush=True)
    print()
    print(f"{'level':<11} {'seeds':>5} {'bound':>6} {'before':>7} {'after':>7} {'ratio b/a':>11} {'target':>6} "
          f"{'success':>7} {'cont':>4} {'drop':>4}")
    for level in args.levels:
        rs = [r for r in rows if r["level"] == level]
        bs = [before[(level, r["seed"])] for r in rs if (level, r["seed"]) in before]
        mean = statistics.fmean
        rb = f"{mean(b['actual'] / r['bound'] for b, r in zip(bs, rs)):.2f}" if bs else "-"
        print(f"{level:<11} {len(rs):>5} {mean(r['bound'] for r in rs):>6.1f} "
              f"{mean(b['actual'] for b in bs) if bs else float('nan'):>7.1f} {mean(r['actual'] for r in rs):>7.1f} "
              f"{rb:>5}/{mean(r['ratio'] for r in rs):<5.2f} {LIMITS.get(level, 2.0):>6.1f} "
              f"{100 * mean(r['success'] for r in rs):>6.0f}% {sum(r['contacts'] or 0 for r in rs):>4} "
              f"{sum(r['drops'] or 0 for r in rs):>4}")
    if args.json:
        for r in rows:
            r.pop("wall", None)
        Path(args.json).write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
