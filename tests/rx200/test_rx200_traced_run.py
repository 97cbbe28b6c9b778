"""The same runner and tracer on the real-arm driver, against the emulated bus: a traced tree run."""

import numpy as np

from armbt.core import ManualClock
from armbt.drivers.dynamixel_emulator import Emulator
from armbt.trace import open_tracer
from armbt.trace.read import load
from armbt.trials.run import run_trial


def test_a_traced_tree_runs_on_the_emulated_rx200(tmp_path):
    # the run, the driver's streaming and the emulated servos share one clock that moves only with the run's
    # ticks: every tick samples the servos mid-motion however busy the machine is
    tree = tmp_path / "wave.yaml"
    tree.write_text("tree: wave\nroot:\n  sequence:\n"
                    "    - home: {}\n"
                    "    - move_to: {joints: [0.4, 0.1, -0.2, -0.3, 0.0]}\n"
                    "    - home: {}\n")
    path = tmp_path / "rx200.rrd"
    clock = ManualClock()
    tracer = open_tracer(path)
    try:
        with Emulator(clock=clock.now) as emu:
            summary = run_trial(str(tree), backend="rx200", camera="none", tracer=tracer,
                                backend_options={"port": emu.port, "clock": clock}, handle_sigint=False)
    finally:
        tracer.close()
    assert summary["status"] == "SUCCESS", summary
    rec = load(path)
    ticks, _, q = rec.scalars("arm/joints")
    assert len(ticks) == summary["ticks"]  # one sample per tick, read from the servos
    assert np.abs(q[:, 0]).max() > 0.35  # the waist really went to 0.4 rad and back
    assert abs(q[-1, 0]) < 0.02
    assert rec.final_statuses()["sequence/move_to"] == "SUCCESS"
