"""The SO-101's gripper body (its servo housing, 56 mm across) in the clearance model and in where event 2
starts a stack: a small block beside a finished stack cannot be taken from above, so no stack starts there."""

import math

import numpy as np
import pytest

from armbt.errors import ArmbtError
from armbt.events import plan_slot
from armbt.model import ArmModel
from armbt.planning.body import body_points
from armbt.planning.params import params_for
from armbt.planning.recipes import plan_pickup
from armbt.world import SIZES, use_board

SO = ArmModel.named("so101")
RX = ArmModel.rx200()


def blk(colour, size, x, y, level=0, yaw=0.0):
    return {"colour": colour, "size": size, "position": [x, y, (level + 1) * SIZES[size]], "yaw": yaw,
            "level": level, "id": None}


@pytest.fixture
def so101_desk():
    use_board(SO.board)
    yield SO.board
    use_board(None)


def test_the_body_points_span_the_housing_across_the_closing_axis():
    p = params_for("adaptive", None, SO)
    x0, x1, b0, b1, z_half = p.gripper_body
    P, r, names = body_points(SO, np.zeros(SO.n), p, None)
    from armbt.kinematics import fk

    T = fk(SO, np.zeros(SO.n))
    local = (P[0] - T[:3, 3]) @ T[:3, :3]  # gripper frame: x closing, y approach, z across
    body = np.array([n == "gripper body" for n in names])
    reach = np.abs(local[body, 2]) + r[body]
    assert reach.max() == pytest.approx(z_half)  # 28 mm either side: the whole housing, not a bar's 12 mm
    assert (local[body, 0] - r[body]).min() == pytest.approx(x0)
    assert (local[body, 0] + r[body]).max() == pytest.approx(x1)
    assert (-local[body, 1] - r[body]).min() == pytest.approx(b0)
    # the Interbotix arms have no such body
    assert "gripper body" not in body_points(RX, np.zeros(RX.n), params_for("adaptive", None, RX), None)[2]


def test_a_small_block_beside_a_finished_stack_is_not_taken_from_above(so101_desk):
    from dataclasses import replace

    top = [blk("red", "large", -0.16, 0.01, level=2)]  # a finished stack as the camera sees it: its top
    near = blk("blue", "small", -0.118, 0.045, yaw=-0.436)  # 55 mm from the stack's axis
    with pytest.raises(ArmbtError, match="would hit the large red block"):
        plan_pickup(SO, near, "adaptive", obstacles=top)
    # the jaws and the wrist alone pass it: the body across them is what strikes the stack
    bare = replace(params_for("adaptive", None, SO), gripper_body=())
    assert plan_pickup(SO, near, "adaptive", obstacles=top, params=bare).steps
    far = blk("blue", "small", -0.09, 0.09, yaw=-0.436)  # 106 mm away: clear
    assert plan_pickup(SO, far, "adaptive", obstacles=top).steps


def test_event2_starts_no_stack_on_a_tag_with_a_block_to_move_beside_it(so101_desk):
    tags = so101_desk.tags
    mover = blk("red", "large", 0.0, 0.12)
    beside = blk("blue", "small", tags[1][0] + 0.042, tags[1][1] + 0.035)  # 55 mm from tag 1
    assert plan_slot(mover, "stack_on_tags", [mover], model=SO).position[:2] == pytest.approx(tags[1])
    slot = plan_slot(mover, "stack_on_tags", [mover, beside], model=SO)
    assert slot.position[:2] == pytest.approx(tags[2])
    # a stack already started there is still finished (the block beside it waits its turn)
    started = [blk("green", "large", *tags[1])]
    assert plan_slot(mover, "stack_on_tags", [mover, beside, *started], model=SO).position[:2] == \
        pytest.approx(tags[1])
    assert math.hypot(beside["position"][0] - tags[1][0], beside["position"][1] - tags[1][1]) < 0.06


def test_the_rx200_keeps_the_nearest_tag():
    from armbt.world import BOARD_TAGS

    mover = blk("red", "large", 0.0, 0.15)
    beside = blk("blue", "small", BOARD_TAGS[1][0] + 0.042, BOARD_TAGS[1][1] + 0.035)
    assert plan_slot(mover, "stack_on_tags", [mover, beside], model=RX).position[:2] == pytest.approx(BOARD_TAGS[1])


def test_event1_puts_no_sorted_block_where_the_body_would_strike_it_over_a_block_still_to_sort(so101_desk):
    from armbt.planning.layout import body_reach

    layout = {"by_size": {"gap": 0.011}}
    mover = blk("green", "large", 0.101, 0.102)
    waiting = blk("green", "small", 0.100, 0.025)  # an input near the y = 0 line, to be sorted after the mover
    alone = plan_slot(mover, layout, [mover], model=SO)
    assert math.hypot(alone.position[0] - 0.100, alone.position[1] - 0.025) < body_reach(SO)
    slot = plan_slot(mover, layout, [mover, waiting], model=SO)
    assert math.hypot(slot.position[0] - 0.100, slot.position[1] - 0.025) >= body_reach(SO)
    # why: with the large block on the nearest spot the small one cannot be taken any more; on the other it can
    on = {**mover, "position": [*alone.position[:2], SIZES["large"]]}
    with pytest.raises(ArmbtError, match="would hit the large green block"):
        plan_pickup(SO, waiting, "adaptive", obstacles=[on])
    assert plan_pickup(SO, waiting, "adaptive", obstacles=[{**mover, "position": [*slot.position[:2], SIZES["large"]]}])
    # a block already sorted is not waited for
    sorted_small = blk("red", "small", -0.12, -0.03)
    assert plan_slot(mover, layout, [mover, sorted_small], model=SO).position == alone.position


def test_the_rx200_sorts_onto_the_nearest_spot_beside_a_block_still_to_sort():
    from armbt.planning.layout import body_reach

    layout = {"by_size": {"gap": 0.011}}
    mover = blk("green", "large", 0.15, 0.15)
    waiting = blk("green", "small", 0.20, -0.04)  # on the wrong side: still to sort, 60 mm from the nearest spot
    assert body_reach(RX) is None
    slot = plan_slot(mover, layout, [mover, waiting], model=RX)
    assert slot.position == plan_slot(mover, layout, [mover], model=RX).position
    assert math.hypot(slot.position[0] - 0.20, slot.position[1] + 0.04) < body_reach(SO)
