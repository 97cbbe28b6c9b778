"""Shared bits of the eval/sweep tests: the tiny tree (about a second a trial) and result comparison."""

from __future__ import annotations

from pathlib import Path

import pytest

TINY = str(Path(__file__).parent / "trees" / "tiny.yaml")
SCENE = "event1-l1"

#: what may differ between two runs of one trial: how long it took, and how often Ray had to submit it
VOLATILE = ("wall_seconds", "attempts")


def outcome(result: dict) -> dict:
    return {k: v for k, v in result.items() if k not in VOLATILE}


@pytest.fixture
def tiny() -> str:
    return TINY
