"""``armbt trace screenshot`` end to end: a traced run rendered by the real rerun web viewer in the system Chromium
(through Playwright) shows, at each time asked for, the node statuses the run had then."""

from __future__ import annotations

import numpy as np
import pytest

from armbt.trace import Tracer
from armbt.trace.style import STATUS_COLORS
from conftest import drive, make_tree


def _browser_or_skip() -> None:
    pytest.importorskip("playwright.sync_api", reason="the screenshot extra (Playwright) is not installed")
    from armbt.errors import ArmbtError
    from armbt.trace.screenshot import find_chromium

    try:
        find_chromium()
    except ArmbtError as error:
        pytest.skip(str(error))


def _pixels_of(image: np.ndarray, rgba: int, tolerance: int = 12) -> int:
    """How many pixels of a BGR image are within ``tolerance`` of a 0xRRGGBBAA colour."""
    bgr = np.array([(rgba >> 8) & 255, (rgba >> 16) & 255, rgba >> 24])
    return int((np.abs(image.astype(int) - bgr).max(axis=2) <= tolerance).sum())


def test_the_tree_view_shows_each_times_statuses(tmp_path, backend):
    _browser_or_skip()
    import cv2

    from armbt.trace.screenshot import take

    rrd = tmp_path / "run.rrd"
    root = make_tree(backend.arm, fail_place="no free slot")  # home, pickup succeed; place then fails
    tracer = Tracer(rrd)
    tracer.start(root, model=backend.arm.model, backend=backend, tree_name="fake_event")
    drive(tracer, root, backend)
    tracer.close(result=str(root.status.value), reason="no free slot")

    shots, _ = take(rrd, tmp_path / "shots", ["start", "end"], ["tree"], width=1000, height=640, timeout=900,
                    log=lambda line: None)
    assert [s.path.name for s in shots] == ["run_start_tree.png", "run_end_tree.png"]
    assert all(not reports for s in shots for reports in s.reports.values())  # no view says "!"
    start, end = (cv2.imread(str(s.path)) for s in shots)
    assert start.shape[2] == 3 and 100 < start.shape[1] <= 1000 and 100 < start.shape[0] <= 640
    # at the start the first leaf runs and nothing has failed; at the end the leaves that succeeded and
    # the one that failed (with the root above it) carry their colours
    assert _pixels_of(start, STATUS_COLORS["RUNNING"]) > 20
    assert _pixels_of(start, STATUS_COLORS["FAILURE"]) == 0
    assert _pixels_of(end, STATUS_COLORS["SUCCESS"]) > 20
    assert _pixels_of(end, STATUS_COLORS["FAILURE"]) > 20
    assert _pixels_of(end, STATUS_COLORS["RUNNING"]) == 0
