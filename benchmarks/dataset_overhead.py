"""What recording a run as a LeRobot episode costs: the same seeds run without and with the recorder,
interleaved in this process (plain, recorded, plain, recorded ... on the same seed), so the machine's
load falls on both sides alike.

    python benchmarks/dataset_overhead.py [--tree trees/event1.yaml] [--scene event1-l2] [--seeds 2]
                                          [--rounds 3] [--realism P] [--fps 30] [--size 640x480] [--no-camera]

Every round runs each seed plain, then recorded; each such pair gives the ratios recorded / plain of

* **wall** seconds -- what the budget (1.3x) is about. The painter (the recorder's process,
  :mod:`armbt.dataset.painter`) renders and encodes beside the run: where a core is free for it the wall
  ratio is about the run's CPU ratio (or the painter's CPU over the run's, if the painter is the slower);
  where every core is busy it tends to the all-CPU ratio;
* **run** CPU seconds of the thread that ticks the tree and steps the twin: what recording adds to the
  run itself;
* **painter** CPU seconds over the plain run's CPU seconds: under 1, the painter keeps up with the run
  on a core of its own;
* **all** CPU seconds (this process and the painter): what recording costs a machine whose cores are
  all busy.

The summary gives the median of the per-pair ratios with their range, and the load average beside them
(the 1-minute figure after each pair). The robot seconds of both runs of a pair must be identical (the
recorder changes nothing the tree sees). Before the first pair one untimed plain run and a round trip to
the painter pay the process's one-time costs (imports, cached scene backgrounds), so no pair carries them.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import tempfile
import time
from pathlib import Path

from armbt.dataset import painter as painting
from armbt.dataset.episodes import EpisodeJob, append, recorder_for
from armbt.dataset.recorder import extras_of
from armbt.trials.run import run_trial


class Meter:
    """Wall, run-thread and process CPU seconds of what runs between ``start`` and ``stop``."""

    def start(self) -> None:
        self.t, self.run, self.cpu = time.perf_counter(), time.thread_time(), time.process_time()

    def stop(self, painter: float = 0.0) -> dict:
        return {"wall": time.perf_counter() - self.t, "run": time.thread_time() - self.run, "painter": painter,
                "cpu": time.process_time() - self.cpu + painter}


def spread(values: list[float]) -> str:
    """``median [min-max]`` of per-pair ratios."""
    return f"{statistics.median(values):.2f} [{min(values):.2f}-{max(values):.2f}]"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--tree", default="trees/event1.yaml")
    parser.add_argument("--scene", default="event1-l2")
    parser.add_argument("--seeds", type=int, default=2)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--fps", type=int, default=30)
    parser.add_argument("--size", default="640x480")
    parser.add_argument("--no-camera", action="store_true")
    parser.add_argument("--realism", default="ideal")
    args = parser.parse_args()
    size = tuple(int(v) for v in args.size.split("x"))
    out = Path(tempfile.mkdtemp(prefix="armbt-ds-bench-"))
    options = {"realism": args.realism}
    meter = Meter()

    def plain_run(seed: int) -> tuple[dict, dict]:
        meter.start()
        summary = run_trial(args.tree, scene=args.scene, seed=seed, handle_sigint=False, backend_options=options)
        return summary, meter.stop()

    def recorded_run(seed: int) -> tuple[dict, dict, int]:
        job = EpisodeJob(args.tree, args.scene, seed, str(out), fps=args.fps, size=size,
                         cameras=not args.no_camera, task="bench", realism=args.realism)
        meter.start()
        recorder = recorder_for(job)
        summary = run_trial(args.tree, scene=args.scene, seed=seed, handle_sigint=False, hooks=[recorder],
                            backend_options=options)
        append(out, job.fps, recorder.episode(extras_of(summary, "rx200")), recorder.feature_spec, "rx200")
        return summary, meter.stop(recorder.painter_cpu), len(recorder.state)

    print(f"{args.tree} on {args.scene}, realism {args.realism}, {args.size} at {args.fps} fps"
          f"{'' if args.no_camera else ' (colour and depth)'}; seeds 0..{args.seeds - 1}, {args.rounds} rounds "
          f"interleaved; load average {os.getloadavg()[0]:.2f} at the start")
    print(f"{'round':>5} {'seed':>4} {'robot s':>8} {'frames':>6} | {'wall plain/rec':>15} {'ratio':>5} | "
          f"{'run cpu plain/rec':>17} {'ratio':>5} | {'painter/run':>11} | {'all cpu':>7} | {'load':>5}")
    ratios: dict[str, list[float]] = {"wall": [], "run": [], "painter": [], "cpu": []}
    loads: list[float] = []
    try:
        plain_run(0)  # (untimed: the process's one-time costs)
        if not args.no_camera:
            painting.painter().end()  # (a round trip: the painter's imports are done)
        for round_ in range(args.rounds):
            for seed in range(args.seeds):
                plain, a = plain_run(seed)
                recorded, b, frames = recorded_run(seed)
                assert recorded["robot_seconds"] == plain["robot_seconds"], "the recorder changed the run"
                pair = {"wall": b["wall"] / a["wall"], "run": b["run"] / a["run"], "painter": b["painter"] / a["run"],
                        "cpu": b["cpu"] / a["cpu"]}
                for key, value in pair.items():
                    ratios[key].append(value)
                loads.append(os.getloadavg()[0])
                print(f"{round_:>5} {seed:>4} {plain['robot_seconds']:>8.2f} {frames:>6} | "
                      f"{a['wall']:>7.2f}/{b['wall']:<7.2f} {pair['wall']:>5.2f} | {a['run']:>8.2f}/{b['run']:<8.2f} "
                      f"{pair['run']:>5.2f} | {pair['painter']:>11.2f} | {pair['cpu']:>7.2f} | {loads[-1]:>5.2f}",
                      flush=True)
        print(f"median [range] of {len(loads)} pairs: wall {spread(ratios['wall'])}, run cpu {spread(ratios['run'])}, "
              f"painter/run cpu {spread(ratios['painter'])}, all cpu {spread(ratios['cpu'])}; "
              f"load average {min(loads):.2f}-{max(loads):.2f}")
    finally:
        shutil.rmtree(out, ignore_errors=True)


if __name__ == "__main__":
    main()
