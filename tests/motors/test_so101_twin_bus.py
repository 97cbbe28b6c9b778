"""The emulated Feetech bus backed by the twin: SO-101 goals move the twin's SO-101, its physics is what the
driver reads; and the drivers stay below the scorer."""

import subprocess
import sys

import numpy as np
import pytest

from armbt.drivers.so101 import SO101Arm, servo_section
from armbt.drivers.twin_emulator import FeetechTwinEmulator
from armbt.model import ArmModel

pytest.importorskip("pybullet")


@pytest.fixture
def twin():
    model = ArmModel.named("so101")
    emu = FeetechTwinEmulator(None, "event1-l1", 0, calibration=servo_section(search=False), model=model)
    emu.start()
    yield emu
    emu.stop()
    emu.close_twin()


def twin_q(emu):
    w = emu.world
    with emu.lock:
        return np.array([s[0] for s in w.p.getJointStates(w.arm, w.joint_ids, physicsClientId=w.client)])


def test_sts_goals_drive_the_twins_so101_and_the_driver_reads_its_joints(twin):
    arm = SO101Arm(twin.path, calibration=servo_section(search=False), warn=lambda m: None, retries=6)
    try:
        q0 = arm.joint_positions()
        np.testing.assert_allclose(q0, twin.world.start_q, atol=3e-3)  # on its cradle, as the sim starts
        target = np.array([0.3, -0.3, 0.4, 0.3, 0.5])
        t = np.linspace(0.0, 1.5, 61)
        from armbt.drivers.base import JointTrajectory

        arm.execute(JointTrajectory(t, q0 + (target - q0) * (t / 1.5)[:, None]))
        while arm.is_moving():
            pass
        np.testing.assert_allclose(twin_q(twin), target, atol=0.01)
        np.testing.assert_allclose(arm.joint_positions(), twin_q(twin), atol=3e-3)
        arm.close_gripper()
        while arm.is_moving():
            pass
        assert arm.gripper_opening() < twin.world.model.gripper_min + 0.003 and not arm.is_holding()
    finally:
        arm.close()


def test_the_drivers_do_not_import_the_scorer():
    code = ("import sys, armbt.drivers.twin_emulator, armbt.drivers.so101, armbt.drivers.rx200; "
            "print(sorted(m for m in sys.modules if m.startswith('armbt.trials')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


def test_the_twins_webcam_serves_colour_only(twin, tmp_path):
    # the SO-101's camera is a webcam: over the emulated bus the driver gets no depth, as from the real one
    from armbt.drivers.cameras import open_camera

    link = str(tmp_path / "so101")
    twin.serve_camera(link + ".camera")
    camera = open_camera(f"twin:{link}")
    try:
        frame = camera.capture()
        assert frame.depth is None
        with twin.lock:
            rgb, _ = twin.sim.camera.render()
        assert frame.rgb.shape == rgb.shape == (720, 1280, 3)
        assert np.mean(np.any(frame.rgb != rgb, axis=2)) < 1e-3
    finally:
        camera.close()


def test_physics_running_late_closes_the_fingers_only_from_the_moment_they_were_told():
    """The physics thread may fall behind the wall clock (a loaded host); a gripper command given meanwhile
    acts from its own moment on, as the joints' profiles do -- not on the late steps before it, which would
    close the fingers while the arm is still on its way down."""
    import time

    from armbt.drivers.emulator_core import BusEmulator
    from armbt.drivers.motors.feetech import INST_WRITE, build_packet

    model = ArmModel.named("so101")
    cal = servo_section(search=False)
    emu = FeetechTwinEmulator(None, "event1-l1", 0, calibration=cal, model=model)  # its physics is stepped here
    try:
        gid, closed = cal.gripper_id, int(cal.gripper["closed_ticks"])
        with emu.lock:
            BusEmulator.step(emu, emu.clock())
            open_before = emu._opening()
        time.sleep(0.3)  # the physics falls 0.3 s behind
        told = emu.clock()
        with emu.lock:
            emu._out = []
            emu._receive(build_packet(gid, INST_WRITE, bytes([40, 1])))  # Torque_Enable
            emu._receive(build_packet(gid, INST_WRITE, bytes([42, closed & 0xFF, closed >> 8])))  # Goal_Position
            BusEmulator.step(emu, told - 0.02)  # the late steps, up to just before the close was given
            assert abs(emu._opening() - open_before) < 5e-4
            BusEmulator.step(emu, told + 0.4)
            assert emu._opening() < open_before - 0.02  # and from then on it closes
    finally:
        emu.close_twin()
