"""The run's drop detector: a block that leaves closed fingers and falls away is a drop, a release is not."""

from types import SimpleNamespace

import numpy as np

from armbt.runs import ScoreHook

GRIP = np.array([0.1, 0.2, 0.15])


def _world(z):
    """The two things the detector reads of a world: the gripper pose and block 0 at height z."""
    pose = np.eye(4)
    pose[:3, 3] = GRIP
    return SimpleNamespace(gripper_pose=lambda: pose, blocks=lambda: [SimpleNamespace(centre=np.array([0.1, 0.2, z]))])


def _feed(ticks):
    hook = ScoreHook(None)
    for between, opening, z in ticks:
        hook._watch_drops(set(between), opening, _world(z))
    return hook


def test_a_block_falling_out_of_closed_fingers_is_a_drop():
    hook = _feed([({0}, 0.033, 0.15), ((), 0.031, 0.14), ((), 0.030, 0.10)])
    assert hook.drops == 1 and hook.dropped == {0}
    # held again: no longer counted as dropped
    hook._watch_drops({0}, 0.033, _world(0.15))
    assert hook.dropped == set() and hook.drops == 1


def test_a_release_and_a_one_tick_flicker_are_not_drops():
    released = _feed([({0}, 0.033, 0.15), ((), 0.040, 0.15), ((), 0.074, 0.11)])
    assert released.drops == 0
    flicker = _feed([({0}, 0.046, 0.15), ((), 0.046, 0.15), ({0}, 0.046, 0.15), ({0}, 0.046, 0.12)])
    assert flicker.drops == 0
