"""Closing the loop on where the arm really goes: every place is checked by the next detection.

A real arm lands a few millimetres from where its model says -- less after ``armbt calibrate-arm``, never
nothing -- and the error is systematic: it depends on where on the board the arm works, not on the run. So
``place`` remembers where it put which block (:func:`remember_place`), the next ``detect`` finds that block
and records how far from its slot it really landed (:func:`observe_places`), and later pickups and places near
there aim that much the other way (:func:`correction`): a kernel-weighted mean of the errors seen within about
a hand's width, so one far away does not count and none yet means no correction. The blocks' own detection
noise (under a millimetre) averages out; a block knocked after its release is not the arm's error, so only
errors under 25 mm are kept.
"""

from __future__ import annotations

import numpy as np

PENDING_KEY = "placement_pending"  # the last place: slot xy, the correction applied, colour, size
ERRORS_KEY = "placement_errors"  # [(x, y, ex, ey)]: where the arm worked and how far off it put the block
KERNEL = 0.10  # m, the width over which one observed error counts
MIN_WEIGHT = 0.3  # total kernel weight below this: too little nearby to correct by
MAX_ERROR = 0.025  # m; a larger offset is a block moved after its release, not the arm's error
KEEP = 30  # newest errors kept


def correction(blackboard, xy) -> np.ndarray:
    """How far (x, y, m) the arm is expected to land from ``xy``: subtract it from a target there."""
    errors = blackboard.get(ERRORS_KEY) or []
    if not errors:
        return np.zeros(2)
    e = np.asarray(errors, dtype=float)
    d2 = np.sum((e[:, :2] - np.asarray(xy, dtype=float)[:2]) ** 2, axis=1)
    w = np.exp(-0.5 * d2 / KERNEL ** 2)
    if w.sum() < MIN_WEIGHT:
        return np.zeros(2)
    return (w[:, None] * e[:, 2:4]).sum(axis=0) / w.sum()


def remember_place(blackboard, slot_xy, applied, colour: str, size: str) -> None:
    blackboard[PENDING_KEY] = {"xy": [float(v) for v in slot_xy[:2]], "applied": [float(v) for v in applied],
                               "colour": colour, "size": size}


def observe_places(blackboard, blocks) -> None:
    """Match the last placed block in a fresh detection and record the arm's error there."""
    pending = blackboard.pop(PENDING_KEY, None)
    if not pending:
        return
    slot = np.asarray(pending["xy"])
    near = [b for b in blocks if b.get("colour") == pending["colour"] and b.get("size") == pending["size"]
            and np.linalg.norm(np.asarray(b["position"][:2]) - slot) < MAX_ERROR]
    if not near:
        return
    seen = min(near, key=lambda b: np.linalg.norm(np.asarray(b["position"][:2]) - slot))
    # where it landed = slot - applied + error, so error = (landed - slot) + applied
    error = np.asarray(seen["position"][:2]) - slot + np.asarray(pending["applied"])
    errors = list(blackboard.get(ERRORS_KEY) or [])
    errors.append((float(slot[0]), float(slot[1]), float(error[0]), float(error[1])))
    blackboard[ERRORS_KEY] = errors[-KEEP:]
