"""Whole tree runs over an emulated bus with faults: transient ones are ridden out, hard ones (injected
mid-motion, so a loaded machine cannot make them land before the run starts) end it. `armbt emulate --fault`
itself: test_emulator_faults."""

import subprocess
import sys
import time

import pytest
from rx200_helpers import patient_cli_command

from armbt.drivers.dynamixel_emulator import GOAL_POSITION, Emulator, parse_faults
from armbt.trace.read import load

WAVE = ("tree: wave\nroot:\n  sequence:\n    - home: {}\n    - repeat:\n        count: 3\n        child:\n"
        "          sequence:\n            - move_to: {joints: [0.6, 0.2, -0.3, -0.3, 0.5]}\n"
        "            - move_to: {joints: [-0.6, 0.1, -0.2, -0.2, -0.5]}\n    - home: {}\n")


def run(tree, link, trace):
    return subprocess.run(patient_cli_command("run", str(tree), "--backend", "rx200", "--port", link,
                                              "--camera", "none", "--trace", str(trace)),
                          capture_output=True, text=True, timeout=900)


@pytest.fixture
def wave(tmp_path):
    path = tmp_path / "wave.yaml"
    path.write_text(WAVE)
    return path


def test_a_run_rides_out_drops_corruption_and_16ms_latency(tmp_path, wave):
    # the emulator in this (otherwise idle) process: a starved emulator child on a loaded machine misses the
    # SDK's 34 ms window with 16 ms of it gone to the delay, and a run then fails for want of CPU, not of bus
    with Emulator(str(tmp_path / "tty")) as emu:
        # corrupt 2 % (0.5 % gives no corrupt reply at all in some short runs, the packet count depending on
        # timing): the run must ride out at least 0.5 %
        emu.apply(parse_faults(["drop=0.01", "corrupt=0.02", "delay=16ms"]))
        p = run(wave, emu.path, tmp_path / "run.rrd")
        assert p.returncode == 0, p.stdout + p.stderr
        assert "SUCCESS" in p.stdout and "gave_up 0" in p.stdout
        assert emu.stats["dropped"] > 0 and emu.stats["corrupted"] > 0 and emu.stats["late_sent"] > 0


# -- a hard fault stops the arm: what the emulator saw -------------------------------------------------------
#: a goal reaches this far past the moment it is written (the calibration's bus.lookahead), plus a stream
#: period: once nothing more is written, the servos stop this soon
REACH = 0.1 + 0.01
HEALTHY_OF_4 = [1, 2, 3, 5, 6]  # every joint servo but the elbow (3 is the shoulder's shadow)


def fault_mid_motion(emu, tree, trace, inject, *extra):
    """Run ``tree`` against ``emu``; once goals stream (the arm moves), ``inject()`` the fault. Returns the
    finished process and the fault's time on the emulator's clock."""
    p = subprocess.Popen(patient_cli_command("run", str(tree), "--backend", "rx200", "--port", emu.path,
                                             "--camera", "none", "--trace", str(trace), *extra),
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        while emu.count("sync_write") < 60 and p.poll() is None:  # 60 goals: well into the first move
            time.sleep(0.01)
        assert p.poll() is None, "the run ended before it moved"
        inject()
        at = time.monotonic()  # after it: every packet the emulator handled before it is in its log
        out, err = p.communicate(timeout=900)
    finally:
        if p.poll() is None:
            p.kill()
    p.out = out + err
    return p, at


def trace_info(trace):
    p = subprocess.run([sys.executable, "-m", "armbt", "trace", "info", str(trace)], capture_output=True, text=True)
    assert p.returncode == 0, p.stdout + p.stderr
    return p.stdout


def test_an_overload_stops_the_stream_and_the_other_joints_hold_where_they_are(tmp_path, wave):
    with Emulator(str(tmp_path / "tty")) as emu:
        p, at = fault_mid_motion(emu, wave, tmp_path / "run.rrd", lambda: emu.hardware_error(4))
        assert p.returncode == 1, p.out
        assert "servo 4 (elbow): hardware error: overload" in p.out and "Traceback" not in p.out
        # the stream stopped and the healthy joints hold where they are: their last goal is their present
        # position (a streamed goal leads the shafts by the look-ahead), however late the driver noticed
        for i in (1, 2, 5, 6):
            assert abs(emu.servos[i].get(GOAL_POSITION, 4, signed=True) - emu.present(i)) <= 2, i
        assert all(emu.servos[i].torque for i in HEALTHY_OF_4) and not emu.servos[4].torque  # hold, not limp
    assert "overload" in trace_info(tmp_path / "run.rrd")
    ticks, _, _ = load(tmp_path / "run.rrd").scalars("arm/joints")  # the trace holds the run up to the fault
    assert len(ticks) >= 1


def test_on_fault_torque_off_goes_limp_when_asked(tmp_path, wave):
    with Emulator(str(tmp_path / "tty")) as emu:
        p, _ = fault_mid_motion(emu, wave, tmp_path / "run.rrd", lambda: emu.hardware_error(4),
                                "--on-fault", "torque-off")
        assert p.returncode == 1, p.out
        assert not any(s.torque for s in emu.servos.values())


def test_a_disconnect_leaves_no_goal_reaching_further_than_the_look_ahead_past_it(tmp_path, wave):
    with Emulator(str(tmp_path / "tty")) as emu:
        p, at = fault_mid_motion(emu, wave, tmp_path / "run.rrd", emu.disconnect)
        assert p.returncode == 1, p.out
        assert f"serial port {emu.path} vanished" in p.out and "Traceback" not in p.out
        # with nobody left to stop them the servos finish their last goal: the stream's look-ahead bounds it
        assert emu.motion_end() - at <= REACH
    assert "vanished" in trace_info(tmp_path / "run.rrd")
