"""armbt fk-error: per-point L2 error, statistics, heat map."""

import numpy as np
import pytest

from armbt.cli import main
from armbt.commands.fk_error_cmd import fk_errors, load_measurements
from armbt.kinematics import fk_batch
from armbt.model import ArmModel


def write_csv(path, q, xyz_mm):
    lines = ["waist_deg,shoulder_deg,elbow_deg,wrist_angle_deg,wrist_rotate_deg,x_mm,y_mm,z_mm"]
    for qi, p in zip(np.degrees(q), xyz_mm):
        lines.append(",".join(f"{v:.6f}" for v in [*qi, *p]))
    path.write_text("\n".join(lines) + "\n")


def test_fk_error_map(tmp_path, capsys):
    model = ArmModel.rx200()
    rng = np.random.default_rng(0)
    q = np.column_stack([rng.uniform(-1.2, 1.2, 12), rng.uniform(0.2, 0.8, 12), rng.uniform(-0.6, 0.0, 12),
                         np.full(12, -1.2), np.zeros(12)])
    truth = fk_batch(model, q)[:, :3, 3] * 1000 + np.array([3.0, -4.0, 0.0])  # a 5 mm systematic error
    csv = tmp_path / "m.csv"
    write_csv(csv, q, truth)
    qq, pp = load_measurements(csv)
    _, err = fk_errors(model, qq, pp)
    np.testing.assert_allclose(err, 0.005, atol=1e-6)
    out = tmp_path / "fk_error.png"
    pytest.importorskip("matplotlib")
    assert main(["fk-error", str(csv), "--out", str(out), "--quiet"]) == 0
    text = capsys.readouterr().out
    assert "mean 5.00 mm" in text and "bias (fk - true) = (-3.0, 4.0, 0.0)" in text
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_fk_error_bad_csv_one_line(tmp_path, capsys):
    csv = tmp_path / "bad.csv"
    csv.write_text("waist,shoulder\n1,2\n")
    assert main(["fk-error", str(csv)]) == 1
    assert "no column for elbow" in capsys.readouterr().err
