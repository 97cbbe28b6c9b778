"""The control flow BT.CPP authors expect: if/then/else, switch, comparisons in check, N-of-M parallel,
forever."""

import textwrap

import pytest
from toys import LOG, fake_backend

from armbt.bt import load_tree, run_tree
from armbt.bt.problems import TreeInvalid


def run(tmp_path, text, **kw):
    path = tmp_path / "t.yaml"
    path.write_text(textwrap.dedent(text))
    return run_tree(str(path), fake_backend(), handle_sigint=False, **kw)


def recorded():
    return [e[2][0] for e in LOG if e[0] == "record"]


@pytest.mark.parametrize("n, branch, status", [(1, "then", "SUCCESS"), (5, "else", "SUCCESS"), (9, None, "FAILURE")])
def test_if_then_else(tmp_path, n, branch, status):
    else_part = "" if n == 9 else ", else: {toy_record: {value: else}}"
    s = run(tmp_path, f"""
        root:
          sequence:
            - set: {{key: n, value: {n}}}
            - if: {{condition: {{check: {{key: n, "<": 3}}}}, then: {{toy_record: {{value: then}}}}{else_part}}}
        """)
    assert s["status"] == status and recorded() == ([branch] if branch else [])


def test_if_runs_the_condition_once_while_the_branch_runs(tmp_path):
    s = run(tmp_path, """
        root:
          if:
            condition: {toy_counter: {key: c, limit: 10}}
            then: {toy_move: {target: [0, 0, 0], duration: 1}}
        """)
    assert s["status"] == "SUCCESS" and [e[2] for e in LOG if e[0] == "count"] == [1] and s["ticks"] > 5


def test_switch_on_a_blackboard_key(tmp_path):
    text = """
        root:
          sequence:
            - set: {{key: mode, value: {mode}}}
            - switch:
                key: mode
                cases: {{sort: {{toy_record: {{value: sort}}}}, "3": {{toy_record: {{value: three}}}}}}
                {default}
        """
    assert run(tmp_path, text.format(mode="sort", default=""))["status"] == "SUCCESS" and recorded() == ["sort"]
    LOG.clear()
    assert run(tmp_path, text.format(mode=3, default=""))["status"] == "SUCCESS" and recorded() == ["three"]
    LOG.clear()
    s = run(tmp_path, text.format(mode="stack", default=""))
    assert s["status"] == "FAILURE" and s["failures"][0]["reason"] == "no case for mode = 'stack' (cases: sort, 3)"
    LOG.clear()
    s = run(tmp_path, text.format(mode="stack", default="default: {toy_record: {value: other}}"))
    assert s["status"] == "SUCCESS" and recorded() == ["other"]


def test_switch_key_must_be_written_before(tmp_path):
    path = tmp_path / "t.yaml"
    path.write_text("root:\n  switch: {key: mdoe, cases: {a: success}}\n")
    with pytest.raises(TreeInvalid, match=r"t.yaml:2:17: 'switch' reads blackboard key 'mdoe', which no node"):
        load_tree(str(path))


@pytest.mark.parametrize(
    "test, expected",
    [
        ('{key: h, ">=": "50 mm"}', "SUCCESS"),
        ('{key: h, ">": 0.05}', "FAILURE"),
        ('{key: h, "<=": 0.05, ">": 0}', "SUCCESS"),
        ("{key: c, in: [red, blue]}", "SUCCESS"),
        ("{key: c, not: red}", "FAILURE"),
        ("{key: c, equals: red}", "SUCCESS"),
        ("{key: unset}", "FAILURE"),
    ],
)
def test_check_comparisons(tmp_path, test, expected):
    s = run(tmp_path, f"""
        root:
          sequence:
            - set: {{key: h, value: 0.05}}
            - set: {{key: c, value: red}}
            - check: {test}
        """)
    assert s["status"] == expected


def test_check_comparing_a_list_with_a_number_is_an_error(tmp_path):
    s = run(tmp_path, """
        root:
          sequence:
            - set: {key: h, value: [1, 2]}
            - selector: [{check: {key: h, "<": 3}}, success]
        """)
    assert s["status"] == "ERROR" and "check: cannot compare h = [1, 2]" in s["reason"]


def test_parallel_n_of_m(tmp_path):
    s = run(
        tmp_path,
        """
        root:
          parallel:
            success: 2
            children: [{toy_move: {target: [0, 0, 0], duration: 0.5}}, failure,
                       {toy_move: {target: [0, 0, 0], duration: 1}},
                       {toy_move: {target: [0, 0, 0], duration: 30}, name: slow}]
        """,
    )
    assert s["status"] == "SUCCESS" and s["robot_seconds"] == pytest.approx(1.0, abs=0.06)
    assert ("halt", "slow", None) in LOG  # the one still running is halted
    LOG.clear()
    s = run(tmp_path, "root: {parallel: {success: 2, children: [failure, failure, running]}}\n")
    assert s["status"] == "FAILURE" and s["ticks"] == 1  # 2 of 3 can no longer succeed


def test_parallel_success_count_checked_at_load(tmp_path):
    path = tmp_path / "t.yaml"
    path.write_text("root: {parallel: {success: 3, children: [success, success]}}\n")
    with pytest.raises(TreeInvalid, match=r"'parallel' needs 3 successes but has 2 children"):
        load_tree(str(path))


def test_retry_and_repeat_forever(tmp_path):
    s = run(tmp_path, "root: {retry: {attempts: forever, child: {toy_flaky: {failures: 40}}}}\n")
    assert s["status"] == "SUCCESS" and len([e for e in LOG if e[0] == "flaky"]) == 41
    s = run(tmp_path, "root: {repeat: {count: forever, child: {toy_counter: {limit: 50}}}}\n")
    assert s["status"] == "FAILURE" and s["ticks"] == 51
    path = tmp_path / "t.yaml"
    path.write_text("root: {retry: {attempts: forevr, child: success}}\n")
    with pytest.raises(
        TreeInvalid,
        match=r"'retry' parameter 'attempts': expected an integer or forever, got 'forevr' "
        r"\(did you mean 'forever'\?\)",
    ):
        load_tree(str(path))


def test_schema_knows_if_and_switch():
    import yaml
    from test_semantics import _mini_validate

    from armbt.bt.schema import tree_schema

    schema = tree_schema()
    doc = yaml.safe_load(CONTROL_DOC)
    assert _mini_validate(doc, schema, schema)
    doc["root"]["sequence"][1]["if"]["than"] = "success"
    assert not _mini_validate(doc, schema, schema)


CONTROL_DOC = """
root:
  sequence:
    - set: {key: mode, value: a}
    - if: {condition: {check: {key: mode, equals: a}}, then: success}
    - switch: {key: mode, cases: {a: success, b: failure}, default: running}
"""
