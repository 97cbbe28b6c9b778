"""Disturbances in the twin (``--disturb``): the spec grammar, what each kind does to the table, determinism,
the scorer over the blocks actually on the table, and the trace's marker."""

from __future__ import annotations

import math
import textwrap

import numpy as np
import pytest

from armbt import world as wm
from armbt.drivers.sim.disturbances import CHECK_STEPS, Disturbances, parse_disturbance, parse_disturbances
from armbt.errors import UsageError
from armbt.events import in_place
from armbt.kinematics import choose, ik

BY_SIZE = {"by_size": {}}
POSITIVE = ((-0.40, 0.40), (0.02, 0.40))


# -- the grammar ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("text, kind, trigger, count", [
    ("knock", "knock", "release", 1),
    ("shift", "shift", "grasp", 1),
    ("topple@12.5", "topple", 12.5, 1),
    ("steal@3s*2", "steal", 3.0, 2),
    ("add@release*3", "add", "release", 3),
    ("REMOVE@Grasp", "remove", "grasp", 1),
])
def test_good_specs_parse(text, kind, trigger, count):
    spec = parse_disturbance(text)
    assert (spec.kind, spec.trigger, spec.count) == (kind, trigger, count)


@pytest.mark.parametrize("text, words", [
    ("knok", ["unknown disturbance kind 'knok'", "did you mean 'knock'"]),
    ("shfit@grasp", ["did you mean 'shift'"]),
    ("knock@grsp", ["unknown trigger '@grsp'", "did you mean 'grasp'"]),
    ("knock*0", ["*N takes a whole number from 1 to 20"]),
    ("knock*2.5", ["*N takes a whole number"]),
    ("knock@-3", ["robot seconds >= 0"]),
    ("@3", ["expected KIND[@TRIGGER][*N]"]),
    ("knock@@3", ["unknown trigger"]),
])
def test_bad_specs_are_one_line_naming_the_problem(text, words):
    with pytest.raises(UsageError) as err:
        parse_disturbances(["knock", text])
    message = str(err.value)
    assert "\n" not in message and f"--disturb {text!r}" in message
    for w in words:
        assert w in message


def test_a_bad_spec_stops_the_cli_before_the_run(capsys):
    from armbt.cli import main

    assert main(["run", "trees/event1.yaml", "--disturb", "knock", "--disturb", "tople"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "did you mean 'topple'" in err[0]


# -- each kind on a small table ------------------------------------------------------------------------
def _scene(*blocks, rules=None):
    specs = []
    for b in blocks:
        specs.append(wm.BlockSpec(colour=b[0], size=b[1], x=b[2], y=b[3], on=b[4] if len(b) > 4 else None))
    return wm.Scene(name="disturbance-test", blocks=specs, rules=rules or {"region": "positive"})


def _disturbed(sim, scene, spec, seed=0, goal=BY_SIZE):
    backend = sim(scene, seed=seed, camera=False)
    d = Disturbances(backend.world, parse_disturbances([spec]), seed, goal=goal, region=POSITIVE)
    backend.world.step(2 * CHECK_STEPS)
    return backend.world, d


def _truth(world):
    return [b for b in world.blocks() if b.index not in world.removed]


def test_knock_moves_a_placed_block_back_among_the_unsorted(sim):
    # the large block is sorted (x > 0, y < 0), the small one is not
    world, d = _disturbed(sim, _scene(("red", "large", 0.20, -0.10), ("blue", "small", -0.20, 0.22)), "knock@0")
    (f,) = d.report()
    assert f["applied"] and f["block"] == 0 and f["label"] == "red large"
    red = world.blocks()[0]
    assert red.position[1] > 0.02 and red.level == 0
    assert not in_place(world.ground_truth()["blocks"], 0, BY_SIZE)
    assert np.allclose(world.blocks()[1].position[:2], (-0.20, 0.22), atol=1e-3)  # the other block stays


def test_knock_with_nothing_in_place_waits_and_says_why(sim):
    world, d = _disturbed(sim, _scene(("red", "large", 0.20, 0.20)), "knock@0")
    (f,) = d.report()
    assert not f["applied"] and f["note"] == "no block in place to knock"
    assert np.allclose(world.blocks()[0].position[:2], (0.20, 0.20), atol=1e-3)


def test_topple_sets_a_stack_top_down_elsewhere(sim):
    world, d = _disturbed(sim, _scene(("red", "large", 0.20, 0.20), ("blue", "small", 0.20, 0.20, 0)), "topple@0")
    (f,) = d.report()
    assert f["applied"] and f["block"] == 1
    world.step(60)
    small = world.blocks()[1]
    assert small.level == 0 and math.hypot(small.position[0] - 0.20, small.position[1] - 0.20) > 0.04
    assert world.blocks()[0].level == 0


def test_steal_puts_an_unsorted_block_where_the_goal_wants_it(sim):
    world, d = _disturbed(sim, _scene(("red", "large", 0.20, 0.20), ("blue", "small", -0.20, 0.22)), "steal@0")
    (f,) = d.report()
    assert f["applied"]
    world.step(60)
    assert in_place(world.ground_truth()["blocks"], f["block"], BY_SIZE)
    other = 1 - f["block"]
    assert not in_place(world.ground_truth()["blocks"], other, BY_SIZE)


def test_add_and_remove_change_the_blocks_on_the_table(sim):
    from armbt.trials.judging import table_at_end

    backend = sim(_scene(("red", "large", 0.20, 0.20), ("blue", "small", -0.20, 0.22)), seed=0, camera=False)
    world = backend.world
    start = world.ground_truth()["blocks"]
    d = Disturbances(world, parse_disturbances(["add@0", "remove@0.05"]), 0, goal=BY_SIZE, region=POSITIVE)
    world.step(8 * CHECK_STEPS)
    added, removed = d.report()
    assert added["applied"] and removed["applied"]
    assert added["block"] == 2 and (added["label"].split()[0], added["label"].split()[1]) not in {
        ("red", "large"), ("blue", "small")}  # a colour and size not on the table
    assert world.removed == {removed["block"]}
    assert len(_truth(world)) == 2
    initial, final = table_at_end(world, start)
    assert len(initial) == len(final) == 2
    kept = [b for b in world.ground_truth()["blocks"]]
    assert [b["colour"] for b in final] == [kept[i]["colour"] for i in range(3) if i not in world.removed]


def _gripper_over(world, xyz):
    q = choose(ik(world.model, xyz, [-math.pi / 2]))
    world.set_joint_positions(q, opening=world.model.gripper_max)


def test_shift_slides_the_block_the_gripper_arrives_at(sim):
    backend = sim(_scene(("red", "large", 0.20, 0.20), ("blue", "large", -0.20, 0.22)), seed=0, camera=False)
    world = backend.world
    d = Disturbances(world, parse_disturbances(["shift"]), 0, goal=BY_SIZE, region=POSITIVE)
    top = world.blocks()[0].position[2]
    _gripper_over(world, (0.20, 0.20, top + 0.15))  # high above: no arrival
    d.check()
    assert not d.report()[0]["applied"]
    for dz in (0.07, 0.05):  # coming down over it
        _gripper_over(world, (0.20, 0.20, top + dz))
        d.check()
    (f,) = d.report()
    assert f["applied"] and f["block"] == 0
    moved = math.hypot(f["after"][0] - 0.20, f["after"][1] - 0.20)
    assert 0.05 - 1e-3 <= moved <= 0.07 + 1e-3
    assert np.allclose(world.blocks()[1].position[:2], (-0.20, 0.22), atol=1e-3)


def test_the_same_seed_gives_the_same_disturbances_and_another_seed_others(sim):
    scene = _scene(("red", "large", 0.20, -0.10), ("blue", "small", -0.20, 0.22), ("green", "large", 0.25, 0.25))

    def once(seed):
        world, d = _disturbed(sim, scene, "knock@0", seed=seed)  # the same specs, a fresh twin
        return d.report(), world.ground_truth()["blocks"]

    a, b, c = once(3), once(3), once(4)
    assert a == b
    assert a[0][0]["after"] != c[0][0]["after"]


# -- a whole run: the summary, the scorer and the trace -------------------------------------------------
def test_a_run_reports_scores_and_traces_its_disturbances(tmp_path):
    from armbt.trace import open_tracer
    from armbt.trace.read import load
    from armbt.trials.run import run_trial

    tree = tmp_path / "idle.yaml"
    tree.write_text(textwrap.dedent("""
        tree: idle
        goal: {event: event1}
        root:
          wait: {seconds: 0.6}
        """))
    path = tmp_path / "run.rrd"
    tracer = open_tracer(path)
    try:
        summary = run_trial(str(tree), scene="event1-l1", seed=2, handle_sigint=False, tracer=tracer,
                            backend_options={"camera": False},
                            disturb=["steal@0.1", "add@0.2*2", "remove@0.3"])
    finally:
        tracer.close()
    fired = summary["disturbances"]
    assert [f["applied"] for f in fired] == [True, True, True, True]
    # 3 blocks + 2 added - 1 removed are on the table and scored; the stolen block earns its points
    assert len(summary["final_blocks"]) == 4
    assert summary["max_score"] == 4 * 30
    removed = next(f for f in fired if f["kind"] == "remove")["block"]
    stolen = next(f for f in fired if f["kind"] == "steal")["block"]
    assert summary["score"] == (30 if stolen != removed else 0)
    lines = load(path).text_log("log/disturbances")
    assert [(level, text.startswith("disturbance: ")) for _, level, text in lines] == [("WARN", True)] * 4
    assert "steal@0.1 #1 at 0.10 s: " in lines[0][2] and " moved (" in lines[0][2]
    moved = load(path).rows("world/blocks/disturbed", "Boxes3D:centers")
    assert moved  # the moved and added blocks drawn where they went


def test_an_event_trigger_that_cannot_apply_waits_for_the_next_such_event(sim):
    backend = sim(_scene(("red", "large", 0.20, 0.20), ("blue", "large", -0.20, 0.22)), seed=0, camera=False)
    world = backend.world
    d = Disturbances(world, parse_disturbances(["knock@grasp"]), 0, goal=BY_SIZE, region=POSITIVE)
    top = world.blocks()[0].position[2]

    def arrive():
        for dz in (0.15, 0.05):
            _gripper_over(world, (0.20, 0.20, top + dz))
            d.check()

    arrive()  # the first grasp: nothing is in place yet
    assert d.report()[0]["note"] == "no block in place to knock"
    world.step(300)  # the moment of that grasp passes
    blue = world.blocks_meta[1][0]
    world.p.resetBasePositionAndOrientation(blue, [0.20, -0.10, 0.0195], [0, 0, 0, 1],
                                            physicsClientId=world.client)
    world.step(60)  # in place now, and no grasp
    assert not d.report()[0]["applied"]
    arrive()  # the next grasp
    (f,) = d.report()
    assert f["applied"] and f["block"] == 1 and world.blocks()[1].position[1] > 0.02


class _ArmGoingTo:
    """Stands in for the twin's arm: its motion ahead is a straight joint-space move to ``q``."""

    def __init__(self, start, q):
        self.path = np.linspace(start, q, 20)

    def motion_ahead(self, horizon=None):
        return self.path


def test_a_block_is_not_set_down_where_the_moving_arm_is_about_to_pass(sim):
    backend = sim(_scene(("red", "large", 0.20, 0.20), ("blue", "small", -0.20, 0.22)), seed=0, camera=False)
    world = backend.world
    d = Disturbances(world, parse_disturbances(["steal@0"]), 0, goal=BY_SIZE, region=POSITIVE)
    spot = (0.16, -0.12)
    edge = world.blocks()[0].edge
    assert d._out_of_the_arms_way(*spot, edge, edge)  # the arm at rest: nothing ahead
    d.arm = _ArmGoingTo(backend.arm.joint_positions(), choose(ik(world.model, (*spot, edge + 0.03), [-math.pi / 2])))
    d._ahead = None
    assert not d._out_of_the_arms_way(*spot, edge, edge)  # the fingers come down 30 mm over it
    assert d._out_of_the_arms_way(-0.20, -0.20, edge, edge)  # a spot the move stays far from


def test_the_twins_arm_reports_the_motion_it_is_still_to_follow(sim):
    from armbt.core import JointTrajectory

    backend = sim(_scene(("red", "large", 0.20, 0.20)), seed=0, camera=False)
    arm, world = backend.arm, backend.world
    assert arm.motion_ahead().shape == (0, world.model.n)
    q0 = arm.commanded_joints()
    q1 = q0 + np.r_[0.4, np.zeros(world.model.n - 1)]
    arm.execute(JointTrajectory([0.0, 1.0], [q0, q1]))
    world.step(int(0.5 / world.time_step))
    ahead = arm.motion_ahead()
    assert np.allclose(ahead[0], arm.commanded_joints(), atol=1e-6) and np.allclose(ahead[-1], q1)
    assert 0.19 < ahead[0][0] - q0[0] < 0.21  # from halfway on
    soon = arm.motion_ahead(0.25)
    assert np.allclose(soon[-1][0] - q0[0], 0.3, atol=0.01)  # a quarter second on: three quarters of the way


class _ArmOverUntil:
    """Stands in for the twin's arm: until robot second ``until`` its motion ahead comes down over ``xyz``;
    then it has nothing left to do."""

    def __init__(self, world, start, xyz, until):
        self.world, self.until = world, until
        self.path = np.linspace(start, choose(ik(world.model, xyz, [-math.pi / 2])), 20)

    def motion_ahead(self, horizon=None):
        return self.path if self.world.time < self.until else self.path[:0]


def test_a_steal_waits_past_its_moment_while_the_arm_is_in_the_slot_it_would_fill(sim):
    from armbt.events import plan_slot

    backend = sim(_scene(("red", "large", 0.20, 0.20)), seed=0, camera=False)
    world = backend.world
    d = Disturbances(world, parse_disturbances(["steal@release"]), 0, goal=BY_SIZE, region=POSITIVE)
    red = world.blocks()[0]
    slot = plan_slot(wm.as_block(red.to_dict()), d.goal, [wm.as_block(red.to_dict())], model=world.model)
    clear_at = world.time + 2.0
    over = (slot.position[0], slot.position[1], slot.position[2] + 0.03)
    d.arm = _ArmOverUntil(world, backend.arm.joint_positions(), over, clear_at)
    d._held = {0}  # the fingers have just let go of it: a release
    d.check()
    assert d.report()[0]["armed_at"] is not None and not d.report()[0]["applied"]
    world.step(int(1.5 / world.time_step))  # past the release's moment, the arm still coming down on the slot
    (f,) = d.report()
    assert not f["applied"] and f["note"] == "waiting for the arm to leave the slot"
    world.step(int(1.0 / world.time_step))  # the arm has left
    (f,) = d.report()
    assert f["applied"] and f["applied_at"] >= clear_at - 1e-9
    world.step(60)
    assert in_place(world.ground_truth()["blocks"], 0, BY_SIZE)
