"""``armbt validate FILE...``, ``armbt show FILE [--format dot]``, ``armbt schema``.

None of them runs a tree's Python: a skill module is checked from its declaration file, or its nodes are
reported as not checked (:mod:`armbt.bt.trust`). Also exports :func:`add_tree_arguments` (``--param``,
``--skills``), :func:`add_consent_argument` (``--allow-imports``) and :func:`add_run_arguments` (``--rate``,
``--timeout``, ``--json-summary``) for ``armbt run``, ``eval`` and ``sweep`` to reuse.
"""

from __future__ import annotations

import json
import os
import sys

from ..bt.loader import load_tree
from ..bt.params import parse_param_overrides
from ..bt.problems import TreeInvalid
from ..bt.skill import REGISTRY
from ..bt.trust import SkillImports, Trust
from ..errors import UsageError

#: ``validate``'s exit code when the tree is valid as far as it could be checked, but some nodes could not be
EXIT_UNCHECKED = 3
_SKILLS_CHECK = ("a module or .py file of custom skills (repeatable); not imported: its skills are read from "
                 "its declaration file (my_skills.py -> my_skills.skills.yaml, written by `armbt declare`)")
_SKILLS_RUN = "import a module or .py file that registers custom skills (repeatable; naming it is the consent)"


def add_tree_arguments(parser, runs: bool = False) -> None:
    parser.add_argument("--param", "-p", action="append", metavar="NAME=VALUE", default=[],
                        help="override a tree param (value parsed as YAML: 3, true, '250 mm', [0.25, 0, 0])")
    parser.add_argument("--skills", action="append", metavar="MODULE_OR_FILE", default=[],
                        help=_SKILLS_RUN if runs else _SKILLS_CHECK)


def add_consent_argument(parser) -> None:
    parser.add_argument("--allow-imports", action="store_true",
                        help="import (that is, run) the Python modules the tree names in 'imports:'; without "
                             "it only installed skill packages and modules in a trusted: folder of the armbt "
                             "config are imported, and a tree naming others is refused")


def add_run_arguments(parser) -> None:
    parser.add_argument("--rate", type=float, default=20.0, help="tick rate in Hz of backend time (default 20)")
    parser.add_argument("--timeout", type=float, default=None, metavar="SECONDS",
                        help="robot-time cap (backend seconds; default: twice the event's time limit, "
                             "1200 s for a tree without one); reaching it ends the run with ERROR")
    parser.add_argument("--stall", type=float, default=60.0, metavar="SECONDS",
                        help="watchdog: end the run with ERROR when no joint moved and no blackboard value "
                             "changed for this long (robot seconds; default 60, 0 = off)")
    parser.add_argument("--json-summary", metavar="FILE", help="write the run summary as JSON")


REALISM_HELP = ("the twin's errors (sim only): ideal (none, the default), typical (a real RX200 and L515: encoder "
                "offsets, backlash, gravity sag, tracking lag, intrinsics error, depth noise and holes, colour "
                "gain, block size and friction spread), harsh (about twice typical), or a profile YAML file "
                "(docs/realism.md). The errors are drawn from the seed: the same seed, the same errors.")


def add_realism_argument(parser) -> None:
    """``--realism ideal|typical|harsh|FILE.yaml`` (checked when the run starts: a bad file is one line)."""
    parser.add_argument("--realism", default="ideal", metavar="PROFILE", help=REALISM_HELP)


def add_disturb_argument(parser) -> None:
    """``--disturb SPEC`` (repeatable): the twin's table changed during the run (docs/realism.md, "Disturbances")."""
    parser.add_argument("--disturb", action="append", default=[], metavar="SPEC",
                        help="change the twin's table during the run: KIND[@TRIGGER][*N], KIND one of knock, shift, "
                             "topple, steal, add, remove; TRIGGER robot seconds (@30), @grasp or @release "
                             "(default: @grasp for shift, @release otherwise); repeatable")


def check_disturb(specs) -> tuple:
    """The ``--disturb`` specs parsed (a bad one is one line, before anything starts)."""
    from ..drivers.sim.disturbances import parse_disturbances

    return parse_disturbances(specs)


def add_arm_calibration_argument(parser) -> None:
    parser.add_argument("--arm-calibration", metavar="FILE|auto",
                        help="apply an arm calibration from `armbt calibrate-arm` (joint offsets, gravity sag); "
                             "auto (sim): run the procedure on this seed's twin first, as a team would once")


#: ``--strategy``'s help on run, eval and sweep
STRATEGY_HELP = "every skill's planning strategy (default adaptive): the tree param 'strategy' if it declares one"


def add_arm_argument(parser) -> None:
    """``--arm NAME|FILE``: which arm model the twin builds and every plan uses."""
    from ..model import DEFAULT_ARM, shipped_arms

    parser.add_argument("--arm", default=DEFAULT_ARM, metavar="NAME|FILE",
                        help=f"the arm: a shipped model ({', '.join(shipped_arms())}) or an arm model YAML "
                             f"(default {DEFAULT_ARM}; the rx200 backend is the rx200)")


def check_arm(spec: str):
    """The arm model ``--arm`` names, loaded here so a bad name or file is a usage error before anything runs."""
    from ..drivers.arm_file import check_servos
    from ..errors import ArmbtError
    from ..model import ArmModel
    from ..world import use_board

    try:
        model = ArmModel.named(spec)
        check_servos(spec, model)  # a file the real arm would refuse is refused on the desk too
    except ArmbtError as error:
        raise UsageError(f"--arm {spec}: {error}") from None
    use_board(model.board)  # the tree is checked against this arm's desk (its tags, its regions)
    return model


def check_realism(spec: str) -> str:
    """The profile named by ``--realism``, loaded once here so a bad name or file is a usage error before
    anything runs; returns ``spec`` unchanged (workers load it again)."""
    from ..drivers.sim.realism import get_profile

    get_profile(spec)
    return spec


def _validate(args) -> int:
    trust = Trust.from_config(skills=args.skills)
    params = parse_param_overrides(args.param)
    missing = [f for f in args.files if not os.path.exists(f)]
    status = 0
    for path in args.files:
        if path in missing:
            print(f"{path}: file not found", file=sys.stderr)
            continue
        try:
            tree = load_tree(path, params, trust=trust)
        except TreeInvalid as error:
            status = 1
            for problem in error.problems:
                print(problem)
            n = len(error.problems)
            print(f"{path}: {n} problem{'s' if n != 1 else ''}", file=sys.stderr)
            continue
        # valid does not mean safe to run: say which Python a run would need consent for
        later = (
            f" (not imported: {', '.join(tree.not_imported)}; running it needs --allow-imports)"
            if tree.not_imported
            else ""
        )
        if tree.unchecked:
            status = status or EXIT_UNCHECKED  # an invalid file (1) outranks it
            for note in tree.unchecked:
                print(note)
            n = len(tree.unchecked)
            print(
                f"{path}: valid as far as checked; {n} node{'s' if n != 1 else ''} not checked{later}", file=sys.stderr
            )
        elif not args.quiet:
            print(f"{path}: ok{later}")
    return 2 if missing else status


def _show(args) -> int:
    from ..bt.render import render_dot, render_text

    if not os.path.exists(args.file):
        raise UsageError(f"{args.file}: file not found")
    try:
        tree = load_tree(args.file, parse_param_overrides(args.param), trust=Trust.from_config(skills=args.skills))
    except TreeInvalid as error:
        print(error.report())
        return 1
    for note in tree.unchecked:
        print(note, file=sys.stderr)
    text = render_dot(tree) if args.format == "dot" else render_text(tree, ascii=_ascii_only(args.output)) + "\n"
    _emit(text, args.output)
    return 0


def _ascii_only(path: str | None) -> bool:
    """Does stdout (not a file: those are UTF-8) lack the box-drawing and arrow characters?"""
    if path:
        return False
    try:
        "→└◆".encode(sys.stdout.encoding or "ascii")
    except (UnicodeEncodeError, LookupError):
        return True
    return False


def _emit(text: str, path: str | None) -> None:
    """Write ``text`` to ``path`` (``--output``), or to stdout."""
    if path:
        with open(path, "w", encoding="utf-8") as handle:
            handle.write(text)
    else:
        sys.stdout.write(text)


def _schema(args) -> int:
    from ..bt.schema import tree_schema

    imports = SkillImports(Trust.from_config(), REGISTRY)  # declarations only, and installed skill packages
    for spec in args.skills:
        error = imports.add(spec, os.getcwd())
        if error:
            raise UsageError(f"--skills {spec}: {error}")
    if imports.unchecked:
        spec, why = imports.unchecked[0]
        raise UsageError(f"--skills {spec}: {why} (`armbt declare {spec}` writes it)")
    text = json.dumps(tree_schema(imports.registry), indent=2) + "\n"
    _emit(text, args.output)
    return 0


def register(subparsers) -> None:
    p = subparsers.add_parser("validate", help="check tree files; report every problem as path:line:col",
                              description="Validate tree files without running any of their Python: skills of "
                                          "modules the tree imports are checked from the modules' declaration "
                                          "files, else their nodes are listed as not checked. Exit 0 valid, 1 "
                                          "invalid, 2 usage error, 3 valid as far as checked but some nodes "
                                          "could not be checked.")
    p.add_argument("files", nargs="+", metavar="FILE")
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing for valid files")
    add_tree_arguments(p)
    p.set_defaults(func=_validate)

    p = subparsers.add_parser(
        "show", help="print a tree (unicode, with parameters) or Graphviz dot",
        description="Print the tree in FILE as it will run: every node with its parameters (defaults and "
                    "--param values applied), the tree's params and goal. Validates first (an invalid tree "
                    "prints its problems and exits 1). --format dot gives Graphviz (dot -Tpng tree.dot -o tree.png).")
    p.add_argument("file", metavar="FILE", help="a tree YAML")
    p.add_argument("--format", choices=("text", "dot"), default="text", help="text (default) or Graphviz dot")
    p.add_argument("-o", "--output", metavar="OUT", help="write to OUT instead of stdout")
    add_tree_arguments(p)
    p.set_defaults(func=_show)

    p = subparsers.add_parser(
        "schema", help="print the JSON Schema of tree files (for editors)",
        description="Print the JSON Schema of tree files: every node kind and every skill with its parameters "
        "(their types, defaults and docs). Point an editor's YAML plugin at it for completion as you type; "
        "`armbt validate` checks the rest (units, ranges, layouts, blackboard keys, includes).")
    p.add_argument("-o", "--output", metavar="OUT")
    p.add_argument("--skills", action="append", metavar="MODULE_OR_FILE", default=[], help=_SKILLS_CHECK)
    p.set_defaults(func=_schema)
