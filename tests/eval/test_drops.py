"""The run summary's ``drops``: a held block that leaves the fingers without a release."""

from types import SimpleNamespace

import numpy as np

from armbt.trials.judging import ScoreHook


class _World:
    def __init__(self):
        self.block = SimpleNamespace(centre=np.array([0.0, 0.2, 0.05]))

    def gripper_pose(self):
        pose = np.eye(4)
        pose[:3, 3] = (0.0, 0.2, 0.05)
        return pose

    def blocks(self):
        return [self.block]


def _carry(opening_after: float, closing: bool) -> int:
    """Block 0 held at 46 mm; then out of the fingers as they read ``opening_after``; then 100 mm away."""
    hook, world = ScoreHook(None), _World()
    hook._watch_drops({0}, 0.046, world, closing=True)
    hook._watch_drops(set(), opening_after, world, closing=closing)
    world.block.centre = np.array([0.1, 0.2, 0.05])
    hook._watch_drops(set(), opening_after, world, closing=closing)
    return hook.drops


def test_a_block_out_of_fingers_pushed_open_while_told_to_close_is_a_drop():
    # a knock can force the fingers from 46 to 56 mm and fling the block off the board: the fingers "opened",
    # but nothing let go of the block, so it is a drop
    assert _carry(0.056, closing=True) == 1


def test_a_release_is_no_drop_and_fingers_that_did_not_open_are():
    assert _carry(0.056, closing=False) == 0  # told to open: a place
    assert _carry(0.030, closing=False) == 1  # slipped out, the fingers closing on nothing
