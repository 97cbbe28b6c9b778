"""Tick overhead: a tree built by armbt (YAML -> loader -> build -> Runner) versus the same tree hand-built in
raw py_trees and ticked with ``tick_once`` in a bare loop; and, with ``--baseline``, armbt versus another
checkout of armbt (the code to be no worse than).

    python benchmarks/tick_overhead.py [--ticks 200] [--rounds 9]
    python benchmarks/tick_overhead.py --baseline /path/to/other/checkout [--rounds 9]

Every leaf returns SUCCESS and every composite has memory=false, so every node is ticked every tick.
Target: armbt <= 1.2x raw py_trees per tick; no worse than the baseline checkout.

A busy machine changes every absolute figure, so each figure is a ratio measured within one round, and the
rounds interleave what they compare: one round times raw py_trees and armbt back to back in one process
(its ratio is armbt's overhead), and with ``--baseline`` each round runs the baseline checkout and then this
one, each in a fresh subprocess timing the same trees (its ratio is this checkout's time over the
baseline's; its overhead/baseline is armbt/raw over the baseline's armbt/raw, each taken within one
process, the figure least moved by load). What is printed is the median of the per-round ratios, with
their spread (lowest-highest) and the load average while the rounds ran. Times are the process's CPU
seconds (``time.process_time``), not the wall clock's: on a shared machine the wall clock also counts the
time other processes held the core.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

NODES = (100, 1000)
HERE = Path(__file__).resolve()


def shape(nodes: int, fanout: int = 9) -> int:
    """Number of sequences (each with `fanout` leaves) under one root to reach ~`nodes` nodes."""
    return max(1, round((nodes - 1) / (fanout + 1)))


def yaml_tree(nodes: int, fanout: int = 9) -> str:
    groups = shape(nodes, fanout)
    lines = ["root:", "  sequence:", "    memory: false", "    children:"]
    for _ in range(groups):
        lines.append("      - sequence: {memory: false, children: [" + ", ".join(["bench_ok"] * fanout) + "]}")
    return "\n".join(lines) + "\n"


class Bench:
    """The trees and their timings, with armbt imported from whichever checkout ``sys.path`` finds."""

    def __init__(self, tmp: str):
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
            """Always SUCCESS (the raw py_trees leaf)."""

            def update(self):
                return Status.SUCCESS

        self.py_trees, self.RawOk = py_trees, RawOk
        self.RunContext, self.Runner, self.build, self.Backend, self.ManualClock = (RunContext, Runner, build, Backend,
                                                                                    ManualClock)
        self.specs = {}
        for nodes in NODES:
            path = os.path.join(tmp, f"bench{nodes}.yaml")
            Path(path).write_text(yaml_tree(nodes))
            self.specs[nodes] = load_tree(path)

    def _context(self):
        return self.RunContext(backend=self.Backend("bench", arm=None, clock=self.ManualClock()))

    def raw(self, nodes: int, ticks: int) -> float:
        """CPU seconds per tick of the hand-built py_trees tree."""
        Sequence = self.py_trees.composites.Sequence
        kids = [Sequence("sequence", memory=False, children=[self.RawOk("bench_ok") for _ in range(9)])
                for _ in range(shape(nodes))]
        return _ticking(Sequence("sequence", memory=False, children=kids), ticks)

    def tree(self, nodes: int, ticks: int) -> float:
        """CPU seconds per tick of the tree armbt built from YAML, ticked in a bare loop."""
        return _ticking(self.build(self.specs[nodes], self._context()), ticks)

    def runner(self, nodes: int, ticks: int) -> float:
        """CPU seconds per tick of armbt's whole runner loop (tick, hooks, clock advance); the root repeats
        forever, so the runner stops at ``max_ticks``."""
        root = self.build(self.specs[nodes], self._context())
        runner = self.Runner(root, self._context(), max_ticks=ticks, handle_sigint=False)
        runner.root = self.py_trees.decorators.Repeat("forever", root, num_success=-1)
        t0 = time.process_time()
        runner.run()
        return (time.process_time() - t0) / ticks


def _ticking(root, ticks: int) -> float:
    for _ in range(10):  # warm-up: first ticks set up statuses and caches
        root.tick_once()
    t0 = time.process_time()
    for _ in range(ticks):
        root.tick_once()
    return (time.process_time() - t0) / ticks


def measure(bench: Bench, ticks: int, repeats: int) -> dict[int, dict[str, float]]:
    """Best of ``repeats`` seconds per tick of raw, tree and runner for every tree size, interleaved."""
    out = {}
    for nodes in NODES:
        best = {"raw": float("inf"), "tree": float("inf"), "runner": float("inf")}
        for _ in range(repeats):
            for kind in best:
                best[kind] = min(best[kind], getattr(bench, kind)(nodes, ticks))
        out[nodes] = best
    return out


def worker(src: str, ticks: int, repeats: int) -> None:
    """One subprocess's round: armbt from checkout ``src``; prints its timings as JSON."""
    sys.path.insert(0, str(Path(src) / "src"))
    import armbt

    where = Path(armbt.__file__).resolve()
    if Path(src).resolve() / "src" not in where.parents:
        raise SystemExit(f"armbt was imported from {where}, not from {src}")
    with tempfile.TemporaryDirectory() as tmp:
        print(json.dumps(measure(Bench(tmp), ticks, repeats)))


def _subprocess_round(src: Path, ticks: int, repeats: int) -> dict[int, dict[str, float]]:
    done = subprocess.run([sys.executable, str(HERE), "--worker", str(src), "--ticks", str(ticks),
                           "--repeats", str(repeats)], capture_output=True, text=True, check=False)
    if done.returncode:
        raise SystemExit(f"the round in {src} failed: {(done.stderr.strip().splitlines() or ['?'])[-1]}")
    return {int(k): v for k, v in json.loads(done.stdout.strip().splitlines()[-1]).items()}


def _spread(ratios: list[float]) -> str:
    return f"{statistics.median(ratios):5.2f} ({min(ratios):.2f}-{max(ratios):.2f})"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--ticks", type=int, default=200)
    parser.add_argument("--repeats", type=int, default=3, help="timings per round, the best kept")
    parser.add_argument("--rounds", type=int, default=9, help="interleaved rounds, the median ratio printed")
    parser.add_argument("--baseline", metavar="CHECKOUT", type=Path,
                        help="another checkout of armbt (its src/ is imported) to compare this one with")
    parser.add_argument("--worker", metavar="CHECKOUT", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        worker(args.worker, args.ticks, args.repeats)
        return
    here = HERE.parent.parent
    loads = [os.getloadavg()[0]]
    rounds: list[tuple[dict, dict | None]] = []
    for _ in range(args.rounds):
        if args.baseline:  # A (the baseline), then B (this checkout): fresh processes, same trees
            base = _subprocess_round(args.baseline, args.ticks, args.repeats)
            rounds.append((_subprocess_round(here, args.ticks, args.repeats), base))
        else:
            if not rounds:
                sys.path.insert(0, str(here / "src"))
                tmp = tempfile.mkdtemp()
                bench = Bench(tmp)
            rounds.append((measure(bench, args.ticks, args.repeats), None))
        loads.append(os.getloadavg()[0])
        print(f"round {len(rounds)}/{args.rounds} done (load {loads[-1]:.1f})", file=sys.stderr, flush=True)
    print(f"{args.rounds} rounds of {args.ticks} ticks (best of {args.repeats} per round); load average "
          f"{min(loads):.1f}-{max(loads):.1f} (1 min) on {os.cpu_count()} cores while they ran")
    print("ratios: median of the per-round ratios (lowest-highest)")
    header = f"{'nodes':>6} {'us/tick raw':>12} {'us/tick armbt':>14} {'armbt/raw':>18} {'armbt+runner/raw':>18}"
    if args.baseline:
        header += f" {'armbt/baseline':>18} {'+runner/baseline':>18} {'overhead/baseline':>18}"
    print(header)
    for nodes in NODES:
        ours = [r[nodes] for r, _ in rounds]
        line = (f"{nodes:>6} {1e6 * statistics.median(o['raw'] for o in ours):>12.1f} "
                f"{1e6 * statistics.median(o['tree'] for o in ours):>14.1f} "
                f"{_spread([o['tree'] / o['raw'] for o in ours]):>18} "
                f"{_spread([o['runner'] / o['raw'] for o in ours]):>18}")
        if args.baseline:
            pairs = [(r[nodes], b[nodes]) for r, b in rounds]
            line += (f" {_spread([o['tree'] / b['tree'] for o, b in pairs]):>18} "
                     f"{_spread([o['runner'] / b['runner'] for o, b in pairs]):>18} "
                     f"{_spread([(o['tree'] / o['raw']) / (b['tree'] / b['raw']) for o, b in pairs]):>18}")
        print(line)
    if args.baseline:
        print(f"baseline {args.baseline}: armbt/raw "
              + ", ".join(f"{n} nodes {_spread([b[n]['tree'] / b[n]['raw'] for _, b in rounds])}" for n in NODES))


if __name__ == "__main__":
    main()
