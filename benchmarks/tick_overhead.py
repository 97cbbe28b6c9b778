"""Tick overhead: a tree built by armbt (YAML -> loader -> build -> Runner) versus the same tree
hand-built in raw py_trees and ticked with ``tick_once`` in a bare loop. Same process, side by side.

    /work/venv/bin/python benchmarks/tick_overhead.py [--ticks 300]

Every leaf returns SUCCESS and every composite has memory=false, so every node is ticked every tick.
Target: armbt <= 1.2x raw py_trees per tick.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

import py_trees
from py_trees.common import Status

from armbt.bt import RunContext, Runner, Skill, build, load_tree, skill
from armbt.drivers.base import Backend, ManualClock


@skill("bench_ok")
class BenchOk(Skill):
    """Always SUCCESS (benchmark leaf)."""

    def update(self):
        return Status.SUCCESS


class RawOk(py_trees.behaviour.Behaviour):
    def update(self):
        return Status.SUCCESS


def shape(nodes: int, fanout: int = 9) -> int:
    """Number of sequences (each with `fanout` leaves) under one root to reach ~`nodes` nodes."""
    return max(1, round((nodes - 1) / (fanout + 1)))


def yaml_tree(nodes: int, fanout: int = 9) -> str:
    groups = shape(nodes, fanout)
    lines = ["root:", "  sequence:", "    memory: false", "    children:"]
    for _ in range(groups):
        lines.append("      - sequence: {memory: false, children: [" + ", ".join(["bench_ok"] * fanout) + "]}")
    return "\n".join(lines) + "\n"


def raw_tree(nodes: int, fanout: int = 9):
    groups = shape(nodes, fanout)
    kids = [py_trees.composites.Sequence("sequence", memory=False,
                                         children=[RawOk("bench_ok") for _ in range(fanout)]) for _ in range(groups)]
    return py_trees.composites.Sequence("sequence", memory=False, children=kids)


def time_raw(root, ticks: int) -> float:
    t0 = time.perf_counter()
    for _ in range(ticks):
        root.tick_once()
    return time.perf_counter() - t0


def time_armbt(path: str, ticks: int) -> tuple[float, float, int]:
    spec = load_tree(path)
    ctx = RunContext(backend=Backend("bench", arm=None, clock=ManualClock()))
    root = build(spec, ctx)
    t0 = time.perf_counter()
    for _ in range(ticks):
        root.tick_once()
    tree_only = time.perf_counter() - t0
    # the full runner loop (tick + hooks + clock advance); the tree never finishes, stop by max_ticks
    root = build(spec, RunContext(backend=Backend("bench", arm=None, clock=ManualClock())))
    runner = Runner(root, RunContext(backend=Backend("bench", arm=None, clock=ManualClock())), max_ticks=ticks,
                    handle_sigint=False)
    runner.root = root
    # make the root never finish: wrap in a repeat-forever decorator
    runner.root = py_trees.decorators.Repeat("forever", root, num_success=-1)
    t0 = time.perf_counter()
    runner.run()
    with_runner = time.perf_counter() - t0
    return tree_only, with_runner, spec.count()


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--ticks", type=int, default=300)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    print(f"{'nodes':>6} {'raw ticks/s':>12} {'armbt ticks/s':>14} {'+runner ticks/s':>16} {'us/tick raw':>12} "
          f"{'us/tick armbt':>14} {'ratio':>6} {'ratio+runner':>13}")
    with tempfile.TemporaryDirectory() as tmp:
        for nodes in (100, 1000):
            path = os.path.join(tmp, f"bench{nodes}.yaml")
            with open(path, "w") as handle:
                handle.write(yaml_tree(nodes))
            raw_best = tree_best = run_best = float("inf")
            count = 0
            for _ in range(args.repeats):  # interleave, keep the best of each
                raw_best = min(raw_best, time_raw(raw_tree(nodes), args.ticks))
                tree_only, with_runner, count = time_armbt(path, args.ticks)
                tree_best, run_best = min(tree_best, tree_only), min(run_best, with_runner)
            n = args.ticks
            print(f"{count:>6} {n / raw_best:>12.0f} {n / tree_best:>14.0f} {n / run_best:>16.0f} "
                  f"{1e6 * raw_best / n:>12.1f} {1e6 * tree_best / n:>14.1f} {tree_best / raw_best:>6.2f} "
                  f"{run_best / raw_best:>13.2f}")


if __name__ == "__main__":
    main()
