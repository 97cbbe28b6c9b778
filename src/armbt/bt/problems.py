"""Problems found in a tree file, reported as ``path:line:col: message``.

Validation never stops at the first problem: every check appends a :class:`Problem` to a list, and
:class:`TreeInvalid` (an :class:`~armbt.errors.ArmbtError`, so the CLI prints it without a traceback)
carries all of them.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass
from typing import Iterable

from ..errors import ArmbtError
from ..yamlio import Loc  # noqa: F401  (a position in any file armbt reads; defined with the YAML loader)


@dataclass(frozen=True)
class Problem:
    loc: Loc
    message: str

    def __str__(self) -> str:
        return f"{self.loc}: {self.message}"


class TreeInvalid(ArmbtError):
    """A tree file (or its includes / params) has problems; ``problems`` lists all of them."""

    def __init__(self, problems: list[Problem]):
        self.problems = list(problems)
        first = str(self.problems[0]) if self.problems else "invalid tree"
        more = len(self.problems) - 1
        super().__init__(first + (f" (and {more} more problem{'s' if more > 1 else ''})" if more > 0 else ""))

    def report(self) -> str:
        return "\n".join(str(p) for p in self.problems)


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
