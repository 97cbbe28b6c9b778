"""The watchdog: a runner hook that stops a run making no progress, with status ERROR and a reason.

Two checks, both on the backend clock (never wall time):

* **put back** -- a block placed within :data:`PUT_BACK_TOLERANCE` of where it was picked up, for the
  :data:`PUT_BACKS`-th time (skills report moves with :meth:`RunContext.note_move`): a loop that picks
  the same block and puts it back where it was is going nowhere, however busy the arm looks.
* **stall** -- for ``stall`` seconds of robot time no joint moved more than :data:`JOINT_EPS` and no
  blackboard value changed (:attr:`Blackboard.version`). The blackboard is looked at every tick, the joints
  every :data:`JOINT_SAMPLE` s (so a stall ends the run up to that much later than ``stall``).

The run's robot-time cap is the runner's ``timeout`` (``armbt run`` sets it to twice the event's time
limit unless ``--timeout`` says otherwise).
"""

from __future__ import annotations

import math

import numpy as np

#: a place this close (m, in x/y) to where the block was picked up puts it back
PUT_BACK_TOLERANCE = 0.015
#: put-backs of one block that stop the run
PUT_BACKS = 3
#: a joint that moved less than this (rad) since the last progress did not move
JOINT_EPS = 1e-3
#: default stall time (robot seconds)
STALL_SECONDS = 60.0
#: robot seconds between two looks at the joints: a stall is a minute, and on the real arm every look is a
#: sync read of the bus (reading at every tick was 60 % of a bus run's reads and made its ticks overrun)
JOINT_SAMPLE = 1.0


class Watchdog:
    """Runner hook; see the module docstring. ``stall=None`` turns the stall check off."""

    def __init__(self, stall: float | None = STALL_SECONDS, put_backs: int = PUT_BACKS):
        self.stall = stall
        self.put_backs = put_backs

    def on_start(self, runner) -> None:
        self.seen_moves = 0
        self.back: dict[tuple, int] = {}  # (block label, rounded spot) -> put-backs there
        self.last_look = runner.clock.now()
        self._progress(runner, self._joints(runner))

    def _progress(self, runner, q) -> None:
        self.last_change = runner.clock.now()
        if q is not None:
            self.last_q = q
        self.last_version = runner.context.blackboard.version

    @staticmethod
    def _joints(runner):
        arm = getattr(runner.context.backend, "arm", None)
        return None if arm is None else np.asarray(arm.joint_positions(), dtype=float)

    def on_tick(self, runner) -> None:
        moves = runner.context.moves
        while self.seen_moves < len(moves):
            reason = self._check_move(moves[self.seen_moves])
            self.seen_moves += 1
            if reason:
                runner.abort(reason)
                return
        if self.stall is None:
            return
        now, q = runner.clock.now(), None
        if now - self.last_look >= JOINT_SAMPLE - 1e-9:
            q, self.last_look = self._joints(runner), now
        moved = q is not None and self.last_q is not None and float(np.abs(q - self.last_q).max()) > JOINT_EPS
        if moved or runner.context.blackboard.version != self.last_version:
            self._progress(runner, q)
        elif now - self.last_change >= self.stall - 1e-9:
            runner.abort(f"watchdog: no progress -- no joint moved and no blackboard value changed for "
                         f"{self.stall:g} s of robot time")

    def _check_move(self, move: dict) -> str | None:
        start, end = move["from"], move["to"]
        if math.hypot(end[0] - start[0], end[1] - start[1]) > PUT_BACK_TOLERANCE:
            return None
        spot = (move["block"], round(end[0] / PUT_BACK_TOLERANCE), round(end[1] / PUT_BACK_TOLERANCE))
        self.back[spot] = self.back.get(spot, 0) + 1
        if self.back[spot] < self.put_backs:
            return None
        return (f"watchdog: no progress -- the {move['block']} block was picked up at ({1000 * start[0]:.0f}, "
                f"{1000 * start[1]:.0f}) mm and put back there {self.back[spot]} times"
                + (f" (by {move['where']})" if move.get("where") else ""))
