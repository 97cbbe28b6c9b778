"""One skill's move handed to the next without a stop, a grasp's close started before the arm arrives, a
look taken while the arm finishes its move out of the view -- what each may and may not do."""

import numpy as np
import pytest

pytest.importorskip("pybullet")

from armbt.drivers.sim.arm import SimArm  # noqa: E402
from armbt.planning import sight  # noqa: E402
from armbt.planning.sight import camera_centre, hides_any  # noqa: E402
from armbt.skills import execute  # noqa: E402
from armbt.trials.run import run_trial  # noqa: E402

TREE = "trees/event1.yaml"


class ArmLog:
    """Every trajectory the arm is given and every close, with the backend time, from the run's start."""

    def __init__(self):
        self.moves, self.closes, self.looks = [], [], []

    def on_start(self, runner):
        arm, clock, camera = runner.context.backend.arm, runner.context.clock, runner.context.backend.camera
        execute_, close, capture = arm.execute, arm.close_gripper, camera.capture
        self.arm, self.context = arm, runner.context

        def logged_execute(traj):
            execute_(traj)
            self.moves.append((clock.now(), traj))

        def logged_close():
            self.closes.append((clock.now(), arm.gripper_opening()))
            close()

        def logged_capture():
            self.looks.append((clock.now(), execute.in_flight(arm, clock.now())))
            return capture()

        arm.execute, arm.close_gripper, camera.capture = logged_execute, logged_close, logged_capture

    def running_at(self, t):
        """The trajectory being followed at backend time t (the last one started before it), and its start."""
        started = [(t0, traj) for t0, traj in self.moves if t0 <= t + 1e-9]
        return started[-1] if started else (None, None)


def velocity(traj, t):
    dt = 1e-3
    return (traj.sample(t + dt) - traj.sample(t)) / dt


@pytest.fixture(scope="module")
def run_log():
    log = ArmLog()
    summary = run_trial(TREE, scene="event1-l1", seed=0, handle_sigint=False, hooks=[log])
    return summary, log


@pytest.mark.sim
def test_a_pickup_hands_its_lift_to_the_place_without_a_stop_or_a_jolt(run_log):
    summary, log = run_log
    assert summary["success"], summary["failures"]
    taken_over = 0
    for (t0, prev), (t1, new) in zip(log.moves, log.moves[1:]):
        into = t1 - t0
        if into >= prev.duration - 1e-9:
            continue  # the arm had arrived: a move from rest
        taken_over += 1
        # the new trajectory starts where the old one was, at the speed it had: no jump, no stop
        np.testing.assert_allclose(new.positions[0], prev.sample(into), atol=2e-3)
        np.testing.assert_allclose(velocity(new, 0.0), velocity(prev, into), atol=0.05)
        assert np.abs(velocity(prev, into)).max() > 0.05  # it was taken over moving
    assert taken_over >= 3  # each of the three blocks' lift into its place


@pytest.mark.sim
def test_a_grasp_starts_closing_before_the_arm_arrives_and_leaves_the_margin_until_it_does(run_log):
    summary, log = run_log
    early = 0
    for t, opening in log.closes:
        t0, traj = log.running_at(t)
        left = t0 + traj.duration - t  # of the approach, when the close began
        if left <= 1e-9:
            continue
        early += 1
        at_arrival = opening - 2 * SimArm.finger_speed * left
        # event 1 level 1 is large blocks: 38 mm +- the twin's size spread
        assert at_arrival >= 0.038 + execute.CLOSE_MARGIN - 0.002
    assert early == 3
    assert summary["unintended_contacts"] == 0 and summary["score"] == summary["max_score"]


@pytest.mark.sim
def test_an_arm_whose_finger_speed_is_unknown_closes_only_on_arrival(monkeypatch):
    monkeypatch.setattr(SimArm, "finger_speed", None)
    log = ArmLog()
    summary = run_trial(TREE, scene="event1-l1", seed=0, handle_sigint=False, hooks=[log])
    assert summary["success"], summary["failures"]
    assert len(log.closes) == 3
    for t, _ in log.closes:
        t0, traj = log.running_at(t)
        assert t >= t0 + traj.duration - 1e-9


@pytest.mark.sim
def test_a_look_taken_while_the_arm_finishes_its_move_sees_an_arm_out_of_the_view(run_log):
    summary, log = run_log
    camera = camera_centre(log.context.blackboard.get("camera_extrinsics"))
    blocks = summary_blocks(log)
    in_flight = [(t, f) for t, f in log.looks if f is not None]
    assert in_flight  # the looks after a place do not wait for the arm to stop
    for t, flight in in_flight:
        for s in np.arange(t - sight.FRAME_AGE, flight.end, 0.005):
            q = flight.trajectory.sample(s - flight.started)
            assert not hides_any(log.arm.model, q, camera, blocks)


def summary_blocks(log):
    from armbt.planning import layout

    return [layout.as_block(b) for b in log.context.blackboard.get("blocks_at_start")]


@pytest.mark.sim
def test_a_smaller_close_margin_starts_the_close_sooner(run_log):
    _, default = run_log
    log = ArmLog()
    summary = run_trial(TREE, scene="event1-l1", seed=0, handle_sigint=False, hooks=[log],
                        params={"close_margin": 0.0})
    assert summary["success"], summary["failures"]

    def lead(log_):
        return [log_.running_at(t)[0] + log_.running_at(t)[1].duration - t for t, _ in log_.closes]

    # 16 mm less of finger travel before the arm arrives: 8 mm per finger at the twin's finger speed sooner
    sooner = np.array(lead(log)) - np.array(lead(default))
    assert sooner == pytest.approx(0.008 / SimArm.finger_speed, abs=0.01)
