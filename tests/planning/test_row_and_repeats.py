"""The ``row`` layout (any colours, any count) and ``rainbow_lines`` with repeated colours: every block gets a
free place in turn, and a block put there is in place (the rule a tree plans by is the rule it is judged by)."""

import numpy as np
import pytest
from py_trees.common import Status

from armbt.events import filter_blocks, in_place, plan_slot
from armbt.model import ArmModel
from armbt.planning.layout import NoSlot, footprint_distance
from armbt.trials.scoring import score

M = ArmModel.rx200()
E = {"large": 0.038, "small": 0.025}


def blk(colour, size, x, y, id):
    return {"colour": colour, "size": size, "position": [x, y, E[size]], "yaw": 0.0, "level": 0, "id": id}


def place_all(board, layout):
    """Plan a slot for each block of ``board`` in turn and put it there; returns the slots."""
    slots = []
    for b in filter_blocks(board, {}, "rainbow"):
        slot = plan_slot(b, layout, board, model=M)
        slots.append(slot)
        for d in board:
            if d["id"] == b.id:
                d["position"] = list(slot.position)
    return slots


def test_a_row_takes_any_colours_and_any_count_each_in_its_own_place():
    board = [blk(c, "small", -0.2 + 0.06 * k, 0.30, id=k) for k, c in enumerate(["red", "red", "blue", "red", "green"])]
    row = {"row": {"at": [0.22, -0.10], "direction": [0, 1], "pitch": 0.04}}
    slots = place_all(board, row)
    ys = sorted(round(s.position[1], 3) for s in slots)
    assert ys == [-0.10, -0.06, -0.02, 0.02, 0.06]  # one place each, in turn along the row
    assert all(abs(s.position[0] - 0.22) < 1e-9 for s in slots)
    assert all(in_place(board, i, row) for i in range(len(board)))
    board[2]["position"][0] += 0.03  # knocked out of the row
    assert not in_place(board, 2, row) and in_place(board, 1, row)
    assert [b.id for b in filter_blocks(board, {"misplaced": row})] == [2]


def test_a_row_out_of_reach_says_which_place():
    with pytest.raises(NoSlot, match="row place 1 .* out of reach"):
        plan_slot(blk("red", "small", 0.1, 0.2, 0), {"row": {"at": [0.6, 0.0]}}, [], model=M)


def test_rainbow_lines_take_repeated_colours_and_score_full():
    colours = ["red", "blue", "red", "yellow", "blue", "red"]
    blocks = [blk(c, "large", -0.25 + 0.08 * k, 0.25, id=f"L{k}") for k, c in enumerate(colours)]
    blocks += [blk(c, "small", -0.25 + 0.08 * k, 0.33, id=f"S{k}") for k, c in enumerate(colours[:4])]
    board = [dict(b, position=list(b["position"])) for b in blocks]
    slots = place_all(board, "rainbow_lines")
    assert len({(round(s.position[0], 3), round(s.position[1], 3)) for s in slots}) == len(blocks)  # no place twice
    assert all(in_place(board, i, "rainbow_lines") for i in range(len(board)))
    result = score("event3", board, blocks)
    assert result.success, [e for e in result.breakdown if e.points < e.max_points]


def test_rainbow_lines_leave_no_gap_for_a_colour_the_board_lacks():
    # no orange or yellow: green is the next place after red
    board = [blk("red", "large", 0.0, 0.3, "r"), blk("green", "large", 0.1, 0.3, "g")]
    red, green = (plan_slot(b, "rainbow_lines", board, model=M) for b in filter_blocks(board, {}, "rainbow"))
    assert green.position[0] - red.position[0] == pytest.approx(0.050)


def test_a_seventh_large_block_packs_its_rainbow_line_within_reach_and_the_event_s_length():
    # six large blocks keep their 50 mm places; a second orange packs the line closer, from the same origin
    six = [blk(c, "large", -0.25 + 0.08 * k, 0.25, id=f"L{k}")
           for k, c in enumerate(["red", "orange", "yellow", "green", "blue", "violet"])]
    board = [dict(b, position=list(b["position"])) for b in six]
    assert [round(s.position[0], 6) for s in place_all(board, "rainbow_lines")] == [0.09, 0.14, 0.19, 0.24, 0.29, 0.34]
    blocks = six + [blk("orange", "large", 0.1, 0.3, id="L6")]
    board = [dict(b, position=list(b["position"])) for b in blocks]
    slots = place_all(board, "rainbow_lines")  # each slot reachable: NoSlot otherwise
    xs = sorted(s.position[0] for s in slots)
    assert xs[0] == pytest.approx(0.09) and len({round(x, 4) for x in xs}) == 7
    assert xs[-1] - xs[0] + E["large"] < 0.300  # the event's line length (outer faces of the end blocks)
    apart = [footprint_distance(a.position[:2], E["large"], 0.0, b.position[:2], E["large"], 0.0)
             for a, b in zip(slots, slots[1:])]
    assert min(apart) >= 0.004  # neighbours: the held block passes with the planner's side margin
    assert all(in_place(board, i, "rainbow_lines") for i in range(len(board)))
    result = score("event3", board, blocks)
    assert result.success, [e for e in result.breakdown if e.points < e.max_points]


def test_a_block_of_a_packed_line_off_towards_its_neighbour_s_slot_is_misplaced():
    colours = ["red", "orange", "orange", "yellow", "green", "blue", "violet"]
    blocks = [blk(c, "large", -0.25 + 0.07 * k, 0.25, id=f"L{k}") for k, c in enumerate(colours)]
    board = [dict(b, position=list(b["position"])) for b in blocks]
    place_all(board, "rainbow_lines")
    yellow, green = (next(d for d in board if d["colour"] == c) for c in ("yellow", "green"))
    towards = np.subtract(green["position"][:2], yellow["position"][:2])
    yellow["position"][:2] = np.add(yellow["position"][:2], 0.006 * towards / np.linalg.norm(towards)).tolist()
    # 6 mm towards green: within 20 mm of its own slot, but green's slot is no longer free
    assert [b.colour for b in filter_blocks(board, {"misplaced": "rainbow_lines"})] == ["yellow"]
    green = next(b for b in filter_blocks(board, {}, "rainbow") if b.colour == "green")
    with pytest.raises(NoSlot, match="taken by a large yellow"):
        plan_slot(green, "rainbow_lines", board, model=M)


def _twin_off_its_place():
    """Seven large blocks, the line packed: every colour but green at its place, one green still at the fourth
    50 mm place (off the packed ones), the other green not yet in the line."""
    colours = ["red", "orange", "yellow", "green", "green", "blue", "violet"]
    board = [blk(c, "large", -0.25 + 0.07 * k, 0.25, id=f"L{k}") for k, c in enumerate(colours)]
    packed = {b.id: plan_slot(b, "rainbow_lines", board, model=M).position
              for b in filter_blocks(board, {}, "rainbow") if b.colour != "green"}
    for d in board:
        if d["id"] in packed:
            d["position"] = list(packed[d["id"]])
    board[3]["position"] = [0.24, -0.105, E["large"]]
    board[4]["position"] = [0.18, 0.107, E["large"]]
    return board


def _block(board, id):
    return next(b for b in filter_blocks(board, {}, "rainbow") if b.id == id)


def test_a_colour_s_twin_off_its_packed_place_takes_the_slot_beside_it_until_it_has_moved():
    """A seventh large block packs the line; the green placed at its old 50 mm place now stands 6.5 mm from the
    second green's packed slot, faces side by side: placed there, the camera sees the two greens as one region
    (a distractor) and neither block. The new green waits; the green in the way moves first."""
    board = _twin_off_its_place()
    with pytest.raises(NoSlot, match="taken by a large green"):
        plan_slot(_block(board, "L4"), "rainbow_lines", board, model=M)
    first = plan_slot(_block(board, "L3"), "rainbow_lines", board, model=M)
    assert first.position[:2] == pytest.approx((0.2195, -0.149), abs=5e-4)
    board[3]["position"] = list(first.position)
    second = plan_slot(_block(board, "L4"), "rainbow_lines", board, model=M)
    assert second.position[:2] == pytest.approx((0.2627, -0.105), abs=5e-4)


def test_select_block_with_slot_in_chooses_the_twin_in_the_way_not_the_one_that_waits_for_it():
    from armbt.bt.skill import RunContext
    from armbt.skills.logic import SelectBlock

    board = _twin_off_its_place()
    chosen = []
    for slot_in in (None, {"rainbow_lines": {}}):
        context = RunContext()
        select = SelectBlock("select_block", {"from": board, "where": {"misplaced": {"rainbow_lines": {}}},
                                              "order_by": "distance", "pickable": False, "slot_in": slot_in,
                                              "strategy": "adaptive", "distractors": [], "into": "target"}, context)
        assert select.update() == Status.SUCCESS
        chosen.append(context.blackboard["target"]["id"])
    assert chosen == ["L4", "L3"]  # the nearest misplaced block waits for its twin; slot_in picks the twin
