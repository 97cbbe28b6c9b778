"""``armbt sweep`` on the local executor, grid parsing, and executor selection (no Ray needed)."""

from __future__ import annotations

import itertools
import json
import sys

import pytest

from armbt.cli import main
from armbt.commands.eval_cmd import make_executor
from armbt.commands.sweep_cmd import parse_grid, settings, sweep_rows
from armbt.errors import ArmbtError, UsageError
from armbt.trials.evaluation import LocalExecutor
from conftest import SCENE, TINY


def test_parse_grid_values_are_yaml_scalars_and_brackets_group():
    grid = parse_grid(["speed=0.5,1.0", "strategy=seed,adaptive", "offset=[0, 1],[2, 3]", "label='a,b',c"])
    assert grid == {"speed": [0.5, 1.0], "strategy": ["seed", "adaptive"], "offset": [[0, 1], [2, 3]],
                    "label": ["a,b", "c"]}


@pytest.mark.parametrize("items", [["speed"], ["speed=1,1"], ["speed=1,,2"], ["=1,2"], ["a=1", "a=2"], []])
def test_parse_grid_rejects(items):
    with pytest.raises(UsageError):
        parse_grid(items)


def test_settings_is_the_cartesian_product_over_fixed_params():
    combos = settings({"a": [1, 2], "b": ["x", "y", "z"]}, {"c": True})
    assert len(combos) == 6
    assert combos[0] == {"c": True, "a": 1, "b": "x"} and combos[-1] == {"c": True, "a": 2, "b": "z"}


def test_rows_rank_by_success_then_robot_seconds():
    def result(params, success, robot):
        return {"seed": 0, "scene": SCENE, "params": params, "status": "SUCCESS", "success": success,
                "score": 1, "max_score": 1, "robot_seconds": robot, "wall_seconds": 1.0, "failures": []}

    combos = settings({"a": [1, 2, 3]})
    rows = sweep_rows([result({"a": 1}, False, 5.0), result({"a": 2}, True, 9.0), result({"a": 3}, True, 7.0)],
                      combos, {"a": [1, 2, 3]})
    assert [row["params"]["a"] for row in rows] == [3, 2, 1]


def test_executor_choice():
    assert isinstance(make_executor("local", 2), LocalExecutor)
    with pytest.raises(UsageError):
        make_executor("local", 2, address="auto")
    with pytest.raises(UsageError):
        make_executor("dask")


def test_ray_executor_without_ray_is_one_clear_error(monkeypatch):
    from armbt.trials.evaluation import Trial

    monkeypatch.setitem(sys.modules, "ray", None)  # as if the extra were not installed
    executor = make_executor("ray", 2)  # constructing it needs no Ray; running does
    with pytest.raises(ArmbtError, match=r"armbt\[ray\]"):
        list(executor.run([Trial(TINY, SCENE, 0)]))


def test_sweep_2x2_local(tmp_path, capsys):
    report_path = tmp_path / "sweep.json"
    code = main(["sweep", TINY, "--scene", SCENE, "--grid", "speed=0.5,1.0", "--grid", "strategy=seed,adaptive",
                 "--trials", "1", "--seed-start", "3", "--workers", "2", "--report", str(report_path)])
    assert code == 0
    report = json.loads(report_path.read_text())
    rows = report["rows"]
    assert len(rows) == 4 and report["settings"] == 4 and report["trials"] == 4
    assert sorted((r["params"]["speed"], r["params"]["strategy"]) for r in rows) == sorted(
        itertools.product([0.5, 1.0], ["seed", "adaptive"]))
    assert all(r["trials"] == 1 and r["infrastructure_errors"] == 0 for r in rows)
    keys = [(-r["success_rate"], r["robot_seconds_mean"]) for r in rows]
    assert keys == sorted(keys)
    # each row is made of its own trial: the params recorded with the trial are the row's
    for r in rows:
        (trial,) = [t for t in report["results"] if t["params"] == r["all_params"]]
        assert trial["seed"] == 3 and trial["robot_seconds"] == r["robot_seconds_mean"]
    # slower arm, longer robot time -- the grid values really reached the tree
    by = {(r["params"]["speed"], r["params"]["strategy"]): r["robot_seconds_mean"] for r in rows}
    assert by[(0.5, "seed")] > by[(1.0, "seed")] and by[(0.5, "adaptive")] > by[(1.0, "adaptive")]
    table = capsys.readouterr().out
    assert "speed" in table and "strategy" in table and table.count("adaptive") == 2


def test_sweep_rejects_a_bad_setting_before_running(capsys):
    code = main(["sweep", TINY, "--scene", SCENE, "--grid", "speed=0.5,7", "--trials", "1", "--workers", "1"])
    out, err = capsys.readouterr()
    assert code == 1 and out == ""  # no trial ran, not even the good setting's
    assert err.strip().splitlines() == [
        "armbt sweep: error: <command line>: param 'speed': 7 is out of range [0.05, 1]"
    ]


def test_eval_of_an_event_tree_judges_success_by_the_full_score(tmp_path, capsys):
    report_path = tmp_path / "eval.json"
    main(["eval", TINY, "--scene", SCENE, "--trials", "1", "--workers", "1", "--report", str(report_path)])
    out = capsys.readouterr().out
    assert "success (full score):" in out and "no goal" not in out
    assert json.loads(report_path.read_text())["scored_by"] == "event"
