"""Wall time of runs with and without tracing, side by side in one process (never asserted).

    python benchmarks/trace_overhead.py                 # synthetic tree on a fake arm
    python benchmarks/trace_overhead.py --sim TREE.yaml  # a tree in the PyBullet twin (e.g. trees/event1.yaml)

Synthetic: a tree of ``--leaves`` moving leaves under sequences/selectors, repeated, on a fake arm whose
joints are linear in backend time; ``--ticks`` ticks per run. Three variants, interleaved over
``--repeat`` rounds (best of): no tracer at all, ``open_tracer(None)`` (the no-op path), and a real
Tracer writing an .rrd. The ratio traced/untraced is bounded (<= 1.10 for event 1 in the sim).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import py_trees
from py_trees.common import Status

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from armbt.drivers.base import Arm, Backend, ManualClock  # noqa: E402
from armbt.model import ArmModel  # noqa: E402
from armbt.trace import NULL_TRACER, Tracer, open_tracer  # noqa: E402

PERIOD = 0.02


class FakeArm(Arm):
    def __init__(self, clock):
        self.model = ArmModel.rx200()
        self.clock = clock
        self.q0 = np.zeros(5)
        self.target = np.zeros(5)
        self.t0 = 0.0
        self.duration = 0.0

    def joint_positions(self):
        w = 1.0 if self.duration <= 0 else min(1.0, (self.clock.now() - self.t0) / self.duration)
        return self.q0 + w * (self.target - self.q0)

    def joint_velocities(self):
        return np.zeros(5)

    def move_to(self, target, duration):
        self.q0 = self.joint_positions()
        self.target, self.t0, self.duration = np.asarray(target, float), self.clock.now(), duration

    def execute(self, trajectory):
        self.move_to(trajectory.final, trajectory.duration)

    def is_moving(self):
        return self.clock.now() - self.t0 < self.duration

    def halt(self):
        self.duration = 0.0

    def set_torque(self, enabled):
        pass

    def open_gripper(self):
        pass

    def close_gripper(self):
        pass

    def gripper_opening(self):
        return 0.05

    def is_holding(self):
        return False


class Move(py_trees.behaviour.Behaviour):
    def __init__(self, name, arm, rng):
        super().__init__(name)
        self.arm, self.rng = arm, rng
        self.skill_name = name.rstrip("0123456789")

    def initialise(self):
        self.arm.move_to(self.rng.uniform(-0.5, 0.5, 5), float(self.rng.uniform(0.1, 0.4)))

    def update(self):
        return Status.RUNNING if self.arm.is_moving() else Status.SUCCESS


def make_tree(arm, leaves, seed=0):
    rng = np.random.default_rng(seed)
    kinds = ["detect", "pickup", "place", "home"]
    groups = []
    for g in range(0, leaves, 4):
        children = [Move(f"{kinds[k % 4]}{g + k}", arm, rng) for k in range(min(4, leaves - g))]
        groups.append(py_trees.composites.Sequence(f"step{g // 4}", memory=True, children=children))
    body = py_trees.composites.Sequence("body", memory=True, children=groups)
    return py_trees.decorators.Repeat("loop", child=body, num_success=-1)


def run_synthetic(ticks, leaves, tracer):
    clock = ManualClock()
    backend = Backend("fake", FakeArm(clock), clock)
    root = make_tree(backend.arm, leaves)
    if tracer is not None:
        tracer.start(root, model=backend.arm.model, urdf_path="auto", backend=backend, tree_name="synthetic")
    t0 = time.perf_counter()
    for tick in range(ticks):
        root.tick_once()
        if tracer is not None:
            tracer.on_tick(tick, clock.now(), root, backend)
        clock.advance(PERIOD)
    if tracer is not None:
        tracer.close(result="SUCCESS")
    return time.perf_counter() - t0


def synthetic(args):
    tmp = Path(tempfile.mkdtemp(prefix="armbt_trace_bench_"))
    best = {"untraced": float("inf"), "null tracer": float("inf"), "traced": float("inf")}
    size = 0
    for r in range(args.repeat):
        best["untraced"] = min(best["untraced"], run_synthetic(args.ticks, args.leaves, None))
        best["null tracer"] = min(best["null tracer"], run_synthetic(args.ticks, args.leaves, open_tracer(None)))
        path = tmp / f"run{r}.rrd"
        best["traced"] = min(best["traced"], run_synthetic(args.ticks, args.leaves, Tracer(path)))
        size = path.stat().st_size
    base = best["untraced"]
    print(f"synthetic: {args.ticks} ticks, {args.leaves} leaves ({args.leaves + args.leaves // 4 + 2} nodes), "
          f"best of {args.repeat}")
    for name, t in best.items():
        print(f"  {name:12s} {t * 1e3:9.1f} ms  {t / args.ticks * 1e6:8.1f} us/tick  x{t / base:6.2f}")
    print(f"  tracer cost  {(best['traced'] - base) / args.ticks * 1e6:.1f} us/tick; recording {size / 1e6:.2f} MB")
    print("  (the synthetic tree does no physics or vision, so the ratio here is an upper bound on the "
          "sim's: compare the absolute us/tick with a sim tick)")


def sim(args):
    from armbt.trials.run import run_trial

    # run_trial is what `armbt run --trace` does: the tracer also gets every camera frame and detection
    tmp = Path(tempfile.mkdtemp(prefix="armbt_trace_bench_"))
    rows = {"untraced": [], "traced": []}
    for r in range(args.repeat):
        for name in ("untraced", "traced"):
            tracer = open_tracer(tmp / f"sim{r}.rrd") if name == "traced" else None
            t0, c0 = time.perf_counter(), time.process_time()
            try:
                summary = run_trial(args.sim, seed=args.seed or 0, rate=args.rate, tracer=tracer,
                                    handle_sigint=False)
            finally:
                if tracer is not None:
                    tracer.close()
            rows[name].append((time.perf_counter() - t0, time.process_time() - c0, summary["ticks"],
                               summary["status"]))
    # CPU seconds of this process (rerun's writer threads included) are far steadier than wall time
    # on a shared machine: other processes' load moves the wall clock, not this process's CPU time
    base = min(r[0] for r in rows["untraced"])
    cpu_base = min(r[1] for r in rows["untraced"])
    print(f"sim: {args.sim}, best of {args.repeat}")
    for name, rs in rows.items():
        t, cpu = min(r[0] for r in rs), min(r[1] for r in rs)
        print(f"  {name:9s} wall {t:8.3f} s x{t / base:5.3f}   cpu {cpu:8.3f} s x{cpu / cpu_base:5.3f}   "
              f"{rs[0][2]} ticks  {rs[0][3]}")


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--ticks", type=int, default=3000)
    parser.add_argument("--leaves", type=int, default=16)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--sim", metavar="TREE.yaml", help="run this tree in the sim instead of the synthetic tree")
    parser.add_argument("--seed", type=int, default=None)
    parser.add_argument("--rate", type=float, default=20.0)
    args = parser.parse_args()
    if args.sim:
        sim(args)
    else:
        synthetic(args)


if __name__ == "__main__":
    main()
