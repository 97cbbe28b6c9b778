import json
import subprocess
import sys

import numpy as np

from armbt.cli import main


def test_fk_json_home(capsys):
    assert main(["fk", "0", "0", "0", "0", "0", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert np.allclose(out["position"], [0, 0.408575, 0.30457])
    assert np.allclose(out["rotation"], np.eye(3))


def test_fk_degrees_and_units(capsys):
    main(["fk", "90", "0", "0", "0", "0", "--deg", "--json"])
    a = json.loads(capsys.readouterr().out)["position"]
    main(["fk", "90deg", "0", "0", "0", "0", "--json"])
    b = json.loads(capsys.readouterr().out)["position"]
    assert np.allclose(a, [-0.408575, 0, 0.30457]) and np.allclose(a, b)


def test_ik_json_chosen_reaches_target(capsys):
    assert main(["ik", "150mm", "0.25", "20 mm", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["chosen"] is not None and len(out["candidates"]) == 16
    main(["fk", *map(str, out["chosen"]), "--json"])
    assert np.allclose(json.loads(capsys.readouterr().out)["position"], [0.15, 0.25, 0.02], atol=1e-9)


def test_ik_unreachable_is_one_line_exit_1():
    proc = subprocess.run([sys.executable, "-m", "armbt", "ik", "1", "1", "1"], capture_output=True, text=True)
    assert proc.returncode == 1
    assert proc.stdout == ""
    assert proc.stderr.count("\n") == 1 and "out of the arm's reach" in proc.stderr
    assert "Traceback" not in proc.stderr
