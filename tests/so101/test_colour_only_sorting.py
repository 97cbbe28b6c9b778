"""Event 1 on the SO-101 with its colour-only webcam: two sorted cubes of one colour are kept far enough apart
that their images (each cube with the sides it shows) do not touch, since the detector cannot split them."""

import math

import numpy as np
import pytest

from armbt.events import plan_slot
from armbt.model import ArmModel
from armbt.world import use_board

pytestmark = pytest.mark.sim

SO = ArmModel.named("so101")
LAYOUT = {"by_size": {"gap": 0.011}}


def blk(colour, size, x, y, yaw=0.0):
    return {"colour": colour, "size": size, "position": [x, y, 0.038 if size == "large" else 0.025], "yaw": yaw,
            "level": 0, "id": None}


def _blues_seen(first, second):
    """How many blue blocks the webcam reads with event1-l2 (seed 6, typical realism)'s two large blue cubes set
    at ``first`` and ``second`` ((x, y, yaw)), the arm parked."""
    from armbt.drivers.sim import open_sim
    from armbt.vision.blocks import detect
    from armbt.vision.calibration import calibrate

    backend = open_sim("event1-l2", 6, model=SO, realism="typical")
    try:
        frame = backend.camera.capture()
        ext = calibrate(frame.rgb, frame.intrinsics)
        w, where = backend.world, [first, second]
        for body, colour, size, edge in w.blocks_meta:
            if (colour, size) == ("blue", "large"):
                x, y, yaw = where.pop(0)
                w.p.resetBasePositionAndOrientation(body, [x, y, edge / 2], w.p.getQuaternionFromEuler([0, 0, yaw]),
                                                    physicsClientId=w.client)
        w.set_joint_positions(np.array(SO.named_poses["park"]))
        frame = backend.camera.capture()
        assert frame.depth is None
        return sum(b.colour == "blue" for b in detect(frame.rgb, None, frame.intrinsics, ext).blocks)
    finally:
        backend.close()
        use_board(None)


def test_a_second_cube_of_one_colour_is_sorted_where_the_webcam_still_sees_two():
    first = (0.1154, -0.0290, -0.084)
    # where the nearest free spot put it, as placed under typical errors: the two images touch, one region
    assert _blues_seen(first, (0.1643, -0.0451, 0.114)) < 2
    use_board(SO.board)
    try:
        placed = blk("blue", "large", first[0], first[1], first[2])
        mover = blk("blue", "large", 0.10, 0.15)
        slot = plan_slot(mover, LAYOUT, [mover, placed], model=SO)
        other = plan_slot(mover, LAYOUT, [mover, {**placed, "colour": "red"}], model=SO)
    finally:
        use_board(None)
    assert math.dist(slot.position[:2], first[:2]) > math.dist(other.position[:2], first[:2]) + 0.005
    assert _blues_seen(first, (slot.position[0] + 0.002, slot.position[1] - 0.002, 0.114)) == 2


def test_a_depth_camera_arm_keeps_the_nearest_spot_beside_its_own_colour():
    rx = ArmModel.rx200()
    placed = blk("blue", "large", 0.20, -0.10)
    mover = blk("blue", "large", 0.10, 0.25)
    assert plan_slot(mover, LAYOUT, [mover, placed], model=rx).position == \
        plan_slot(mover, LAYOUT, [mover, {**placed, "colour": "red"}], model=rx).position
