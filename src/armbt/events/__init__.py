"""The competition events, one module each (``event1.py`` ... ``bonus.py``) with its data file beside it.

An event module defines its goal layout(s) (:class:`Layout` subclasses: where a block goes, and whether it
is there), its ``score(final, initial)`` function, and ``EVENT = Event.from_data(__file__, score)``; its
YAML file holds the names, the time limit and the scene levels as data. This package finds every such
module here, so a new event is one module plus one data file (docs/architecture.md shows how).

* :func:`get` -- an event by name or alias; :func:`names`; :func:`level` -- the event a scene level belongs to;
* :func:`layout_of`, :func:`plan_slot`, :func:`in_place`, and the block filters with ``misplaced``
  (:func:`filter_blocks`, :func:`select_block`, :func:`matches`, :func:`unstack_targets`).
"""

from __future__ import annotations

import importlib
import pkgutil

from ..errors import ArmbtError
from ._base import LAYOUTS, Entry, Event, Layout, Score, columns, layout, rests_on_board
from ._layouts import (
    filter_blocks,
    in_place,
    layout_of,
    matches,
    plan_slot,
    resolve_where,
    select_block,
    unstack_targets,
)

__all__ = ["Event", "Layout", "Score", "Entry", "LAYOUTS", "layout", "columns", "rests_on_board", "get", "names",
           "all_events", "level", "scene_names", "layout_of", "plan_slot", "in_place", "filter_blocks",
           "select_block", "matches", "unstack_targets", "resolve_where", "canonical"]


def _discover() -> dict[str, Event]:
    found: dict[str, Event] = {}
    # the competition's numbered events first, in order, then the rest by name
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda m: (not m.name.startswith("event"), m.name)):
        if info.name.startswith("_"):
            continue
        event = getattr(importlib.import_module(f"{__name__}.{info.name}"), "EVENT", None)
        if not isinstance(event, Event):
            raise ArmbtError(f"armbt.events.{info.name} defines no EVENT (an Event)")
        if event.name in found:
            raise ArmbtError(f"event {event.name!r} is defined twice")
        found[event.name] = event
    return found


_EVENTS = _discover()
_ALIASES = {alias: e.name for e in _EVENTS.values() for alias in e.aliases}
_LEVELS = {lvl: e.name for e in _EVENTS.values() for lvl in e.levels}


def names() -> tuple[str, ...]:
    """Every event's name, the competition's in their order (event1..event4, bonus) before the rest."""
    return tuple(_EVENTS)


def all_events() -> list[Event]:
    return list(_EVENTS.values())


def canonical(name) -> str:
    """An event's name from its name or an alias (``1``, ``pick_n_sort``, ``Pick 'n Sort``, ``event1_x``)."""
    e = str(name).lower().replace("-", "_").replace("'", "").replace(" ", "_")
    e = _ALIASES.get(e, e)
    if e.startswith("event") and "_" in e:
        e = e.split("_")[0]
    if e not in _EVENTS:
        raise ArmbtError(f"unknown event {name!r} (known: {', '.join(_EVENTS)})")
    return e


def get(name) -> Event:
    """An event by name or alias."""
    return _EVENTS[canonical(name)]


def scene_names() -> tuple[str, ...]:
    """Every scene level of every event, in event order."""
    return tuple(_LEVELS)


def level(scene: str) -> Event | None:
    """The event whose level ``scene`` is (None: not a level)."""
    name = _LEVELS.get(scene)
    return None if name is None else _EVENTS[name]
