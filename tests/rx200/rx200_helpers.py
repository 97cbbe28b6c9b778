"""Helpers the rx200 tests share: a straight joint-space trajectory, waiting for the arm to stop."""

import time

import numpy as np

from armbt.drivers.base import JointTrajectory


def line(q0, q1, duration, n=51):
    """q0 -> q1 at constant speed over ``duration`` s, ``n`` samples."""
    t = np.linspace(0.0, duration, n)
    q0 = np.asarray(q0, dtype=float)
    return JointTrajectory(t, q0 + (np.asarray(q1) - q0) * (t / duration)[:, None])


def wait_still(arm, timeout=5.0):
    """Poll ``arm.is_moving()`` until it is False (fails the test after ``timeout`` s)."""
    end = time.monotonic() + timeout
    while arm.is_moving():
        assert time.monotonic() < end, "motion did not finish"
        time.sleep(0.01)
