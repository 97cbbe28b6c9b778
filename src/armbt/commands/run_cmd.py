"""``armbt run TREE``: validate a tree, then run it on the sim (default) or the real arm, scored and traced."""

from __future__ import annotations

import sys
import time

from ..bt import exit_code, format_summary, parse_param_overrides, write_json_summary
from ..errors import UsageError
from .tree_cmd import (
    STRATEGY_HELP,
    add_arm_argument,
    add_arm_calibration_argument,
    add_consent_argument,
    add_disturb_argument,
    add_realism_argument,
    add_run_arguments,
    add_tree_arguments,
    check_arm,
    check_disturb,
    check_realism,
)


def register(sub) -> None:
    from ..drivers.sim.scenes import GENERATORS  # every event's levels (scene_cmd imports them for its help too)

    run = sub.add_parser(
        "run",
        help="run a tree on the sim (default) or the real arm",
        description="Validate TREE completely, then run it: in the PyBullet twin (headless, faster than real "
        "time, deterministic for a scene + seed) or on a real arm over its serial bus (RX200, SO-101). Prints a "
        "summary with the event's score on the sim; exit 0 on success, 1 on failure, 3 on ERROR (a misconfigured "
        "node, an internal fault, or the watchdog: robot-time cap or no progress), 130 on Ctrl-C.",
    )
    run.add_argument("tree", metavar="TREE", help="tree file (YAML)")
    run.add_argument("--backend", choices=("sim", "rx200", "so101"), default="sim",
                     help="where to run: the twin, or a real arm's bus (default: sim)")
    run.add_argument("--scene", metavar="NAME|FILE",
                     help=f"sim scene: a generator ({', '.join(GENERATORS)}) or a scene YAML "
                          "(default: level 1 of the tree's event)")
    run.add_argument("--seed", type=int, default=0, help="scene seed (default 0)")
    run.add_argument("--strategy", choices=("seed", "adaptive"),
                     help=STRATEGY_HELP)
    add_realism_argument(run)
    add_arm_argument(run)
    add_arm_calibration_argument(run)
    add_disturb_argument(run)
    run.add_argument("--gui", action="store_true", help="open the PyBullet window")
    run.add_argument("--realtime", action="store_true", help="pace the sim to wall time")
    run.add_argument("--port", help="serial port of the arm (rx200/so101 backend; `armbt emulate` makes one)")
    run.add_argument("--calibration", metavar="FILE",
                     help="rx200: servo calibration YAML (default: the shipped one); so101: LeRobot's calibration "
                          "JSON of the arm (default: the one in LeRobot's calibration folder, if any)")
    run.add_argument("--on-fault", choices=("hold", "torque-off"), default="hold",
                     help="rx200/so101: after a fault or Ctrl-C hold position (default) or switch torque off")
    run.add_argument("--camera", metavar="SPEC",
                     help="camera: sim | realsense[:SERIAL] | uvc[:INDEX] | recorded:DIR | twin:PATH (the camera of "
                          "`armbt emulate --link PATH --twin SCENE`) | none "
                          "(default: the twin's camera on sim, realsense on rx200, uvc on so101)")
    run.add_argument("--save-frames", metavar="DIR",
                     help="write every captured frame to DIR (replay later with --camera recorded:DIR)")
    add_tree_arguments(run, runs=True)
    add_consent_argument(run)
    run.add_argument("--input", "-i", action="append", metavar="NAME=VALUE", default=[],
                     help="give a value to one of the tree's inputs: (parsed as YAML, checked against its declaration)")
    add_run_arguments(run)
    run.add_argument("--dataset", metavar="DIR",
                     help="also record the run as one episode of the LeRobot dataset DIR (created, or appended "
                          "to): joints, commands, camera videos on the robot clock; see `armbt dataset --help`")
    run.add_argument("--btlog", metavar="RUN.btlog",
                     help="also write the run as BehaviorTree.CPP's FileLogger2 file, which Groot2 replays")
    run.add_argument("--groot", metavar="PORT", type=int, nargs="?", const=1667,
                     help="publish the run live to Groot2 (BT.CPP's protocol: ZeroMQ on PORT and PORT+1, "
                          "default 1667; needs pip install 'armbt[groot]')")
    from ..trace import add_trace_arguments

    add_trace_arguments(run)
    run.set_defaults(func=run_command)


def tree_params(args) -> dict:
    params = parse_param_overrides(args.param)
    if getattr(args, "strategy", None):
        params["strategy"] = args.strategy
    return params


def breakdown_lines(entries) -> list[str]:
    """The points lost, one line per reason: blocks that lost the same points for the same reason (a line
    that is not straight costs each of its blocks) are counted on one line."""
    counts: dict[tuple, int] = {}
    for entry in entries:
        key = (entry["max_points"] - entry["points"], entry["reason"])
        counts[key] = counts.get(key, 0) + 1
    return [f"  lost {lost * n} points: {reason}" + (f" ({n} blocks, {lost} each)" if n > 1 else "")
            for (lost, reason), n in counts.items()]


def format_layout(blocks) -> str:
    """The final layout, one block a line (the sim's ground truth)."""
    if blocks is None:
        return "final layout:  (not known on this backend)"
    lines = [f"final layout:  {len(blocks)} block{'s' if len(blocks) != 1 else ''}"]
    for b in sorted(blocks, key=lambda b: (b["position"][0], b["position"][1], b["position"][2])):
        x, y, z = (1000 * v for v in b["position"])
        lines.append(f"  {b['colour']:<7}{b['size']:<6} ({x:6.0f}, {y:6.0f}, {z:4.0f}) mm  level {b.get('level')}")
    return "\n".join(lines)


def groot_hooks(args, load) -> list:
    """The hooks of --btlog and --groot (``load``: the run's tree, loaded again, for its node list)."""
    hooks = []
    if args.btlog:
        if not args.btlog.endswith(".btlog"):
            raise UsageError(f"--btlog {args.btlog}: Groot2 opens only files ending in .btlog")
        from ..bt.btcpp.btlog import BtlogHook

        hooks.append(BtlogHook(args.btlog, load))
    if args.groot is not None:
        if not 0 < args.groot < 65535:
            raise UsageError(f"--groot {args.groot}: a port is 1..65534 (it uses PORT and PORT+1)")
        from ..bt.btcpp.groot import GrootHook

        hooks.append(GrootHook(load, args.groot))
    return hooks


def run_command(args) -> int:
    from ..model import DEFAULT_ARM
    from ..trace import tracer_from_args
    from ..trials.run import run_trial

    params = tree_params(args)
    disturb = check_disturb(args.disturb)
    if disturb and args.backend != "sim":
        raise UsageError("--disturb changes the twin's table: it needs --backend sim")
    options = {}
    if args.backend == "sim":
        options.update(gui=args.gui, realtime=args.realtime, realism=check_realism(args.realism),
                       model=check_arm(args.arm))
    else:
        arm = args.backend if args.arm == DEFAULT_ARM else args.arm  # the backend names its arm
        if check_arm(arm).name != args.backend:
            raise UsageError(f"--arm {args.arm}: the {args.backend} backend drives the {args.backend} "
                             f"(use --backend sim)")
        if args.realism != "ideal":
            raise UsageError("--realism changes the twin; a real arm brings its own errors (use --backend sim)")
        if not args.port:
            raise UsageError(f"the {args.backend} backend needs --port (e.g. /dev/ttyUSB0)")
        options.update(port=args.port, on_fault=args.on_fault, calibration=args.calibration, arm=arm)
    from ..bt import load_tree
    from ..bt.trust import Trust

    consent = dict(allow_imports=args.allow_imports, skills=tuple(args.skills))
    inputs = parse_param_overrides(args.input, "--input")
    # every problem of the tree is reported before a tracer or backend opens
    spec = load_tree(args.tree, params, inputs=inputs, trust=Trust.for_run(**consent))
    if args.backend == "sim" and args.scene is None and spec.goal is None:
        print("armbt run: warning: the tree has no goal: and no --scene is given, so it runs on an empty board "
              "and only its status says success (give --scene event1-l1 or a scene file, and a goal: to be "
              "scored by)", file=sys.stderr)
    recorder = None
    if args.dataset:
        from ..dataset.episodes import recorder_for_run
        from ..dataset.video import _av

        _av()
        recorder = recorder_for_run(args.dataset, args.tree)
    hooks = groot_hooks(args, lambda: load_tree(args.tree, params, inputs=inputs, trust=Trust.for_run(**consent)))
    started = time.perf_counter()
    tracer = tracer_from_args(args)
    try:
        summary = run_trial(args.tree, backend=args.backend, scene=args.scene, seed=args.seed, params=params,
                            rate=args.rate, timeout=args.timeout, tracer=tracer, backend_options=options,
                            camera=args.camera, save_frames=args.save_frames,
                            arm_calibration=args.arm_calibration, stall=args.stall or None, inputs=inputs,
                            hooks=([recorder] if recorder else []) + hooks, disturb=disturb, **consent)
    except KeyboardInterrupt:  # Ctrl-C before the runner took over SIGINT (opening the sim, the port)
        summary = {"status": "INTERRUPTED", "reason": "interrupted (Ctrl-C) before the first tick", "ticks": 0,
                   "rate": args.rate, "robot_seconds": 0.0, "wall_seconds": round(time.perf_counter() - started, 6),
                   "failures": []}
    finally:
        tracer.close()
    if recorder is not None:
        from ..dataset.episodes import save_run

        index = save_run(args.dataset, recorder, summary, args.arm, check_arm(args.arm).name)
        if index is not None:
            print(f"dataset:       episode {index} of {args.dataset}", file=sys.stderr)
    print(
        format_summary(
            {k: v for k, v in summary.items()
             if k not in ("score_breakdown", "final_blocks", "goal_problems", "disturbances")}
        )
    )
    for line in breakdown_lines(summary.get("score_breakdown", []))[:10]:
        print(line)
    for problem in summary.get("goal_problems", [])[:10]:
        print(f"  goal: {problem}")
    for firing in summary.get("disturbances", []):
        print(f"disturbance:   {firing['text']}")
    print(format_layout(summary.get("final_blocks")))
    if args.json_summary:
        write_json_summary(summary, args.json_summary)
    if args.trace:
        print(f"trace written to {args.trace} (open it with: rerun {args.trace})", file=sys.stderr)
    return exit_code(summary) if summary.get("success", True) or summary["status"] != "SUCCESS" else 1
