"""Telling a block someone took from one the arm may have knocked off: where the arm went since the block
was last seen standing."""

import math
from types import SimpleNamespace

import numpy as np

from armbt.core import JointTrajectory
from armbt.kinematics import choose, ik
from armbt.model import ArmModel
from armbt.skills import execute
from armbt.skills.logic import GoalMet, gone_clear_of_the_arm, gone_from_under

MODEL = ArmModel.named("rx200")
RED = {"colour": "red", "size": "large", "position": [0.15, 0.20, 0.038], "yaw": 0.0, "level": 0}
BLUE = {"colour": "blue", "size": "large", "position": [-0.15, 0.20, 0.038], "yaw": 0.0, "level": 0}


class _Arm:
    model = MODEL


def _skill(moves=()):
    return SimpleNamespace(arm=_Arm(), context=SimpleNamespace(moves=list(moves)))


def _send(arm, started, xyz):
    """Record a motion of ``arm`` that starts at ``started`` and brings the fingers down to ``xyz``."""
    home = MODEL.pose("home")
    down = choose(ik(MODEL, xyz, [-math.pi / 2]))
    traj = JointTrajectory(np.linspace(0.0, 1.0, 20), np.linspace(home, down, 20))
    execute._SWEPT.setdefault(arm, []).append((started, traj))


def test_a_block_gone_from_where_no_part_of_the_arm_went_counts():
    skill_ = _skill()
    _send(skill_.arm, 10.0, (-0.15, 0.20, 0.05))  # the arm went to blue, far from red
    assert gone_clear_of_the_arm(skill_, [RED, BLUE], [BLUE], since=9.0) == 1


def test_a_block_gone_from_where_the_arm_went_does_not_count():
    skill_ = _skill()
    _send(skill_.arm, 10.0, (0.15, 0.20, 0.05))  # the fingers came down over red
    assert gone_clear_of_the_arm(skill_, [RED, BLUE], [BLUE], since=9.0) == 0
    assert gone_clear_of_the_arm(skill_, [RED, BLUE], [BLUE], since=11.5) == 1  # that motion was before


def test_a_block_the_arm_placed_and_saw_resting_is_judged_where_it_was_put():
    # red moved by a place to (0, -0.2), seen resting there at t=12: only the arm's motion after that counts
    moved = {"block": "red large", "from": (0.15, 0.20, 0.038), "to": (0.0, -0.20, 0.038), "time": 11.0,
             "seen_at": 12.0}
    skill_ = _skill([moved])
    _send(skill_.arm, 10.0, (0.15, 0.20, 0.05))  # the pickup at its old spot, before it was seen placed
    assert gone_clear_of_the_arm(skill_, [RED, BLUE], [BLUE], since=9.0) == 1
    _send(skill_.arm, 12.5, (0.0, -0.20, 0.05))  # the arm back at the slot after it was seen there
    assert gone_clear_of_the_arm(skill_, [RED, BLUE], [BLUE], since=9.0) == 0
    unseen = dict(moved)
    del unseen["seen_at"]  # never seen resting at the slot: judged where it was, which the pickup reached
    skill_ = _skill([unseen])
    _send(skill_.arm, 10.0, (0.15, 0.20, 0.05))
    assert gone_clear_of_the_arm(skill_, [RED, BLUE], [BLUE], since=9.0) == 0


def test_a_block_the_arm_moved_and_is_seen_where_it_was_put_is_not_gone():
    # red placed at (0, -0.2) and seen there; blue gone where the arm's fingers came down since: nothing is
    # gone clear of the arm (red's move does not stand in for blue)
    moved = {"block": "red large", "from": (0.15, 0.20, 0.038), "to": (0.0, -0.20, 0.038), "time": 11.0,
             "seen_at": 12.0}
    skill_ = _skill([moved])
    _send(skill_.arm, 12.5, (-0.15, 0.20, 0.05))
    red_there = dict(RED, position=[0.0, -0.20, 0.038])
    assert gone_clear_of_the_arm(skill_, [RED, BLUE], [red_there], since=9.0) == 0
    assert gone_clear_of_the_arm(skill_, [RED, BLUE], [], since=9.0) == 1  # red gone from its slot too


def test_a_block_let_go_at_its_slot_and_then_seen_nowhere_is_judged_from_that_look():
    # the place let red go at (0, -0.2) and its look at t=12 saw it nowhere: the pickup that reached its old
    # spot was before, and only the arm's motion after that look could have taken it
    vanished = {"block": "red large", "from": (0.15, 0.20, 0.038), "to": (0.0, -0.20, 0.038), "time": 11.0,
                "vanished_at": 12.0}
    skill_ = _skill([vanished])
    _send(skill_.arm, 10.0, (0.15, 0.20, 0.05))
    assert gone_clear_of_the_arm(skill_, [RED, BLUE], [BLUE], since=9.0) == 1
    _send(skill_.arm, 12.5, (0.0, -0.20, 0.05))  # the fingers back over the slot after that look
    assert gone_clear_of_the_arm(skill_, [RED, BLUE], [BLUE], since=9.0) == 0


def _check(moves, after_failed_fix):
    """A goal check that saw red and blue at t=9 and now, after a fix, sees blue alone."""
    check = SimpleNamespace(arm=_Arm(), context=SimpleNamespace(moves=list(moves)), params={"holding": None},
                            clock=SimpleNamespace(now=lambda: 14.0), after_failed_fix=False)
    check._lost_after_release = lambda: GoalMet._lost_after_release(check)
    GoalMet._taken_away(check, [RED, BLUE], 2)
    check._last_time = 9.0
    check.after_failed_fix = after_failed_fix
    return GoalMet._taken_away(check, [BLUE], 1)


def test_after_a_failed_fix_a_drop_counts_only_if_the_place_let_the_block_go_and_then_saw_it_nowhere():
    # the fix picked red up and its place let it go at (0, -0.2); the arm went nowhere near it since
    vanished = {"block": "red large", "from": (0.15, 0.20, 0.038), "to": (0.0, -0.20, 0.038), "time": 11.0,
                "vanished_at": 12.0}
    assert _check([vanished], after_failed_fix=True) == 1
    lost_on_the_way = {k: v for k, v in vanished.items() if k != "vanished_at"}  # failed before any release
    assert _check([lost_on_the_way], after_failed_fix=True) == 0
    assert _check([lost_on_the_way], after_failed_fix=False) == 1  # a fix that succeeded: judged by the path


def test_a_stack_taken_apart_is_no_block_gone_but_a_block_taken_with_it_is():
    # the last check saw a stack whose height may hold one block more than it does (the most: 3, the fewest:
    # 2) and red; now the stack is taken apart (2 blocks, counted exactly) and red is gone, far from the arm
    check = SimpleNamespace(arm=_Arm(), context=SimpleNamespace(moves=[]), params={"holding": None},
                            clock=SimpleNamespace(now=lambda: 14.0), after_failed_fix=False)
    check._lost_after_release = lambda: False
    GoalMet._taken_away(check, [RED, BLUE], 4, fewest=3)
    check._last_time = 9.0
    assert GoalMet._taken_away(check, [BLUE], 2, fewest=2) == 1  # one certain drop: red, clear of the arm


# a stack seen by its top: a small yellow at 101 mm has at least two blocks under it (two large: 76 mm)
YELLOW_TOP = {"colour": "yellow", "size": "small", "position": [0.10, 0.25, 0.101], "yaw": 0.0, "level": 2}
RED_UNDER = {"colour": "red", "size": "large", "position": [0.10, 0.25, 0.038], "yaw": 0.0, "level": 0}
YELLOW_MOVED = dict(YELLOW_TOP, position=[0.0, 0.12, 0.025], level=0)
UNSTACKED = {"block": "yellow small", "from": (0.10, 0.25, 0.101), "to": (0.0, 0.12, 0.025), "time": 11.0}


def test_a_block_gone_from_under_a_top_the_arm_lifted_away_counts_once_the_arm_kept_clear_of_its_column():
    # the arm took the yellow top off to (0, 0.12); its column now holds the red alone: one block is gone
    # from under it, though no check ever saw it
    skill_ = _skill([UNSTACKED])
    _send(skill_.arm, 9.5, (0.10, 0.25, 0.09))  # the grasp of the top, before the release
    assert gone_from_under(skill_, [YELLOW_TOP, BLUE], [RED_UNDER, YELLOW_MOVED, BLUE], since=9.0) == 1
    # the yellow not where it was put, or a block seen where none was and no move put one: none counted
    assert gone_from_under(skill_, [YELLOW_TOP, BLUE], [RED_UNDER, BLUE], since=9.0) == 0
    knocked = {"colour": "green", "size": "large", "position": [0.2, 0.3, 0.038], "yaw": 0.0, "level": 0}
    assert gone_from_under(skill_, [YELLOW_TOP, BLUE], [RED_UNDER, YELLOW_MOVED, BLUE, knocked], since=9.0) == 0
    # the column still as high as the fewest cubes that filled it: nothing gone
    two = dict(RED_UNDER, position=[0.10, 0.25, 0.076], level=1)
    assert gone_from_under(skill_, [YELLOW_TOP, BLUE], [two, YELLOW_MOVED, BLUE], since=9.0) == 0
    # the fingers back over the column after the release: the arm may have taken it
    _send(skill_.arm, 12.0, (0.10, 0.25, 0.05))
    assert gone_from_under(skill_, [YELLOW_TOP, BLUE], [RED_UNDER, YELLOW_MOVED, BLUE], since=9.0) == 0
