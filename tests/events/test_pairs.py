"""The sixth event, colour pairs (armbt/events/pairs.py): its scene levels, its layout's rule, its score
(which asks the layout, so the two agree), and one run of its tree in the twin."""

import math

import pytest

from armbt import events
from armbt.drivers.sim import scenes as sc
from armbt.events import in_place, plan_slot
from armbt.model import ArmModel
from armbt.trials.scoring import score

M = ArmModel.rx200()


def blk(colour, x, y, size="large", level=0):
    edge = 0.038 if size == "large" else 0.025
    return {"colour": colour, "size": size, "position": [x, y, edge * (level + 1)], "level": level}


def test_the_event_is_found_with_its_names_time_limit_and_levels():
    event = events.get("colour pairs")
    assert event is events.get("pairs") and event.name == "pairs"
    assert event.time_limit == 240.0 and event.default_scene == "pairs-l1"
    assert "colour_pairs" in events.LAYOUTS
    assert "pairs-l1" in sc.GENERATORS


@pytest.mark.parametrize("seed", range(5))
def test_level1_puts_three_same_colour_pairs_in_the_positive_half_plane(seed):
    scene = sc.generate("pairs-l1", seed, M)
    colours = sorted(b.colour for b in scene.blocks)
    assert colours == ["blue", "blue", "green", "green", "red", "red"]
    assert all(b.on is None and b.y - 0.038 / math.sqrt(2) >= 0.0 for b in scene.blocks)
    assert scene.to_dict() == sc.generate("pairs-l1", seed, M).to_dict()


def test_a_block_is_in_place_only_beside_its_colour_in_the_negative_half_plane():
    board = [blk("red", 0.20, -0.10), blk("red", 0.26, -0.10), blk("blue", 0.35, -0.10), blk("blue", 0.20, 0.20)]
    assert [in_place(board, i, "colour_pairs") for i in range(4)] == [True, True, False, False]
    far = [blk("red", 0.20, -0.10), blk("red", 0.30, -0.10)]  # 100 mm apart: not side by side
    assert not any(in_place(far, i, "colour_pairs") for i in range(2))
    stacked = [blk("red", 0.20, -0.10), blk("red", 0.20, -0.10, level=1)]
    assert not in_place(stacked, 1, "colour_pairs")


def test_the_score_counts_only_blocks_beside_their_partner():
    board = [blk("red", 0.20, -0.10), blk("red", 0.26, -0.10), blk("blue", 0.35, -0.10), blk("blue", 0.20, 0.20),
             blk("green", -0.30, -0.10)]
    result = score("pairs", board)
    assert result.max_score == 20 * 4  # the lone green has no partner
    assert result.score == 40 and [e.points for e in result.breakdown] == [20, 20, 0, 0, 0]
    assert in_place(board, 4, "colour_pairs")  # parked, nothing to pair with: left alone, but earns nothing


def test_a_block_with_no_partner_left_is_in_place_once_parked():
    # a colour added alone, or the partner of a block taken away: nothing can make it a pair
    assert in_place([blk("green", -0.30, -0.10)], 0, "colour_pairs")
    assert not in_place([blk("green", -0.30, 0.20)], 0, "colour_pairs")  # still to be moved to y < 0
    # its partner still waits in the positive half-plane: the parked one waits for it, out of place
    waiting = [blk("red", 0.20, -0.10), blk("red", 0.20, 0.20)]
    assert [in_place(waiting, i, "colour_pairs") for i in range(2)] == [False, False]
    # both parked but apart: each still wants the other
    apart = [blk("red", 0.20, -0.10), blk("red", -0.30, -0.10)]
    assert not any(in_place(apart, i, "colour_pairs") for i in range(2))


def test_the_third_block_of_a_colour_is_in_place_parked_anywhere_and_adds_no_points():
    pair = [blk("red", 0.20, -0.10), blk("red", 0.26, -0.10)]
    alone = [*pair, blk("red", -0.30, -0.10)]
    assert all(in_place(alone, i, "colour_pairs") for i in range(3))
    chained = [*pair, blk("red", 0.32, -0.10)]
    result = score("pairs", chained)
    assert result.max_score == 40 and result.score == 40 and result.success
    # a third red beside the pair must not stand in for a blue pair that is not made
    masked = [*chained, blk("blue", 0.20, -0.15), blk("blue", -0.30, -0.15)]
    assert score("pairs", masked).score == 40 and not score("pairs", masked).success


def test_the_second_of_a_colour_goes_beside_the_first_and_the_first_leaves_room():
    first = blk("red", 0.0, 0.25)
    board = [first, blk("red", 0.1, 0.25)]
    slot = plan_slot(first, "colour_pairs", board, model=M)
    assert slot.position[1] < 0 and abs(slot.position[0]) >= 0.12  # negative half-plane, not before the base
    placed = [{"colour": "red", "size": "large", "position": list(slot.position)}, board[1]]
    second = plan_slot(board[1], "colour_pairs", placed, model=M)
    placed[1] = {"colour": "red", "size": "large", "position": list(second.position)}
    assert in_place(placed, 0, "colour_pairs") and in_place(placed, 1, "colour_pairs")
    gap = math.dist(slot.position[:2], second.position[:2]) - 0.038
    assert gap >= 0.02 - 1e-9  # far enough that the camera sees two blocks


@pytest.mark.sim
def test_the_pairs_tree_scores_full_marks_in_the_twin():
    pytest.importorskip("pybullet")
    from armbt.trials.run import run_trial

    summary = run_trial("trees/pairs.yaml", scene="pairs-l1", seed=2, handle_sigint=False)
    assert summary["status"] == "SUCCESS", summary["failures"]
    assert summary["score"] == summary["max_score"] == 120
    assert summary["success"] and summary["unintended_contacts"] == 0


def test_a_partners_spot_is_planned_inside_the_rule_by_a_margin():
    """The rule allows 78 mm between two large partners' centres; a block lands and is seen a millimetre or two
    off its spot, so a spot at 75 mm (the nearest free one with blocks on both sides of the partner) can pass the
    tree's check and fail the scorer's. A spot is taken
    only SLOT_MARGIN inside the rule, else no spot."""
    from armbt.events.pairs import BESIDE, SLOT_MARGIN
    from armbt.planning.layout import NoSlot

    partner, mover = blk("red", 0.25, -0.10), blk("red", 0.0, 0.25)
    for blockers, free_at_60 in (([0, 180], False), ([0, 90, 270], True)):
        others = [blk("green", 0.25 + 0.06 * math.cos(math.radians(a)), -0.10 + 0.06 * math.sin(math.radians(a)))
                  for a in blockers]
        try:
            slot = plan_slot(mover, "colour_pairs", [partner, mover, *others], model=M)
        except NoSlot:
            assert not free_at_60
            continue
        distance = math.dist(slot.position[:2], partner["position"][:2])
        assert distance <= 0.038 + BESIDE - SLOT_MARGIN
        assert free_at_60 and distance == pytest.approx(0.060)


def test_a_partner_keeps_out_of_the_room_of_a_block_still_waiting_for_its_own():
    """The first blue block at the inner edge of the left side (x = -0.125), the first red 87 mm to its left:
    red's partner in the spot between them would take the blue block's only side left, leaving its partner no
    spot beside it. A partner keeps ROOM from the other colours' waiting blocks
    (and does without that room only when nothing else is left)."""
    greens = [blk("green", 0.20, -0.10), blk("green", 0.26, -0.10)]
    blue, red = blk("blue", -0.125, -0.10), blk("red", -0.252, -0.10)  # seen 2 mm left of its spot
    red_to_move, blue_to_move = blk("red", 0.279, 0.106), blk("blue", 0.132, 0.329)
    board = [*greens, blue, red, red_to_move, blue_to_move]
    red_spot = plan_slot(red_to_move, "colour_pairs", board, model=M)
    board[4] = {"colour": "red", "size": "large", "position": list(red_spot.position)}
    blue_spot = plan_slot(blue_to_move, "colour_pairs", board, model=M)  # NoSlot had red's partner taken blue's side
    board[5] = {"colour": "blue", "size": "large", "position": list(blue_spot.position)}
    assert all(in_place(board, i, "colour_pairs") for i in range(len(board)))
    assert red_spot.position[0] < -0.25  # red's partner went to the side away from the waiting blue block


def test_a_block_with_no_partner_keeps_out_of_the_room_the_waiting_pairs_need():
    # two pairs' first blocks wait on the left side (the right side is taken by a blue pair); a yellow block
    # set on the table alone must not take the room either partner needs beside its first block
    # (as the camera saw them: the green 0.4 mm right of its slot, so a spot on its right is the nearer one)
    board = [blk("blue", 0.2004, -0.0996), blk("blue", 0.2603, -0.0996), blk("red", -0.1251, -0.0996),
             blk("green", -0.2496, -0.0996), blk("yellow", 0.186, 0.267), blk("green", 0.3052, 0.1696),
             blk("red", 0.1198, 0.334)]
    for i in (4, 5, 6):  # the yellow, then each partner, as the tree moves them
        slot = plan_slot(board[i], "colour_pairs", board, model=M)
        board[i] = {**board[i], "position": list(slot.position)}
    assert all(in_place(board, i, "colour_pairs") for i in range(len(board)))
    assert score("pairs", board).success
