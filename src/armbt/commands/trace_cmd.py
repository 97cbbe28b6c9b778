"""``armbt trace info run.rrd`` (what a recording holds, without a viewer) and ``armbt trace screenshot``
(the recording rendered by the real rerun web viewer in a headless browser)."""

from __future__ import annotations

import json
import os
import re

from ..errors import UsageError


def _info(args) -> int:
    from ..trace.read import check_readable, summarize  # imports rerun only when the command runs

    if os.path.exists(args.file):
        check_readable(args.file)  # a recording from elsewhere may crash rerun's reader: try it in a child
    info = summarize(args.file)
    if args.json:
        print(json.dumps({
            "path": info.path, "tree": info.tree, "backend": info.backend, "ticks": info.ticks,
            "first_tick": info.first_tick, "last_tick": info.last_tick, "duration": info.duration,
            "nodes": info.nodes, "final": info.final,
            "failures": [{"tick": t, "line": line} for t, line in info.failures],
            "result": info.result,
        }, indent=2))
    else:
        print(info.format())
    return 0


def _btlog(args) -> int:
    import os

    from ..bt import load_tree
    from ..bt.btcpp.btlog import btlog_from_trace
    from ..bt.params import parse_param_overrides
    from ..trace.read import check_readable, load

    if os.path.exists(args.file):
        check_readable(args.file)
    recording = load(args.file)
    tree = args.tree
    if tree is None:  # the tree file the run loaded: where its root node was written
        nodes = recording.info().get("nodes", [])
        tree = (nodes[0].get("where") or "").rsplit(":", 2)[0] if nodes else ""
        if not tree or not os.path.exists(tree):
            raise UsageError(f"{args.file}: the recording does not name a tree file that exists here (give --tree)")
    if not args.out.endswith(".btlog"):
        raise UsageError(f"--out {args.out}: Groot2 opens only files ending in .btlog")
    nodes, count = btlog_from_trace(recording, load_tree(tree, parse_param_overrides(args.param)), args.out)
    print(f"wrote {args.out}: the tree of {tree} ({nodes} nodes) and {count} transitions "
          "(open it in Groot2's log replay)")
    return 0


def _screenshot(args) -> int:
    from ..trace.screenshot import take

    size = re.fullmatch(r"(\d+)x(\d+)", args.size)
    if not size:
        raise UsageError(f"--size {args.size!r}: expected WIDTHxHEIGHT, e.g. 1600x1000")
    shots, logs = take(args.file, args.out, args.time or [], args.view or [], width=int(size.group(1)),
                       height=int(size.group(2)), timeout=args.timeout)
    problems = 0
    for shot in shots:
        for view, reports in sorted(shot.reports.items()):
            for r in reports:
                problems += 1
                print(f"  {shot.path.name}: view {view!r}: {r.severity}: {r.summary}"
                      + (f" ({r.details})" if r.details else ""))
    counts: dict[str, int] = {}
    for line in logs:  # the web backend repeats some ("Unhandled egui viewport command: Focus"): once each
        text = f"{line.level} {line.target}: {line.message}"
        counts[text] = counts.get(text, 0) + 1
    if args.verbose:  # the viewer's own log: its web backend's warnings, none about the recording
        for text, n in counts.items():
            print(f"  viewer log: {text}" + (f" (x{n})" if n > 1 else ""))
    hint = "" if args.verbose or not logs else " (--verbose prints them)"
    print(f"{len(shots)} screenshots in {args.out}; {problems} view reports; {len(logs)} viewer log "
          f"warnings/errors{hint}")
    return 1 if problems else 0


SCREENSHOT_HELP = """Render a recording in the real rerun web viewer (the rerun-sdk's own `rerun --serve-web`, so the
version that wrote the file) inside a headless Chromium driven by Playwright, and write one PNG per
--time and --view to DIR. The viewer paints each image itself after its time cursor moved; its own
reports are printed: every warning or error a view shows behind its "!" (zero expected; the exit code
is 1 if there is any), and how many warnings and errors the viewer's own log has (--verbose prints
them: its web backend's, none about the recording).

Needs: the screenshot extra (`pip install 'armbt[screenshot]'`: Playwright and the protobuf runtime;
Playwright's own browser download is not used) and Chromium (Debian: `apt-get install -y chromium`;
any Chromium binary via ARMBT_CHROMIUM) with software GL, which is what headless Chromium uses without
a GPU; the viewer runs with WebGL (`renderer=webgl`: WebGPU crashes under SwiftShader). No network.
Software rendering is slow: allow a minute or two per recording, plus a few seconds per image.

Files are named RUN_TIME[_VIEW].png, e.g. event1_t12.50s.png, event1_end_world.png."""


def register(sub) -> None:
    trace = sub.add_parser("trace", help="inspect rerun recordings written by `armbt run --trace`",
                           description="Inspect a recording written by `armbt run --trace FILE.rrd`.")
    tsub = trace.add_subparsers(dest="trace_command", metavar="SUBCOMMAND")
    info = tsub.add_parser("info", help="duration, ticks, nodes, final statuses and failures of a recording",
                           description="Print what a recording holds: tree, ticks, robot-time duration, "
                                       "every node's final status, and each failure with its reason.")
    info.add_argument("file", metavar="FILE.rrd", help="the recording")
    info.add_argument("--json", action="store_true", help="print JSON instead of text")
    info.set_defaults(func=_info)

    btlog = tsub.add_parser("btlog", help="write a recording as Groot2's replay file (BT.CPP FileLogger2 .btlog)",
                            description="Write the node transitions of a recording as a BehaviorTree.CPP "
                                        "FileLogger2 file that Groot2 replays: the tree (from the file the run "
                                        "loaded, or --tree) with a uid per node, then one record per status change.")
    btlog.add_argument("file", metavar="RUN.rrd", help="the recording")
    btlog.add_argument("--out", metavar="RUN.btlog", required=True, help="the .btlog to write")
    btlog.add_argument("--tree", metavar="TREE", help="the tree file the run loaded (default: the one it names)")
    btlog.add_argument("--param", "-p", action="append", metavar="NAME=VALUE", default=[],
                       help="a param the run was given (only include params change the tree's shape)")
    btlog.set_defaults(func=_btlog)

    shot = tsub.add_parser("screenshot", help="render a recording in the rerun web viewer (headless Chromium) to PNGs",
                           description=SCREENSHOT_HELP, formatter_class=_raw())
    shot.add_argument("file", metavar="RUN.rrd", help="the recording")
    shot.add_argument("--out", metavar="DIR", required=True, help="directory for the PNGs (created)")
    shot.add_argument("--time", metavar="T", nargs="+", action="extend",
                      help="robot-time seconds (12.5), `start` or `end` (default: end); several allowed")
    shot.add_argument("--view", metavar="NAME", action="append",
                      help="capture only this view, by its name in the layout (world, camera, log, tree, "
                           "node states, ...); repeatable; default: the whole viewer")
    shot.add_argument("--size", default="1600x1000", metavar="WxH", help="browser window size (default 1600x1000)")
    shot.add_argument("--timeout", type=float, default=300.0, metavar="S",
                      help="seconds to wait for the viewer to start and load the recording (default 300)")
    shot.add_argument("--verbose", action="store_true", help="also print the viewer's own log warnings")
    shot.set_defaults(func=_screenshot)

    def _usage(args) -> int:
        trace.print_help()
        return 2

    trace.set_defaults(func=_usage)


def _raw():
    import argparse

    return argparse.RawDescriptionHelpFormatter
