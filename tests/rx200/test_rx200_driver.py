"""The rx200 driver against the emulated bus through a pty: start-up, mapping, motion, safety."""

import math
import time

import numpy as np
import pytest
from rx200_helpers import ManualClock, line, wait_still

from armbt.drivers.dynamixel_emulator import (
    DRIVE_MODE,
    GOAL_POSITION,
    MODEL_XL430_W250,
    MODEL_XM430_W350,
    RX200_SERVOS,
    SECONDARY_ID,
    Emulator,
)
from armbt.drivers.rx200 import RX200Arm, UnsafeMotion, check_latency_timer
from armbt.errors import ArmbtError


def test_ping_and_models(arm, emu):
    assert arm.models == {1: 1060, 2: 1020, 3: 1020, 4: 1020, 5: 1060, 6: 1060, 7: 1060}
    assert emu.stats["ping"] == 7
    np.testing.assert_allclose(arm.joint_positions(), 0.0, atol=1e-9)


def test_other_x_series_model_is_accepted_and_named(patient_bus):
    # some course arms carry XM430s where the vendor ships XL430s (and the reverse): same control table
    servos = dict(RX200_SERVOS)
    servos[4] = ("elbow", MODEL_XL430_W250)
    servos[5] = ("wrist_angle", MODEL_XM430_W350)
    said = []
    with Emulator(servos=servos) as emu:
        arm = RX200Arm(emu.port, warn=said.append)
        try:
            assert arm.models[4] == MODEL_XL430_W250 and arm.models[5] == MODEL_XM430_W350
            assert any("servo 4 (elbow) is an XL430-W250 (the calibration says XM430-W350)" in m for m in said)
            assert any("servo 5 (wrist_angle) is an XM430-W350" in m for m in said)
        finally:
            arm.close()


def test_wrong_model_is_named(patient_bus):
    servos = dict(RX200_SERVOS)
    servos[4] = ("elbow", 1200)  # an XL330: a 5 V servo on a 12 V bus
    with Emulator(servos=servos) as emu:
        with pytest.raises(ArmbtError, match=r"servo 4 \(elbow\) is model 1200 \(XL330-M288\), not a 12 V X-series"):
            RX200Arm(emu.port, warn=lambda m: None)


def test_missing_servo_is_named():
    servos = {k: v for k, v in RX200_SERVOS.items() if k != 6}
    with Emulator(servos=servos) as emu:
        with pytest.raises(ArmbtError, match=r"no answer .* servo\(s\) 6 \(wrist_rotate\)"):
            RX200Arm(emu.port, warn=lambda m: None, retries=0)


def test_missing_port_is_one_clear_error(tmp_path):
    with pytest.raises(ArmbtError, match="does not exist"):
        RX200Arm(str(tmp_path / "ttyUSB9"))


def test_latency_timer_warning_with_fix(tmp_path, emu):
    dev = tmp_path / "sys" / "ttyUSB0"
    dev.mkdir(parents=True)
    (dev / "latency_timer").write_text("16\n")
    link = tmp_path / "ttyUSB0"
    link.symlink_to(tmp_path / "ttyUSB0-real")
    msg = check_latency_timer(str(tmp_path / "ttyUSB0-real"), str(tmp_path / "sys"))
    assert msg is None  # different device name: nothing to check
    (tmp_path / "sys" / "ttyUSB0-real").mkdir()
    (tmp_path / "sys" / "ttyUSB0-real" / "latency_timer").write_text("16")
    msg = check_latency_timer(str(link), str(tmp_path / "sys"))
    assert "16 ms" in msg and "echo 1 | sudo tee" in msg
    (tmp_path / "sys" / "ttyUSB0-real" / "latency_timer").write_text("1")
    assert check_latency_timer(str(link), str(tmp_path / "sys")) is None
    assert check_latency_timer(emu.port) is None  # a pty has no latency timer


def test_setup_configures_shadow_and_modes(arm, emu):
    assert emu.servos[3].table[DRIVE_MODE] == 5  # time-based + reverse
    assert emu.servos[3].table[SECONDARY_ID] == 2
    for i in (1, 2, 4, 5, 6):
        assert emu.servos[i].table[DRIVE_MODE] == 4
    assert emu.servos[7].table[11] == 16  # PWM mode
    assert all(not s.torque for s in emu.servos.values())  # torque waits for the first motion


def test_sync_round_trip_with_signs(arm, emu):
    q0 = arm.joint_positions()
    q1 = np.array([0.5, 0.3, 0.4, -0.3, 0.6])
    arm.execute(line(q0, q1, 0.8))
    wait_still(arm)
    np.testing.assert_allclose(arm.joint_positions(), q1, atol=3 * 2 * math.pi / 4096)
    ticks = {i: emu.servos[i].get(GOAL_POSITION, 4) for i in range(1, 7)}
    k = 4096 / (2 * math.pi)
    assert ticks[1] == round(2048 + 0.5 * k) and ticks[2] == round(2048 + 0.3 * k)
    assert ticks[4] == round(2048 - 0.4 * k)  # elbow: sign -1
    assert ticks[5] == round(2048 + 0.3 * k)  # wrist_angle: sign -1
    # the shadow mirrors the shoulder on the shaft, reports the same in its (reversed) frame, no fight
    assert emu.present(3) == emu.present(2)
    assert emu.servos[3].table[70] == 0 and emu.servos[3].torque
    assert arm.counters["gave_up"] == 0


def test_motion_takes_its_time_and_joints_arrive_together(clocked):
    emu, arm, clock = clocked
    q0 = arm.joint_positions()
    q1 = q0 + np.array([0.6, 0.0, 0.3, 0.0, -0.6])
    arm.execute(line(q0, q1, 1.0))
    clock.run(arm, 0.5)
    mid = arm.joint_positions()
    frac = (mid - q0)[[0, 2, 4]] / (q1 - q0)[[0, 2, 4]]
    assert np.all((frac > 0.3) & (frac < 0.7)), frac
    assert np.ptp(frac) < 0.05  # together
    clock.run(arm, 1.0)
    assert not arm.is_moving()
    np.testing.assert_allclose(arm.joint_positions(), q1, atol=0.01)


@pytest.mark.parametrize("bad, why", [
    (np.radians([0, 0, 120, 0, 0]), "outside its limits"),      # elbow limit +108
    (np.radians([0, 120, 0, 0, 0]), "outside its limits"),      # shoulder +113
    (np.radians([-190, 0, 0, 0, 0]), "outside its limits"),
])
def test_limits_refused_nothing_sent(arm, emu, packets, bad, why):
    before = packets(emu)
    q0 = np.zeros(5)
    with pytest.raises(UnsafeMotion, match=why):
        arm.execute(line(q0, bad, 5.0))
    assert packets(emu) == before  # not even a read


def test_over_velocity_refused_nothing_sent(arm, emu, packets):
    before = packets(emu)
    with pytest.raises(UnsafeMotion, match="rad/s"):
        arm.execute(line(np.zeros(5), [0, 0, 0, 0, 1.5], 0.2))
    assert packets(emu) == before


def test_below_board_refused_nothing_sent(arm, emu, packets):
    before = packets(emu)
    # shoulder forward, elbow down, wrist down: the gripper point goes through the board
    target = np.array([0.0, 1.2, -0.3, -1.3, 0.0])
    with pytest.raises(UnsafeMotion, match="below the board"):
        arm.execute(line(np.zeros(5), target, 4.0))
    assert packets(emu) == before
    assert not any(s.torque for s in emu.servos.values())


def test_far_start_refused(arm, emu):
    writes = emu.count("write", "sync_write")
    with pytest.raises(UnsafeMotion, match="starts"):
        arm.execute(line(np.array([0.5, 0, 0, 0, 0]), np.array([0.6, 0, 0, 0, 0]), 1.0))
    assert emu.count("write", "sync_write") == writes


def test_gripper_holding_from_position(arm, emu):
    arm.close_gripper()
    wait_still(arm)
    assert arm.gripper_opening() == pytest.approx(0.030, abs=1e-3)
    assert not arm.is_holding()  # closed on nothing
    arm.open_gripper()
    wait_still(arm)
    assert arm.gripper_opening() == pytest.approx(0.074, abs=1e-3)
    assert not arm.is_holding()
    emu.place_object(1536 + 8 / 44 * 1024)  # a 38 mm block
    arm.close_gripper()
    wait_still(arm)
    assert arm.gripper_opening() == pytest.approx(0.038, abs=1e-3)
    assert arm.is_holding()


def test_torque_off_for_teaching_reads_hand_moves(arm, emu):
    arm.set_torque(True)
    arm.set_torque(False)
    assert not any(emu.servos[i].torque for i in range(1, 7))
    emu.move_by_hand(4, 2048 - 512)  # elbow servo turned by hand: model elbow +pi/4
    emu.move_by_hand(2, 2048 + 256)
    q = arm.joint_positions()
    np.testing.assert_allclose(q[[1, 2]], [math.pi / 8, math.pi / 4], atol=1e-9)


def test_halt_during_motion_holds(clocked):
    emu, arm, clock = clocked
    q0 = arm.joint_positions()
    q1 = q0 + np.array([1.0, 0.0, 0.5, 0.0, 1.0])
    arm.execute(line(q0, q1, 2.0))
    clock.run(arm, 0.5)
    arm.halt()
    clock.run(arm, 0.3)
    p1 = np.array([emu.present(i) for i in range(1, 7)])
    clock.run(arm, 0.4)
    p2 = np.array([emu.present(i) for i in range(1, 7)])
    assert np.all(np.abs(p2 - p1) <= 1), "servos kept moving after halt"
    assert all(emu.servos[i].torque for i in range(1, 8) if i != 7) and emu.servos[3].torque
    q = arm.joint_positions()
    assert 0.15 < q[0] < 0.5  # stopped part way, not at the goal
    clock.run(arm, 1.0)  # past the settle window after the stop ramp
    assert not arm.is_moving()


def test_a_held_block_rocking_the_fingers_is_still_held(arm, emu, monkeypatch):
    # as the arm stops after a lift, the held block rocks the fingers: their velocity passes the moving
    # threshold while the opening stays put: that is no "grasp missed", the block is still carried
    emu.place_object(1536 + 8 / 44 * 1024)  # a 38 mm block
    arm.close_gripper()
    wait_still(arm)
    step_pwm = emu._step_pwm

    def rocking(s, dt):
        step_pwm(s, dt)
        if s.dxl_id == emu.gripper_id:
            s.position = emu.object_tick + 3.0 * math.sin(2 * math.pi * 5.0 * time.monotonic())

    monkeypatch.setattr(emu, "_step_pwm", rocking)
    time.sleep(0.1)
    assert arm.is_holding()
    emu.place_object(None)  # the block slips out: the fingers close on nothing
    monkeypatch.setattr(emu, "_step_pwm", step_pwm)
    wait_still(arm)
    assert not arm.is_holding()


def test_a_trajectory_taking_over_a_moving_arm_starts_at_the_command_not_at_the_lagging_joints(patient_bus):
    # servos that follow 60 ms late: at 2.7 rad/s the joints are ~0.16 rad behind the command, more than the
    # start tolerance -- a plan that continues the command (a skill handing its move to the next) must pass,
    # one that jumps away from the command must not. Emulator and driver share a clock the test advances, so
    # the instant the command is sampled at and the lag are the same however loaded the machine is.
    clock = ManualClock()
    with Emulator(tau=0.06, clock=clock) as emu:
        arm = RX200Arm(emu.port, warn=lambda m: None, clock=clock)
        try:
            first = line(np.zeros(5), np.array([1.2, 0, 0, 0, 0]), 0.45)
            started = clock()
            arm.execute(first)
            clock.run(arm, 0.2)
            commanded = first.sample(clock() - started)
            lag = commanded[0] - arm.joint_positions()[0]
            assert 0.1 < lag < 0.25  # the joints lag by more than the tolerance (~tau x speed)
            with pytest.raises(UnsafeMotion, match="starts"):
                arm.execute(line(commanded + [0.15, 0, 0, 0, 0], np.array([1.2, 0, 0, 0, 0]), 0.5))
            arm.execute(line(commanded, np.array([1.2, 0, 0, 0, 0]), 0.3))
            clock.run(arm, 1.5)
            assert not arm.is_moving()
            assert arm.joint_positions()[0] == pytest.approx(1.2, abs=0.01)
        finally:
            arm.close()


def test_the_finger_speed_a_grasp_is_timed_by_is_never_below_the_fingers_real_speed(arm, emu):
    # the calibration's stroke (1024 ticks for 44 mm) at the XL430's no-load 61 rpm, full PWM, per finger
    assert arm.finger_speed == pytest.approx(61 / 60 * 4096 * 0.044 / 1024 / 2)
    # the emulated fingers at the PWM the driver grasps with are slower: a close timed by it starts late
    g = arm.cal.gripper
    emulated = emu.gripper_speed * float(g["pwm"]) / 885 * 0.044 / 1024 / 2
    assert emulated < arm.finger_speed
    # and the twin's behind `armbt emulate --twin` (its finger motors' cap at the nominal grasp PWM)
    from armbt.drivers.sim.arm import GRIPPER_SPEED

    assert GRIPPER_SPEED < arm.finger_speed
    arm.cal.gripper["finger_speed"] = 0.03  # measured on this arm: used as given
    assert arm.finger_speed == 0.03
