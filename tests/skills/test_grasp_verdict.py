"""The pickup's verdict on a closed gripper: the finger opening against the block's size."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from armbt import world as wm
from armbt.skills.manipulation import GRASP_READING, grasp_problem

CLOSED = 0.030  # the RX200's fully closed opening (m)


class _Fingers:
    def __init__(self, opening, holding=True):
        self.model = SimpleNamespace(gripper_min=CLOSED)
        self.opening, self.holding = opening, holding

    def gripper_opening(self):
        return self.opening

    def is_holding(self):
        return self.holding


SMALL = wm.as_block({"colour": "violet", "size": "small", "position": [0.2, 0.1, 0.025]})
LARGE = wm.as_block({"colour": "red", "size": "large", "position": [0.2, 0.1, 0.038]})


@pytest.mark.parametrize("opening", [CLOSED, CLOSED + 0.0003, CLOSED + 0.0009])
def test_fingers_closed_to_within_a_millimetre_hold_nothing(opening):
    assert grasp_problem(_Fingers(opening), SMALL).startswith("grasp closed on nothing")


@pytest.mark.parametrize("opening", [CLOSED + 0.0013, CLOSED + 0.0016, 0.025 + GRASP_READING])
def test_a_small_block_pressed_into_the_pads_reads_as_held(opening):
    assert grasp_problem(_Fingers(opening), SMALL) is None


def test_an_arm_that_feels_nothing_is_not_overruled_by_the_opening():
    assert grasp_problem(_Fingers(CLOSED + 0.003, holding=False), SMALL).startswith("grasp closed on nothing")


def test_a_reading_well_short_of_the_blocks_size_is_an_edge_at_most():
    problem = grasp_problem(_Fingers(CLOSED + 0.004), LARGE)  # 34 mm on a 38 mm block: its edge at most
    assert problem.startswith("grasp closed on nothing") and "edge" in problem
