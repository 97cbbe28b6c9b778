"""Events as units: every event module is found with its data, the competition's facts (docs/domain.md) come out
of the data files unchanged, and a layout's rule is the one the filters, goal_met and the scorer use."""

import pytest

from armbt import events
from armbt.errors import ArmbtError
from armbt.trials.run import _default_scene, time_cap
from armbt.trials.scoring import score, score_goal


def test_the_competition_events_in_order_with_their_time_limits():
    assert events.names()[:5] == ("event1", "event2", "event3", "event4", "bonus")
    limits = {name: events.get(name).time_limit for name in events.names()[:5]}
    assert limits == {"event1": 180.0, "event2": 120.0, "event3": 600.0, "event4": 600.0, "bonus": None}
    assert time_cap("event2") == 240.0


@pytest.mark.parametrize("alias, name", [("1", "event1"), ("pick_n_sort", "event1"), ("Pick 'n Stack", "event2"),
                                         ("line-em-up", "event3"), ("stack_em_high", "event4"),
                                         ("to_the_sky", "bonus"), ("event3_l2", "event3")])
def test_aliases_name_their_event(alias, name):
    assert events.get(alias).name == name


def test_an_unknown_event_lists_the_known_ones():
    with pytest.raises(ArmbtError, match=r"unknown event 'event9' \(known: event1, event2"):
        events.get("event9")


def test_levels_belong_to_their_event_and_the_first_is_the_default_scene():
    assert events.level("event3-l2").name == "event3" and events.level("nope") is None
    assert _default_scene("event2") == "event2-l1" and _default_scene("bonus") == "bonus"
    assert {"free", "stack", "by_size", "stack_on_tags", "rainbow_lines", "rainbow_stacks"} <= set(events.LAYOUTS)


def test_misplaced_goal_met_and_the_goal_score_ask_the_same_layout():
    # a red block knocked 30 mm off its line slot: misplaced for the filter, not in place for the goal
    slot = events.plan_slot({"colour": "red", "size": "large", "position": [0.2, 0.2, 0.038]}, "rainbow_lines", [])
    on = {"colour": "red", "size": "large", "position": list(slot.position)}
    off = {"colour": "red", "size": "large", "position": [slot.position[0] + 0.03, slot.position[1], 0.038]}
    for block, placed in ((on, True), (off, False)):
        assert events.in_place([block], 0, "rainbow_lines") is placed
        assert (events.filter_blocks([block], {"misplaced": "rainbow_lines"}) == []) is placed
        assert score_goal({"layout": "rainbow_lines"}, [block], [block]).met is placed


def test_event1s_score_and_its_layout_agree_on_the_sides():
    board = [{"colour": "red", "size": "small", "position": [-0.2, -0.1, 0.025]},
             {"colour": "red", "size": "large", "position": [-0.2, -0.1, 0.038]},
             {"colour": "red", "size": "large", "position": [0.2, 0.1, 0.038]}]
    result = score("event1", board)
    assert [e.points for e in result.breakdown] == [30, 0, 0]
    assert [events.in_place(board, i, "by_size") for i in range(3)] == [True, False, False]


@pytest.mark.parametrize("name", events.names())
def test_each_events_tree_seeks_the_goal_layout_its_data_names(name):
    # the tree in trees/ is an achieve loop over the event's goal: looks, then goal_met on the tree's goal (the
    # layout the event's data file calls its goal), then a second look and the same check before it may succeed
    from armbt.bt import load_tree

    spec = load_tree(f"trees/{name}.yaml")
    assert spec.goal == {"event": name}
    loops = [n for n in spec.root.walk() if n.kind == "achieve"]
    assert len(loops) == 1
    look, check, confirm, _fix, set_down = loops[0].children
    assert check.label == "goal_met" and "detect" in {n.label for n in confirm.walk()} and look.label == "detect"
    assert set_down.label == "set_down"  # a failed fix never leaves a block in the fingers
    assert check.args["goal"] is None and check.args["layout"] is None  # the tree's goal, from the run's context
    assert events.layout_of(events.get(name).goal_layout).goal
    assert loops[0].args["time_limit"] == events.get(name).time_limit


def test_a_layout_kind_is_defined_once():
    from armbt.events import LAYOUTS, Layout, layout

    stack = LAYOUTS["stack"]
    assert layout(stack) is stack  # registering the same class again is harmless

    class Other(Layout):
        kind = "stack"

    try:
        with pytest.raises(ArmbtError, match="layout 'stack' is defined twice"):
            layout(Other)
    finally:
        LAYOUTS["stack"] = stack
    assert LAYOUTS["stack"] is stack
