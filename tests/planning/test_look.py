"""Where detect may look from: the arm must not stand in the camera's sight line to a known block."""

import numpy as np

from armbt.kinematics import solve
from armbt.model import ArmModel
from armbt.skills.base import named_pose
from armbt.skills.perception import hides_any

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
