"""The driver's behaviour a powered RX200 needs, each against the emulated bus."""

import math
import re
import subprocess
import time

import numpy as np
import pytest
from rx200_helpers import ManualClock, line, patient_cli_command, wait_still

from armbt.drivers.dynamixel_emulator import (
    DRIVE_MODE,
    GOAL_POSITION,
    GOAL_PWM,
    MAX_POSITION_LIMIT,
    MIN_POSITION_LIMIT,
    OPERATING_MODE,
    PWM_LIMIT,
    TORQUE_ENABLE,
    VELOCITY_LIMIT,
    Emulator,
)
from armbt.drivers.rx200 import Bus, Calibration, RX200Arm, ServoSilent, UnsafeMotion, configure_servos
from armbt.drivers.safety import SafetyLimits, check_motion
from armbt.errors import ArmbtError
from armbt.model import ArmModel

NAMED_POSES = ArmModel.rx200().named_poses

TICK = 2 * math.pi / 4096


def powered(emu, drive_mode=None):
    """Every servo torqued as a running arm's are; optionally with a drive mode armbt does not use."""
    with emu.lock:
        for s in emu.servos.values():
            if drive_mode is not None:
                s.put(DRIVE_MODE, 1, drive_mode)
            s.put(TORQUE_ENABLE, 1, 1)


def at_sleep_pose():
    """The arm resting at its sleep pose, on a clock that stands still: a torqued shadow in drive mode 0
    strains against its master and latches an overload after 0.3 s of its time, which a loaded host would
    otherwise let pass between two lines of a test."""
    cal = Calibration.load()
    ticks = cal.to_ticks(NAMED_POSES["sleep"])
    return Emulator(initial_ticks={j.dxl_id: t for j, t in zip(cal.joints, ticks)}, clock=ManualClock())


# -- 1: no torque cut on a powered arm ------------------------------------------------------------------
def test_startup_never_turns_torque_off_on_a_powered_arm():
    with Emulator(gravity={2: 1000.0, 4: 3000.0, 5: 3000.0}) as emu:  # limp, the arm would fall
        powered(emu, drive_mode=0)  # velocity-based profile: armbt needs time-based
        with pytest.raises(ArmbtError, match=r"torque is on.*servo 1 \(waist\): drive mode 0 \(armbt needs 4\)"
                                             r".*armbt arm configure --port"):
            RX200Arm(emu.port, warn=lambda m: None)
        assert all(s.torque for s in emu.servos.values())
        assert all(s.table[DRIVE_MODE] == 0 for s in emu.servos.values())  # nothing was changed
        time.sleep(0.2)  # a limp shoulder would fall 300 ticks in this time
        assert [emu.present(i) for i in (2, 4, 5)] == [2048, 2048, 2048]  # nothing fell


def test_a_limp_arm_is_configured_at_startup_a_torqued_one_only_warned_about_backstops(emu):
    RX200Arm(emu.port, warn=lambda m: None).close()  # limp: EEPROM written
    assert emu.servos[3].table[DRIVE_MODE] == 5 and emu.servos[7].table[OPERATING_MODE] == 16
    powered(emu)
    with emu.lock:
        emu.servos[2].put(MAX_POSITION_LIMIT, 4, 4095)
    said = []
    arm = RX200Arm(emu.port, warn=said.append)
    arm.close()
    assert all(s.torque for s in emu.servos.values())
    assert emu.servos[2].get(MAX_POSITION_LIMIT, 4) == 4095
    assert any("backstop limits not set (torque is on): servo 2 (shoulder): max position limit 4095" in m
               for m in said)


def test_arm_configure_needs_the_sleep_pose_and_a_yes():
    with at_sleep_pose() as emu:
        powered(emu, drive_mode=0)
        with pytest.raises(ArmbtError, match="not confirmed"):
            configure_servos(emu.port, sleep_pose=NAMED_POSES["sleep"], confirm=lambda q: False, say=lambda m: None)
        assert all(s.torque for s in emu.servos.values())
        with pytest.raises(ArmbtError, match="not at its sleep pose"):
            configure_servos(emu.port, sleep_pose=NAMED_POSES["home"], confirm=lambda q: True, say=lambda m: None)
        assert all(s.torque for s in emu.servos.values())
        asked = []
        assert configure_servos(emu.port, sleep_pose=NAMED_POSES["sleep"], confirm=lambda q: asked.append(q) or True,
                                say=lambda m: None) == 7
        assert "limp" in asked[0]
        assert not any(s.torque for s in emu.servos.values())
        assert [emu.servos[i].table[DRIVE_MODE] for i in range(1, 8)] == [4, 4, 5, 4, 4, 4, 0]
        RX200Arm(emu.port, warn=lambda m: pytest.fail(m)).close()  # configured: starts without a word


def test_arm_configure_cli_with_yes():
    with at_sleep_pose() as emu:
        powered(emu, drive_mode=0)
        p = subprocess.run(patient_cli_command("arm", "configure", "--port", emu.port, "--yes"),
                           capture_output=True, text=True, timeout=60)
        assert p.returncode == 0, p.stderr
        assert "configured 7 servo(s)" in p.stdout and "drive mode 0 (armbt needs 4)" in p.stdout
        assert emu.servos[1].table[DRIVE_MODE] == 4


# -- 2: the gripper's PWM is bounded and released ----------------------------------------------------------
def goal_pwm(emu):
    return emu.servos[7].get(GOAL_PWM, 2, signed=True)


def test_gripper_pwm_limit_set_and_released_at_the_finger_limits(patient_bus, arm, emu):
    assert emu.servos[7].get(PWM_LIMIT, 2) == 350
    arm.open_gripper()
    wait_still(arm)
    assert arm.gripper_opening() == pytest.approx(0.074, abs=1.5e-3)
    assert goal_pwm(emu) == 0  # open at the end stop: not pushing it
    arm.close_gripper()
    wait_still(arm)
    assert goal_pwm(emu) == 0  # closed on nothing
    emu.place_object(1536 + 8 / 44 * 1024)  # a 38 mm block
    arm.open_gripper()
    wait_still(arm)
    arm.close_gripper()
    wait_still(arm)
    assert arm.is_holding() and goal_pwm(emu) == -350  # holds it with the bounded grip


def test_close_releases_the_gripper(patient_bus, arm, emu):
    emu.place_object(1536 + 8 / 44 * 1024)
    arm.close_gripper()
    wait_still(arm)
    assert goal_pwm(emu) == -350
    arm.close()
    assert goal_pwm(emu) == 0


# -- 4: transient status errors and stale replies ---------------------------------------------------------------
def test_crc_error_status_at_startup_and_on_a_gripper_command_is_retried(emu):
    emu.garble(1)  # the first ping arrives damaged: the servo answers "CRC error"
    arm = RX200Arm(emu.port, warn=lambda m: None)
    try:
        assert arm.models[1] == 1060 and arm.counters["status_crc"] == 1
        emu.garble(1)
        arm.open_gripper()
        assert arm.counters["status_crc"] == 2 and goal_pwm(emu) == 350
    finally:
        arm.close()


def test_a_late_reply_is_never_taken_for_a_later_request(arm, emu, impatient):
    emu.delay(0.06, 1)  # beyond the SDK's timeout: the read is retried and answered
    np.testing.assert_allclose(arm.joint_positions(), 0.0)
    emu.move_by_hand(1, 2048 + 500)
    emu.delay(0.025, 1)  # the next reply is slower still: the late one lands while it is awaited
    assert arm.joint_positions()[0] == pytest.approx(500 * TICK)  # fresh, not the first read's late answer
    emu.move_by_hand(1, 2048 + 700)
    assert arm.joint_positions()[0] == pytest.approx(700 * TICK)


def test_replies_older_than_the_last_accepted_are_stale():
    bus = Bus.__new__(Bus)
    bus._ticks = {}
    assert bus._fresh(1, 1000) and bus._fresh(1, 1000) and bus._fresh(1, 1040)
    assert not bus._fresh(1, 1005)  # an answer to an earlier request
    assert bus._fresh(2, 5)  # per servo
    assert bus._fresh(3, 32760) and bus._fresh(3, 4)  # the tick wraps at 32768 ms
    assert not bus._fresh(3, 32700)


# -- 5: tick range, backstop limits, a silent servo, counters, models -----------------------------------------------
def test_plus_180_deg_is_tick_4095_and_the_servo_goes_there(arm, emu):
    cal = Calibration.load()
    assert cal.to_ticks([math.pi, 0, 0, 0, -math.pi]).tolist() == [4095, 2048, 2048, 2048, 0]
    arm.execute(line(arm.joint_positions(), [math.pi, 0, 0, 0, 0], 2.0))
    wait_still(arm)
    assert emu.servos[1].get(GOAL_POSITION, 4) == 4095 and emu.present(1) >= 4094


def test_an_offset_narrows_the_limits_to_the_tick_range():
    cal = Calibration.load()
    cal.joints[0].offset = math.radians(-5.0)  # tick 4096 would be 175 deg
    assert math.degrees(cal.limits[0, 1]) == pytest.approx(175.0, abs=1e-9)
    assert math.degrees(cal.limits[0, 0]) == -180.0
    with pytest.raises(UnsafeMotion, match="waist at 178.0 deg, outside its limits"):
        model = ArmModel.rx200().replace(joint_limits=cal.limits)
        check_motion(model, SafetyLimits(), line(np.zeros(5), np.radians([178, 0, 0, 0, 0]), 4.0))


def test_eeprom_position_and_velocity_limits_are_the_servos_backstop(arm, emu):
    margin = 2.0 / 360 * 4096
    shoulder = [emu.servos[i].get(a, 4) for i in (2, 3) for a in (MIN_POSITION_LIMIT, MAX_POSITION_LIMIT)]
    assert shoulder[0] == round(2048 - (108 / 360 * 4096 + margin)) and shoulder[1] == round(
        2048 + (113 / 360 * 4096 + margin)
    )
    assert shoulder[2:] == shoulder[:2]  # the shadow reports in the master's frame
    # elbow: sign -1, so its model's upper limit (+108 deg) is the servo's minimum
    assert emu.servos[4].get(MIN_POSITION_LIMIT, 4) == round(2048 - (108 / 360 * 4096 + margin))
    assert (emu.servos[1].get(MIN_POSITION_LIMIT, 4), emu.servos[1].get(MAX_POSITION_LIMIT, 4)) == (0, 4095)
    assert all(emu.servos[i].get(VELOCITY_LIMIT, 4) == 131 for i in range(1, 7))
    # a goal past the backstop is refused by the servo itself
    arm.set_torque(True)
    with pytest.raises(ArmbtError, match=r"servo 2 \(shoulder\): write at 116 refused: data limit error"):
        arm.bus.write(2, GOAL_POSITION, int(2048 + 118 / 360 * 4096).to_bytes(4, "little"))


def test_a_silent_servo_is_named(arm, emu):
    arm.joint_positions()
    emu.silence(5)
    with pytest.raises(ServoSilent, match=r"servo\(s\) 5 \(wrist_angle\) do not answer"):
        arm.joint_positions()


def test_arm_info_shows_the_bus_counters(emu):
    emu.drop(1)
    p = subprocess.run(patient_cli_command("arm", "info", "--port", emu.port),
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stdout + p.stderr
    counters = dict((k, int(v)) for k, v in re.findall(r"(\w+) (\d+)", p.stdout.split("bus: ", 1)[1]))
    assert counters["ok"] > 0 and counters["timeout"] >= 1 and counters["retries"] >= 1 and counters["gave_up"] == 0


# -- 3: streaming and the halt ------------------------------------------------------------------------------------
def test_halt_decelerates_along_the_path_instead_of_snapping_back(clocked):
    emu, arm, clock = clocked
    q0 = arm.joint_positions()
    arm.execute(line(q0, [1.2, 0, 0, 0, 0], 1.2))  # the waist at 1 rad/s
    while arm.joint_positions()[0] < 0.4:
        clock.run(arm, 0.01)
    at_halt = arm.joint_positions()[0]
    arm.halt()
    clock.run(arm, 1.5)
    assert not arm.is_moving()
    stop = arm.joint_positions()[0]
    # braking at the 4 pi rad/s^2 limit from 1 rad/s takes 0.04 rad (plus the shaft's lag): never backwards
    assert at_halt + 0.02 < stop < at_halt + 0.15
    assert emu.servos[1].torque
    clock.run(arm, 0.5)
    assert abs(arm.joint_positions()[0] - stop) < 2 * TICK  # and holds there


def test_a_late_reply_to_another_request_is_not_taken_for_the_state(arm, emu, impatient):
    # a ping answered late lands while the state read waits: same servo, wrong length
    port, ph = arm.bus.port, arm.bus.ph
    arm.bus._fresh = lambda dxl_id, tick: True  # whatever its "tick" bytes say: the length gives it away
    emu.delay(0.05, 1)
    with arm.bus.lock:
        ph.ping(port, 1)  # gives up after the SDK's timeout; its answer comes later
    emu.delay(0.03, 1)  # the state read's answers come later still
    np.testing.assert_allclose(arm.joint_positions(), 0.0, atol=1e-9)  # not the ping's 3 bytes read as a state
