"""``armbt declare MODULE_OR_FILE``: write a skill module's declaration file (what it registers, as data).

``validate``, ``show``, ``schema`` and ``export`` never import a tree's modules; they check the module's skills
from this file instead (:mod:`armbt.bt.declaration`). Writing it imports the module -- run it on your own code.
"""

from __future__ import annotations

import os
import sys

from ..bt.declaration import declaration_path, declare, registered_by
from ..bt.skill import REGISTRY
from ..bt.trust import import_skills, imported_as, locate
from ..errors import ArmbtError, UsageError


def register(sub) -> None:
    p = sub.add_parser(
        "declare", help="write a skill module's declaration file (so validate checks trees without importing it)",
        description="Import MODULE_OR_FILE -- this runs its Python, so use it on your own code -- and write the "
                    "skills it registers (names, parameters with types, units, ranges and defaults, blackboard "
                    "reads and writes) to a declaration file beside it: my_skills.py -> my_skills.skills.yaml. "
                    "Ship that file with the module; armbt validate/show/schema read it instead of importing.")
    p.add_argument("module", metavar="MODULE_OR_FILE", help="a module name or a .py file")
    p.add_argument("-o", "--output", metavar="FILE", help="write here instead of beside the module ('-': stdout)")
    p.add_argument("--check", action="store_true",
                   help="write nothing; exit 1 if the declaration beside the module is missing or out of date")
    p.set_defaults(func=declare_command)


def declare_command(args) -> int:
    ref = locate(args.module, os.getcwd())
    if isinstance(ref, str):
        raise UsageError(ref)
    if ref.origin is None and not args.output:
        raise UsageError(f"'{args.module}' is not a file a declaration could sit beside: give --output")
    error = import_skills(args.module, os.getcwd())
    if error:
        raise ArmbtError(error)
    infos = registered_by(REGISTRY, imported_as(ref) or ref.name)
    if not infos:
        raise ArmbtError(f"'{args.module}' registers no skills (nothing decorated with @skill)")
    shown = os.path.splitext(os.path.basename(args.module))[0] if ref.is_file else ref.name
    text = declare(infos, shown)
    target = args.output or declaration_path(ref.origin)
    if args.check:
        current = open(target, encoding="utf-8").read() if os.path.isfile(target) else None
        if current != text:
            print(f"{target}: {'missing' if current is None else 'out of date'} (run: armbt declare {args.module})",
                  file=sys.stderr)
            return 1
        print(f"{target}: up to date")
        return 0
    if target == "-":
        sys.stdout.write(text)
        return 0
    with open(target, "w", encoding="utf-8") as handle:
        handle.write(text)
    print(f"{target}: {len(infos)} skill{'s' if len(infos) != 1 else ''} declared ({', '.join(i.name for i in infos)})")
    return 0
