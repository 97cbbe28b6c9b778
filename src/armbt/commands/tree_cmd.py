"""``armbt validate FILE...``, ``armbt show FILE [--format dot]``, ``armbt schema``.

Also exports :func:`add_tree_arguments` (``--param``, ``--skills``) and :func:`add_run_arguments`
(``--rate``, ``--timeout``, ``--json-summary``) for ``armbt run`` to reuse.
"""

from __future__ import annotations

import json
import os
import sys

from ..errors import ArmbtError, UsageError
from ..bt.loader import import_skills, load_tree, parse_param_overrides, validate_file
from ..bt.problems import TreeInvalid


def add_tree_arguments(parser) -> None:
    parser.add_argument("--param", "-p", action="append", metavar="NAME=VALUE", default=[],
                        help="override a tree param (value parsed as YAML: 3, true, '250 mm', [0.25, 0, 0])")
    parser.add_argument("--skills", action="append", metavar="MODULE_OR_FILE", default=[],
                        help="import a module or .py file that registers custom skills (repeatable)")


def add_run_arguments(parser) -> None:
    parser.add_argument("--rate", type=float, default=20.0, help="tick rate in Hz of backend time (default 20)")
    parser.add_argument("--timeout", type=float, default=None, help="stop after this many backend seconds")
    parser.add_argument("--json-summary", metavar="FILE", help="write the run summary as JSON")


REALISM_HELP = ("the twin's errors (sim only): ideal (none, the default), typical (a real RX200 and L515: encoder "
                "offsets, backlash, gravity sag, tracking lag, intrinsics error, depth noise and holes, colour "
                "gain, block size and friction spread), harsh (about twice typical), or a profile YAML file "
                "(docs/realism.md). The errors are drawn from the seed: the same seed, the same errors.")


def add_realism_argument(parser) -> None:
    """``--realism ideal|typical|harsh|FILE.yaml`` (checked when the run starts: a bad file is one line)."""
    parser.add_argument("--realism", default="ideal", metavar="PROFILE", help=REALISM_HELP)


def add_arm_calibration_argument(parser) -> None:
    parser.add_argument("--arm-calibration", metavar="FILE|auto",
                        help="apply an arm calibration from `armbt calibrate-arm` (joint offsets, gravity sag); "
                             "auto (sim): run the procedure on this seed's twin first, as a team would once")


def check_realism(spec: str) -> str:
    """The profile named by ``--realism``, loaded once here so a bad name or file is a usage error before
    anything runs; returns ``spec`` unchanged (workers load it again)."""
    from ..drivers.sim.realism import get_profile

    get_profile(spec)
    return spec


def load_skill_modules(specs: list[str]) -> None:
    for spec in specs or []:
        error = import_skills(spec, os.getcwd())
        if error:
            raise UsageError(error)


def _validate(args) -> int:
    load_skill_modules(args.skills)
    params = parse_param_overrides(args.param)
    missing = [f for f in args.files if not os.path.exists(f)]
    status = 0
    for path in args.files:
        if path in missing:
            print(f"{path}: file not found", file=sys.stderr)
            continue
        problems = validate_file(path, params)
        if problems:
            status = 1
            for problem in problems:
                print(problem)
            print(f"{path}: {len(problems)} problem{'s' if len(problems) != 1 else ''}", file=sys.stderr)
        elif not args.quiet:
            print(f"{path}: ok")
    return 2 if missing else status


def _show(args) -> int:
    from ..bt.render import render_dot, render_text

    load_skill_modules(args.skills)
    if not os.path.exists(args.file):
        raise UsageError(f"{args.file}: file not found")
    try:
        tree = load_tree(args.file, parse_param_overrides(args.param))
    except TreeInvalid as error:
        print(error.report())
        return 1
    text = render_dot(tree) if args.format == "dot" else render_text(tree) + "\n"
    _emit(text, args.output)
    return 0


def _emit(text: str, path: str | None) -> None:
    """Write ``text`` to ``path`` (``--output``), or to stdout."""
    if path:
        with open(path, "w", encoding="utf-8") as handle:
            handle.write(text)
    else:
        sys.stdout.write(text)


def _schema(args) -> int:
    from ..bt.schema import tree_schema

    load_skill_modules(args.skills)
    text = json.dumps(tree_schema(), indent=2) + "\n"
    _emit(text, args.output)
    return 0


def register(subparsers) -> None:
    p = subparsers.add_parser("validate", help="check tree files; report every problem as path:line:col",
                              description="Validate tree files. Exit 0 valid, 1 invalid, 2 usage error.")
    p.add_argument("files", nargs="+", metavar="FILE")
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing for valid files")
    add_tree_arguments(p)
    p.set_defaults(func=_validate)

    p = subparsers.add_parser("show", help="print a tree (unicode, with parameters) or Graphviz dot")
    p.add_argument("file", metavar="FILE")
    p.add_argument("--format", choices=("text", "dot"), default="text")
    p.add_argument("-o", "--output", metavar="OUT", help="write to OUT instead of stdout")
    add_tree_arguments(p)
    p.set_defaults(func=_show)

    p = subparsers.add_parser("schema", help="print the JSON Schema of tree files (for editors)")
    p.add_argument("-o", "--output", metavar="OUT")
    p.add_argument("--skills", action="append", metavar="MODULE_OR_FILE", default=[],
                   help="include custom skills from this module or .py file")
    p.set_defaults(func=_schema)
