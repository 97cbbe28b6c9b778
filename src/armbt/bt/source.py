"""YAML text -> a tree of located values (every mapping, list and scalar knows its line and column).

Built on PyYAML's *compose* stage (``yaml.compose``), which keeps a start mark on every node, and its
``SafeConstructor`` for scalars (so ``3`` is an int, ``true`` a bool, ``"3"`` a string, as in any YAML).
Duplicate mapping keys -- which PyYAML silently overwrites -- are reported as problems.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import yaml

from .problems import Loc, Problem


@dataclass
class Val:
    """A located YAML value. ``kind`` is ``map``, ``seq`` or ``scalar``.

    For ``map``: ``items`` maps each key to its value (``Val``) and ``keys`` maps each key to the
    location of the key itself. For ``seq``: ``items`` is a list of ``Val``. For ``scalar``:
    ``value`` is the constructed Python scalar.
    """

    kind: str
    loc: Loc
    value: Any = None
    items: Any = None
    keys: dict = field(default_factory=dict)

    def plain(self) -> Any:
        """The plain Python value (dicts, lists, scalars)."""
        if self.kind == "map":
            return {k: v.plain() for k, v in self.items.items()}
        if self.kind == "seq":
            return [v.plain() for v in self.items]
        return self.value

    def describe(self) -> str:
        if self.kind == "map":
            return "a mapping"
        if self.kind == "seq":
            return f"a list of {len(self.items)}"
        return repr_scalar(self.value)


def repr_scalar(value: Any) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f"'{value}'"
    return repr(value)


def from_plain(value: Any, loc: Loc) -> Val:
    """Wrap a plain Python value (e.g. a ``--param`` override) as a ``Val`` located at ``loc``."""
    if isinstance(value, dict):
        items = {str(k): from_plain(v, loc) for k, v in value.items()}
        return Val("map", loc, items=items, keys={k: loc for k in items})
    if isinstance(value, (list, tuple)):
        return Val("seq", loc, items=[from_plain(v, loc) for v in value])
    return Val("scalar", loc, value=value)


class _Constructor(yaml.constructor.SafeConstructor):
    pass


def _loc(path: str, node: yaml.Node) -> Loc:
    return Loc(path, node.start_mark.line + 1, node.start_mark.column + 1)


def _convert(path: str, node: yaml.Node, problems: list[Problem], constructor: _Constructor) -> Val:
    loc = _loc(path, node)
    if isinstance(node, yaml.MappingNode):
        items: dict[str, Val] = {}
        keys: dict[str, Loc] = {}
        constructor.flatten_mapping(node)  # merge keys (<<)
        for key_node, value_node in node.value:
            if not isinstance(key_node, yaml.ScalarNode):
                problems.append(Problem(_loc(path, key_node), "mapping keys must be plain names"))
                continue
            key = constructor.construct_object(key_node)
            key = "null" if key is None else str(key) if not isinstance(key, bool) else str(key).lower()
            if key in keys:
                first = keys[key]
                problems.append(Problem(_loc(path, key_node), f"duplicate key '{key}' (first at line {first.line})"))
                continue
            keys[key] = _loc(path, key_node)
            items[key] = _convert(path, value_node, problems, constructor)
        return Val("map", loc, items=items, keys=keys)
    if isinstance(node, yaml.SequenceNode):
        return Val("seq", loc, items=[_convert(path, n, problems, constructor) for n in node.value])
    return Val("scalar", loc, value=constructor.construct_object(node))


def parse_yaml(text: str, path: str) -> tuple[Val | None, list[Problem]]:
    """Parse one YAML document. Returns ``(root value or None, problems)``."""
    problems: list[Problem] = []
    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.MarkedYAMLError as error:
        mark = error.problem_mark or error.context_mark
        what = error.problem or error.context or "invalid YAML"
        if error.context and error.problem:
            what = f"{error.problem} ({error.context})"
        loc = Loc(path, mark.line + 1, mark.column + 1) if mark else Loc(path)
        return None, [Problem(loc, f"YAML syntax error: {what}")]
    except yaml.YAMLError as error:  # pragma: no cover - composer errors are marked
        return None, [Problem(Loc(path), f"YAML error: {error}")]
    if node is None:
        return None, [Problem(Loc(path, 1, 1), "empty file (a tree file needs at least 'root:')")]
    constructor = _Constructor()
    try:
        value = _convert(path, node, problems, constructor)
    except yaml.constructor.ConstructorError as error:
        mark = error.problem_mark
        return None, [Problem(Loc(path, mark.line + 1, mark.column + 1) if mark else Loc(path), f"YAML error: {error.problem}")]
    return value, problems
