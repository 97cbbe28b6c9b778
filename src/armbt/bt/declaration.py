"""Skill declaration files: what a skill module registers, as data, so trees can be checked without running it.

A module ``my_skills.py`` is declared by ``my_skills.skills.yaml`` beside it (a package by
``pkg/__init__.skills.yaml``). ``armbt declare my_skills.py`` writes it from the module's registered skills;
``validate``, ``show``, ``schema`` and ``export`` read it instead of importing the module::

    module: my_skills
    skills:
      count_down:
        doc: Count down from `start` ...
        params:
          start: {type: int, default: 3, range: [0, 100], doc: where to start}
          into: {type: key, writes: true, default: launched}
        reads: []
        writes: []

Every :class:`~armbt.bt.skill.Param` field can be given (a missing ``default`` means required), except
``check``: a check written in Python is not in the file, so what it would catch is found only when the
tree runs.
"""

from __future__ import annotations

import dataclasses
import os
from typing import Any

import yaml

from ..errors import ArmbtError
from ..yamlio import Val, load_located
from .skill import REF_SYNTAX, REQUIRED, Param, ParamError, Ref, Registry, Skill, SkillInfo

SUFFIX = ".skills.yaml"
_SKILL_KEYS = ("doc", "params", "reads", "writes")
_PARAM_FIELDS = tuple(f.name for f in dataclasses.fields(Param) if f.name not in ("name", "check"))


def declaration_path(module_file: str) -> str:
    """``my_skills.py`` -> ``my_skills.skills.yaml`` (beside it)."""
    return os.path.splitext(module_file)[0] + SUFFIX


# ---------------------------------------------------------------------------------------------- write


def declare(infos: list[SkillInfo], module: str) -> str:
    """The declaration file text for ``infos`` (the skills ``module`` registers)."""
    skills = {}
    for info in sorted(infos, key=lambda i: i.name):
        skills[info.name] = {
            "doc": info.doc,
            "params": {p.name: _param_spec(p) for p in info.params.values()},
            "reads": list(info.reads),
            "writes": list(info.writes),
        }
    head = (f"# What {module} registers, for checking trees without running it (armbt validate/show/schema).\n"
            f"# Written by `armbt declare`; write it again after changing the module.\n")
    return head + yaml.safe_dump({"module": module, "skills": skills}, sort_keys=False, allow_unicode=True,
                                 default_flow_style=None, width=110)


def _param_spec(p: Param) -> dict:
    spec: dict[str, Any] = {}
    defaults = {f.name: f.default for f in dataclasses.fields(Param)}
    for name in _PARAM_FIELDS:
        value = getattr(p, name)
        if name == "default":
            if value is REQUIRED:
                continue
        elif value == defaults[name]:
            continue
        spec[name] = _plain(value)
    return spec


def _plain(value: Any) -> Any:
    if isinstance(value, Ref):
        return str(value)
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    return value


# ----------------------------------------------------------------------------------------------- read


def read_declaration(path: str, module: str) -> list[SkillInfo]:
    """The skills declared in ``path`` for ``module``; a malformed file is one line naming file:line:col."""
    doc = load_located(path, what="skill declaration")
    if doc is None or doc.kind != "map" or "skills" not in doc.items or doc.items["skills"].kind != "map":
        raise ArmbtError(f"{doc.loc if doc is not None else path}: a skill declaration is a mapping with "
                         f"'skills:' (written by `armbt declare`)")
    for key, loc in doc.keys.items():
        if key not in ("module", "skills"):
            raise ArmbtError(f"{loc}: unknown key '{key}' in a skill declaration (module, skills)")
    skills = doc.items["skills"]
    return [_skill(name, skills.items[name], skills.keys[name], module, path) for name in skills.items]


def _skill(name: str, val: Val, loc, module: str, path: str) -> SkillInfo:
    if not isinstance(name, str) or val.kind != "map":
        raise ArmbtError(f"{loc}: skill '{name}' is declared by a mapping ({', '.join(_SKILL_KEYS)})")
    for key, kloc in val.keys.items():
        if key not in _SKILL_KEYS:
            raise ArmbtError(f"{kloc}: unknown key '{key}' for skill '{name}' ({', '.join(_SKILL_KEYS)})")
    params = {}
    pval = val.items.get("params")
    if pval is not None and pval.kind != "map":
        raise ArmbtError(f"{pval.loc}: 'params' of skill '{name}' is a mapping of name: {{type, unit, default, ...}}")
    for pname, spec in (pval.items.items() if pval is not None else ()):
        params[pname] = _param(name, str(pname), spec)
    lists = {}
    for key in ("reads", "writes"):
        item = val.items.get(key)
        plain = item.plain() if item is not None else []
        if not isinstance(plain, list) or not all(isinstance(k, str) for k in plain):
            raise ArmbtError(f"{item.loc}: '{key}' of skill '{name}' is a list of blackboard keys")
        lists[key] = tuple(plain)
    doc = val.items["doc"].value if "doc" in val.items and isinstance(val.items["doc"].value, str) else ""
    cls = type(f"Declared_{name}", (_Declared,), {"__doc__": doc, "skill_name": name, "__module__": module})
    return SkillInfo(name, cls, params, lists["reads"], lists["writes"], doc, f"{module} (declared in {path})")


def _param(skill: str, name: str, val: Val) -> Param:
    if val.kind != "map":
        raise ArmbtError(f"{val.loc}: parameter '{name}' of skill '{skill}' is a mapping ({', '.join(_PARAM_FIELDS)})")
    kwargs: dict[str, Any] = {"name": name}
    for key, item in val.items.items():
        if key not in _PARAM_FIELDS:
            raise ArmbtError(
                f"{val.keys[key]}: unknown key '{key}' for parameter '{name}' ({', '.join(_PARAM_FIELDS)})"
            )
        value = item.plain()
        if key in ("range", "choices") and isinstance(value, list):
            value = tuple(value)
        if key == "default":
            value = _ref_or_value(value)
        kwargs[key] = value
    try:
        param = Param(**kwargs)
        if not param.required:
            param.coerce(param.default)
    except (ValueError, TypeError, ParamError) as error:
        raise ArmbtError(f"{val.loc}: parameter '{name}' of skill '{skill}': {error}") from None
    return param


def _ref_or_value(value: Any) -> Any:
    if isinstance(value, str):
        match = REF_SYNTAX.match(value)
        if match:
            return Ref(match.group(1), tuple(f for f in match.group(2).split(".") if f))
    return value


class _Declared(Skill):
    """A skill known only from its declaration: checkable, never runnable."""

    def configure(self) -> None:
        raise ArmbtError(f"skill '{self.skill_name}' is only declared (its module was not imported): "
                         f"run the tree with --allow-imports")


def registered_by(registry: Registry, module: str) -> list[SkillInfo]:
    """The skills ``module`` (a module ``__name__``) registered into ``registry``."""
    return [info for _, info in registry.items() if info.module == module]
