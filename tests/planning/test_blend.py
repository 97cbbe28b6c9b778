"""Blended trajectories (trajectory.blend) and the plan executor's stretches (skills.execute)."""

import math

import numpy as np
import pytest

from armbt.drivers.base import ManualClock
from armbt.kinematics import fk, solve
from armbt.model import ArmModel
from armbt.planning.plans import Step
from armbt.planning.trajectory import blend, line, move, peak_rates, ramp_times
from armbt.skills.execute import PlanExecution

MODEL = ArmModel.rx200()
V, A = MODEL.velocity_limits, MODEL.accel_limits


def _passes(traj, q, tol=1e-6) -> float:
    """Closest approach (max-joint distance, rad) of the trajectory's samples to ``q``."""
    return float(np.abs(traj.positions - q).max(axis=1).min())


def _velocity(traj):
    return np.diff(traj.positions, axis=0) / np.diff(traj.times)[:, None]


# via points whose every joint keeps its direction: these blend
MONOTONE = [np.zeros(5), np.array([0.8, 0.3, -0.2, 0.1, 0.0]), np.array([1.6, 0.5, -0.5, 0.3, 0.2]),
            np.array([2.0, 0.9, -0.6, 0.6, 0.4])]


def test_a_blend_through_monotone_via_points_is_faster_and_within_every_joint_limit():
    segs = [move(MODEL, a, b) for a, b in zip(MONOTONE[:-1], MONOTONE[1:])]
    traj, ends = blend(MODEL, segs)
    stop_and_go = sum(s.duration for s in segs)
    assert traj.duration < stop_and_go - 0.2  # two stops saved
    v, a = peak_rates(traj)
    assert np.all(v <= V * 1.02) and np.all(a <= A * 1.02)
    np.testing.assert_allclose(traj.positions[0], MONOTONE[0])
    np.testing.assert_allclose(traj.final, MONOTONE[-1], atol=1e-9)
    assert ends == sorted(ends) and abs(ends[-1] - traj.duration) < 1e-9


def test_a_blend_is_continuous_in_position_and_velocity():
    segs = [move(MODEL, a, b) for a, b in zip(MONOTONE[:-1], MONOTONE[1:])]
    traj, _ = blend(MODEL, segs)
    dt = np.diff(traj.times)
    assert dt.max() <= 1 / 240 + 1e-9
    v = _velocity(traj)
    # no velocity jump larger than one sample of full acceleration (plus round-off)
    assert np.all(np.abs(np.diff(v, axis=0)) <= A * dt.max() * 1.05)
    # the arm really does not stop at the via points: its speed there stays well above zero
    for q in MONOTONE[1:-1]:
        k = int(np.argmin(np.abs(traj.positions - q).max(axis=1)))
        assert np.abs(v[min(k, len(v) - 1)]).max() > 0.5


def test_a_blend_passes_near_its_via_points():
    segs = [move(MODEL, a, b) for a, b in zip(MONOTONE[:-1], MONOTONE[1:])]
    traj, _ = blend(MODEL, segs)
    for q in MONOTONE[1:-1]:
        assert _passes(traj, q) < 0.15  # corners are cut, by less than the ramps cover


def test_a_junction_where_a_joint_turns_back_too_hard_stops_instead():
    # joint 0 goes +1 then -1 at full acceleration: overlapping the ramps would double its acceleration
    q0, q1, q2 = np.zeros(5), np.array([1.0, 0, 0, 0, 0]), np.zeros(5)
    segs = [move(MODEL, q0, q1), move(MODEL, q1, q2)]
    traj, _ = blend(MODEL, segs)
    assert traj.duration >= segs[0].duration + segs[1].duration - 1e-9
    assert _passes(traj, q1) < 1e-9  # it is exactly there, stopped
    v, a = peak_rates(traj)
    assert np.all(a <= A * 1.02)


def test_may_blend_false_keeps_the_stop():
    segs = [move(MODEL, a, b) for a, b in zip(MONOTONE[:-1], MONOTONE[1:])]
    traj, _ = blend(MODEL, segs, [True, False])
    assert _passes(traj, MONOTONE[2]) < 1e-9
    assert _passes(traj, MONOTONE[1]) > 1e-3
    free, _ = blend(MODEL, segs)
    assert traj.duration > free.duration


def test_ramp_times_of_a_trapezoid_are_its_accel_time():
    traj = move(MODEL, np.zeros(5), np.array([2.0, 0, 0, 0, 0]))
    t_in, t_out = ramp_times(traj, MODEL)
    assert t_in == pytest.approx(0.25, abs=0.01) and t_out == pytest.approx(0.25, abs=0.01)


def test_a_joint_move_blended_into_a_straight_line_stays_within_limits():
    q_hop = solve(MODEL, (0.0, 0.25, 0.15), [-math.pi / 2])
    q_app = solve(MODEL, (0.05, 0.25, 0.08), [-math.pi / 2])
    segs = [move(MODEL, np.zeros(5), q_hop), move(MODEL, q_hop, q_app),
            line(MODEL, q_app, (0.05, 0.25, 0.03), speed=0.4, accel=2.0)]
    traj, _ = blend(MODEL, segs, [True, False])
    v, a = peak_rates(traj)
    assert np.all(v <= V * 1.02) and np.all(a <= np.maximum(A, peak_rates(segs[2])[1]) * 1.02)
    np.testing.assert_allclose(fk(MODEL, traj.final)[:3, 3], (0.05, 0.25, 0.03), atol=1e-4)


class _FakeArm:
    """Follows trajectories instantly in backend time (enough for the executor's bookkeeping)."""

    def __init__(self, clock, opening=MODEL.gripper_max):
        self.model, self.clock = MODEL, clock
        self.q = np.zeros(5)
        self.opening = opening
        self.executed, self.gripper_commands = [], []
        self.until = 0.0

    def joint_positions(self):
        return self.q.copy()

    def execute(self, traj):
        self.executed.append(traj)
        self.q = traj.final.copy()
        self.until = self.clock.now() + traj.duration

    def is_moving(self):
        return self.clock.now() < self.until

    def gripper_opening(self):
        return self.opening

    def is_holding(self):
        return False

    def open_gripper(self):
        self.gripper_commands.append(("open", self.clock.now()))
        self.opening = MODEL.gripper_max

    def close_gripper(self):
        self.gripper_commands.append(("close", self.clock.now()))
        self.opening = 0.04

    def halt(self):
        pass


def _run(execution, clock, period=0.05, limit=20.0):
    execution.start()
    while execution.poll() is None and clock.now() < limit:
        clock.advance(period)
    return clock.now()


def test_steps_up_to_a_gripper_action_are_one_trajectory_and_open_fingers_are_not_waited_for():
    clock = ManualClock()
    arm = _FakeArm(clock)
    steps = [Step("approach", MONOTONE[1], gripper="open"), Step("hop", MONOTONE[2], blend=True),
             Step("grasp", MONOTONE[3], gripper="close", settle=0.1), Step("lift", MONOTONE[2])]
    ex = PlanExecution(arm, clock, steps)
    _run(ex, clock)
    # the open is a no-op (already open), so approach..grasp is one trajectory, lift another
    assert len(arm.executed) == 2
    assert [c[0] for c in arm.gripper_commands] == ["close"]
    np.testing.assert_allclose(arm.executed[0].final, MONOTONE[3])
    assert ex.index == len(steps)


def test_closed_fingers_open_on_the_way_and_a_stop_index_ends_the_stretch():
    clock = ManualClock()
    arm = _FakeArm(clock, opening=0.03)
    steps = [Step("approach", MONOTONE[1], gripper="open"), Step("a", MONOTONE[2]), Step("b", MONOTONE[3])]
    ex = PlanExecution(arm, clock, steps, stops=(1,))
    _run(ex, clock)
    assert arm.gripper_commands[0] == ("open", 0.0)  # commanded as the first motion started
    assert len(arm.executed) == 3  # approach (its open ends a stretch), a (a stop), b


def test_a_blended_pick_passes_the_real_arms_safety_check():
    from armbt.drivers.safety import SafetyLimits, check_motion
    from armbt.planning import recipes
    from armbt.planning.trajectory import step_trajectory
    from armbt.skills.base import named_pose

    block = {"colour": "red", "size": "large", "position": [0.10, 0.25, 0.038]}
    pick = recipes.plan_pickup(MODEL, block, "adaptive", start_q=named_pose(MODEL, "park"))
    place = recipes.plan_place(MODEL, (0.15, -0.10, 0.0), held=pick.held, strategy="adaptive", start_q=pick.end_q)
    recipes.blend_where_clear(MODEL, place, [])
    assert place.steps[0].blend > 0  # the approach above the free slot is passed at speed
    q, segs = place.start_q, []
    for step in place.steps[:2]:  # approach, descend: one stretch
        segs.append(step_trajectory(MODEL, q, step))
        q = step.q
    traj, _ = blend(MODEL, segs, [place.steps[0].blend])
    check_motion(MODEL, SafetyLimits(), traj)  # raises UnsafeMotion if a joint turned too fast
    assert traj.duration < sum(s.duration for s in segs)


def test_accel_scale_shortens_a_move_and_raises_its_acceleration_by_that_factor():
    q1 = np.array([1.0, 0.4, -0.3, 0.2, 0.0])
    base, hard = move(MODEL, np.zeros(5), q1), move(MODEL, np.zeros(5), q1, accel_scale=4.0)
    assert hard.duration < base.duration
    assert peak_rates(hard)[1].max() == pytest.approx(4 * peak_rates(base)[1].max(), rel=0.05)
    assert np.all(peak_rates(hard)[0] <= V * 1.02)  # the speed limit stays


def test_a_release_with_nothing_left_between_the_fingers_fails_instead_of_opening():
    # a block knocked out of the fingers on the way would otherwise be "placed" by opening an empty hand, and
    # the run would end SUCCESS without it
    from armbt.errors import ArmbtError

    clock = ManualClock()
    arm = _FakeArm(clock, opening=0.01)  # closed on nothing
    steps = [Step("approach", MONOTONE[1], holding=True), Step("release", MONOTONE[2], gripper="open", holding=True)]
    ex = PlanExecution(arm, clock, steps)
    with pytest.raises(ArmbtError, match="no longer in the fingers"):
        _run(ex, clock)
    assert arm.gripper_commands == []  # the hand was not opened
    arm = _FakeArm(clock, opening=0.038)
    arm.is_holding = lambda: True
    ex = PlanExecution(arm, clock, steps)
    _run(ex, clock)
    assert [c[0] for c in arm.gripper_commands] == ["open"] and ex.index == len(steps)


def test_a_reading_a_hair_beyond_a_joint_limit_starts_the_next_move_at_the_limit():
    # a wrist rotate commanded to +180 deg reads 180.1 through its encoder error: every move from the reading
    # would be refused (outside the limits)
    clock = ManualClock()
    arm = _FakeArm(clock)
    arm.q = np.array([0.0, 0.0, 0.0, 0.0, MODEL.joint_limits[4, 1] + 0.002])
    ex = PlanExecution(arm, clock, [Step("back", np.zeros(5))])
    _run(ex, clock)
    first = arm.executed[0].positions[0]
    assert first[4] == MODEL.joint_limits[4, 1]
    assert np.all(arm.executed[0].positions[:, 4] <= MODEL.joint_limits[4, 1])
