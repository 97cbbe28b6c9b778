"""Block selection and slot planning: filters, orders, every layout, determinism, reachability."""

import math

import pytest

from armbt.errors import ArmbtError
from armbt.events import filter_blocks, in_place, plan_slot, select_block, unstack_targets
from armbt.model import ArmModel
from armbt.planning.layout import (
    COLOURS,
    TAG_SIZE,
    NoSlot,
    _clear_of_tags,
    as_block,
    column_height,
    column_root,
    find_free_spot,
    footprint_distance,
    is_top,
    stack_parents,
    vertical_place_ok,
)
from armbt.planning.recipes import plan_place
from armbt.trials.scoring import score
from armbt.world import BOARD_TAGS

M = ArmModel.rx200()
E = {"large": 0.038, "small": 0.025}


def blk(colour, size, x, y, level=0, yaw=0.0, below=0.0, id=None):
    return {"colour": colour, "size": size, "position": [x, y, below + E[size]], "yaw": yaw, "level": level,
            "id": id}


SCENE = [blk("red", "large", 0.10, 0.25), blk("blue", "small", -0.05, 0.15), blk("green", "large", 0.0, 0.30),
         blk("orange", "small", 0.0, 0.30, level=1, below=0.038), blk("violet", "large", 0.2, -0.12)]


def test_select_filters_and_orders():
    b = select_block(SCENE, {"region": "positive_half"}, "distance")
    assert b.colour == "blue"
    assert select_block(SCENE, {"half_plane": "negative"}).colour == "violet"
    assert select_block(SCENE, {"size": "large", "region": "positive_half"}).colour == "red"
    assert select_block(SCENE, {"colour": ["green", "orange"]}).colour == "orange"  # green is covered
    assert select_block(SCENE, {"colour": "green", "top": False}).colour == "green"
    assert select_block(SCENE, {"level": 1}).colour == "orange"
    assert select_block(SCENE, {"colour": "pink"}) is None
    assert [b.colour for b in filter_blocks(SCENE, {"top": False}, "rainbow")] == [
        "red", "orange", "green", "blue", "violet"]
    assert [b.size for b in filter_blocks(SCENE, {}, "size")][:2] == ["large", "large"]
    assert select_block(SCENE, {"region": {"x": [0.05, 0.5], "y": [0, 1]}}).colour == "red"


def test_stack_geometry():
    parents = stack_parents(SCENE)
    assert parents[3] == 2 and parents[2] is None
    assert not is_top(SCENE, 2) and is_top(SCENE, 3)
    assert [b.colour for b in unstack_targets(SCENE)] == ["orange"]


def test_footprint_distance():
    assert footprint_distance((0, 0), 0.038, 0, (0.05, 0), 0.038, 0) == pytest.approx(0.012)
    assert footprint_distance((0, 0), 0.038, 0, (0.03, 0), 0.038, 0) == 0.0
    # a 45-degree square reaches further along x
    assert footprint_distance((0, 0), 0.038, math.pi / 4, (0.05, 0), 0.038, 0) == pytest.approx(
        0.05 - 0.019 - 0.019 * math.sqrt(2))


def _sort_all(blocks):
    """Sort every positive-half block by size with plan_slot, as event 1 would."""
    board = [dict(b) for b in blocks]
    slots = []
    for _ in range(len(board)):
        b = select_block(board, {"region": "positive_half"}, "distance")
        if b is None:
            break
        slot = plan_slot(b, {"by_size": {}}, board, model=M)
        slots.append(slot)
        for d in board:
            if d["id"] == b.id:
                d["position"] = list(slot.position)
    return board, slots


def test_by_size_slots_are_free_reachable_and_score_full():
    blocks = [blk(c, s, x, y, id=i) for i, (c, s, x, y) in enumerate([
        ("red", "large", 0.1, 0.2), ("green", "small", -0.1, 0.2), ("blue", "large", 0.0, 0.3),
        ("yellow", "small", 0.2, 0.25), ("orange", "large", -0.2, 0.25), ("violet", "small", 0.05, 0.35),
        ("red", "small", -0.25, 0.1), ("blue", "large", 0.25, 0.1), ("green", "large", -0.3, 0.3)])]
    final, slots = _sort_all(blocks)
    for i, a in enumerate(final):
        bb = as_block(a)
        assert bb.position[1] + bb.edge / 2 < 0
        assert (bb.position[0] < 0) == (bb.size == "small")
        for _j, o in enumerate(final[:i]):
            oo = as_block(o)
            assert footprint_distance(bb.xy, bb.edge, 0, oo.xy, oo.edge, 0) >= 0.02 - 1e-9
        for t in BOARD_TAGS.values():
            assert footprint_distance(bb.xy, bb.edge, 0, t, 0.025, 0) > 0
        assert vertical_place_ok(M, bb.xy, 0.0, bb.edge)
    result = score("event1", final, blocks)
    assert result.success and result.score == 9 * 30
    # determinism: same inputs, same slots
    _, again = _sort_all(blocks)
    assert again == slots


def test_stack_on_tags_builds_three_high_and_scores_full():
    blocks = [blk(c, s, x, y, id=i) for i, (c, s, x, y) in enumerate([
        ("red", "large", 0.0, 0.1), ("green", "large", 0.1, 0.15), ("blue", "large", -0.1, 0.2),
        ("red", "small", 0.05, 0.25), ("green", "small", -0.15, 0.1), ("blue", "small", 0.15, 0.2)])]
    board = [dict(b) for b in blocks]
    for b in filter_blocks(board, {}, "size"):  # large first: never large on small
        slot = plan_slot(b, {"stack_on_tags": {"height": 3}}, board, model=M)
        # a real place plan exists there
        plan_place(M, slot, held=b.size, obstacles=board, strategy="adaptive")
        for d in board:
            if d["id"] == b.id:
                d["position"] = list(slot.position)
    result = score("event2", board, blocks)
    assert result.success and result.score == 180, result.breakdown
    tags_used = {min(BOARD_TAGS, key=lambda t: math.dist(BOARD_TAGS[t], d["position"][:2])) for d in board}
    assert tags_used == {1, 2}  # the two nearest tags


@pytest.mark.parametrize("layout, event", [("rainbow_lines", "event3"), ("rainbow_stacks", "event4")])
def test_rainbow_layouts_score_full(layout, event):
    blocks = []
    for k, c in enumerate(COLOURS):
        blocks.append(blk(c, "large", -0.25 + 0.09 * k, 0.22, id=f"L{c}"))
        blocks.append(blk(c, "small", -0.25 + 0.09 * k, 0.33, id=f"S{c}"))
    board = [dict(b) for b in blocks]
    for b in filter_blocks(board, {}, "rainbow"):
        slot = plan_slot(b, layout, board, model=M)
        plan_place(M, slot, held=b.size, obstacles=[d for d in board if d["id"] != b.id], strategy="adaptive")
        for d in board:
            if d["id"] == b.id:
                d["position"] = list(slot.position)
    result = score(event, board, blocks)
    assert result.success, [e for e in result.breakdown if e.points < e.max_points]


def test_rainbow_stack_refuses_out_of_order():
    board = [blk("green", "large", 0.14, -0.11)]
    with pytest.raises(NoSlot, match="rainbow stack"):
        plan_slot(blk("red", "large", 0.1, 0.3), "rainbow_stacks", board, model=M)
    slot = plan_slot(blk("blue", "large", 0.1, 0.3), "rainbow_stacks", board, model=M)
    assert slot.support_height == pytest.approx(0.038) and slot.level == 1


def test_free_spot_is_near_and_clear():
    stack = [blk("red", "large", 0.1, 0.25, id=0), blk("blue", "large", 0.1, 0.25, level=1, below=0.038, id=1)]
    spot = find_free_spot(stack[1], stack, model=M)
    assert spot.support_height == 0.0
    assert footprint_distance(spot.xy, 0.038, 0, (0.1, 0.25), 0.038, 0) >= 0.02
    assert math.dist(spot.xy, (0.1, 0.25)) <= 0.038 + 0.02 + 0.025 + 1e-9  # next grid step out
    assert find_free_spot(stack[1], stack, model=M) == spot


def test_no_slot_reasons():
    with pytest.raises(NoSlot, match="out of reach"):
        plan_slot(blk("red", "large", 0, 0.3), {"rainbow_lines": {"large": {"origin": [0.45, -0.1]}}}, [], model=M)
    with pytest.raises(NoSlot, match="taken"):
        plan_slot(blk("red", "large", 0, 0.3), "rainbow_lines", [blk("blue", "small", 0.09, -0.105)], model=M)


def test_misplaced_selects_the_blocks_a_layout_has_not_put_in_place_yet():
    # event 4: red and orange stacked on the small spot, a yellow knocked off it, green still an input
    stack = [blk("red", "small", -0.14, -0.11), blk("orange", "small", -0.141, -0.109, level=1, below=0.025),
             blk("yellow", "small", -0.10, -0.12), blk("green", "small", 0.2, 0.2),
             blk("blue", "large", -0.14, -0.11, level=2, below=0.05)]  # a large block on the small stack
    left = filter_blocks(stack, {"misplaced": {"rainbow_stacks": {}}}, "rainbow")
    # the blocks on a stack's site (the knocked-off yellow, the wrong-size blue) come before the rest, each
    # group in rainbow order: the stack cannot grow while they stand where it grows
    assert [b.colour for b in left] == ["yellow", "blue", "green"]
    # event 1: right side, wrong side, on the line, still an input, stacked
    sort = [blk("red", "large", 0.2, -0.1), blk("blue", "small", 0.2, -0.1 + 0.1, level=0),
            blk("green", "small", 0.15, -0.12), blk("yellow", "small", -0.2, -0.12),
            blk("violet", "large", 0.05, 0.004), blk("orange", "small", 0.1, 0.3, level=1, below=0.038)]
    assert {b.colour for b in filter_blocks(sort, {"misplaced": {"by_size": {}}})} == {"blue", "green", "violet",
                                                                                   "orange"}
    # event 3: a line slot is within 20 mm of where plan_slot puts it
    slot = plan_slot(blk("yellow", "large", 0.3, 0.2), {"rainbow_lines": {}}, [], model=M)
    near = blk("yellow", "large", slot.position[0] + 0.012, slot.position[1])
    far = blk("yellow", "large", slot.position[0] + 0.03, slot.position[1])
    assert filter_blocks([near], {"misplaced": {"rainbow_lines": {}}}) == []
    assert len(filter_blocks([far], {"misplaced": {"rainbow_lines": {}}})) == 1
    with pytest.raises(Exception, match="does not say where"):
        filter_blocks(stack, {"misplaced": {"free": {}}})


def test_an_unknown_filter_key_is_an_error_not_ignored():
    with pytest.raises(Exception, match="unknown filter key 'colur'"):
        filter_blocks(SCENE, {"colur": "red"})


# --- rules pinned one by one ----------------------------------------------------------------------------------
def _gap_to_base(xy, edge):
    """Clearance between an axis-aligned square footprint and the base box (docs/domain.md: 249 x 103 mm)."""
    gx = max(abs(xy[0]) - 0.1245 - edge / 2, 0.0)
    gy = max(abs(xy[1]) - 0.0515 - edge / 2, 0.0)
    return math.hypot(gx, gy)


def test_stack_layout_fills_its_spots_in_order_up_to_the_height():
    at = [[0.14, -0.11], [-0.14, -0.11]]
    new = blk("red", "large", 0.1, 0.3)
    first = plan_slot(new, {"stack": {"at": at, "height": 2}}, [], model=M)
    assert first.position == pytest.approx((0.14, -0.11, 0.038)) and first.support_height == 0.0 and first.level == 0
    one = [blk("blue", "large", 0.14, -0.11)]
    second = plan_slot(new, {"stack": {"at": at, "height": 2}}, one, model=M)
    assert second.position == pytest.approx((0.14, -0.11, 0.076)) and second.level == 1
    full = one + [blk("green", "large", 0.14, -0.11, level=1, below=0.038)]
    third = plan_slot(new, {"stack": {"at": at, "height": 2}}, full, model=M)
    assert third.position == pytest.approx((-0.14, -0.11, 0.038))  # the first spot is full: the next one
    # no height given: one stack as high as it goes (bonus.yaml)
    assert plan_slot(new, {"stack": {"at": at[:1]}}, full, model=M).level == 2
    with pytest.raises(NoSlot, match="no stack"):
        plan_slot(new, {"stack": {"at": at[:1], "height": 2}}, full, model=M)


def test_stack_layout_never_puts_a_large_block_on_a_small_one():
    small = [blk("blue", "small", 0.14, -0.11)]
    with pytest.raises(NoSlot, match="a small block tops every stack"):
        plan_slot(blk("red", "large", 0.1, 0.3), {"stack": {"at": [[0.14, -0.11]]}}, small, model=M)
    assert plan_slot(blk("red", "small", 0.1, 0.3), {"stack": {"at": [[0.14, -0.11]]}}, small, model=M).level == 1


def test_a_stack_too_tall_to_top_says_so():
    # six large blocks (top 228 mm): no vertical place reaches above them, however high the layout allows
    tower = [blk(c, "large", 0.14, -0.11, level=k, below=0.038 * k) for k, c in enumerate(COLOURS)]
    with pytest.raises(NoSlot, match="out of the arm's reach"):
        plan_slot(blk("red", "large", 0.1, 0.3), {"stack": {"at": [[0.14, -0.11]]}}, tower, model=M)
    with pytest.raises(NoSlot, match="every stack is 6 high"):
        plan_slot(blk("red", "large", 0.1, 0.3), {"stack": {"at": [[0.14, -0.11]], "height": 6}}, tower, model=M)


def test_a_free_spot_near_the_base_keeps_its_clearance():
    b = blk("red", "large", 0.14, -0.06)  # the arm reaches here, but the footprint overlaps the base margin
    spot = find_free_spot(b, [b], model=M)
    assert _gap_to_base(spot.xy, 0.038) >= 0.02 - 1e-9
    assert math.dist(spot.xy, (0.14, -0.06)) < 0.06  # still the nearby spot, not a far one


def test_a_free_spot_keeps_clear_of_a_reserved_footprint():
    b = blk("red", "large", 0.2, 0.2)
    assert find_free_spot(b, [b], model=M).xy == pytest.approx((0.2, 0.2))  # its own spot is free
    spot = find_free_spot(b, [b], model=M, reserved=[((0.2, 0.2), 0.038)])
    assert footprint_distance(spot.xy, 0.038, 0, (0.2, 0.2), 0.038, 0) >= 0.02 - 1e-9


def test_a_block_is_recognised_by_its_position_when_it_has_no_id():
    # no id: the block at its own position is the block itself, so its footprint is not in its way
    b = blk("red", "large", 0.2, 0.2)
    other = blk("blue", "large", 0.3, 0.3, id=7)
    assert find_free_spot(b, [other, b], model=M).xy == pytest.approx((0.2, 0.2))
    # 5 mm away is another block: the spot is taken
    assert find_free_spot(b, [other, blk("green", "large", 0.205, 0.2)], model=M).xy != pytest.approx((0.2, 0.2))


def test_no_free_spot_raises_rather_than_returning_nothing():
    b = blk("red", "large", 0.0, 0.0)
    with pytest.raises(NoSlot, match="no free reachable spot"):
        find_free_spot(b, [], model=M, region=(-0.05, 0.05, -0.03, 0.03))  # all on the base
    with pytest.raises(NoSlot):
        plan_slot(b, {"free": {"region": [-0.05, 0.05, -0.03, 0.03]}}, [], model=M)


def test_free_spots_stay_inside_the_board_edges():
    for near, axis, limit in [((0.2, -0.25), 1, -0.175), ((-0.6, 0.1), 0, -0.5), ((0.6, 0.1), 0, 0.5)]:
        b = blk("red", "large", *near)
        try:
            spot = find_free_spot(b, [], model=M, near=near)
        except NoSlot:
            continue  # the edge is out of the arm's reach there: nothing to place, nothing off the board
        assert abs(spot.xy[axis] - limit) >= 0.019 + 0.005 - 1e-9


def test_the_board_edge_that_matters_is_in_reach():
    # the near edge (y = -175 mm) is in reach: an unturned block's half edge (19 mm) + 5 mm stays on the
    # board, so the nearest grid spot is y = -150 mm (footprint edge at -169 mm)
    spot = find_free_spot(blk("red", "large", 0.2, -0.25), [], model=M, near=(0.2, -0.25))
    assert spot.xy == pytest.approx((0.2, -0.15))


def test_free_spot_candidates_include_the_region_edges():
    b = blk("red", "large", 0.0, 0.4)
    spot = find_free_spot(b, [], model=M, near=(0.3, 0.3), region=(0.1, 0.2, 0.1, 0.2))
    assert spot.xy == pytest.approx((0.2, 0.2))  # the region's far corner is a candidate


def test_a_vertical_place_reaches_as_far_as_the_arm_geometry_allows():
    # docs/domain.md: shoulder 104.57 mm up, shoulder->wrist links 205.73 + 200 mm, wrist->gripper point 158.575 mm.
    # A 38 mm block released 4 mm above the board is held at its mid height (23 mm); the approach is 30 mm
    # higher, so the wrist must reach (r, 23 + 30 + 158.575 mm) from the shoulder.
    reach = 0.20573 + 0.200
    dz = 0.023 + 0.03 + 0.158575 - 0.10457
    r_max = math.sqrt(reach ** 2 - dz ** 2)
    assert vertical_place_ok(M, (0.0, r_max - 0.003), 0.0, 0.038)
    assert not vertical_place_ok(M, (0.0, r_max + 0.003), 0.0, 0.038)
    # on a 2-block stack the wrist is 76 mm higher still, further from the shoulder: out of reach there
    assert not vertical_place_ok(M, (0.0, r_max - 0.003), 0.076, 0.038)


@pytest.mark.parametrize("order_by, first", [("distance", "blue"), ("-distance", "green"), ("rainbow", "red"),
                                             ("-rainbow", "violet"), ("size", "violet"), ("-size", "blue"),
                                             ("height", "orange"), ("-height", "blue")])
def test_orders_and_their_reverses(order_by, first):
    blocks = [blk("red", "large", 0.10, 0.25), blk("blue", "small", -0.05, 0.15), blk("green", "large", 0.0, 0.40),
              blk("orange", "small", 0.25, 0.25, below=0.038), blk("violet", "large", 0.2, -0.12)]
    # distances: blue 158, violet 233, red 269, orange 354, green 400 mm; tops: orange 63 (held up), blue 25 mm
    assert select_block(blocks, {"top": False}, order_by).colour == first


def test_named_regions():
    blocks = [blk("red", "large", -0.52, 0.1), blk("blue", "large", -0.26, 0.1), blk("green", "large", -0.24, 0.1),
              blk("yellow", "large", 0.0, 0.28), blk("orange", "large", 0.0, -0.02)]
    assert {b.colour for b in filter_blocks(blocks, {"region": "board"})} == {"orange", "yellow", "green", "blue"}
    assert {b.colour for b in filter_blocks(blocks, {"region": "tag_box"})} == {"green", "orange"}
    assert {b.colour for b in filter_blocks(blocks, {"region": "left"})} == {"red", "blue", "green"}
    assert {b.colour for b in filter_blocks(blocks, {"half_plane": "y<0"})} == {"orange"}
    assert {b.colour for b in filter_blocks(blocks, {"region": [-0.3, 0.0, 0.0, 0.2]})} == {"blue", "green"}


@pytest.mark.parametrize("region", [[0, 1, 2], "nowhere", 3.5])
def test_a_malformed_region_is_an_error(region):
    from armbt.errors import ArmbtError

    with pytest.raises(ArmbtError, match="region"):
        select_block(SCENE, {"region": region})


def test_the_kind_form_of_a_layout_is_the_same_layout():
    b = blk("yellow", "large", 0.3, 0.2)
    board = [blk("red", "large", 0.25, 0.25), blk("orange", "large", 0.2, 0.3), b]
    opts = {"large": {"origin": [0.05, -0.11], "direction": [1, 0], "pitch": 0.045}}
    a = plan_slot(b, {"kind": "rainbow_lines", **opts}, board, model=M)
    # a red and an orange large block on the board go before yellow: two pitches along the line from its origin
    assert a.position[:2] == pytest.approx((0.05 + 2 * 0.045, -0.11))
    assert plan_slot(b, {"rainbow_lines": opts}, board, model=M) == a
    # with no red or orange on the board the line has no gap: yellow takes the origin
    assert plan_slot(b, {"rainbow_lines": opts}, [b], model=M).position[:2] == pytest.approx((0.05, -0.11))
    with pytest.raises(Exception, match="one key naming the layout"):
        plan_slot(b, {"rainbow_lines": {}, "free": {}}, [], model=M)


def test_block_dicts_may_give_an_edge_in_metres_and_a_2d_position():
    b = as_block({"colour": "red", "size": 0.03, "position": [0.1, 0.2, 0.03]})
    assert b.size == "small" and b.edge == pytest.approx(0.03)  # 30 mm: nearer the small cube's 25 mm
    assert as_block({"colour": "red", "size": 0.036, "position": [0.1, 0.2, 0.036]}).size == "large"
    flat = as_block({"colour": "red", "size": "large", "position": [0.1, 0.2]})
    assert flat.top == pytest.approx(0.038) and flat.bottom == pytest.approx(0.0)  # resting on the board


def test_ties_in_the_order_do_not_depend_on_the_input_order():
    a, b = blk("red", "large", 0.1, 0.2), blk("blue", "large", 0.1, -0.2)  # same distance, same x
    assert select_block([a, b]).colour == select_block([b, a]).colour == "blue"  # then y: -0.2 first
    c, d = blk("red", "large", -0.1, 0.2), blk("blue", "large", 0.1, 0.2)
    assert select_block([d, c]).colour == select_block([c, d]).colour == "red"  # then x: -0.1 first


def test_by_size_keeps_the_whole_footprint_behind_the_base_line():
    # origin just behind y = 0: the nearest grid spot (25 mm) with the footprint 10 mm clear of y = 0
    slot = plan_slot(blk("red", "large", 0.1, 0.3), {"by_size": {"large": [0.2, -0.03]}}, [], model=M)
    assert slot.position[:2] == pytest.approx((0.2, -0.05))
    assert slot.position[1] + 0.019 < 0


def test_a_top_face_seen_at_level_one_is_an_unstack_target():
    # the camera sees only the top face of a 2-stack: level 1, no detected block under it
    top_only = [blk("red", "large", 0.1, 0.25, level=1, below=0.038), blk("blue", "large", -0.1, 0.25)]
    assert [b.colour for b in unstack_targets(top_only)] == ["red"]


def test_a_rainbow_stack_takes_no_second_block_of_the_same_colour():
    board = [blk("green", "large", 0.14, -0.11)]
    with pytest.raises(NoSlot, match="rainbow stack"):
        plan_slot(blk("green", "large", 0.1, 0.3), {"rainbow_stacks": {"large": [[0.14, -0.11]]}}, board, model=M)


def test_a_repeated_colour_starts_the_second_rainbow_stack_as_the_scorer_counts_it():
    # the scorer's best table: one stack of every colour, then a stack of the colours seen twice
    spots = {"large": [[0.14, -0.11], [0.20, -0.06]]}
    first = [blk("red", "large", 0.14, -0.11), blk("orange", "large", 0.14, -0.11, level=1, below=0.038),
             blk("yellow", "large", 0.14, -0.11, level=2, below=0.076)]
    second_orange = blk("orange", "large", 0.1, 0.3)
    slot = plan_slot(second_orange, {"rainbow_stacks": spots}, first + [second_orange], model=M)
    assert slot.position[:2] == pytest.approx((0.20, -0.06)) and slot.level == 0
    # a colour seen once never starts the second stack, even when the first cannot take it yet
    with pytest.raises(NoSlot):
        plan_slot(blk("violet", "large", 0.1, 0.3), {"rainbow_stacks": spots},
                  first[:1] + [blk("green", "large", 0.2, 0.2)], model=M)
    # on the second stack, the repeated colour is in place and the first stack's blocks stay in place
    done = first + [blk("orange", "large", 0.20, -0.06)]
    assert [in_place(done, i, {"rainbow_stacks": spots}) for i in range(4)] == [True, True, True, True]
    # the camera sees a stack's top only: a yellow at level 3 of a rainbow stack has the orange under it
    assert in_place([first[2], done[3]], 1, {"rainbow_stacks": spots})
    # ... counted from the top's height: a detector's level one too high under depth noise changes nothing
    misread = dict(first[2], level=3, position=[0.14, -0.11, 0.116])
    assert in_place([misread, done[3]], 1, {"rainbow_stacks": spots})
    # a lone block on the second stack whose colour is seen once is not: the first stack is where it goes
    alone = first + [blk("green", "large", 0.20, -0.06)]
    assert not in_place(alone, 3, {"rainbow_stacks": spots})
    assert score("event4", done, done).success


@pytest.mark.parametrize("region", [{"x": [0.10, 0.30], "y": [-0.10, 0.20]}, [0.10, 0.30, -0.10, 0.20]])
def test_a_region_includes_its_edges(region):
    # docs/trees.md: a region's [lo, hi] ends are included -- a block centred on an edge is inside
    blocks = [blk("red", "large", 0.10, 0.0), blk("red", "large", 0.30, 0.20), blk("red", "large", 0.0999, 0.0),
              blk("red", "large", 0.20, 0.2001)]
    picked = filter_blocks(blocks, {"region": region})
    assert sorted(tuple(b.position[:2]) for b in picked) == [(0.10, 0.0), (0.30, 0.20)]


def test_the_board_region_includes_the_boards_edges():
    from armbt.world import BOARD_X, BOARD_Y

    blocks = [blk("red", "large", BOARD_X[0], 0.0), blk("red", "large", BOARD_X[1], BOARD_Y[1]),
              blk("red", "large", BOARD_X[1] + 0.001, 0.0)]
    assert sorted(tuple(b.position[:2]) for b in filter_blocks(blocks, {"region": "board"})) == \
        [(BOARD_X[0], 0.0), (BOARD_X[1], BOARD_Y[1])]


def test_a_next_layer_just_off_its_spot_goes_back_onto_the_spot():
    # the top block 3 mm off its tag: within the 4 mm the next layer may be pulled, so it goes on the tag
    x, y = 0.25, -0.025  # tag 2
    below = blk("green", "small", x + 0.003, y + 0.001)
    new = blk("blue", "small", 0.0, 0.25)
    slot = plan_slot(new, {"stack_on_tags": {"tags": [2]}}, [below, new])
    assert slot.position[:2] == pytest.approx((x, y), abs=1e-9)
    assert slot.support_height == pytest.approx(0.025)


def test_free_spots_lie_on_a_grid_through_the_arms_base():
    # the grid is anchored at the base (0, 0): with a 30 mm pitch every spot is a multiple of 30 mm
    b = blk("red", "large", 0.0, 0.30)
    for near in ([0.1, -0.1], [-0.2, 0.05], [0.31, 0.16]):
        spot = find_free_spot(b, [b], model=M, near=near, pitch=0.03)
        assert [round(c / 0.03, 6) % 1 for c in spot.position[:2]] == [0.0, 0.0], spot.position


def test_not_id_leaves_those_blocks_out_and_an_unknown_order_is_refused():
    blocks = [blk("red", "large", 0.1, 0.2, id=1), blk("red", "large", 0.2, 0.2, id=2)]
    assert [b.id for b in filter_blocks(blocks, {"not_id": [1]})] == [2]
    with pytest.raises(ArmbtError, match="unknown order_by 'nearest'"):
        filter_blocks(blocks, order_by="nearest")


def test_a_column_is_rooted_on_the_board_or_not_at_all():
    """column_root: a stack's blocks lead down to the one on the board; a block held in the air (nothing under
    it, its camera level above 0) belongs to no column, so no layout can count it as stacked."""
    on_board = blk("red", "large", 0.10, 0.25)
    second = blk("orange", "large", 0.10, 0.25, level=1, below=0.038)
    floating = blk("green", "large", -0.10, 0.25, level=2, below=0.076)
    blocks = [on_board, second, floating]
    assert column_root(blocks, 0) == 0
    assert column_root(blocks, 1) == 0
    assert column_root(blocks, 2) is None


def test_a_column_seen_from_above_counts_the_blocks_under_its_top():
    """A camera sees only a stack's top face: a top block at level 2 is a column of three."""
    top = as_block(blk("red", "large", 0.10, 0.25, level=2, below=0.076))
    assert column_height([top]) == 3
    assert column_height([]) == 0


def test_the_tag_gap_is_measured_on_the_squares_not_their_circles():
    """A slot 11 mm beside a tag's square (the margin is 10 mm) is clear; the same slot turned 45 degrees
    would reach into it, which is why both squares are taken axis-aligned, as they are placed."""
    tx, ty = next(iter(BOARD_TAGS.values()))
    edge = E["large"]
    gap = 0.011
    assert _clear_of_tags((tx + TAG_SIZE / 2 + edge / 2 + gap, ty), edge)
    assert not _clear_of_tags((tx + TAG_SIZE / 2 + edge / 2 + 0.009, ty), edge)
    assert not _clear_of_tags((tx, ty + TAG_SIZE / 2 + edge / 2 + 0.005), edge)


def test_a_free_spot_in_a_named_region_comes_from_the_whole_board_grid():
    """find_free_spot over a named half-plane searches the board's lattice, nearest the block first."""
    b = blk("red", "large", 0.12, 0.22)
    slot = find_free_spot(b, [b], model=M, region="positive_half")
    assert slot.xy[0] > 0 and slot.xy[1] > 0
    assert math.dist(slot.xy, (0.12, 0.22)) < 0.06


def test_the_reach_check_uses_the_arm_it_is_given():
    """vertical_place_ok plans with the model passed in: a point past the RX200's vertical reach is fine for
    the longer WidowX-250."""
    far = (0.0, 0.42)
    assert not vertical_place_ok(M, far, 0.0, E["large"])
    assert vertical_place_ok(ArmModel.named("wx250s"), far, 0.0, E["large"])


# --- rules the mutation benchmark found unpinned ----------------------------------------------------------
def test_the_tag_box_includes_the_tag_centres_edges():
    # docs/domain.md: tags 1-4 at x = +-250 mm, y = -25 / 275 mm bound the box; a block centred on an edge is inside
    inside = [(-0.25, 0.10), (0.25, 0.10), (0.0, -0.025), (0.0, 0.275)]
    outside = [(-0.2501, 0.10), (0.2501, 0.10), (0.0, -0.0251), (0.0, 0.2751)]
    blocks = [blk("red", "large", x, y) for x, y in inside + outside]
    assert sorted(tuple(b.position[:2]) for b in filter_blocks(blocks, {"region": "tag_box"})) == sorted(inside)


@pytest.mark.parametrize("order_by", ["distance", "rainbow", "size"])
def test_distances_equal_to_the_micrometre_are_a_tie(order_by):
    # 0.1 um further is no reason to go first: the distances tie (to 1 um), so x decides (-0.1 before 0.1)
    near = blk("red", "large", 0.1, 0.2)  # 223.6068 mm
    same = blk("red", "large", -0.1, 0.2000001)  # 223.6069 mm
    assert select_block([near, same], order_by=order_by) is not None
    assert select_block([near, same], order_by=order_by).position[0] == -0.1
    assert select_block([same, near], order_by=order_by).position[0] == -0.1


def test_an_x_equal_to_the_micrometre_is_a_tie():
    # same distance and x to 1 um: y decides (-0.2 before 0.2), not the 0.3 um of x
    a = blk("red", "large", 0.1, 0.2)
    b = blk("red", "large", 0.1000003, -0.2)
    assert select_block([a, b]).position[1] == -0.2
    assert select_block([b, a]).position[1] == -0.2


def test_heights_equal_to_the_micrometre_are_a_tie():
    # 'height' (unstacking): tops 0.3 um apart are equally high, then the distances tie, so x decides
    higher = blk("red", "large", 0.1, 0.2, below=0.0000003)
    lower = blk("red", "large", -0.1, 0.2000001)
    assert select_block([higher, lower], order_by="height").position[0] == -0.1
    assert select_block([lower, higher], order_by="height").position[0] == -0.1


def test_a_free_spot_keeps_5_mm_more_than_its_half_edge_from_the_board_edge():
    # on a 5 mm grid the first spot in from the near edge (y = -175 mm) with 19 + 5 mm to spare is y = -150 mm;
    # y = -155 mm (20 mm to spare) would let a place's release offset push the block over the edge
    spot = find_free_spot(blk("red", "large", 0.2, 0.2), [], model=M, near=(0.2, -0.25), pitch=0.005)
    assert spot.xy == pytest.approx((0.2, -0.15))


def test_a_free_spot_stays_inside_its_region_on_the_near_side():
    # the region's lower-left corner is the nearest candidate to a point below-left of it, not a grid
    # point one step outside
    b = blk("red", "large", 0.0, 0.4)
    assert find_free_spot(b, [], model=M, near=(0.0, 0.1), region=(0.1, 0.2, 0.15, 0.25)).xy == pytest.approx(
        (0.1, 0.15))
    # and on the far side: the upper-right corner, not a grid point beyond it
    assert find_free_spot(b, [], model=M, near=(0.3, 0.35), region=(0.1, 0.2, 0.15, 0.25)).xy == pytest.approx(
        (0.2, 0.25))


def test_slot_footprints_are_axis_aligned_when_checked_against_others():
    # pitch 5 mm: two unturned 38 mm squares 20 mm apart need 58 mm between centres along x or y, so the
    # nearest free spot beside a reserved footprint is 60 mm off (x first on a tie); a slot or reserved
    # square taken as turned would need more
    b = blk("red", "large", 0.2, 0.2)
    spot = find_free_spot(b, [b], model=M, reserved=[((0.2, 0.2), 0.038)], pitch=0.005)
    assert spot.xy == pytest.approx((0.14, 0.2))
    assert spot.yaw == 0.0 and spot.level == 0 and spot.support_height == 0.0
    # the same beside an unturned block standing there
    mover = blk("red", "large", 0.0, 0.3, id=0)
    spot = find_free_spot(mover, [mover, blk("blue", "large", 0.2, 0.2, id=1)], model=M, near=(0.2, 0.2), pitch=0.005)
    assert spot.xy == pytest.approx((0.14, 0.2))


def test_a_next_layer_far_off_its_spot_is_pulled_back_by_at_most_4_mm():
    # the top block 10 mm off the stack's spot (6 mm in x, 8 mm in y): the next layer sits on it, moved
    # 4 mm towards the spot (the RX200's recentre), i.e. 6 mm from the spot along the same line
    sx, sy = 0.14, -0.11
    below = blk("green", "large", sx + 0.006, sy + 0.008)
    slot = plan_slot(blk("blue", "large", 0.1, 0.3), {"stack": {"at": [[sx, sy]]}}, [below], model=M)
    assert slot.position[:2] == pytest.approx((sx + 0.006 * 0.6, sy + 0.008 * 0.6), abs=1e-9)
    assert slot.support_height == pytest.approx(0.038) and slot.level == 1 and slot.yaw == 0.0


def test_the_so101_draws_a_next_layer_back_by_up_to_its_own_recentre():
    # its tilted places at a far tag land several mm out: the arm file's recipe pulls a layer back up to 10 mm
    from armbt.model import ArmModel
    from armbt.world import use_board

    so = ArmModel.named("so101")
    use_board(so.board)
    try:
        sx, sy = so.board.tags[3]
        below = blk("green", "large", sx + 0.0072, sy + 0.0096)  # 12 mm off
        slot = plan_slot(blk("blue", "large", 0.1, 0.1), {"stack": {"at": [[sx, sy]]}}, [below], model=so)
        assert slot.position[:2] == pytest.approx((sx + 0.0072 / 6, sy + 0.0096 / 6), abs=1e-9)
        near = blk("green", "large", sx + 0.0048, sy + 0.0064)  # 8 mm off: onto the spot itself
        assert plan_slot(blk("blue", "large", 0.1, 0.1), {"stack": {"at": [[sx, sy]]}}, [near],
                         model=so).position[:2] == pytest.approx((sx, sy), abs=1e-9)
    finally:
        use_board(None)


def test_a_block_without_an_id_standing_in_its_own_column_is_lifted_off_it():
    # re-planning the top block of a stack (no id: matched by position): its slot is on the block under it,
    # level 1, not on top of itself
    spot = (0.14, -0.11)
    bottom = blk("blue", "large", *spot)
    top = blk("red", "large", *spot, level=1, below=0.038)
    slot = plan_slot(top, {"stack": {"at": [spot]}}, [bottom, top], model=M)
    assert slot.level == 1 and slot.support_height == pytest.approx(0.038)
    assert slot.position == pytest.approx((*spot, 0.076))


def test_a_layout_object_is_a_layout_spec_too():
    # the Python API may pass the Layout a spec names instead of the spec
    from armbt.events import layout_of

    b = blk("red", "large", 0.1, 0.3)
    lay = layout_of({"stack": {"at": [[-0.14, -0.11]]}})
    assert layout_of(lay) is lay
    assert plan_slot(b, lay, [], model=M).position == pytest.approx((-0.14, -0.11, 0.038))


def test_an_unknown_layout_is_named_in_a_clear_error():
    with pytest.raises(ArmbtError, match="unknown layout 'stacks'"):
        plan_slot(blk("red", "large", 0.1, 0.3), {"stacks": {}}, [], model=M)


def test_the_generic_stack_without_spots_goes_right_behind_the_base():
    # docs: without ``at`` the stack layout builds at (140, -110) mm, the band bonus.yaml stacks in
    slot = plan_slot(blk("red", "large", 0.1, 0.3), "stack", [], model=M)
    assert slot.position == pytest.approx((0.14, -0.11, 0.038))


def test_a_layout_plans_with_the_arm_it_is_given():
    # a stack at (0, 420) mm is past the RX200's vertical reach but within the longer WidowX-250's
    spec = {"stack": {"at": [[0.0, 0.42]]}}
    b = blk("red", "large", 0.1, 0.3)
    with pytest.raises(NoSlot):
        plan_slot(b, spec, [], model=M)
    assert plan_slot(b, spec, [], model=ArmModel.named("wx250s")).position == pytest.approx((0.0, 0.42, 0.038))


def test_a_free_layout_keeps_clear_of_its_reserved_footprints():
    # free: {reserved: [[[x, y], edge], ...]} as a tree writes it, on the layout's own 25 mm grid
    b = blk("red", "large", 0.2, 0.2)
    assert plan_slot(b, {"free": {}}, [b], model=M).position[:2] == pytest.approx((0.2, 0.2))
    slot = plan_slot(b, {"free": {"reserved": [[[0.2, 0.2], 0.038]]}}, [b], model=M)
    # two unturned 38 mm squares 20 mm apart: 58 mm between centres, the next grid step is 75 mm off
    assert slot.position[:2] == pytest.approx((0.125, 0.2))


def test_a_layout_that_is_no_goal_is_refused_as_misplaced_even_with_nothing_to_check():
    # the spec is wrong whatever the blocks: an empty board or a filter no block passes says so too
    with pytest.raises(ArmbtError, match="does not say where"):
        filter_blocks([], {"misplaced": {"free": {}}})
    with pytest.raises(ArmbtError, match="does not say where"):
        filter_blocks(SCENE, {"misplaced": "free", "colour": "pink"})


def test_by_size_holds_a_block_only_strictly_inside_its_quarter():
    # event 1: y < 0, small at x < 0, large at x > 0 -- a block centred on either axis is not in place
    blocks = [blk("red", "large", 0.2, 0.0), blk("red", "large", 0.0, -0.1), blk("red", "small", 0.0, -0.1),
              blk("red", "large", 0.2, -0.001), blk("red", "small", -0.001, -0.1)]
    left = filter_blocks(blocks, {"misplaced": {"by_size": {}}, "top": False})
    assert sorted((b.size, tuple(b.position[:2])) for b in left) == [
        ("large", (0.0, -0.1)), ("large", (0.2, 0.0)), ("small", (0.0, -0.1))]


def test_a_rainbow_stack_never_puts_a_small_block_on_a_large_one():
    # a large red block left on the small blocks' spot: no small block goes on it, and it is not in place
    board = [blk("red", "large", -0.14, -0.11)]
    with pytest.raises(NoSlot, match="rainbow stack"):
        plan_slot(blk("blue", "small", 0.1, 0.3), "rainbow_stacks", board, model=M)
    assert [b.colour for b in filter_blocks(board, {"misplaced": "rainbow_stacks"})] == ["red"]


def test_stack_on_tags_starts_on_the_nearest_tag_and_the_lower_number_of_a_pair():
    # tags 1 and 2 are equally near the base (251 mm), 3 and 4 further (372 mm): an empty board starts on
    # tag 1; given only 3 and 4, on tag 3
    b = blk("red", "large", 0.0, 0.15)
    assert plan_slot(b, "stack_on_tags", [], model=M).position[:2] == pytest.approx(BOARD_TAGS[1])
    assert plan_slot(b, {"stack_on_tags": {"tags": [4, 3]}}, [], model=M).position[:2] == pytest.approx(
        BOARD_TAGS[3])


@pytest.mark.parametrize("spec, xy", [({"by_size": {}}, (0.2, -0.1)), ({"rainbow_lines": {}}, (0.09, -0.105))])
def test_a_layout_holds_a_block_resting_within_8_mm_of_the_board(spec, xy):
    # world.BOARD_Z_TOL: a 38 mm cube's bottom 8 mm above (top 46 mm) or below (top 30 mm) the board still rests
    # on it; 8.1 mm does not (red: the first slot of the large rainbow line)
    def at_top(z):
        return {"colour": "red", "size": "large", "position": [*xy, z], "yaw": 0.0, "level": 0}

    for z, held in [(0.046, True), (0.030, True), (0.0461, False), (0.0299, False)]:
        assert (filter_blocks([at_top(z)], {"misplaced": spec}) == []) is held, z


def test_a_rainbow_line_holds_a_block_up_to_20_mm_from_its_slot():
    # PLACED_TOLERANCE: 20 mm from the slot is in place, 20.1 mm is not (red's slot is the line's origin)
    spec = {"rainbow_lines": {"large": {"origin": [0.25, 0.0], "direction": [1, 0]}}}
    assert filter_blocks([blk("red", "large", 0.25, 0.02)], {"misplaced": spec}) == []
    assert len(filter_blocks([blk("red", "large", 0.25, 0.0201)], {"misplaced": spec})) == 1


def test_a_free_spot_keeps_5_mm_more_than_its_half_edge_from_the_side_edges():
    # the board's side edges (x = -+500 mm) are out of the RX200's reach, within the WidowX-250's: on a 5 mm
    # grid the first spot in from x = -500 mm with 19 + 5 mm to spare is x = -475 mm (and -475 on the right)
    wx = ArmModel.named("wx250s")
    b = blk("red", "large", 0.0, 0.3)
    assert find_free_spot(b, [], model=wx, near=(-0.6, 0.1), pitch=0.005).xy == pytest.approx((-0.475, 0.1))
    assert find_free_spot(b, [], model=wx, near=(0.6, 0.1), pitch=0.005).xy == pytest.approx((0.475, 0.1))


def test_a_stack_spot_may_carry_a_height():
    # spots are [x, y]; a 3-vector such as a slot's position is read by its x and y
    b = blk("red", "large", 0.1, 0.3)
    below = [blk("blue", "large", 0.14, -0.11)]
    assert plan_slot(b, {"stack": {"at": [[0.14, -0.11, 0.038]]}}, below, model=M) == plan_slot(
        b, {"stack": {"at": [[0.14, -0.11]]}}, below, model=M)


def test_in_place_answers_a_bool():
    from armbt.events import in_place

    board = [blk("red", "large", 0.14, -0.11), blk("blue", "large", 0.3, 0.3)]
    assert in_place(board, 0, "stack") is True
    assert in_place(board, 1, "stack") is False


def test_by_size_defaults_start_200_mm_either_side_of_the_base_100_mm_behind_it():
    # an empty board: the large block goes to (200, -100) mm, the small one to (-200, -100) mm, as the
    # report's team placed them; an origin given as {origin: ...} is the same as the bare [x, y]
    assert plan_slot(blk("red", "large", 0.1, 0.3), "by_size", [], model=M).position[:2] == pytest.approx((0.2, -0.1))
    assert plan_slot(blk("red", "small", 0.1, 0.3), "by_size", [], model=M).position[:2] == pytest.approx(
        (-0.2, -0.1))
    given = plan_slot(blk("red", "large", 0.1, 0.3), {"by_size": {"large": {"origin": [0.25, -0.125]}}}, [], model=M)
    assert given.position[:2] == pytest.approx((0.25, -0.125))
    assert plan_slot(blk("red", "large", 0.1, 0.3), {"by_size": {"large": [0.25, -0.125]}}, [], model=M) == given


def test_by_size_says_which_side_has_no_room():
    # a region all out of reach (x < -460 mm)
    with pytest.raises(NoSlot, match=r"small red block on the left \(x < 0\) side of the negative half-plane"):
        plan_slot(blk("red", "small", 0.1, 0.3), {"by_size": {"small": {"region": [-0.48, -0.46, -0.175, 0.0]}}},
                  [], model=M)


def test_a_rainbow_lines_direction_need_not_be_a_unit_vector():
    # direction [0, -2] is "towards -y": with a red and an orange before it, yellow sits two pitches from the origin
    spec = {"rainbow_lines": {"large": {"origin": [0.2, -0.02], "direction": [0, -2], "pitch": 0.05}}}
    yellow = blk("yellow", "large", 0.1, 0.3)
    board = [blk("red", "large", -0.1, 0.3), blk("orange", "large", 0.0, 0.3), yellow]
    slot = plan_slot(yellow, spec, board, model=M)
    assert slot.position[:2] == pytest.approx((0.2, -0.12))
    assert slot.yaw == pytest.approx(-math.pi / 2)  # the fingers across the line


@pytest.mark.parametrize("where", [{"colour": "pink"}, {"region": "negative_half"}, {"half_plane": "left"},
                                   {"size": "small"}, {"level": 1}, {"not_id": [3]},
                                   {"misplaced": {"stack": {"at": [[0.1, 0.2]]}}}])
def test_each_filter_answers_a_bool(where):
    from armbt.events import matches

    blocks = [blk("red", "large", 0.1, 0.2, id=3), blk("blue", "large", 0.1, 0.2, level=1, below=0.038, id=4)]
    assert matches(blocks[:1], 0, where) is False
    assert matches(blocks[:1], 0, {}) is True
    assert matches(blocks, 0, {"colour": "red"}) is False  # covered: top by default
    assert matches([{"kind": "arch", "colour": "red", "size": "large", "position": [0.1, 0.2, 0.038]}], 0, {}) is False


def test_a_block_with_an_id_is_recognised_by_it_wherever_the_list_has_it():
    # the list holds block 5 at 5 mm from where the caller thinks it is (ids win over positions): its own
    # footprint is not in its way, so its spot is free
    b = blk("red", "large", 0.2, 0.2, id=5)
    assert find_free_spot(b, [blk("red", "large", 0.205, 0.2, id=5)], model=M).xy == pytest.approx((0.2, 0.2))
    assert find_free_spot(b, [blk("red", "large", 0.205, 0.2, id=6)], model=M).xy != pytest.approx((0.2, 0.2))


def test_a_block_on_a_column_that_does_not_reach_the_board_is_not_in_place():
    # the camera saw a top face at level 1 (38 mm up, nothing under it) and a block standing on that: the
    # column under the upper block is broken, so it is not stacked on the spot, whatever its position
    from armbt.events import in_place

    spot = (0.14, -0.11)
    raised = blk("blue", "large", *spot, level=1, below=0.038)
    upper = blk("red", "large", *spot, level=2, below=0.076)
    assert in_place([raised, upper], 1, {"stack": {"at": [spot]}}) is False


@pytest.mark.parametrize("spec, held_xy", [("stack", (0.14, -0.11)), ("stack_on_tags", (-0.25, -0.025)),
                                          ("rainbow_stacks", (0.14, -0.11)), ("by_size", (0.2, -0.1)),
                                          ("rainbow_lines", (0.09, -0.105))])
def test_every_goal_layout_answers_in_place_with_a_bool(spec, held_xy):
    from armbt.events import in_place

    board = [blk("red", "large", *held_xy), blk("red", "large", 0.3, 0.3)]
    assert in_place(board, 0, spec) is True
    assert in_place(board, 1, spec) is False


def test_stack_on_tags_says_when_every_tag_stack_is_full():
    full = [b for t in (1, 2) for b in [blk(c, "large", *BOARD_TAGS[t], below=0.038 * k)
                                       for k, c in enumerate(["red", "green", "blue"])]]
    with pytest.raises(NoSlot, match=r"no tag stack \(tags \[1, 2\], 3 high\)"):
        plan_slot(blk("violet", "large", 0.0, 0.3), {"stack_on_tags": {"tags": [1, 2]}}, full, model=M)


def test_a_column_takes_a_block_exactly_its_tolerance_off_and_not_beyond():
    """``column_at``'s 20 mm is inclusive: a layer placed 20 mm off (a 4 mm recentre on top of a 16 mm
    release slide) still stands in the column; 20.5 mm is another column."""
    from armbt.planning.layout import column_at

    base = {"colour": "red", "size": "large", "position": [0.0, 0.2, 0.038]}
    for dx, inside in ((0.02, True), (0.0205, False)):
        top = {"colour": "blue", "size": "large", "position": [dx, 0.2, 0.076], "level": 1}
        col = column_at([base, top], (0.0, 0.2))
        assert [b.colour for b in col] == (["red", "blue"] if inside else ["red"]), dx


def test_a_spot_is_free_answers_a_bool_for_a_reserved_footprint_too():
    """The same answer type whichever check says no: another block or a reserved footprint."""
    from armbt.planning.layout import spot_is_free

    other = {"colour": "red", "size": "large", "position": [0.2, -0.1, 0.038]}
    assert spot_is_free((0.2, -0.1), 0.038, [other]) is False
    assert spot_is_free((0.2, -0.1), 0.038, [], reserved=[((0.2, -0.1), 0.038)]) is False
    assert spot_is_free((0.2, -0.1), 0.038, [], reserved=[((0.3, -0.1), 0.038)]) is True


def test_footprints_certainly_apart_are_never_closer_than_the_gap():
    import numpy as np

    from armbt.planning.layout import _certainly_apart

    rng = np.random.default_rng(5)
    said_apart = 0
    for _ in range(20000):
        a, b = rng.uniform(-0.15, 0.15, 2), rng.uniform(-0.15, 0.15, 2)
        ea, eb, yaw, gap = rng.uniform(0.01, 0.05), rng.uniform(0.01, 0.05), rng.uniform(-math.pi, math.pi), \
            rng.uniform(0.0, 0.03)
        if _certainly_apart(a, ea, b, eb, gap):
            said_apart += 1
            assert footprint_distance(a, ea, 0.0, b, eb, yaw) >= gap
    assert said_apart > 5000  # it does skip most far pairs


def test_reach_checks_of_many_spots_at_once_answer_as_one_spot_at_a_time():
    from armbt.planning.layout import vertical_places_ok

    so101 = ArmModel.named("so101")
    spots = [(0.025 * i, 0.1 + 0.025 * j) for i in range(-14, 15, 2) for j in range(-6, 16, 2)]
    for model in (so101, M):
        together = vertical_places_ok(model, spots, 0.0, E["large"])
        assert together == [vertical_place_ok(model.replace(), s, 0.0, E["large"]) for s in spots]
        assert any(together) and not all(together)


def test_every_free_spot_offered_to_the_so101_can_be_placed_into():
    """The SO-101's one jaw holds a block's centre half an edge off its gripper point and its body is too wide
    for a level place on the board: behind the base line, where only a wedge of the pan's range reaches, the
    block's centre alone is reachable at spots no place reaches. Each spot the search offers (each set aside
    in turn, as a placeable plan_slot does with one it cannot plan) can be placed into."""
    so = ArmModel.named("so101")
    sorted_blue = blk("blue", "large", 0.116, -0.033)
    held = blk("blue", "large", 0.07, 0.17)
    reserved = []
    for _ in range(3):
        slot = find_free_spot(held, [sorted_blue, held], model=so, near=(0.12, -0.03),
                              region=(0.02, 0.28, -0.135, -0.029), gap=0.011, pitch=0.005, reserved=reserved,
                              avoid=[((0.116, -0.033), 0.06)])
        plan_place(so, slot, strategy="adaptive", held="large")  # raises if no place plan exists
        reserved.append((slot.xy, 0.001))


def test_a_spot_only_the_over_the_top_branch_reaches_is_not_offered_to_the_so101():
    """Behind the base line at the pan's wedge a place may reach a spot only over the top (the pan turned half a
    turn, the arm bent back over its base): the search leaves such a spot out."""
    from armbt.planning.layout import Slot, offset_place_ok

    so = ArmModel.named("so101")
    spot = (0.23, -0.10)
    plan = plan_place(so, Slot(position=(*spot, 0.038), support_height=0.0, level=0, layout="by_size"),
                      strategy="adaptive", held="large")
    release = next(s for s in plan.steps if s.name == "release")
    assert release.q[0] > 0.0  # facing the spot (x > 0) the pan turns negative: this is the other branch
    assert not offset_place_ok(so, spot, 0.0, 0.038)
    assert offset_place_ok(so, (0.24, -0.08), 0.0, 0.038)  # reached facing it


def test_one_jaw_place_checks_of_many_spots_at_once_answer_as_one_spot_at_a_time():
    """offset_places_ok solves every (spot, roll) pose of a psi in one IK batch: each spot's answer is the one
    the spot alone gets, on a model with nothing remembered."""
    from armbt.planning.layout import offset_place_ok, offset_places_ok

    so101 = ArmModel.named("so101")
    spots = [(0.03 * i, 0.03 * j) for i in range(-9, 10, 2) for j in range(-5, 13, 2)]
    for edge in (E["small"], E["large"]):
        together = offset_places_ok(so101.replace(), spots, 0.0, edge)
        assert together == [offset_place_ok(so101.replace(), s, 0.0, edge) for s in spots]
        assert any(together) and not all(together)
    assert offset_places_ok(M, spots[:3], 0.0, E["large"]) == [True] * 3  # two fingers hold the centre


def test_a_place_check_asked_again_is_answered_from_the_model_s_store_without_ik(monkeypatch):
    from armbt.kinematics import inverse
    from armbt.planning.layout import offset_places_ok, vertical_places_ok

    so101 = ArmModel.named("so101").replace()
    spots = [(0.15, 0.05), (0.3, 0.3), (-0.1, 0.2)]
    first = (vertical_places_ok(so101, spots, 0.0, E["large"]), offset_places_ok(so101, spots, 0.0, E["large"]))
    asked = []
    solve = inverse.ik_numeric
    monkeypatch.setattr(inverse, "ik_numeric", lambda *a, **k: asked.append(a) or solve(*a, **k))
    assert (vertical_places_ok(so101, spots[::-1], 0.0, E["large"])[::-1],
            offset_places_ok(so101, spots[::-1], 0.0, E["large"])[::-1]) == first
    assert not asked
    vertical_places_ok(so101, spots, 0.04, E["large"])  # another height is another question
    assert asked


def test_the_free_spot_search_in_growing_batches_finds_the_spot_one_at_a_time_does(monkeypatch):
    """Across a stretch the SO-101 cannot place into (behind its base line) the search asks ever larger batches;
    the spot it returns is the first in its order that passes, as with batches of one."""
    from armbt.planning import layout

    so = ArmModel.named("so101")
    held = blk("blue", "large", 0.07, 0.17)
    cases = [dict(near=(0.25, -0.13)), dict(near=(0.0, -0.16)), dict(near=(0.35, 0.35))]
    asked = []
    reach = layout.vertical_places_ok
    monkeypatch.setattr(layout, "vertical_places_ok", lambda m, xys, *a, **k: asked.append(len(xys)) or reach(m, xys,
                                                                                                             *a, **k))
    found = [tuple(find_free_spot(held, [held], model=so.replace(), **case).xy) for case in cases]
    assert layout.REACH_CHUNK_MAX in asked  # a search that crossed a long stretch out of reach, in grown batches
    monkeypatch.setattr(layout, "REACH_CHUNK", 1)
    monkeypatch.setattr(layout, "REACH_CHUNK_MAX", 1)
    assert [tuple(find_free_spot(held, [held], model=so.replace(), **case).xy) for case in cases] == found
