"""What the command line says to a user who got something wrong: every problem of a tree once, where it is
written, without follow-on noise; units and hints; help texts a terminal shows as written."""

import argparse

import pytest

from armbt.bt import format_summary
from armbt.bt.skill import Param, ParamError
from armbt.cli import main
from armbt.commands.arm_calibrate_cmd import marker_height
from armbt.commands.run_cmd import breakdown_lines
from armbt.drivers.sim.scenes import get_scene
from armbt.errors import ArmbtError
from armbt.trials.evaluation import format_table

MISSPELT = """tree: misspelt
params:
  speed: 2.0
root:
  sequence:
    - detect: {}
    - selct_block: {where: {colour: red}, into: target}
    - pickup: {block: $target, speed: $speed}
    - place: {at: [0.2, -0.1, 0.0], speed: $speed}
    - home: {speed: $speed}
    - move_to: {pose: homee}
"""


def test_run_of_an_invalid_tree_names_every_problem_once_where_it_is_written(tmp_path, capsys):
    tree = tmp_path / "misspelt.yaml"
    tree.write_text(MISSPELT)
    assert main(["run", str(tree)]) == 1
    lines = capsys.readouterr().err.strip().splitlines()
    assert lines[-1] == "armbt run: error: 3 problems (nothing ran)"
    assert lines[0].endswith("misspelt.yaml:7:7: unknown node kind or skill 'selct_block' "
                             "(did you mean 'select_block'?)")
    # the misspelt node's into: target is no "nobody writes 'target'" for the pickup after it; the speed
    # param's misfit is one problem at its definition, not one per use
    assert lines[1].endswith("misspelt.yaml:11:23: 'move_to' parameter 'pose': 'homee' is not one of home, sleep, "
                             "park, upright (did you mean 'home'?)")
    assert lines[2].endswith("misspelt.yaml:3:10: param 'speed': 2 is out of range [0.05, 1], which 'pickup' "
                             "parameter 'speed' at line 8 and 2 more uses cannot take")


def test_a_word_for_a_unitless_number_says_a_plain_number_is_wanted():
    with pytest.raises(ParamError, match=r"^expected a plain number between 0.05 and 1, got 'fast'$"):
        Param("speed", "float", default=1.0, range=(0.05, 1.0)).coerce("fast")
    with pytest.raises(ParamError, match="expected a plain number"):
        Param("speed", "float", default=1.0, range=(0.05, 1.0)).coerce("2 mm")


def test_a_misspelt_scene_gets_a_did_you_mean():
    with pytest.raises(ArmbtError, match=r"unknown scene 'evnt1-l2' \(did you mean 'event1-l2'\?\)"):
        get_scene("evnt1-l2")


def test_ik_of_millimetres_written_as_bare_numbers_says_they_are_metres(capsys):
    assert main(["ik", "200", "150", "50"]) == 1
    err = capsys.readouterr().err
    assert "(bare numbers are metres: write 200mm 150mm 50mm or 0.2 0.15 0.05)" in err
    assert main(["ik", "200mm", "150mm", "50mm"]) == 0


def test_marker_height_takes_a_length_and_a_bare_number_is_millimetres():
    assert marker_height("3cm") == pytest.approx(0.03)
    assert marker_height("30 mm") == pytest.approx(0.03)
    assert marker_height("30") == pytest.approx(0.03)
    with pytest.raises(argparse.ArgumentTypeError, match=r"got 0.03 mm \(a bare number is millimetres; for 0.03 m "
                                                         r"write 30mm\)"):
        marker_height("0.03")
    with pytest.raises(argparse.ArgumentTypeError, match="unknown unit"):
        marker_height("3 furlong")


def test_points_lost_for_one_reason_by_several_blocks_are_one_line():
    entries = [{"points": 0, "max_points": 20, "reason": "large line: line is 320 mm long"}] * 6 + [
        {"points": 10, "max_points": 20, "reason": "small line: colours out of ROYGBV order"}]
    assert breakdown_lines(entries) == ["  lost 120 points: large line: line is 320 mm long (6 blocks, 20 each)",
                                        "  lost 10 points: small line: colours out of ROYGBV order"]


def test_a_failure_repeated_by_one_node_is_one_summary_line_with_its_count():
    miss = {"node": "select_block", "where": "t.yaml:17:19", "reason": "no block matches"}
    text = format_summary({"status": "SUCCESS", "reason": "tree succeeded", "ticks": 10, "rate": 20,
                           "robot_seconds": 1.0, "wall_seconds": 1.0,
                           "failures": [miss, {"node": "pickup", "reason": "grasp closed on nothing"}, miss, miss]})
    lines = text.splitlines()
    assert "failures:      4" in lines
    assert lines[-2:] == ["  - select_block [t.yaml:17:19]: no block matches (3 times)",
                          "  - pickup: grasp closed on nothing"]


def test_an_eval_of_a_tree_without_a_goal_says_so():
    report = {"trials": 2, "infrastructure_errors": 0, "success_rate": 1.0, "score_mean": None, "score_min": None,
              "max_score_mean": None, "robot_seconds_mean": 1.0, "robot_seconds_p95": 1.0, "within_time_limit": 2,
              "wall_seconds_mean": 1.0, "unintended_contacts": 0, "failures_by_reason": {}, "scored_by": "none",
              "timed": False}
    text = format_table(report)
    assert "success (no goal):    100.0 %" in text and "full score" not in text
    assert "within time limit:    - (no event: no time limit)" in text
    assert "failures by reason" not in text
    report["failures_by_reason"] = {"select_block: no block matches": 9}
    assert format_table(report).splitlines()[-2:] == [
        "failures by reason (every node's FAILURE, those the tree got past too):",
        "     9  select_block: no block matches"]


@pytest.mark.parametrize("command, wanted", [
    ("show", "Print the tree in FILE as it will run"),
    ("fk-error", "* joint readings: waist, shoulder"),
    ("schema", "Print the JSON Schema of tree files"),
    ("calibrate", "Find the camera's pose over the board"),
    ("detect", "Detect the blocks in one RGB-D frame"),
])
def test_help_describes_the_command_in_plain_text(capsys, command, wanted):
    with pytest.raises(SystemExit):
        main([command, "--help"])
    out = capsys.readouterr().out
    assert wanted in out and "``" not in out


@pytest.mark.sim
def test_a_goal_less_run_on_an_empty_board_is_warned_about(tmp_path, capsys):
    tree = tmp_path / "home.yaml"
    tree.write_text("tree: home\nroot:\n  sequence:\n    - home: {}\n")
    assert main(["run", str(tree)]) == 0
    captured = capsys.readouterr()
    assert "warning: the tree has no goal: and no --scene is given, so it runs on an empty board" in captured.err
    assert "goal:          none (the tree's status is its result" in captured.out


def _fake_take(logs):
    from types import SimpleNamespace

    from armbt.trace.screenshot import LogLine

    def take(rrd, out, times, views, **_):
        return [SimpleNamespace(path=__import__("pathlib").Path(out) / "run_end.png", reports={})], [
            LogLine(k, "WARN", "egui", "Unhandled egui viewport command: Focus") for k in range(logs)]
    return take


@pytest.mark.parametrize("verbose", [False, True])
def test_trace_screenshot_counts_the_viewers_own_log_and_prints_it_when_asked(tmp_path, capsys, monkeypatch,
                                                                               verbose):
    import armbt.trace.screenshot as screenshot

    monkeypatch.setattr(screenshot, "take", _fake_take(8))
    assert main(["trace", "screenshot", str(tmp_path / "run.rrd"), "--out", str(tmp_path)]
                + (["--verbose"] if verbose else [])) == 0
    out = capsys.readouterr().out.strip().splitlines()
    assert out[-1].startswith(f"1 screenshots in {tmp_path}; 0 view reports; 8 viewer log warnings/errors")
    assert len(out) == (2 if verbose else 1)  # one line: the warnings counted once, not printed unasked
    assert verbose or out[-1].endswith("(--verbose prints them)")
