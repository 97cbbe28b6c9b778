"""The real SO-101 (LeRobot / The Robot Studio) on Feetech STS3215 servos: ``--backend so101 --port PORT``.

One USB serial adapter (the arm's Waveshare / Feetech bus board), one bus at 1 Mbps, six servos: five
joints and the gripper (``data/arms/so101.yaml``, its ``servos:`` section). The arm driver is the shared
one (:class:`armbt.drivers.servo_arm.ServoArm`: start-up checks, safety, goal streaming, gripper, faults)
on a :class:`~armbt.drivers.motors.feetech.FeetechBus`; what is the SO-101's own is here:

* **Calibration**: LeRobot's own file for the arm, read as is (:mod:`armbt.drivers.lerobot_calibration`):
  ``--calibration FILE``, else the one file in LeRobot's ``robots/so101_follower`` calibration folder. Without
  one (or with ``--calibration none``), the servo section's mapping (middle of the travel at tick 2048) is used:
  the emulated arm's, the twin's.
* **Its EEPROM** (:func:`required_settings`): position mode, no return delay, and the calibration's
  ``Homing_Offset`` and ``Min/Max_Position_Limit`` on every servo; the gripper's torque and current limits as
  LeRobot sets them (50 %, so a grasp never burns the servo). The driver writes them only on servos whose
  torque is off (EEPROM unlocked for the write, locked again).
* **Motion**: one sync write of ``Acceleration`` / ``Goal_Position`` / ``Goal_Time`` / ``Goal_Velocity``
  (41..47, as Feetech's own ``WritePosEx``) per goal, the speed covering the goal's chord in its time; state is
  one sync read of 56..66 (position, speed, load, moving).
* **Gripper**: position mode -- a goal at the stroke's end under ``Torque_Limit`` (the servo section's
  ``effort``): the jaw stops on the block and holds it with bounded torque.

The emulated bus is :mod:`armbt.drivers.feetech_emulator` (``armbt emulate --arm so101``).
"""

from __future__ import annotations

from pathlib import Path

from ..errors import ArmbtError
from ..model import ARMS_DIR, ArmModel
from .arm_file import servos_of
from .base import Backend, RealClock
from .lerobot_calibration import apply_lerobot, default_path, servo_eeprom
from .motors.feetech import FeetechDrive
from .servo_arm import ServoArm, Setting
from .servo_map import Calibration

DRIVE = FeetechDrive()
#: the gripper's limits as LeRobot's SO-101 follower configures them (0.1 % of stall torque / 6.5 mA units)
GRIPPER_LIMITS = {"Max_Torque_Limit": 500, "Protection_Current": 250, "Overload_Torque": 25}


def servo_section(arm: str = "so101", calibration: str | Path | None = None, model: ArmModel | None = None,
                  *, search: bool = True) -> Calibration:
    """The arm file's ``servos:`` section, with LeRobot's calibration applied (``calibration``, else the one
    in LeRobot's folder when ``search``)."""
    path = Path(arm) if Path(arm).suffix in (".yaml", ".yml") else ARMS_DIR / f"{arm}.yaml"
    if not path.is_file():
        raise ArmbtError(f"unknown arm {arm!r}: no arm file {path}")
    model = model or ArmModel.named(str(arm))
    cal = servos_of(path, model.joint_names)
    if cal is None:
        raise ArmbtError(f"{path}: servos: missing key (the arm file names no servos, so no bus can drive it)")
    if cal.vendor != DRIVE.vendor:
        raise ArmbtError(f"{path}: servos.vendor: {cal.vendor!r}, but the so101 backend drives {DRIVE.vendor} servos")
    if calibration is None and search:
        calibration = default_path()
    if calibration is not None and str(calibration) != "none":  # "none": the servo section's middles (a twin)
        apply_lerobot(cal, calibration)
    return cal


def required_settings(cal: Calibration) -> dict[int, list[Setting]]:
    """Per servo: position mode, no return delay, the LeRobot calibration's homing offset and position limits;
    the gripper's torque and current limits."""
    eeprom = servo_eeprom(cal)
    out: dict[int, list[Setting]] = {}
    for servo_id in cal.all_ids:
        settings = [Setting("operating mode", "Operating_Mode", 0, True),
                    Setting("return delay", "Return_Delay_Time", 0, False)]
        for register, value in eeprom.get(servo_id, {}).items():
            settings.append(Setting(register.replace("_", " ").lower(), register, value, register == "Homing_Offset"))
        if servo_id == cal.gripper_id:
            settings += [Setting(r.replace("_", " ").lower(), r, v, False) for r, v in GRIPPER_LIMITS.items()]
        out[servo_id] = settings
    return out


class SO101Arm(ServoArm):
    """:class:`~armbt.drivers.servo_arm.ServoArm` on a real (or emulated) SO-101 bus.

    Args:
        port: serial device (``/dev/ttyACM0``, or the path ``armbt emulate --arm so101`` prints).
        calibration: LeRobot's calibration JSON of the arm (default: the one in LeRobot's folder, if any).
        arm: the arm file (default the shipped ``so101``).
        Other keywords: those of :class:`~armbt.drivers.servo_arm.ServoArm`.
    """

    def __init__(self, port: str, *, calibration: str | Path | Calibration | None = None, arm: str = "so101",
                 model: ArmModel | None = None, **options):
        model = model or ArmModel.named(arm)
        cal = calibration if isinstance(calibration, Calibration) else servo_section(arm, calibration, model)
        super().__init__(port, cal, model, DRIVE, required_settings, **options)


def open_backend(port: str | None = None, calibration=None, on_fault: str = "hold", camera=None,
                 arm: str = "so101", **_ignored) -> Backend:
    """``open_backend("so101", port=..., calibration=LEROBOT_JSON, on_fault="hold"|"torque-off", camera=...)``."""
    if not port:
        raise ArmbtError("the so101 backend needs --port (e.g. /dev/ttyACM0, or the path `armbt emulate --arm so101` "
                         "prints)")
    so101 = SO101Arm(port, calibration=calibration, on_fault=on_fault, arm=arm)
    return Backend(name="so101", arm=so101, clock=RealClock(), camera=camera,
                   options={"port": port, "on_fault": on_fault, "calibration": so101.cal.source})
