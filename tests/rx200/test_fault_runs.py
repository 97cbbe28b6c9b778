"""Whole tree runs on `armbt emulate --fault ...`: transient faults are ridden out, hard ones end the run."""

import subprocess
import sys

import pytest

from armbt.trace_read import load

WAVE = ("tree: wave\nroot:\n  sequence:\n    - home: {}\n    - repeat:\n        count: 3\n        child:\n"
        "          sequence:\n            - move_to: {joints: [0.6, 0.2, -0.3, -0.3, 0.5]}\n"
        "            - move_to: {joints: [-0.6, 0.1, -0.2, -0.2, -0.5]}\n    - home: {}\n")


def emulate(link, *faults):
    args = [sys.executable, "-m", "armbt", "emulate", "--link", link]
    for f in faults:
        args += ["--fault", f]
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, text=True)
    assert "RX200 emulator" in proc.stdout.readline()
    return proc


def run(tree, link, trace):
    return subprocess.run([sys.executable, "-m", "armbt", "run", str(tree), "--backend", "rx200", "--port", link,
                           "--camera", "none", "--trace", str(trace)], capture_output=True, text=True, timeout=180)


@pytest.fixture
def wave(tmp_path):
    path = tmp_path / "wave.yaml"
    path.write_text(WAVE)
    return path


def test_a_run_rides_out_drops_corruption_and_16ms_latency(tmp_path, wave):
    link = str(tmp_path / "tty")
    proc = emulate(link, "drop=0.01", "corrupt=0.005", "delay=16ms")
    try:
        p = run(wave, link, tmp_path / "run.rrd")
        assert p.returncode == 0, p.stdout + p.stderr
        assert "SUCCESS" in p.stdout and "gave_up 0" in p.stdout
    finally:
        proc.terminate()
        proc.wait(10)


def test_an_overload_mid_run_names_the_servo_holds_and_leaves_a_trace(tmp_path, wave):
    link = str(tmp_path / "tty")
    proc = emulate(link, "overload=4@4s")
    try:
        p = run(wave, link, tmp_path / "run.rrd")
        assert p.returncode == 1, p.stdout + p.stderr
        assert "servo 4 (elbow): hardware error: overload" in p.stdout + p.stderr
        assert "Traceback" not in p.stderr
        ticks, _, _ = load(tmp_path / "run.rrd").scalars("arm/joints")  # the trace is readable, up to the fault
        assert len(ticks) >= 1
    finally:
        proc.terminate()
        proc.wait(10)


def test_a_disconnect_mid_run_names_the_port(tmp_path, wave):
    link = str(tmp_path / "tty")
    proc = emulate(link, "disconnect@4s")
    try:
        p = run(wave, link, tmp_path / "run.rrd")
        assert p.returncode == 1, p.stdout + p.stderr
        assert f"serial port {link} vanished" in p.stdout + p.stderr and "Traceback" not in p.stderr
        load(tmp_path / "run.rrd")  # readable
    finally:
        proc.kill()
        proc.wait(10)
