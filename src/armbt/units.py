"""Unit strings in tree files and on the command line: ``"250 mm"``, ``"90 deg"``, ``"2 s"`` -> SI.

Everything inside armbt is SI (metres, radians, seconds). Users may write a number with a unit; this
module is the single place that converts. Plain numbers are taken as already SI.
"""

from __future__ import annotations

import math
import re

from .errors import ArmbtError

#: unit -> (dimension, factor to SI)
UNITS: dict[str, tuple[str, float]] = {
    "m": ("length", 1.0),
    "cm": ("length", 0.01),
    "mm": ("length", 0.001),
    "rad": ("angle", 1.0),
    "deg": ("angle", math.pi / 180.0),
    "°": ("angle", math.pi / 180.0),
    "s": ("time", 1.0),
    "ms": ("time", 0.001),
    "min": ("time", 60.0),
    "hz": ("frequency", 1.0),
    "n": ("force", 1.0),
    "kg": ("mass", 1.0),
    "g": ("mass", 0.001),
}

_QUANTITY = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*([A-Za-z°]+)\s*$")


class UnitError(ArmbtError):
    pass


def parse_quantity(text: str) -> tuple[float, str]:
    """``"250 mm"`` -> ``(0.25, "length")``. Raises :class:`UnitError` for anything else."""
    match = _QUANTITY.match(text)
    if not match:
        raise UnitError(f"not a number with a unit: {text!r} (write e.g. '250 mm', '90 deg', '2 s')")
    value, unit = match.groups()
    key = unit.lower()
    if key not in UNITS:
        known = ", ".join(sorted(UNITS))
        raise UnitError(f"unknown unit {unit!r} in {text!r} (known: {known})")
    dimension, factor = UNITS[key]
    return float(value) * factor, dimension


def to_si(value: float | int | str, dimension: str | None = None) -> float:
    """A plain number (already SI) or a unit string, checked against ``dimension`` if given."""
    if isinstance(value, bool):
        raise UnitError(f"expected a number, got {value!r}")
    if isinstance(value, (int, float)):
        return float(value)
    if isinstance(value, str):
        try:
            return float(value)
        except ValueError:
            pass
        number, found = parse_quantity(value)
        if dimension is not None and found != dimension:
            raise UnitError(f"{value!r} is a {found}, expected a {dimension}")
        return number
    raise UnitError(f"expected a number or a unit string, got {value!r}")
