"""Where detect may look from: the arm must not stand in the camera's sight line to a known block."""

import numpy as np

from armbt.kinematics import solve
from armbt.model import ArmModel
from armbt.planning.sight import hides_any
from armbt.skills.base import named_pose

MODEL = ArmModel.rx200()
CAMERA = np.array([0.0, 0.15, 1.0])  # the twin's camera, straight above the board


def _block(x, y):
    return {"colour": "red", "size": "large", "position": [x, y, 0.038]}


def test_the_gripper_just_above_a_block_hides_it_and_not_one_across_the_board():
    q = solve(MODEL, (0.15, -0.10, 0.09), [-np.pi / 2])
    assert hides_any(MODEL, q, CAMERA, [_block(0.15, -0.10)])
    assert not hides_any(MODEL, q, CAMERA, [_block(-0.15, 0.30)])


def test_the_park_pose_hides_no_block_on_the_board_but_one_right_behind_the_base():
    blocks = [_block(x, y) for x in (-0.2, 0.0, 0.2) for y in (0.1, 0.3)] + [_block(-0.14, -0.11), _block(0.14, -0.11)]
    assert not hides_any(MODEL, named_pose(MODEL, "park"), CAMERA, blocks)
    assert hides_any(MODEL, named_pose(MODEL, "park"), CAMERA, [_block(0.0, -0.12)])  # under the leaning arm


def test_home_hides_the_blocks_under_its_forearm():
    assert hides_any(MODEL, named_pose(MODEL, "home"), CAMERA, [_block(0.0, 0.30)])
    assert not hides_any(MODEL, named_pose(MODEL, "home"), CAMERA, [])


def test_a_long_joint_move_is_checked_densely_enough_to_find_a_thin_obstacle():
    """A waist swing of 340 deg with the gripper 300 mm out: a fixed 48 samples leave 31 mm of gripper travel
    between two, and an obstacle narrower than that (the corner of a stack's top block an open finger passes
    through) stands between them unseen. Every joint move is checked at most SAMPLE_STEP apart in every joint."""
    import math

    from armbt.kinematics import solve
    from armbt.planning import clearance as C
    from armbt.planning.layout import Block
    from armbt.planning.params import ADAPTIVE

    q = solve(MODEL, [0.0, 0.30, 0.10], [-math.pi / 2])
    q0, q1 = q.copy(), q.copy()
    q0[0], q1[0] = math.radians(-170), math.radians(170)
    post = C._boxes([Block("red", "small", (0.0, 0.30, 0.08), kind="distractor", footprint=0.002,
                           height_override=0.08)])

    def hits(n):
        return bool(C._first_collisions(MODEL, np.linspace(q0, q1, n), post, None, ADAPTIVE))

    assert hits(3000) and not hits(48)  # there, and missed by a fixed 48 samples
    assert not C._joint_move_clear(MODEL, q0, q1, post, ADAPTIVE)
    assert C.joint_move_samples(q0, q1, 48) - 1 >= math.radians(340) / C.SAMPLE_STEP
