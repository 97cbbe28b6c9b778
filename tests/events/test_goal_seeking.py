"""Goal-seeking event trees in the twin: the table changes under the tree (a block moved by hand mid-run) and
the tree still ends with its goal met -- it looks, compares with the goal, fixes one discrepancy, looks again.

Each hook moves blocks in the twin's PyBullet world directly, at a moment the tree cannot foresee."""

import math

import numpy as np
import pytest

pytest.importorskip("pybullet")

from armbt.trials.run import run_trial  # noqa: E402


def _move(world, block, x, y, z_bottom=0.0):
    p = world.p
    _pos, orn = p.getBasePositionAndOrientation(block.body, physicsClientId=world.client)
    p.resetBasePositionAndOrientation(block.body, [x, y, z_bottom + block.edge / 2], orn, physicsClientId=world.client)
    p.resetBaseVelocity(block.body, [0, 0, 0], [0, 0, 0], physicsClientId=world.client)


def finished(runner, name, was) -> int:
    """How many nodes called ``name`` went from RUNNING to SUCCESS since the last tick (``was``: their
    statuses then, kept by the caller)."""
    done = 0
    for node in runner.root.iterate():
        if node.name == name:
            done += node.status.name == "SUCCESS" and was.get(id(node)) == "RUNNING"
            was[id(node)] = node.status.name
    return done


class AfterPlaces:
    """Once ``n`` places have finished, calls ``act(world)`` (once)."""

    def __init__(self, n, act):
        self.n, self.act, self.done, self.places, self.was = n, act, False, 0, {}

    def on_tick(self, runner):
        if self.done:
            return
        self.places += finished(runner, "place", self.was)
        if self.places >= self.n:
            self.act(runner.context.backend.world)
            self.done = True


@pytest.mark.sim
def test_a_goal_unmet_at_the_end_is_fixed():
    # event 2: the top of the first tag stack is lifted off and set down in the negative half-plane, outside
    # the tag box the inputs came from -- a block no input loop looks at, found only by comparing with the goal
    def lift_the_top(world):
        top = max(world.blocks(), key=lambda b: b.position[2])
        _move(world, top, 0.06, -0.12)

    hook = AfterPlaces(2, lift_the_top)
    summary = run_trial("trees/event2.yaml", scene="event2-l1", seed=0, hooks=[hook], handle_sigint=False)
    assert hook.done
    assert summary["status"] == "SUCCESS", summary["failures"]
    assert summary["success"] and summary["score"] == summary["max_score"] == 90


@pytest.mark.sim
def test_a_moved_stack_base_is_rebuilt(tmp_path):
    # event 4: with orange stacked on red, red is pulled out from under it; orange drops onto the stack's
    # site. The site is not an empty stack: orange goes out of the way, red back at the bottom, orange on it
    scene = tmp_path / "two.yaml"
    scene.write_text("scene: two\nblocks:\n  - {colour: red, size: large, x: 0.12, y: 0.22}\n"
                     "  - {colour: orange, size: large, x: -0.12, y: 0.22}\n")

    def pull_the_base(world):
        red = next(b for b in world.blocks() if b.colour == "red")
        _move(world, red, 0.0, 0.22)

    hook = AfterPlaces(2, pull_the_base)
    summary = run_trial("trees/event4.yaml", scene=str(scene), seed=0, hooks=[hook], handle_sigint=False)
    assert hook.done
    assert summary["status"] == "SUCCESS", summary["failures"]
    assert summary["score"] == summary["max_score"] == 30  # red at the bottom, orange on it: 10 + 20
    red, orange = summary["final_blocks"]
    assert math.hypot(red["position"][0] - 0.14, red["position"][1] + 0.11) < 0.01 and red["level"] == 0
    assert orange["level"] == 1


class ShiftAsTheGripperArrives:
    """Slides the block under the open gripper by ``d`` (m) as it comes down over it (once): the fingers close
    beside it, catching at most an edge of it."""

    def __init__(self, d):
        self.d, self.done = np.asarray(d, float), False

    def on_tick(self, runner):
        if self.done or getattr(runner.context.backend.arm, "_grip_cmd", None) == "close":
            return
        world = runner.context.backend.world
        grip = world.gripper_pose()[:3, 3]
        for b in world.blocks():
            if math.hypot(*(b.position[:2] - grip[:2])) < 0.01 and 0 < grip[2] - b.position[2] < 0.05:
                _move(world, b, b.centre[0] + self.d[0], b.centre[1] + self.d[1])
                self.done = True
                return


def orange_and_blue(tmp_path):
    """A scene file with two blocks to sort: an orange large one and a blue small one."""
    scene = tmp_path / "two.yaml"
    scene.write_text("scene: two\nblocks:\n  - {colour: orange, size: large, x: 0.10, y: 0.20}\n"
                     "  - {colour: blue, size: small, x: -0.12, y: 0.22}\n")
    return scene


@pytest.mark.sim
def test_a_grasp_on_nothing_fails_at_the_pickup(tmp_path):
    scene = orange_and_blue(tmp_path)
    shift = ShiftAsTheGripperArrives((0.02, 0.0))
    summary = run_trial("trees/event1.yaml", scene=str(scene), seed=0, hooks=[shift], handle_sigint=False)
    assert shift.done
    first = summary["failures"][0]
    assert first["node"] == "pickup" and first["reason"].startswith("grasp closed on nothing"), summary["failures"]
    assert not [f for f in summary["failures"] if f["node"] == "place"]  # no block "placed" from an empty hand
    assert summary["status"] == "SUCCESS" and summary["success"]  # looked again, picked it where it now is


class AfterPlacesTake:
    """Once ``n`` places have finished, takes one block off the table (the twin's ``take_away``): ``pick``
    chooses it from the world's blocks."""

    def __init__(self, n, pick):
        self.counter = AfterPlaces(n, self._take)
        self.pick, self.taken = pick, None

    def _take(self, world):
        i, self.taken = self.pick(world)
        world.take_away(i)

    def on_tick(self, runner):
        self.counter.on_tick(runner)


@pytest.mark.sim
def test_a_block_taken_away_mid_run_leaves_the_rest_to_finish():
    # event 1 level 2: after the first place a person takes away a block not yet sorted; the tree sorts the
    # rest and ends SUCCESS on the blocks actually there (fewer than at the start)
    def an_input(world):
        i, b = max(enumerate(world.blocks()), key=lambda ib: ib[1].position[1])  # the farthest from the sides
        return i, f"{b.colour} {b.size}"

    take = AfterPlacesTake(1, an_input)
    summary = run_trial("trees/event1.yaml", scene="event1-l2", seed=3, hooks=[take], handle_sigint=False)
    assert take.taken
    assert summary["status"] == "SUCCESS", summary["failures"]
    assert summary["success"] and len(summary["final_blocks"]) == 5


class TakenFromTheFingers:
    """Once the first pickup has finished, takes the block in the fingers out of the world (as one that fell
    from them off the board would vanish from every look)."""

    def __init__(self):
        self.taken, self.was = None, {}

    def on_tick(self, runner):
        if self.taken or not finished(runner, "pickup", self.was):
            return
        world = runner.context.backend.world
        grip = world.gripper_pose()[:3, 3]
        i, b = min(enumerate(world.blocks()), key=lambda ib: math.dist(ib[1].position, grip))
        world.take_away(i)
        self.taken = f"{b.colour} {b.size}"


@pytest.mark.sim
def test_a_block_lost_from_the_fingers_is_not_taken_away():
    # the camera cannot tell a block lost by the arm (fallen off the board, out of view) from one a person
    # took: a block gone after a failed fix keeps the goal unmet, and the run does not end SUCCESS
    lost = TakenFromTheFingers()
    summary = run_trial("trees/event1.yaml", scene="event1-l1", seed=0, hooks=[lost], handle_sigint=False,
                        timeout=60.0)
    assert lost.taken
    assert summary["status"] != "SUCCESS" and not summary["success"]
    assert any("at the start" in f["reason"] for f in summary["failures"]), summary["failures"]


class KnockedAsTheFingersOpen:
    """Pushes the block the fingers are letting go of ``d`` (m) across the board, once, as a ``place``
    opens the gripper over its slot: the place ends with its block elsewhere."""

    def __init__(self, d):
        self.d, self.done, self.was_closed = np.asarray(d, float), False, False

    def on_tick(self, runner):
        if self.done:
            return
        arm = runner.context.backend.arm
        placing = any(n.name == "place" and n.status.name == "RUNNING" for n in runner.root.iterate())
        closed = getattr(arm, "_grip_cmd", None) == "close"
        if placing and self.was_closed and not closed:
            world = runner.context.backend.world
            grip = world.gripper_pose()[:3, 3]
            block = min(world.blocks(), key=lambda b: math.hypot(*(b.position[:2] - grip[:2])))
            _move(world, block, block.centre[0] + self.d[0], block.centre[1] + self.d[1])
            self.done = True
        self.was_closed = closed


@pytest.mark.sim
def test_a_place_whose_block_does_not_rest_at_its_slot_fails_and_is_fixed(tmp_path):
    scene = orange_and_blue(tmp_path)
    knock = KnockedAsTheFingersOpen((0.0, 0.06))
    summary = run_trial("trees/event1.yaml", scene=str(scene), seed=0, hooks=[knock], handle_sigint=False)
    assert knock.done
    places = [f for f in summary["failures"] if f["node"] == "place"]
    assert len(places) == 1 and "is not where it was put" in places[0]["reason"], summary["failures"]
    assert summary["status"] == "SUCCESS" and summary["success"]  # looked again and put it back in place


@pytest.mark.sim
def test_a_pickup_never_opens_the_fingers_on_a_held_block_and_set_down_puts_it_back(tmp_path):
    # a fix that failed with a block in the fingers: another pickup refuses (the recipe would open the fingers
    # over the board and drop it); set_down puts it on a free spot near where it was picked up
    scene = orange_and_blue(tmp_path)
    tree = tmp_path / "hold.yaml"
    tree.write_text(
        "tree: hold\nroot:\n  sequence:\n    - calibrate: {}\n    - detect: {}\n"
        "    - select_block: {where: {colour: orange}, into: first}\n    - pickup: {block: $first}\n"
        "    - select_block: {where: {colour: blue}, into: second}\n"
        "    - selector:\n        - pickup: {block: $second}\n        - set_down: {}\n"
        "    - set_down: {}\n")
    summary = run_trial(str(tree), scene=str(scene), seed=0, handle_sigint=False)
    assert summary["status"] == "SUCCESS", summary["failures"]
    (refused,) = [f for f in summary["failures"] if f["node"] == "pickup"]
    assert "still holds the orange large block" in refused["reason"]
    orange = next(b for b in summary["final_blocks"] if b["colour"] == "orange")
    blue = next(b for b in summary["final_blocks"] if b["colour"] == "blue")
    # back where it came from (the nearest free spot to it), on the board, out of the fingers
    assert orange["level"] == 0 and math.hypot(orange["position"][0] - 0.10, orange["position"][1] - 0.20) < 0.02
    assert orange["position"][2] < 0.05
    assert np.allclose(blue["position"][:2], (-0.12, 0.22), atol=0.005)  # never touched
    assert summary["drops"] == 0 and summary["unintended_contacts"] == 0



@pytest.mark.sim
@pytest.mark.parametrize("scene, kind, moved", [
    # orange is taken away after the first place: every later colour's place moves down one, and the nearest
    # block out of line (violet) finds its new place taken by blue, itself one place too far now
    ("event3-l1", "remove", "orange large"),
    # a second small yellow is set on the table once the small violet is in line: every later colour's
    # place moves up one, blue's onto violet's, and only the last colour's place is free
    ("event3-l3", "add", "yellow small"),
], ids=["taken-out-closes-up", "added-opens-up"])
def test_a_rainbow_line_a_block_left_or_joined_is_laid_out_again(scene, kind, moved):
    summary = run_trial("trees/event3.yaml", scene=scene, seed=200, disturb=[kind], handle_sigint=False)
    (d,) = summary["disturbances"]
    assert d["applied"] and d["kind"] == kind and d["label"] == moved
    assert summary["status"] == "SUCCESS" and summary["score"] == summary["max_score"], summary["failures"]
