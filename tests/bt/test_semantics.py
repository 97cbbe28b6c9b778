"""Semantics of composites, decorators, params, refs, units, includes and the runner (fake backend)."""

import math
import os
import signal
import textwrap

import pytest
from py_trees.common import Status
from toys import LOG, fake_backend

from armbt.bt import RunContext, Runner, build, exit_code, load_tree, run_tree

HERE = os.path.dirname(__file__)


def tree(tmp_path, text, name="t.yaml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return str(path)


def run(tmp_path, text, **kw):
    backend = kw.pop("backend", None) or fake_backend()
    return run_tree(tree(tmp_path, text), backend, handle_sigint=False, **kw), backend


def test_sequence_and_selector(tmp_path):
    s, _ = run(tmp_path, """
        root:
          sequence:
            - selector: [failure, {toy_record: {value: 1}}, {toy_record: {value: 2}}]
            - toy_record: {value: 3}
        """)
    assert s["status"] == "SUCCESS" and exit_code(s) == 0
    assert [e[2][0] for e in LOG if e[0] == "record"] == [1, 3]


def test_sequence_failure_reports_reason(tmp_path):
    s, _ = run(tmp_path, """
        root:
          sequence: [success, {failure: {reason: no blocks left}}, {toy_record: {value: 9}}]
        """)
    assert s["status"] == "FAILURE" and exit_code(s) == 1
    assert s["failures"][0]["node"] == "failure" and s["failures"][0]["reason"] == "no blocks left"
    assert not [e for e in LOG if e[0] == "record"]


def test_selector_memory_default_no_livelock(tmp_path):
    # two long actions under a selector: with memory (the default) the second one finishes
    s, _ = run(tmp_path, """
        root:
          selector:
            - sequence: [{toy_move: {target: [0, 0, 0], duration: 0.5}}, failure]
            - toy_move: {target: [1, 0, 0], duration: 0.5}
        """, timeout=5)
    assert s["status"] == "SUCCESS"
    assert s["ticks"] == 21


def test_parallel_policies(tmp_path):
    s, _ = run(tmp_path, """
        root:
          parallel:
            policy: one
            children: [running, {toy_move: {target: [0, 0, 0], duration: 0.2}}]
        """)
    assert s["status"] == "SUCCESS" and s["ticks"] == 5
    assert ("terminate", "running", Status.INVALID) not in LOG  # 'running' isn't a toy_move
    s, _ = run(tmp_path, """
        root:
          parallel: [{toy_move: {target: [0, 0, 0], duration: 0.1}}, {toy_move: {target: [0, 0, 0], duration: 0.3}}]
        """)
    assert s["status"] == "SUCCESS" and s["ticks"] == 7


def test_retry_and_fail_reasons(tmp_path):
    s, _ = run(tmp_path, "root: {retry: {attempts: 3, child: {toy_flaky: {failures: 2}}}}\n")
    assert s["status"] == "SUCCESS"
    assert [f["reason"] for f in s["failures"]] == ["attempt 1 missed", "attempt 2 missed"]
    s, _ = run(tmp_path, "root: {retry: {attempts: 2, child: {toy_flaky: {failures: 2}}}}\n")
    assert s["status"] == "FAILURE"


def test_repeat_and_repeat_until_failure(tmp_path):
    s, _ = run(tmp_path, "root: {repeat: {count: 3, child: {toy_counter: {limit: 10}}}}\n")
    assert s["status"] == "SUCCESS" and [e[2] for e in LOG if e[0] == "count"] == [1, 2, 3]
    LOG.clear()
    s, _ = run(tmp_path, "root: {repeat_until_failure: {toy_counter: {limit: 3}}}\n")
    assert s["status"] == "SUCCESS" and [e[2] for e in LOG if e[0] == "count"] == [1, 2, 3, 4]


def test_while_and_until(tmp_path):
    s, _ = run(tmp_path, """
        root:
          sequence:
            - set: {key: n, value: 0}
            - while:
                condition: {toy_counter: {key: c, limit: 3}}
                child: {toy_record: {value: $c}}
        """)
    assert s["status"] == "SUCCESS"
    assert [e[2][0] for e in LOG if e[0] == "record"] == [1, 2, 3]
    LOG.clear()
    s, _ = run(tmp_path, """
        root:
          until:
            condition: {check: {key: done}}
            child: {sequence: [{toy_record: {value: x}}, {set: {key: done}}]}
        """)
    assert s["status"] == "SUCCESS" and len([e for e in LOG if e[0] == "record"]) == 1


def test_inverter_force_once(tmp_path):
    assert run(tmp_path, "root: {inverter: failure}\n")[0]["status"] == "SUCCESS"
    assert run(tmp_path, "root: {force_success: failure}\n")[0]["status"] == "SUCCESS"
    assert run(tmp_path, "root: {force_failure: success}\n")[0]["status"] == "FAILURE"
    s, _ = run(tmp_path, "root: {repeat: {count: 3, child: {once: {toy_counter: {limit: 5}}}}}\n")
    assert s["status"] == "SUCCESS" and [e[2] for e in LOG if e[0] == "count"] == [1]


def test_timeout_on_fake_clock_halts_running_leaf(tmp_path):
    s, backend = run(tmp_path, """
        root:
          timeout: {seconds: "500 ms", child: {toy_move: {target: [0, 0, 0], duration: 10}}}
        """)
    assert s["status"] == "FAILURE"
    assert s["failures"][0]["reason"] == "timed out after 0.5 s"
    assert math.isclose(s["robot_seconds"], 0.5)
    assert ("halt", "toy_move", None) in LOG and ("terminate", "toy_move", Status.INVALID) in LOG
    assert s["wall_seconds"] < 1.0


def test_wait_and_delay(tmp_path):
    s, _ = run(tmp_path, "root: {sequence: [{wait: 2 s}, {delay: {seconds: 1, child: success}}]}\n")
    assert s["status"] == "SUCCESS" and math.isclose(s["robot_seconds"], 3.0) and s["ticks"] == 61


def test_runner_timeout_interrupt_fault(tmp_path):
    s, backend = run(tmp_path, "root: {toy_move: {target: [0, 0, 0], duration: 100}}\n", timeout=2.0)
    assert (
        s["status"] == "ERROR"
        and "robot-time cap of 2 s" in s["reason"]
        and s["ticks"] == 40
        and ("halt", "toy_move", None) in LOG
    )
    assert "halt" in backend.arm.commands

    from armbt.bt import Skill, skill

    @skill("toy_sigint")
    class Sigint(Skill):
        """Send SIGINT to ourselves on the third tick."""

        def update(self):
            self.n = getattr(self, "n", 0) + 1
            if self.n == 3:
                os.kill(os.getpid(), signal.SIGINT)
            return Status.RUNNING

    path = tree(
        tmp_path,
        "root: {parallel: {policy: one, children: [toy_sigint, {toy_move: {target: [0, 0, 0], duration: 9}}]}}\n",
    )
    LOG.clear()
    s = run_tree(path, fake_backend())
    assert s["status"] == "INTERRUPTED" and exit_code(s) == 130 and s["ticks"] == 3
    assert ("halt", "toy_move", None) in LOG

    from armbt.errors import DriverFault

    class FaultyClock:
        t = 0.0

        def now(self):
            return self.t

        def advance(self, dt):
            self.t += dt
            if self.t > 0.2:
                raise DriverFault("servo 4 overload")

    backend = fake_backend()
    backend.clock = FaultyClock()
    LOG.clear()
    s = run_tree(tree(tmp_path, "root: {toy_move: {target: [0, 0, 0], duration: 9}}\n"), backend, handle_sigint=False)
    assert s["status"] == "FAULT" and exit_code(s) == 1 and "servo 4 overload" in s["reason"]
    assert ("halt", "toy_move", None) in LOG


def test_params_override_units_and_refs(tmp_path):
    text = """
        params:
          origin: {x: "250 mm", y: 0.1}
          len: "25 cm"
          n: {default: 2, type: int, min: 1}
        root:
          sequence:
            - toy_detect: {into: blocks}
            - toy_record: {value: $origin.x, length: $origin.x}
            - toy_record: {value: $blocks.1.name, length: $len}
            - repeat: {count: $n, child: {toy_record: {value: $$literal}}}
        """
    s, _ = run(tmp_path, text)
    rec = [e[2] for e in LOG if e[0] == "record"]
    assert rec[0] == ("250 mm", 0.25) and rec[1] == ("b2", 0.25) and len(rec) == 4 and rec[2][0] == "$literal"
    LOG.clear()
    s, _ = run(tmp_path, text, params={"n": 3, "len": "1 m"})
    rec = [e[2] for e in LOG if e[0] == "record"]
    assert rec[1][1] == 1.0 and len(rec) == 5
    from armbt.bt import TreeInvalid

    with pytest.raises(TreeInvalid, match="param 'n': 0 is out of range"):
        run(tmp_path, text, params={"n": 0})


def test_angles_and_time_units(tmp_path):
    spec = load_tree(tree(tmp_path, "root: {toy_move: {target: ['90 mm', 0, 1], duration: '250 ms'}}\n"))
    assert spec.root.args["target"] == [0.09, 0.0, 1.0] and spec.root.args["duration"] == 0.25


def test_include_with_params(tmp_path):
    sub = os.path.join(HERE, "trees", "move_sub.yaml")
    s, backend = run(tmp_path, f"""
        root:
          sequence:
            - include: {{file: {sub}, params: {{target: [0.1, 0.2, 0.3], height: "10 cm"}}}}
            - toy_detect: {{into: b}}
            - include: {{file: {sub}, params: {{target: $b.0.xyz}}}}
        """)
    assert s["status"] == "SUCCESS"
    rec = [e[2] for e in LOG if e[0] == "record"]
    assert rec == [([0.1, 0.2, 0.3], 0.1), ([0.1, 0.2, 0.0], 0.05)]


def test_determinism(tmp_path):
    text = "root: {retry: {attempts: 4, child: {sequence: [{toy_flaky: {failures: 2}}, {wait: 0.3}]}}}\n"
    a, _ = run(tmp_path, text)
    b, _ = run(tmp_path, text)
    for s in (a, b):
        s.pop("wall_seconds")
    assert a == b


def test_hooks_and_summary_extension(tmp_path):
    seen = []

    class Score:
        def on_start(self, runner):
            seen.append("start")

        def on_end(self, runner, summary):
            summary["score"] = 42

    spec = load_tree(tree(tmp_path, "root: {wait: 0.1}\n"))
    ctx = RunContext(backend=fake_backend())
    runner = Runner(
        build(spec, ctx), ctx, rate=50, hooks=[Score(), lambda r: seen.append(r.ticks)], handle_sigint=False
    )
    s = runner.run()
    assert s["score"] == 42 and seen == ["start", 1, 2, 3, 4, 5, 6]


def test_show_and_dot(capsys):
    from armbt.cli import main

    sub = os.path.join(HERE, "trees", "move_sub.yaml")
    assert main(["show", sub, "-p", "target=[0, 0, '5 cm']"]) == 0
    out = capsys.readouterr().out
    assert "◆ toy_move  target=[0, 0, 0.05], speed=0.1" in out
    assert main(["show", sub, "-p", "target=[0,0,0]", "--format", "dot"]) == 0
    assert capsys.readouterr().out.startswith('digraph "move_sub"')


def _mini_validate(instance, schema, root):
    """A small JSON-Schema checker for the subset armbt.bt.schema emits."""
    import re

    if "$ref" in schema:
        return _mini_validate(instance, root["definitions"][schema["$ref"].split("/")[-1]], root)
    if "anyOf" in schema:
        if not any(_mini_validate(instance, s, root) for s in schema["anyOf"]):
            return False
    t = schema.get("type")
    types = {"object": dict, "array": list, "string": str, "boolean": bool, "null": type(None)}
    if t is not None:
        ts = t if isinstance(t, list) else [t]
        ok = False
        for one in ts:
            if one in ("number", "integer"):
                ok |= (
                    isinstance(instance, (int, float))
                    and not isinstance(instance, bool)
                    and (one == "number" or isinstance(instance, int))
                )
            else:
                ok |= isinstance(instance, types[one])
        if not ok:
            return False
    if "enum" in schema and instance not in schema["enum"]:
        return False
    if "pattern" in schema and isinstance(instance, str) and not re.search(schema["pattern"], instance):
        return False
    if isinstance(instance, dict):
        props = schema.get("properties", {})
        if any(k not in instance for k in schema.get("required", [])):
            return False
        for k, v in instance.items():
            if k in props:
                if not _mini_validate(v, props[k], root):
                    return False
            elif schema.get("additionalProperties") is False:
                return False
    if isinstance(instance, list):
        if "items" in schema and not all(_mini_validate(i, schema["items"], root) for i in instance):
            return False
        if len(instance) < schema.get("minItems", 0):
            return False
    return True


def test_schema_accepts_valid_trees_and_rejects_bad_ones():
    import glob

    import yaml

    from armbt.bt.schema import tree_schema

    schema = tree_schema()
    files = glob.glob(os.path.join(HERE, "trees", "*.yaml")) + glob.glob(
        os.path.join(HERE, "..", "..", "examples", "*", "*.yaml")
    )
    files += glob.glob(os.path.join(HERE, "..", "..", "trees", "*.yaml"))
    # tree files only: examples/ also holds skill declarations and realism profiles
    files = [f for f in files if "root" in (yaml.safe_load(open(f)) or {})]
    assert files
    from armbt.bt.trust import import_skills

    for f in files:
        doc = yaml.safe_load(open(f))
        if "root" not in doc:  # not a tree (examples/realism holds realism profiles)
            continue
        for mod in doc.get("imports", []):
            assert import_skills(mod, os.path.dirname(f)) is None
        schema = tree_schema()
        assert _mini_validate(doc, schema, schema), f
    bad = yaml.safe_load(open(os.path.join(HERE, "malformed", "06_unknown_kind.yaml")))
    assert not _mini_validate(bad, schema, schema)
    try:
        import jsonschema
    except ImportError:
        return
    jsonschema.validate(yaml.safe_load(open(files[0])), schema)


def test_a_node_that_asks_to_be_woken_is_ticked_then_and_otherwise_at_the_period():
    """``context.wake_at``: a motion ending between ticks goes on at once; a wake already due waits one
    clock resolution (an early tick must let time pass), and without a wake the period holds."""
    import py_trees

    ctx = RunContext(backend=fake_backend())
    times = []

    class Wakes(py_trees.behaviour.Behaviour):
        def update(self):
            now = ctx.clock.now()
            times.append(now)
            if len(times) == 1:
                ctx.wake_at(0.013)  # before the next periodic tick (0.1)
            elif len(times) == 2:
                ctx.wake_at(0.5)  # after it: the period wins
            elif len(times) == 3:
                ctx.wake_at(now - 1.0)  # already due: one resolution on
            return Status.SUCCESS if len(times) == 5 else Status.RUNNING

    Runner(Wakes("w"), ctx, rate=10, handle_sigint=False).run()
    res = ctx.clock.resolution
    assert times == pytest.approx([0.0, 0.013, 0.113, 0.113 + res, 0.213 + res])


def test_a_loop_asks_for_its_next_iteration_at_once_not_a_tick_period_later(tmp_path):
    """An iteration that ends starts the next on the next tick, which the loop asks for one clock
    resolution later: a loop over pick-and-place does not stand still a tick period per block."""
    s, backend = run(tmp_path, """
        root:
          while:
            condition: {toy_counter: {key: c, limit: 4}}
            child: {toy_record: {value: $c}}
        """)
    assert [e[2][0] for e in LOG if e[0] == "record"] == [1, 2, 3, 4]
    # four iterations, then the condition that fails: each on its own tick, one resolution apart
    assert s["robot_seconds"] == pytest.approx(4 * backend.clock.resolution)


def test_every_node_is_set_up_once_before_the_robot_clock_starts():
    import py_trees

    ctx = RunContext(backend=fake_backend())
    events = []

    class Slow(py_trees.behaviour.Behaviour):
        def setup(self, **kwargs):
            events.append(("setup", self.name))
            ctx.clock.advance(5.0)  # a setup that takes time: none of it is the run's

        def update(self):
            events.append(("tick", self.name))
            return Status.SUCCESS

    root = py_trees.composites.Sequence("seq", memory=True, children=[Slow("a"), Slow("b")])
    summary = Runner(root, ctx, rate=10, handle_sigint=False).run()
    assert events == [("setup", "a"), ("setup", "b"), ("tick", "a"), ("tick", "b")]
    assert summary["robot_seconds"] == 0.0
