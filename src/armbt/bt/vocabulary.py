"""The nested values trees write -- layouts and their options, ``where`` filters, regions, colours --
checked when the tree loads, with did-you-mean, and normalised to SI (``"150 mm"`` -> 0.15).

Each checker raises :class:`~armbt.bt.skill.ParamError` whose ``path`` points at the culprit inside
the value, so the loader reports it at that inner key's or value's line:col; a blackboard reference
(:class:`~armbt.bt.skill.Ref`) inside is left for the run to resolve (the runtime check sees it then).
The layouts themselves (what each option does) are the :class:`armbt.events.Layout` classes.
"""

from __future__ import annotations

import math
from typing import Any, Callable, Mapping

from .. import events
from ..errors import did_you_mean
from ..planning import layout
from .skill import Param, ParamError, Ref

#: words authors write for an option that has another name (did-you-mean cannot see these)
SYNONYMS = {"position": "at", "positions": "at", "spot": "at", "spots": "at", "location": "at",
            "locations": "at", "xy": "at", "place": "at", "max_height": "height", "levels": "height"}

_XY = Param("xy", "vector", unit="m", length=2, range=(-1.0, 1.0))
_RECT = Param("region", "vector", unit="m", length=4, range=(-1.0, 1.0))
_PITCH = Param("pitch", "float", unit="m", range=(0.005, 0.3))
_GAP = Param("gap", "float", unit="m", range=(0.0, 0.2))
_HEIGHT = Param("height", "int", range=(1, 100))
_DIRECTION = Param("direction", "vector", length=2, range=(-1.0, 1.0))


def _param(p: Param) -> Callable[[Any], Any]:
    return p.coerce


def _unknown(what: str, name: Any, known, also: str = "") -> str:
    """``unknown layout 'stak' (known: ...) (did you mean 'stack'?)``, synonyms included."""
    name = str(name)
    hint = did_you_mean(name, known)
    if not hint and SYNONYMS.get(name) in known:
        hint = f" (did you mean '{SYNONYMS[name]}'?)"
    return f"unknown {what} {name!r} (known: {', '.join(sorted(known))}{also}){hint}"


def _options(what: str, value: Any, schema: Mapping[str, Callable[[Any], Any]], noun: str = "option") -> dict:
    """Check a mapping of options against ``schema`` (name -> checker); returns the normalised mapping."""
    if isinstance(value, Ref):
        return value
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise ParamError(
            f"the options of {what} are a mapping (e.g. {{{next(iter(schema))}: ...}}), got {_show(value)}"
        )
    out = {}
    for key, item in value.items():
        if key not in schema:
            raise ParamError(_unknown(f"{what} {noun}", key, schema), (key,), key=True)
        out[key] = _nested(schema[key], item, key)
    return out


def _nested(check: Callable[[Any], Any], value: Any, *where) -> Any:
    if isinstance(value, Ref):
        return value
    try:
        return check(value)
    except ParamError as error:
        raise error.inside(*where) from None


def _show(value: Any) -> str:
    from .skill import _show as show

    return show(value)


def _spots(value: Any) -> Any:
    """One [x, y] or a list of them."""
    if isinstance(value, (list, tuple)) and value and not isinstance(value[0], (list, tuple, Ref)):
        return _XY.coerce(value)
    if not isinstance(value, (list, tuple)) or not value:
        raise ParamError(f"expected [x, y] or a list of [x, y], got {_show(value)}")
    return [_nested(_XY.coerce, v, i) for i, v in enumerate(value)]


def _tags(value: Any) -> list:
    from ..world import board

    BOARD_TAGS = board().tags
    if not isinstance(value, (list, tuple)) or not value:
        raise ParamError(
            f"expected a list of tag ids ({', '.join(str(t) for t in sorted(BOARD_TAGS))}), got {_show(value)}"
        )
    for i, t in enumerate(value):
        if t not in BOARD_TAGS:
            raise ParamError(
                f"{_show(t)} is not a board tag (tags: {', '.join(str(t) for t in sorted(BOARD_TAGS))})", (i,)
            )
    return list(value)


def _size_spec(value: Any) -> Any:
    """by_size's per-size option: an origin [x, y] or {origin: [x, y], region: [xmin, xmax, ymin, ymax]}."""
    if isinstance(value, Mapping):
        return _options("by_size size", value, {"origin": _param(_XY), "region": _param(_RECT)})
    return _XY.coerce(value)


def _line_spec(value: Any) -> dict:
    return _options(
        "rainbow_lines size", value, {"origin": _param(_XY), "direction": _direction, "pitch": _param(_PITCH)}
    )


def _direction(value: Any) -> list:
    d = _DIRECTION.coerce(value)
    if not any(isinstance(v, Ref) for v in d) and math.hypot(*d) < 1e-6:
        raise ParamError("a direction cannot be [0, 0]")
    return d


def _reserved(value: Any) -> list:
    if not isinstance(value, (list, tuple)):
        raise ParamError(f"expected a list of [[x, y], edge], got {_show(value)}")
    out = []
    for i, item in enumerate(value):
        if not isinstance(item, (list, tuple)) or len(item) != 2:
            raise ParamError(f"expected [[x, y], edge], got {_show(item)}", (i,))
        out.append(
            [
                _nested(_XY.coerce, item[0], i, 0),
                _nested(Param("edge", "float", unit="m", range=(0, 0.2)).coerce, item[1], i, 1),
            ]
        )
    return out


#: the kinds of value a layout option takes (each :class:`armbt.events.Layout` names its options' kinds)
OPTION_CHECKS: dict[str, Callable[[Any], Any]] = {
    "xy": _param(_XY), "rect": _param(_RECT), "pitch": _param(_PITCH), "gap": _param(_GAP),
    "height": _param(_HEIGHT), "spots": _spots, "tags": _tags, "region": lambda v: check_region(v),
    "reserved": _reserved, "size_spec": _size_spec, "line_spec": _line_spec, "direction": _direction,
}
#: every layout a tree may name, with its options' checks
LAYOUTS: dict[str, dict[str, Callable[[Any], Any]]] = {
    kind: {opt: OPTION_CHECKS[what] for opt, what in cls.options.items()} for kind, cls in events.LAYOUTS.items()}


def check_layout(value: Any, known: Any = None) -> Any:
    """A layout (``by_size`` | ``{stack: {at: [x, y]}}`` | ``{kind: stack, at: ...}``): the known name,
    its known options with values of the right type, unit and range. Returns it normalised. ``known``: the
    names an unknown layout's message lists (default: every layout; a goal lists the goal layouts)."""
    known = LAYOUTS if known is None else known
    if isinstance(value, Ref):
        return value
    if isinstance(value, str):
        if value not in LAYOUTS:
            raise ParamError(_unknown("layout", value, known))
        return value
    if isinstance(value, Mapping) and "kind" in value:
        kind = value["kind"]
        if kind not in LAYOUTS:
            raise ParamError(_unknown("layout", kind, known), ("kind",))
        rest = _options(kind, {k: v for k, v in value.items() if k != "kind"}, LAYOUTS[kind])
        return {"kind": kind, **rest}
    if isinstance(value, Mapping) and len(value) == 1:
        (kind, opts), = value.items()
        if kind not in LAYOUTS:
            raise ParamError(_unknown("layout", kind, known), (kind,), key=True)
        return {kind: _nested(lambda v: _options(kind, v, LAYOUTS[kind]), opts, kind)}
    raise ParamError(f"a layout is one key naming it ({', '.join(LAYOUTS)}) with its options, got {_show(value)}")


def check_region(value: Any) -> Any:
    """A region: a name, ``[xmin, xmax, ymin, ymax]`` or ``{x: [lo, hi], y: [lo, hi]}``."""
    if isinstance(value, Ref) or value is None:
        return value
    if isinstance(value, str):
        if layout.HALF_PLANES.get(value, value) not in layout.REGIONS:
            raise ParamError(_unknown("region", value, layout.REGIONS,
                                      also=", or [xmin, xmax, ymin, ymax] or {x: [lo, hi], y: [lo, hi]}"))
        return value
    if isinstance(value, Mapping):
        return _options("region", value, {"x": _param(Param("x", "vector", unit="m", length=2)),
                                          "y": _param(Param("y", "vector", unit="m", length=2))})
    if isinstance(value, (list, tuple)) and len(value) == 4:
        return Param("region", "vector", unit="m", length=4).coerce(value)
    raise ParamError(
        f"a region is a name, [xmin, xmax, ymin, ymax] or {{x: [lo, hi], y: [lo, hi]}}, got {_show(value)}"
    )


def _one_or_many(check: Callable[[Any], Any]) -> Callable[[Any], Any]:
    def both(value):
        if isinstance(value, (list, tuple)):
            return [_nested(check, v, i) for i, v in enumerate(value)]
        return check(value)
    return both


def _colour(value: Any) -> str:
    from ..vision.colours import BLOCK_COLOURS

    if value not in BLOCK_COLOURS:
        raise ParamError(_unknown("colour", value, BLOCK_COLOURS))
    return value


def _size(value: Any) -> str:
    if value not in layout.SIZES:
        raise ParamError(_unknown("size", value, layout.SIZES))
    return value


WHERE: dict[str, Callable[[Any], Any]] = {
    "region": check_region,
    "half_plane": check_region,
    "colour": _one_or_many(_colour),
    "color": _one_or_many(_colour),
    "size": _one_or_many(_size),
    "level": _one_or_many(Param("level", "int", range=(0, 20)).coerce),
    "top": Param("top", "bool").coerce,
    "not_id": lambda v: v,
    "misplaced": lambda value: check_goal_layout(value),  # where a block belongs: checked at load, not mid-run
}
assert set(WHERE) == layout.WHERE_KEYS  # one vocabulary: the filter the planner applies


def check_goal(value: Any) -> dict:
    """A tree's ``goal:``: ``{event: event1}`` (the competition's scoring), ``{layout: LAYOUT, where:
    FILTER}`` -- the blocks ``where`` names (default: all) must end where ``layout`` puts them, every
    other block within :data:`armbt.trials.scoring.GOAL_KEEP_STILL` of where it started -- or ``{all: [PART,
    ...]}``, parts of that second form each met by the blocks it names (large ones in a tower, small
    ones in a row): a block no part names keeps still."""
    EVENTS = events.names()
    if not isinstance(value, Mapping):
        raise ParamError(f"a goal is {{event: ...}}, {{layout: ..., where: ...}} or {{all: [...]}}, got {_show(value)}")
    if "event" in value:
        extra = [k for k in value if k != "event"]
        if extra:
            raise ParamError(
                "a goal with 'event' takes nothing else (the event's rules say what counts)", (extra[0],), key=True
            )
        if value["event"] not in EVENTS:
            raise ParamError(_unknown("event", value["event"], EVENTS), ("event",))
        return dict(value)
    if "all" in value:
        extra = [k for k in value if k != "all"]
        if extra:
            raise ParamError("a goal with 'all' takes nothing else (put 'layout' and 'where' in its parts)",
                             (extra[0],), key=True)
        parts = value["all"]
        if not isinstance(parts, (list, tuple)) or not parts:
            raise ParamError(f"'all' is a list of goal parts ({{layout: ..., where: ...}}), got {_show(parts)}",
                             ("all",))
        return {"all": [_nested(_goal_part, part, "all", i) for i, part in enumerate(parts)]}
    return _goal_part(value)


def _goal_part(value: Any) -> dict:
    out = _options("goal", value, {"layout": check_goal_layout, "where": check_where}, noun="key")
    if "layout" not in out:
        raise ParamError("a goal needs 'layout' (where the blocks must end), 'all' (several parts) or 'event'")
    return out


def check_goal_layout(value: Any) -> Any:
    """A layout that says where a block belongs (for goals and ``goal_met``), checked as :func:`check_layout`."""
    value = check_layout(value, known=GOAL_LAYOUTS)
    if isinstance(value, Ref):
        return value
    kind = value if isinstance(value, str) else value.get("kind", next(iter(value)))
    if kind not in GOAL_LAYOUTS:
        raise ParamError(
            f"a '{kind}' layout does not say where a block belongs (a goal, goal_met and misplaced take "
            f"{', '.join(GOAL_LAYOUTS)})"
        )
    return value


#: the layouts that say where a block belongs (:meth:`armbt.events.Layout.holds`)
GOAL_LAYOUTS = tuple(kind for kind, cls in events.LAYOUTS.items() if cls.goal)


def check_where(value: Any) -> Any:
    """A ``where`` filter: known keys, and for each a value it can match (colour, size, region names...)."""
    return _options("filter", value, WHERE, noun="key")
