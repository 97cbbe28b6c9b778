"""The achieve loop with toy leaves: look, check, a second look before SUCCESS, a fix after every unmet check,
and the bounds (failed fixes of one block, fixes in a row, the time limit) that end a hopeless run naming why."""

import textwrap

import pytest
from toys import LOG, fake_backend

from armbt.bt import load_tree, run_tree
from armbt.bt.problems import TreeInvalid


def run(tmp_path, text, **kw):
    path = tmp_path / "t.yaml"
    path.write_text(textwrap.dedent(text))
    return run_tree(str(path), fake_backend(), handle_sigint=False, **kw)


def looks():
    return sum(1 for e in LOG if e[0] == "count" and e[1] == "look")


def test_the_goal_is_sought_until_it_holds_on_two_looks(tmp_path):
    # each fix brings the count one nearer; the check holds from n >= 3, and then needs a second look
    LOG.clear()
    s = run(tmp_path, """
        root:
          achieve:
            look: {toy_counter: {key: seen, limit: 100}, name: look}
            confirm: {toy_counter: {key: seen, limit: 100}, name: look}
            check: {check: {key: n, ">=": 3}}
            child: {toy_counter: {key: n, limit: 100}, name: fix}
        """)
    assert s["status"] == "SUCCESS", s
    fixes = [e for e in LOG if e[0] == "count" and e[1] == "fix"]
    assert len(fixes) == 3  # n = 1, 2, 3: no fix once the goal holds
    assert looks() == 4 + 1  # a look before every check, and the confirming second look
    assert not s["failures"]  # an unmet check is the loop's "go on", not a failure of the run


def test_a_goal_that_does_not_hold_on_the_second_look_is_fixed_again(tmp_path):
    # every look sees a new n (1, 2, ...): holds at 2 but not at 3 (the confirming look), so one more fix; then
    # n = 4 and n = 5 both hold: SUCCESS
    LOG.clear()
    s = run(tmp_path, """
        root:
          achieve:
            look: {toy_counter: {key: n, limit: 100}, name: look}
            confirm: {toy_counter: {key: n, limit: 100}, name: look}
            check: {check: {key: n, in: [2, 4, 5]}}
            child: {toy_counter: {key: f, limit: 100}, name: fix}
        """)
    assert s["status"] == "SUCCESS", s
    assert len([e for e in LOG if e[0] == "count" and e[1] == "fix"]) == 2  # after n = 1 and after n = 3
    assert looks() == 5


def test_failed_fixes_of_one_block_end_the_run_naming_it(tmp_path):
    s = run(tmp_path, """
        root:
          achieve:
            attempts: 2
            look: success
            check: failure
            child:
              sequence:
                - toy_emit: {into: target, value: {colour: red, size: large, position: [0.1, 0.2, 0.038]}}
                - toy_flaky: {failures: 99}
        """)
    assert s["status"] == "FAILURE"
    last = s["failures"][-1]
    assert last["node"] == "achieve" and "2 attempts at the red large block failed" in last["reason"]
    assert "attempt 2 missed" in last["reason"]
    assert len([f for f in s["failures"] if f["node"] == "toy_flaky"]) == 2


def test_the_time_limit_ends_an_unmet_goal(tmp_path):
    s = run(tmp_path, """
        root:
          achieve:
            time_limit: 3 s
            look: success
            check: failure
            child: {toy_move: {target: [0, 0, 0], duration: 1}}
        """)
    assert s["status"] == "FAILURE" and "time limit of 3 s" in s["reason"] + s["failures"][-1]["reason"]
    assert 3.0 <= s["robot_seconds"] < 4.5


def test_achieve_needs_a_goal_or_a_check(tmp_path):
    path = tmp_path / "t.yaml"
    path.write_text("root:\n  achieve: {child: success}\n")
    with pytest.raises(TreeInvalid, match="give the tree a goal"):
        load_tree(str(path))
    path.write_text("goal: {event: event1}\nroot:\n  achieve: {child: success, attemps: 2}\n")
    with pytest.raises(TreeInvalid, match="did you mean 'attempts'"):
        load_tree(str(path))


def test_a_goal_of_several_parts_is_the_default_check(tmp_path):
    path = tmp_path / "t.yaml"
    goal = ("{all: [{layout: by_size, where: {size: large}}, "
            "{layout: {stack: {at: [[0.1, -0.1]]}}, where: {size: small}}]}")
    path.write_text(f"goal: {goal}\nroot:\n  achieve: {{child: success}}\n")
    tree = load_tree(str(path))
    check = tree.root.children[1]
    assert check.skill.name == "goal_met" and check.args["goal"] is None and check.args["layout"] is None
    assert tree.goal["all"][1]["where"] == {"size": "small"}  # what goal_met checks: the run's context holds it


def test_the_look_after_a_failed_fix_sees_the_whole_board(tmp_path):
    # a failed fix may leave the arm anywhere over the board: the next look parks (full_view); a look after a
    # fix that succeeded, or the first, looks from where the arm is
    LOG.clear()
    s = run(tmp_path, """
        root:
          achieve:
            attempts: 5
            look: {toy_look: {}, name: look}
            check: {check: {key: f, ">=": 3}}
            confirm: success
            child:
              sequence:
                - toy_counter: {key: f, limit: 100}
                - toy_flaky: {failures: 1}
        """)
    assert s["status"] == "SUCCESS", s
    assert [e[2] for e in LOG if e[0] == "look"] == [False, True, False, False]
