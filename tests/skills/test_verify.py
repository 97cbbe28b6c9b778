"""Judging where a released block came to rest, from one detection."""

import numpy as np

from armbt.planning.layout import Slot
from armbt.skills.verify import rests_at
from armbt.vision.detection import Detection, SeenBlock, Unexplained


def seen(colour, size, x, y, z, level=0):
    return SeenBlock(colour=colour, size=size, position=np.array([x, y, z]), yaw=0.0, level=level,
                     confidence=1.0, contour=np.zeros((4, 2), int))


ON_BOARD = Slot(position=(0.15, -0.10, 0.038), support_height=0.0)
ON_A_STACK = Slot(position=(0.15, -0.10, 0.076), support_height=0.038, level=1)


def test_a_block_at_its_slot_rests_where_it_was_put():
    found = Detection(blocks=[seen("red", "large", 0.158, -0.105, 0.039)])
    verdict = rests_at(found, "red", "large", ON_BOARD, has_depth=True)
    assert verdict.problem is None and verdict.rests


def test_a_block_pushed_off_its_slot_is_named_with_how_far():
    found = Detection(blocks=[seen("red", "large", 0.15, -0.05, 0.038)])
    problem = rests_at(found, "red", "large", ON_BOARD, has_depth=True).problem
    assert problem == "the red large block is not where it was put (150, -100) mm: the nearest is 50 mm away"


def test_a_block_that_slid_off_its_stack_is_too_low():
    found = Detection(blocks=[seen("red", "large", 0.152, -0.10, 0.038)])
    problem = rests_at(found, "red", "large", ON_A_STACK, has_depth=True).problem
    assert problem is not None and "its top is at 38 mm, not 76 mm" in problem


def test_another_colour_at_the_slot_does_not_count():
    found = Detection(blocks=[seen("blue", "large", 0.15, -0.10, 0.038)])
    problem = rests_at(found, "red", "large", ON_BOARD, has_depth=True).problem
    assert problem is not None and "none is seen" in problem


def test_a_view_with_unexplained_foreground_leaves_the_verdict_to_the_next_look():
    hidden = Unexplained(colour="red", position=np.array([0.15, -0.1, 0.03]), reason="occluded", area=4e-4,
                         contour=np.zeros((4, 2), int))
    verdict = rests_at(Detection(unexplained=[hidden]), "red", "large", ON_BOARD, has_depth=True)
    assert verdict.problem is None and "next look" in verdict.seen


def test_a_colour_only_frame_judges_a_block_on_the_board_but_not_one_on_a_stack():
    found = Detection(blocks=[seen("red", "large", 0.15, -0.04, 0.038)])
    assert rests_at(found, "red", "large", ON_BOARD, has_depth=False).problem is not None
    assert rests_at(found, "red", "large", ON_A_STACK, has_depth=False).problem is None


def test_a_block_set_on_the_released_one_leaves_the_verdict_to_the_next_look():
    # someone stacked the orange block on the red one just released: the red one is under it, not gone
    covered = Detection(blocks=[seen("orange", "large", 0.151, -0.10, 0.076, level=1)])
    verdict = rests_at(covered, "red", "large", ON_BOARD, has_depth=True)
    assert verdict.problem is None and "orange large block stands over" in verdict.seen and not verdict.rests
    beside = Detection(blocks=[seen("orange", "large", 0.151, -0.04, 0.076, level=1)])
    assert "none is seen" in rests_at(beside, "red", "large", ON_BOARD, has_depth=True).problem
