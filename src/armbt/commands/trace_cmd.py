"""``armbt trace info run.rrd``: what a recording holds, without a viewer."""

from __future__ import annotations

import json


def _info(args) -> int:
    from ..trace_read import summarize  # imports rerun only when the command runs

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

    def _usage(args) -> int:
        trace.print_help()
        return 2

    trace.set_defaults(func=_usage)
    info.set_defaults(func=_info)
