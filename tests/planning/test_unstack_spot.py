"""Unstack's new spot: clear of what vision could not explain, and named for the next look."""

from __future__ import annotations

import numpy as np
import pytest


def _unstack(tmp_path, unexplained=None):
    from armbt.bt import RunContext, Runner, build, load_tree
    from armbt.bt.skill import Blackboard
    from armbt.drivers.sim import open_sim

    extra = ("" if unexplained is None
             else f", unexplained: [{{colour: violet, reason: occluded, position: {unexplained}}}]")
    tree = tmp_path / "unstack.yaml"
    tree.write_text("root:\n  sequence:\n    - calibrate: {}\n    - detect: {}\n"
                    f"    - unstack: {{region: positive_half, gap: 45 mm{extra}}}\n")
    backend = open_sim("event4-l2", 2)
    try:
        context = RunContext(backend=backend, blackboard=Blackboard())
        summary = Runner(build(load_tree(str(tree)), context), context, handle_sigint=False).run()
    finally:
        backend.close()
    assert summary["status"] == "SUCCESS", summary.get("failures")
    return context.blackboard["slot"]


@pytest.mark.sim
def test_an_unstacked_block_keeps_off_unexplained_foreground_and_its_spot_is_the_next_looks(tmp_path):
    """A block the look saw only as an "occluded" strip (the arm hid the rest) is still there: a block
    unstacked onto it would be knocked off by the fingers. The spot keeps the gap from
    unexplained foreground as from a block, and is written to ``slot`` (a detect after it keeps the arm from
    hiding it)."""
    pytest.importorskip("pybullet")
    free = _unstack(tmp_path)
    kept = _unstack(tmp_path, unexplained=[float(free.position[0]), float(free.position[1]), 0.038])
    # the gap, half the 45 mm footprint, half the small block moved
    assert np.hypot(*(kept.xy - free.xy)) >= 0.045 + 0.0225 + 0.0125
