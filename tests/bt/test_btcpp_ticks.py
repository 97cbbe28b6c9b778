"""Same ticks in both engines: each tree of the corpus runs in armbt and, exported, in BehaviorTree.CPP v4 itself
(behaviortreepy), with the same stub leaves -- each leaf answers its own scripted sequence of SUCCESS / FAILURE /
RUNNING / ERROR, one entry per tick it gets -- and the two runs must tick the same leaves in the same order, in
the same root ticks, and end with the same status.

The corpus covers every control armbt has: sequence and selector (with and without memory), parallel with each
policy and N-of-M, retry, repeat (and forever), repeat_until_failure, timeout, delay, wait, inverter,
force_success/force_failure, once, while, until, if/else, switch, include (a SubTree with remapping, twice), achieve
(the goal-seeking loop, from standard nodes and its bookkeeping leaves), and a leaf raising ERROR (BT.CPP: the
leaf's tick throws, and the exception ends the tree's tick).

The BT.CPP side builds the exported file as it is, registering only the actions and conditions its
TreeNodesModel declares, each with its declared ports (see :mod:`btcpp_ports`).
"""

from __future__ import annotations

import math
import time
import xml.etree.ElementTree as ET

import btcpp_ports
import pytest

from armbt.bt import Skill, Status, load_tree, skill
from armbt.bt.btcpp import export_file
from armbt.bt.build import build
from armbt.bt.skill import Blackboard, NodeError, RunContext
from armbt.drivers.base import ManualClock

bt = pytest.importorskip("behaviortreepy")

SCRIPTS: dict[str, list] = {}  # leaf name -> statuses it answers, one per tick (the last repeats)
PERIOD = 0.2  # seconds between root ticks: times in the corpus fall half-way between ticks, never on one
LATE = PERIOD / 4  # a BT.CPP tick later than this on its wall-clock schedule: the run says nothing, run again


class _Leaves:
    """The script state of one run: each leaf's position in its script, the ticks seen."""

    def __init__(self):
        self.at: dict[str, int] = {}
        self.ticks: list = []  # (root tick, leaf, answer)
        self.tick = 0
        self.late = False  # a wall-clock tick came late (BT.CPP's timers)

    def answer(self, name: str) -> str:
        script = SCRIPTS[name]
        i = self.at.get(name, 0)
        self.at[name] = i + 1
        answer = script[min(i, len(script) - 1)]
        self.ticks.append((self.tick, name, answer))
        return answer


LEAVES = _Leaves()


@skill("stub")
class Stub(Skill):
    """A scripted leaf: its next answer from SCRIPTS[name] on every tick."""

    def update(self) -> Status:
        answer = LEAVES.answer(self.name)
        if answer == "ERROR":
            raise NodeError(f"{self.name}: scripted error")
        return Status[answer]


CORPUS = {
    "sequence": ("{sequence: [{stub: {}, name: A}, {stub: {}, name: B}, {stub: {}, name: C}]}",
                 {"A": ["SUCCESS"], "B": ["RUNNING", "RUNNING", "SUCCESS"], "C": ["FAILURE"]}),
    "reactive_sequence": ("{sequence: {memory: false, children: [{stub: {}, name: A}, {stub: {}, name: B}]}}",
                          {"A": ["SUCCESS", "SUCCESS", "FAILURE"], "B": ["RUNNING"]}),
    "selector": ("{selector: [{stub: {}, name: A}, {stub: {}, name: B}]}",
                 {"A": ["FAILURE"], "B": ["RUNNING", "SUCCESS"]}),
    "reactive_selector": ("{selector: {memory: false, children: [{stub: {}, name: A}, {stub: {}, name: B}]}}",
                          {"A": ["FAILURE", "FAILURE", "SUCCESS"], "B": ["RUNNING"]}),
    "parallel_all": ("{parallel: [{stub: {}, name: A}, {stub: {}, name: B}, {stub: {}, name: C}]}",
                     {"A": ["RUNNING", "SUCCESS"], "B": ["RUNNING", "RUNNING", "SUCCESS"], "C": ["SUCCESS"]}),
    "parallel_all_fails": ("{parallel: [{stub: {}, name: A}, {stub: {}, name: B}, {stub: {}, name: C}]}",
                           {"A": ["RUNNING", "FAILURE"], "B": ["RUNNING"], "C": ["RUNNING"]}),
    "parallel_one": ("{parallel: {policy: one, children: [{stub: {}, name: A}, {stub: {}, name: B}]}}",
                     {"A": ["RUNNING", "RUNNING", "SUCCESS"], "B": ["RUNNING", "SUCCESS"]}),
    "parallel_one_fails": ("{parallel: {policy: one, children: [{stub: {}, name: A}, {stub: {}, name: B}]}}",
                           {"A": ["SUCCESS"], "B": ["FAILURE"]}),
    "n_of_m": ("{parallel: {success: 2, children: [{stub: {}, name: A}, {stub: {}, name: B}, {stub: {}, name: C}]}}",
               {"A": ["RUNNING", "SUCCESS"], "B": ["FAILURE"], "C": ["RUNNING", "RUNNING", "SUCCESS"]}),
    "n_of_m_fails": ("{parallel: {success: 2, children: [{stub: {}, name: A}, {stub: {}, name: B},"
                     " {stub: {}, name: C}]}}",
                     {"A": ["RUNNING", "FAILURE"], "B": ["FAILURE"], "C": ["RUNNING"]}),
    "retry": ("{retry: {attempts: 3, child: {stub: {}, name: A}}}",
              {"A": ["FAILURE", "RUNNING", "FAILURE", "SUCCESS"]}),
    "retry_exhausted": ("{retry: {attempts: 2, child: {stub: {}, name: A}}}", {"A": ["RUNNING", "FAILURE"]}),
    "retry_beside_a_sibling": ("{parallel: [{retry: {attempts: 4, child: {stub: {}, name: A}}}, {stub: {}, name: B}]}",
                               {"A": ["RUNNING", "FAILURE", "FAILURE", "SUCCESS"], "B": ["RUNNING"] * 5 + ["SUCCESS"]}),
    "retry_forever": ("{retry: {attempts: forever, child: {stub: {}, name: A}}}",
                      {"A": ["FAILURE"] * 5 + ["SUCCESS"]}),
    "repeat": ("{repeat: {count: 3, child: {stub: {}, name: A}}}", {"A": ["SUCCESS", "RUNNING", "SUCCESS", "SUCCESS"]}),
    "repeat_beside_a_sibling": ("{parallel: [{repeat: {count: 3, child: {stub: {}, name: A}}}, {stub: {}, name: B}]}",
                                {"A": ["RUNNING", "SUCCESS", "SUCCESS", "SUCCESS"],
                                 "B": ["RUNNING"] * 4 + ["SUCCESS"]}),
    "repeat_forever": ("{repeat: {count: forever, child: {stub: {}, name: A}}}", {"A": ["SUCCESS"] * 4 + ["FAILURE"]}),
    "repeat_until_failure": ("{repeat_until_failure: {stub: {}, name: A}}", {"A": ["SUCCESS", "RUNNING", "FAILURE"]}),
    "timeout": ("{sequence: [{timeout: {seconds: 0.5, child: {stub: {}, name: A}}}, {stub: {}, name: B}]}",
                {"A": ["RUNNING"], "B": ["SUCCESS"]}),
    "timeout_in_time": ("{timeout: {seconds: 0.5, child: {stub: {}, name: A}}}", {"A": ["RUNNING", "SUCCESS"]}),
    "delay": ("{sequence: [{delay: {seconds: 0.5, child: {stub: {}, name: A}}}, {stub: {}, name: B}]}",
              {"A": ["RUNNING", "SUCCESS"], "B": ["SUCCESS"]}),
    "wait": ("{parallel: [{wait: 0.7}, {stub: {}, name: A}]}", {"A": ["RUNNING", "SUCCESS"]}),
    "decorators": ("{sequence: [{inverter: {stub: {}, name: A}}, {force_success: {stub: {}, name: B}},"
                   " {inverter: {force_failure: {stub: {}, name: C}}}]}",
                   {"A": ["RUNNING", "FAILURE"], "B": ["FAILURE"], "C": ["RUNNING", "SUCCESS"]}),
    "once": ("{repeat: {count: 3, child: {sequence: [{once: {stub: {}, name: A}}, {stub: {}, name: B}]}}}",
             {"A": ["RUNNING", "SUCCESS"], "B": ["SUCCESS"]}),
    "while": ("{while: {condition: {stub: {}, name: C}, child: {stub: {}, name: B}}}",
              {"C": ["SUCCESS", "RUNNING", "SUCCESS", "SUCCESS", "FAILURE"], "B": ["RUNNING", "SUCCESS"]}),
    "while_body_fails": ("{while: {condition: {stub: {}, name: C}, child: {stub: {}, name: B}}}",
                         {"C": ["SUCCESS"], "B": ["SUCCESS", "RUNNING", "FAILURE"]}),
    "until": ("{until: {condition: {stub: {}, name: C}, child: {stub: {}, name: B}}}",
              {"C": ["FAILURE", "FAILURE", "SUCCESS"], "B": ["SUCCESS", "RUNNING", "SUCCESS"]}),
    "if_else": ("{sequence: [{if: {condition: {stub: {}, name: C}, then: {stub: {}, name: T},"
                " else: {stub: {}, name: E}}}, {if: {condition: {stub: {}, name: D}, then: {stub: {}, name: U}}}]}",
                {"C": ["RUNNING", "FAILURE"], "T": ["SUCCESS"], "E": ["RUNNING", "SUCCESS"], "D": ["SUCCESS"],
                 "U": ["FAILURE"]}),
    "switch": ("{sequence: [{switch: {key: mode, cases: {sort: {stub: {}, name: S}, stack: {stub: {}, name: K}},"
               " default: {stub: {}, name: D}}}, {switch: {key: mode, cases: {other: {stub: {}, name: O}}}}]}",
               {"S": ["SUCCESS"], "K": ["RUNNING", "SUCCESS"], "D": ["SUCCESS"], "O": ["SUCCESS"]}),
    "include": ("{sequence: [{include: {file: sub.yaml, in: {m: $mode}}},"
                " {include: {file: sub.yaml, in: {m: $other}}}]}",
                {"S": ["RUNNING", "SUCCESS"], "K": ["SUCCESS"], "D": ["FAILURE", "SUCCESS"]}),
    "error": ("{sequence: [{stub: {}, name: A}, {stub: {}, name: E}, {stub: {}, name: B}]}",
              {"A": ["RUNNING", "SUCCESS"], "E": ["ERROR"], "B": ["SUCCESS"]}),
    "error_under_a_handler": ("{selector: [{retry: {attempts: 3, child: {stub: {}, name: E}}}, {stub: {}, name: B}]}",
                              {"E": ["FAILURE", "ERROR"], "B": ["SUCCESS"]}),
}
ACHIEVE = {  # needs the achieve kind (the goal-seeking loop); its bookkeeping leaves are the harness's below
    "achieve": ("{achieve: {attempts: 2, look: {stub: {}, name: L}, check: {stub: {}, name: C},"
                " confirm: {stub: {}, name: K}, child: {stub: {}, name: F}}}",
                {"L": ["RUNNING", "SUCCESS"], "C": ["FAILURE", "FAILURE", "SUCCESS", "FAILURE", "SUCCESS"],
                 "K": ["SUCCESS"], "F": ["RUNNING", "FAILURE", "SUCCESS"]}),
    "achieve_gives_up": ("{achieve: {attempts: 2, look: {stub: {}, name: L}, check: {stub: {}, name: C},"
                         " confirm: {stub: {}, name: K}, child: {stub: {}, name: F}}}",
                         {"L": ["SUCCESS"], "C": ["FAILURE"], "K": ["SUCCESS"], "F": ["RUNNING", "FAILURE"]}),
    "achieve_confirm_fails": ("{achieve: {look: {stub: {}, name: L}, check: {stub: {}, name: C},"
                              " confirm: {stub: {}, name: K}, child: {stub: {}, name: F}}}",
                              {"L": ["SUCCESS"], "C": ["SUCCESS"], "K": ["RUNNING", "FAILURE"], "F": ["SUCCESS"]}),
}
SUB = """
inputs: [m]
root:
  retry:
    attempts: 2
    child:
      switch: {key: m, cases: {sort: {stub: {}, name: S}, stack: {stub: {}, name: K}}, default: {stub: {}, name: D}}
"""
INPUTS = {"mode": "stack", "other": "none"}


def _tree(tmp_path, name: str) -> str:
    body, _ = {**CORPUS, **ACHIEVE}[name]
    (tmp_path / "sub.yaml").write_text(SUB)
    path = tmp_path / f"{name}.yaml"
    inputs = "inputs: {mode: {default: stack}, other: {default: none}}\n"
    path.write_text(f"tree: {name}\n{inputs}root: {body}\n")
    return str(path)


def _timed(xml: str) -> bool:
    return any(e.tag in ("Timeout", "Delay", "Sleep") for e in ET.fromstring(xml).iter())


def run_armbt(path: str, max_ticks: int = 40) -> tuple:
    global LEAVES
    LEAVES = _Leaves()
    spec = load_tree(path, inputs={})
    clock = ManualClock()
    context = RunContext(blackboard=Blackboard(spec.inputs), clock=clock)
    root = build(spec, context)
    status = "RUNNING"
    for tick in range(max_ticks):
        LEAVES.tick = tick
        try:
            root.tick_once()
        except NodeError:
            status = "ERROR"
            break
        status = root.status.name
        if status != "RUNNING":
            break
        clock.advance(PERIOD)
    return LEAVES.ticks, status


def run_btcpp(xml: str, max_ticks: int = 40) -> tuple:
    """The exported file as it is, in BT.CPP, with exactly its TreeNodesModel's actions and conditions
    registered, each with the ports the model declares (:mod:`btcpp_ports`): the stub answers its script
    (ERROR: its tick throws, as a C++ node's error does), the achieve leaves keep their count of failed
    fixes from the ports they are given."""
    global LEAVES
    LEAVES = _Leaves()
    achieve = _AchieveLeaves()

    def tick(node):
        if node.phase == "halted":
            return "IDLE"
        if node.id == "stub":
            return LEAVES.answer(node.name)
        if node.id in achieve.leaves:
            return achieve.leaves[node.id](node)
        if node.id == "set_down":  # achieve's default set_down: the toys' fingers hold nothing (armbt's: SUCCESS)
            return "SUCCESS"
        raise AssertionError(f"{node.id} is not a leaf of the corpus")

    factory = bt.BehaviorTreeFactory()
    btcpp_ports.register_model(btcpp_ports.shared(), factory, xml, tick)
    factory.register_behavior_tree_from_text(xml)
    board = bt.Blackboard.create()
    for key, value in INPUTS.items():
        board.set_string(key, value)
    tree = factory.create_tree(ET.fromstring(xml).get("main_tree_to_execute"), board)
    timed, start = _timed(xml), time.monotonic()
    status = "RUNNING"
    LEAVES.late = False
    for n in range(max_ticks):
        if timed:  # BT.CPP's timers run on the wall clock: tick on a schedule of PERIOD
            time.sleep(max(0.0, start + n * PERIOD - time.monotonic()))
            LEAVES.late |= time.monotonic() - (start + n * PERIOD) > LATE
        LEAVES.tick = n
        try:
            status = tree.tick_exactly_once().name
        except RuntimeError as error:  # a tick threw: BT.CPP's tree stops with the exception
            assert "scripted error" in str(error), error
            status = "ERROR"
            break
        if status != "RUNNING":
            break
    tree.halt_tree()
    return LEAVES.ticks, status


class _AchieveLeaves:
    """The bookkeeping leaves of an exported achieve, as the model describes them: a count of failed
    fixes per block of ``target`` -- the stub fixes choose none, so per fix (one achieve_failed node
    each) -- and in a row; given up at ``attempts`` (its port) failed fixes for one block or
    3 x ``attempts`` in a row. Time is never up here."""

    def __init__(self):
        self.failed: dict = {}
        self.in_a_row = 0
        self.leaves = {"achieve_start": self.start, "achieve_time_left": lambda node: "SUCCESS",
                       "achieve_fixed": self.fixed, "achieve_failed": self.gave_up}

    def start(self, node):
        self.failed, self.in_a_row = {}, 0
        return "SUCCESS"

    def fixed(self, node):
        self.in_a_row = 0
        return "SUCCESS"

    def gave_up(self, node):
        attempts = int(node.input("attempts"))
        self.failed[node.name] = self.failed.get(node.name, 0) + 1
        self.in_a_row += 1
        done = self.failed[node.name] >= attempts or self.in_a_row >= 3 * attempts
        return "FAILURE" if done else "SUCCESS"


def _has_achieve() -> bool:
    from armbt.bt.kinds import KINDS as KEYWORDS

    return "achieve" in KEYWORDS


@pytest.mark.parametrize("name", sorted(CORPUS) + sorted(ACHIEVE))
def test_armbt_and_behaviortree_cpp_tick_the_same_leaves(name, tmp_path):
    if name in ACHIEVE and not _has_achieve():
        pytest.skip("the tree language has no achieve node")
    SCRIPTS.clear()
    SCRIPTS.update({**CORPUS, **ACHIEVE}[name][1])
    path = _tree(tmp_path, name)
    ours = run_armbt(path)
    for _ in range(3):  # a machine too busy to tick on time is asked again (only the timed trees can be late)
        theirs = run_btcpp(export_file(path))
        if not LEAVES.late:
            break
    assert theirs == ours
    assert ours[1] != "RUNNING"  # every corpus tree finishes


def test_the_comparison_sees_a_difference(tmp_path):
    """A tree BT.CPP runs differently is caught: the export's Fallback where armbt has a sequence."""
    SCRIPTS.clear()
    SCRIPTS.update(CORPUS["sequence"][1])
    path = _tree(tmp_path, "sequence")
    wrong = export_file(path).replace("<Sequence>", "<Fallback>", 1).replace("</Sequence>", "</Fallback>", 1)
    assert run_btcpp(wrong) != run_armbt(path)


def test_corpus_covers_every_control(tmp_path):
    """Every node kind of the tree language (a new control too) and every variant of one that ticks
    differently is in the corpus, as the loader reads the corpus trees."""
    from armbt.bt.kinds import KINDS

    seen = set()
    for name in sorted(CORPUS) + (sorted(ACHIEVE) if _has_achieve() else []):
        for node in load_tree(_tree(tmp_path, name), inputs={}).root.walk():
            a = node.args
            seen.add(node.kind)
            if node.kind in ("sequence", "selector"):
                seen.add(f"{node.kind} memory {a['memory']}")
            if node.kind == "parallel":
                seen.add(f"parallel success {a['success']}" if a.get("success") else f"parallel {a['policy']}")
            if node.kind in ("retry", "repeat"):
                times = a["attempts" if node.kind == "retry" else "count"]
                seen.add(f"{node.kind} {'forever' if math.isinf(times) else 'n'}")
            if node.kind == "switch":
                seen.add(f"switch default {None in a['labels']}")
            if node.kind == "if":
                seen.add(f"if else {len(node.children) == 3}")
            if node.kind == "include":
                seen.add(f"include in {bool(a['in'])}")
    scripted = {answer for _, scripts in {**CORPUS, **ACHIEVE}.values() for s in scripts.values() for answer in s}
    wanted = {kind.word for kind in KINDS.values()} | {
        "sequence memory True", "sequence memory False", "selector memory True", "selector memory False",
        "parallel all", "parallel one", "parallel success 2", "retry n", "retry forever", "repeat n",
        "repeat forever", "switch default True", "switch default False", "if else True", "if else False",
        "include in True",
    }
    if not _has_achieve():
        wanted.discard("achieve")
    assert wanted - seen == set()
    assert scripted == {"SUCCESS", "FAILURE", "RUNNING", "ERROR"}
