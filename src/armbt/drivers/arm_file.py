"""An arm file's ``servos:`` section checked as data, before anything runs.

Every command that takes ``--arm FILE`` (run, eval, sweep, fk, ik, calibrate-arm, emulate) loads the model
and then :func:`check_servos`: a section that misses one of the model's joints, names a joint the model has
not, names a vendor no driver speaks or a servo model its vendor's control table does not know is a one-line
error naming the file and the key -- also for a command (fk, a sim run) that never opens the bus, so a file
that would fail on the real arm fails at once on the desk.
"""

from __future__ import annotations

from pathlib import Path

from ..errors import ArmbtError
from ..model import ARMS_DIR
from ..yamlio import PHYSICAL, load_yaml
from .motors.drive import Drive
from .motors.dynamixel import DynamixelDrive
from .motors.feetech import FeetechDrive
from .servo_map import Calibration

#: the servo vendors a ``servos:`` section may name, and the drive that speaks each
DRIVES: dict[str, type[Drive]] = {"dynamixel": DynamixelDrive, "feetech": FeetechDrive}


def arm_path(spec: str) -> Path:
    """The arm file ``--arm`` names: a shipped arm's by name, else the path itself."""
    shipped = ARMS_DIR / f"{spec}.yaml"
    return shipped if shipped.is_file() else Path(spec)


def drive_for(vendor: str, source: str) -> Drive:
    try:
        return DRIVES[vendor]()
    except KeyError:
        raise ArmbtError(f"{source}: servos.vendor: unknown servo vendor {vendor!r} (known: "
                         f"{', '.join(DRIVES)})") from None


def servos_of(path: str | Path, joint_names) -> Calibration | None:
    """The arm file's ``servos:`` section, every key checked (None when the file has none: its servos are
    configured elsewhere, as the RX200's)."""
    data = load_yaml(path, what="arm file", limits=PHYSICAL)
    if not isinstance(data, dict) or data.get("servos") is None:
        return None
    cal = Calibration.from_dict(data["servos"], str(path), list(joint_names), what="servos")
    table = drive_for(cal.vendor, str(path)).bus_class.table
    keys = [(f"joints.{j.name}.model", j.model) for j in cal.joints]
    keys += [(f"joints.{j.name}.shadow.model", j.shadow_model) for j in cal.joints if j.shadow_id is not None]
    keys.append(("gripper.model", cal.gripper["model"]))
    for key, model_name in keys:
        try:
            table.model_number(model_name)
        except ArmbtError as error:
            raise ArmbtError(f"{path}: servos.{key}: {error}") from None
    return cal


def check_servos(spec: str, model) -> None:
    """Raise a one-line :class:`ArmbtError` if the arm file ``spec`` names has a bad ``servos:`` section."""
    servos_of(arm_path(spec), model.joint_names)
