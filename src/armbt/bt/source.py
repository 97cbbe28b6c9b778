"""YAML text -> a tree of located values (every mapping, list and scalar knows its line and column).

The parsing itself is :mod:`armbt.yamlio`'s (bounded: file size, depth, node count with alias expansion;
plain-data tags only), shared with every other file armbt reads. Here: tree files' keys are names
(strings), and every problem -- a syntax error, an exceeded limit, a duplicate key, which PyYAML would
silently overwrite -- becomes a :class:`~armbt.bt.problems.Problem`.
"""

from __future__ import annotations

from typing import Any

from ..yamlio import Budget, Loc, Val, YamlError, compose, repr_scalar
from .problems import Problem

__all__ = ["Val", "from_plain", "parse_yaml", "repr_scalar"]


def from_plain(value: Any, loc: Loc) -> Val:
    """Wrap a plain Python value (e.g. a ``--param`` override) as a ``Val`` located at ``loc``."""
    if isinstance(value, dict):
        items = {str(k): from_plain(v, loc) for k, v in value.items()}
        return Val("map", loc, items=items, keys={k: loc for k in items})
    if isinstance(value, (list, tuple)):
        return Val("seq", loc, items=[from_plain(v, loc) for v in value])
    return Val("scalar", loc, value=value)


def parse_yaml(text: str, path: str, budget: Budget | None = None) -> tuple[Val | None, list[Problem]]:
    """Parse one YAML document. Returns ``(root value or None, problems)``. ``budget``: a node allowance
    shared with other files (a tree and its includes)."""
    try:
        value, notes = compose(text, path, str_keys=True, budget=budget)
    except YamlError as error:
        return None, [Problem(error.loc, error.reason)]
    if value is None:
        return None, [Problem(Loc(path, 1, 1), "empty file (a tree file needs at least 'root:')")]
    return value, [Problem(loc, reason) for loc, reason in notes]
