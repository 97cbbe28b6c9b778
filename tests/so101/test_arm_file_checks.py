"""Every command that takes ``--arm FILE`` refuses a bad servo section in one line naming the file and the key,
before it does anything -- also the ones (fk, ik, a sim run) that never open the bus."""

import json

import pytest
import yaml

from armbt.cli import main
from armbt.model import ARMS_DIR

NAMES = ["shoulder_pan", "shoulder_lift", "elbow_flex", "wrist_flex", "wrist_roll", "gripper"]


def arm_file(tmp_path, edit, name="my_so101.yaml"):
    data = yaml.safe_load((ARMS_DIR / "so101.yaml").read_text())
    edit(data["servos"])
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data))
    return path


def one_line_error(capsys, argv):
    code = main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert code != 0 and len(err) == 1, err
    return err[0]


#: each command's arguments up to the arm (what it needs to reach its checks)
COMMANDS = {
    "fk": ["fk", "0", "0", "0", "0", "0"],
    "ik": ["ik", "0.0", "0.15", "0.05"],
    "run": ["run", "trees/event1.yaml", "--scene", "event1-l1"],
    "eval": ["eval", "trees/event1.yaml", "--scene", "event1-l1", "--trials", "1", "--workers", "1"],
    "sweep": ["sweep", "trees/event1.yaml", "--scene", "event1-l1", "--trials", "1", "--workers", "1",
              "--grid", "strategy=seed,adaptive"],
    "calibrate-arm": ["calibrate-arm", "--out", "never_written.yaml"],
    "emulate": ["emulate"],
}


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_an_unknown_servo_model_is_refused_by_every_command_taking_an_arm(command, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(ARMS_DIR.parents[3])  # the repository: trees/ are found
    bad = arm_file(tmp_path, lambda s: s["joints"]["wrist_flex"].update(model="STS9999"))
    line = one_line_error(capsys, [*COMMANDS[command], "--arm", str(bad)])
    assert str(bad) in line and "servos.joints.wrist_flex.model" in line and "STS9999" in line
    assert not (tmp_path / "never_written.yaml").exists()


@pytest.mark.parametrize("command", ["fk", "ik", "run"])
def test_a_missing_joint_and_an_unknown_vendor_are_refused(command, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(ARMS_DIR.parents[3])
    missing = arm_file(tmp_path, lambda s: s["joints"].pop("elbow_flex"), "missing.yaml")
    line = one_line_error(capsys, [*COMMANDS[command], "--arm", str(missing)])
    assert str(missing) in line and "joints.elbow_flex: missing joint" in line
    vendor = arm_file(tmp_path, lambda s: s.update(vendor="herkulex"), "vendor.yaml")
    line = one_line_error(capsys, [*COMMANDS[command], "--arm", str(vendor)])
    assert str(vendor) in line and "servos.vendor" in line and "herkulex" in line


def test_a_good_arm_file_is_taken(tmp_path, capsys):
    same = arm_file(tmp_path, lambda s: None)
    assert main(["fk", "0", "0", "0", "0", "0", "--arm", str(same), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["position"][1] == pytest.approx(0.352526, abs=1e-6)


@pytest.mark.parametrize("action", ["info", "reboot", "configure"])
def test_a_lerobot_calibration_missing_a_motor_is_refused_before_the_port_opens(action, tmp_path, capsys):
    data = {name: {"id": i + 1, "drive_mode": 0, "homing_offset": 0, "range_min": 900, "range_max": 3100}
            for i, name in enumerate(NAMES) if name != "wrist_roll"}
    path = tmp_path / "follower.json"
    path.write_text(json.dumps(data))
    line = one_line_error(capsys, ["arm", action, "--arm", "so101", "--calibration", str(path),
                                   "--port", str(tmp_path / "no_such_port")])
    assert str(path) in line and "wrist_roll: missing motor" in line
