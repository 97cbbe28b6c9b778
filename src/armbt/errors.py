"""Errors a user can cause, and the one rule about them.

Anything derived from :class:`ArmbtError` is the user's mistake or the world's state (a bad tree, an
unreachable target, a missing serial port), not a bug: the CLI prints its message on one line and exits
with ``exit_code`` -- never a traceback.
"""

import difflib
from typing import Iterable


class ArmbtError(Exception):
    """A problem the user can fix; printed as one line by the CLI."""

    exit_code = 1


class UsageError(ArmbtError):
    """The command line itself is wrong (exit code 2, like argparse)."""

    exit_code = 2


class DriverFault(ArmbtError):
    """A backend (sim or hardware) failed while running: the tree halts and the arm is made safe."""


class Unreachable(ArmbtError):
    """No inverse-kinematics candidate reaches a target within the joint limits."""


def did_you_mean(word: str, candidates: Iterable[str]) -> str:
    """`` (did you mean 'x'?)`` for the closest candidate, or an empty string. A word with a non-ASCII
    letter (a Cyrillic 'е' looks like 'e') says which letter, or the suggestion would look identical."""
    word = str(word)
    matches = difflib.get_close_matches(word, sorted(set(candidates)), n=1, cutoff=0.6)
    odd = [c for c in word if not c.isascii()]
    note = f"contains the non-ASCII letter {odd[0]!r} (U+{ord(odd[0]):04X})" if odd else ""
    if matches and note:
        return f" ({note}; did you mean '{matches[0]}'?)"
    if note:
        return f" ({note})"
    return f" (did you mean '{matches[0]}'?)" if matches else ""
