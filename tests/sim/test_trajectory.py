"""Trajectory generator: synchronised trapezoids within limits, vendor times checked, straight lines via IK."""

import math

import numpy as np
import pytest

from armbt.errors import ArmbtError, Unreachable
from armbt.kinematics import fk, solve
from armbt.model import ArmModel
from armbt.planning.trajectory import line, move, peak_rates, profile_times, through

MODEL = ArmModel.rx200()


@pytest.mark.parametrize("delta", [[1.0, 0.5, -0.3, 0.2, 0.0], [0.05, 0.0, 0.0, 0.0, -0.02], [3.0, 0, 0, 0, 0]])
def test_move_respects_limits_and_all_joints_arrive_together(delta):
    q0 = np.zeros(5)
    tr = move(MODEL, q0, delta)
    v, a = peak_rates(tr)
    assert np.all(v <= MODEL.velocity_limits * (1 + 1e-9))
    assert np.all(a <= MODEL.accel_limits * (1 + 1e-6))
    assert np.allclose(tr.final, delta) and np.allclose(tr.positions[0], q0)
    # all joints share one normalised profile: the fraction done is the same for every moving joint
    moving = np.abs(np.asarray(delta)) > 0
    frac = (tr.positions[:, moving] - q0[moving]) / np.asarray(delta)[moving]
    assert np.allclose(frac, frac[:, :1])
    # and it is the fastest such profile: the limiting joint reaches its velocity or accel limit
    assert max(np.max(v / MODEL.velocity_limits), np.max(a / MODEL.accel_limits)) > 0.97


def test_profile_times_cases():
    T, ta = profile_times([math.pi], [math.pi], [4 * math.pi])  # trapezoid: 1 s at cap + 0.25 s ramp
    assert (T, ta) == pytest.approx((1.25, 0.25))
    T, ta = profile_times([0.01], [math.pi], [4 * math.pi])  # triangle
    assert ta == pytest.approx(T / 2) and T == pytest.approx(2 * math.sqrt(0.01 / (4 * math.pi)))


def test_vendor_times_are_checked_and_refused_when_too_fast():
    tr = move(MODEL, np.zeros(5), [1, 0, 0, 0, 0], moving_time=2.0, accel_time=0.5)
    assert tr.duration == pytest.approx(2.0)
    with pytest.raises(ArmbtError, match="waist"):
        move(MODEL, np.zeros(5), [1, 0, 0, 0, 0], moving_time=0.2)
    with pytest.raises(ArmbtError, match="half"):
        move(MODEL, np.zeros(5), [1, 0, 0, 0, 0], moving_time=2.0, accel_time=1.5)
    with pytest.raises(ArmbtError, match="outside"):
        move(MODEL, np.zeros(5), [0, 0, 3.0, 0, 0])


def test_through_chains_waypoints():
    wps = [np.zeros(5), [0.5, 0, 0, 0, 0], [0.5, 0.3, -0.2, 0, 0]]
    tr = through(MODEL, wps)
    assert np.allclose(tr.final, wps[-1])
    assert np.any(np.all(np.isclose(tr.positions, wps[1]), axis=1))  # stops at the middle waypoint


def test_line_is_straight_and_within_limits():
    q0 = solve(MODEL, (0.2, 0.2, 0.15), [-math.pi / 2])
    end = np.array([-0.15, 0.25, 0.05])
    tr = line(MODEL, q0, end, speed=0.5, accel=2.0)
    p0 = fk(MODEL, q0)[:3, 3]
    u = (end - p0) / np.linalg.norm(end - p0)
    for q in tr.positions[::10]:
        T = fk(MODEL, q)
        d = T[:3, 3] - p0
        assert np.linalg.norm(d - (d @ u) * u) < 2e-4  # off the line by < 0.2 mm
        assert T[2, 1] == pytest.approx(-1.0, abs=1e-6)  # gripper stays pointing down
    assert np.allclose(fk(MODEL, tr.final)[:3, 3], end, atol=1e-9)
    v, _ = peak_rates(tr)
    assert np.all(v <= MODEL.velocity_limits * (1 + 1e-9))


def test_line_out_of_reach_runs_nothing():
    q0 = solve(MODEL, (0.0, 0.2, 0.15), [-math.pi / 2])
    with pytest.raises(Unreachable, match="nothing moved"):
        line(MODEL, q0, (0.0, 0.6, 0.15))


def test_a_slower_move_scales_acceleration_by_speed_squared():
    # a short move is acceleration-bound: at half speed its peak acceleration is a quarter of the limit
    tr = move(MODEL, np.zeros(5), [0.05, 0, 0, 0, 0], speed=0.5)
    _, a = peak_rates(tr)
    assert a[0] <= 0.25 * MODEL.accel_limits[0] * 1.01
    assert a[0] >= 0.25 * MODEL.accel_limits[0] * 0.9  # and it is used: still the fastest such profile


def test_a_move_ends_at_its_moving_time_on_the_sample_grid():
    tr = move(MODEL, np.zeros(5), [1, 0, 0, 0, 0], moving_time=2.0, accel_time=0.5, dt=0.01)
    assert tr.times[-1] == pytest.approx(2.0) and len(tr.times) == 201
    assert np.allclose(np.diff(tr.times), 0.01)


def test_a_fast_line_is_slowed_to_the_joint_limits():
    # asked for 2 m/s and 10 m/s^2 past the base: the joints cannot, so the whole line slows down
    q0 = solve(MODEL, (0.25, 0.05, 0.10), [-math.pi / 2])
    tr = line(MODEL, q0, (-0.25, 0.05, 0.10), speed=2.0, accel=10.0)
    v, _ = peak_rates(tr)
    assert np.all(v <= MODEL.velocity_limits * 1.02)
    assert np.max(v / MODEL.velocity_limits) > 0.9  # slowed just enough: the waist is at its limit


def test_a_line_points_straight_down_by_default_and_starts_where_the_arm_is():
    # q0 has the gripper tilted (psi = -60 deg): the line's vertical first pose is reached by a joint move
    q0 = solve(MODEL, (0.0, 0.25, 0.12), [-math.pi / 3])
    tr = line(MODEL, q0, (0.05, 0.25, 0.08))
    assert np.allclose(tr.positions[0], q0)
    assert np.abs(np.diff(tr.positions, axis=0)).max() < 0.05  # continuous: no jump to the line's start
    for q in tr.positions[-20:]:
        assert fk(MODEL, q)[2, 1] == pytest.approx(-1.0, abs=1e-6)


def test_vendor_times_20_percent_too_fast_are_refused():
    # 2 rad in 0.85 s with 0.32 s ramps: 3.77 rad/s peak (1.2 x the pi rad/s cap), acceleration within limits
    with pytest.raises(ArmbtError, match=r"waist joint's limits \(3.77 rad/s of 3.14"):
        move(MODEL, np.zeros(5), [2.0, 0, 0, 0, 0], moving_time=0.85, accel_time=0.32)


def test_a_vertical_line_keeps_the_fingers_world_yaw_as_the_waist_turns():
    q0 = solve(MODEL, (0.20, 0.20, 0.10), [-math.pi / 2], block_yaw=0.3)
    tr = line(MODEL, q0, (-0.20, 0.20, 0.10))
    R0 = fk(MODEL, q0)[:3, :3]
    yaw0 = math.atan2(R0[1, 0], R0[0, 0])
    assert abs(tr.final[0] - q0[0]) > 1.0  # the waist turned a lot
    for q in tr.positions[::20]:
        R = fk(MODEL, q)[:3, :3]
        assert abs(math.remainder(math.atan2(R[1, 0], R[0, 0]) - yaw0, math.pi)) < 1e-6


def test_a_line_at_another_psi_keeps_the_wrist_roll():
    q0 = solve(MODEL, (0.0, 0.30, 0.15), [0.0])
    q0[4] = 0.3
    tr = line(MODEL, q0, (0.0, 0.30, 0.08), psi=0.0)
    assert np.allclose(tr.positions[:, 4], 0.3)
    assert np.allclose(fk(MODEL, tr.final)[:3, 3], (0.0, 0.30, 0.08), atol=1e-9)


def test_a_hard_acceleration_request_is_slowed_to_the_joint_limits():
    # straight down in front of the arm (smooth joint paths) at 100 m/s^2: only the joints' limits bound it
    q0 = solve(MODEL, (0.0, 0.25, 0.15), [-math.pi / 2])
    tr = line(MODEL, q0, (0.0, 0.25, 0.05), speed=0.3, accel=100.0)
    _, a = peak_rates(tr)
    assert np.all(a <= MODEL.accel_limits * 1.10)
