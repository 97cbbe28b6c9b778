"""Running a motion plan without blocking the tree: one trajectory per stretch of steps, polled every tick.

A :class:`PlanExecution` walks a :class:`armbt.planning.recipes.Plan` (or any list of steps with
``q``, ``gripper``, ``cartesian``, ``settle``, ``xyz``, ``psi``, optionally ``blend``). The steps up to
the next one that acts on arrival (a gripper action, a settle, or the last step) are *one* trajectory
(:func:`armbt.planning.trajectory.blend`): the arm does not wait for a tick between them, and passes
the pose of a step marked ``blend`` without stopping (where every joint's limits allow). Then it
applies the gripper action and waits for the fingers, then waits ``settle`` seconds of backend time.
An ``open`` on a step that holds nothing starts with the motion into it (the fingers open on the way),
and a gripper already where it is asked to go is not commanded or waited for. ``poll`` returns
``None`` while running, ``"done"`` at the end, or raises :class:`MotionFailed`.

**Handing a moving arm over.** An execution made with ``hand_over`` whose plan ends in a plain move (no
gripper action, no settle there) is done when that move starts to slow down: the arm finishes the move
on its own, and what it is still doing is its :class:`Flight`. The next execution on the same arm takes
the flight over: it plans from the flight's end (:func:`resting_joints`), runs the flight's rest as the
first segment of its own first stretch and blends it into its first move (:func:`trajectory.blend`)
where ``clear`` passes the rounded corner -- the arm goes from one skill to the next without stopping
(a pickup's lift into the place's first move: the two stops the task-time lower bound does not make).
An execution with nothing to move waits for the flight to end; so do the gripper and replay skills.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np

from ..core import JointTrajectory
from ..errors import ArmbtError
from ..planning import trajectory

#: the gripper needs this long of backend time at least before its state is read
GRIPPER_MIN_TIME = 0.25
#: and gives up waiting for the fingers after this long
GRIPPER_MAX_TIME = 2.0
#: how soon to look again at a motion or gripper past its expected end (s of backend time)
POLL_PERIOD = 0.01
#: an opening this close to the widest counts as open already (m)
OPEN_TOLERANCE = 0.002
#: m: a grasp's early close leaves each finger at least half this clear of the block until the arm arrives
CLOSE_MARGIN = 0.016
#: a release waits until the fingers have opened this much wider than on the block (both sides, m), not
#: for the full stroke: the retreat only needs them clear of it, and they finish opening on the way
RELEASE_CLEAR = 0.012


@dataclass
class Flight:
    """A trajectory an execution left running when it handed the arm over (see the module docstring)."""

    trajectory: JointTrajectory
    started: float  # backend time of its first sample
    holding: bool  # a block in the hand during its last segment

    @property
    def end(self) -> float:
        return self.started + self.trajectory.duration

    def rest(self, now: float) -> JointTrajectory:
        """What is left of it from ``now``, as a trajectory starting at 0 on its own sample grid (a blend
        adds segments sample by sample; one off the grid would turn into acceleration spikes)."""
        traj = self.trajectory
        k = int(np.argmin(np.abs(traj.times - (now - self.started))))  # the sample nearest now
        return JointTrajectory(traj.times[k:] - traj.times[k], traj.positions[k:])


#: per arm, the flight its last execution left (weak: an arm that is gone takes its flight with it)
_FLIGHTS: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


#: per arm, the motions its executions sent (started, trajectory), newest last: where the arm has been, for a
#: check that must tell a block the arm may have knocked from one someone took (bounded: the oldest go)
_SWEPT: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()
SWEPT_KEPT = 64


def swept_since(arm, since: float) -> list[np.ndarray]:
    """The joint samples, from backend time ``since`` on, of every motion sent to ``arm`` (each to its planned
    end: a motion taken over counts beyond where the arm left it -- more than the arm went through)."""
    out = []
    for started, traj in _SWEPT.get(arm, ()):
        later = started + traj.times >= since - 1e-9
        if later.any():
            out.append(traj.positions[later])
    return out


def in_flight(arm, now: float) -> Flight | None:
    """The motion an execution handed over on ``arm`` that is still running at ``now``, or None."""
    flight = _FLIGHTS.get(arm)
    return flight if flight is not None and now < flight.end - 1e-9 else None


def waiting_for_flight(skill) -> bool:
    """For a skill that commands the arm but cannot take a moving arm over (the gripper, a playback): True,
    and a wake at its end asked for, while a move a skill handed over still runs."""
    flight = in_flight(skill.arm, skill.clock.now())
    if flight is not None:
        skill.context.wake_at(flight.end)
    return flight is not None


def present_joints(arm) -> np.ndarray:
    """The joints as read, a reading a hair beyond a joint's limit taken back to the limit: where a move
    from rest starts (a command at the limit reads beyond it by the encoder's error, and every trajectory
    from the reading would be refused, leaving the arm unable to move)."""
    lo, hi = arm.model.joint_limits[:, 0], arm.model.joint_limits[:, 1]
    return np.clip(arm.joint_positions(), lo, hi)


def resting_joints(arm, clock) -> np.ndarray:
    """Where the arm comes to rest: a handed-over motion's end while it runs, else :func:`present_joints`.
    What a plan made while the arm finishes a move starts from."""
    flight = in_flight(arm, clock.now())
    return flight.trajectory.final.copy() if flight is not None else present_joints(arm)


class MotionFailed(ArmbtError):
    """A step could not be executed (unreachable line, a limit the trajectory check refused)."""


def _stops(step) -> bool:
    """The arm must be at this step's pose, still, before the plan goes on."""
    return bool(getattr(step, "gripper", None)) or getattr(step, "settle", 0.0) > 1e-9


def _holding(step) -> bool:
    return bool(getattr(step, "holding", False))


class PlanExecution:
    """Executes steps on ``arm`` against ``clock``; see the module docstring.

    ``stops``: indices of steps after which the arm stops and the stretch ends even without an action
    there (a caller checks something between them, e.g. the grasp half of an unstack). ``hand_over``: be
    done when the plan's last move starts to slow down, if it ends without an action. ``clear(positions,
    holding)``: whether the arm at those joint samples (holding a block or not) is clear of the scene --
    given, the rounded corner from a flight taken over into the first move is run where it passes,
    otherwise the flight ends and the first move starts from rest. ``close_margin``: how much wider than the
    block the fingers of a grasp whose close starts on the way still are when the arm arrives (m)."""

    def __init__(self, arm, clock, steps, speed: float = 1.0, stops=(), line_speed: float = trajectory.LINE_SPEED,
                 accel: float = 1.0, hand_over: bool = False, clear=None, close_margin: float = CLOSE_MARGIN):
        self.arm = arm
        self.clock = clock
        self.steps = list(steps)
        self.speed = speed
        self.line_speed = line_speed
        self.accel = accel
        self.stops = set(stops)
        self.first = 0  # first step of the stretch being run
        self.last = -1  # its last step
        self.ends: list[float] = []  # per step of the stretch: when its segment ends (from the stretch start)
        self.phase = "idle"
        self.phase_started = 0.0
        self.moving_since = 0.0
        self.moving_until = 0.0  # when the stretch's trajectory ends (backend time)
        self.gripper_since = None  # when the gripper was commanded for the present stretch's action
        self.release_from = None  # the opening when a release began (m), None for any other action
        self.hand_over = hand_over
        self.close_margin = close_margin
        self.clear = clear
        self.flight: Flight | None = None  # the motion this execution takes over (first stretch)
        self.handing_over_at = None  # when the last stretch hands the arm over (backend time), if it does
        self.closing_on = None  # the block width a grasp at the stretch's end closes on early (m)
        self.close_due = 0.0  # when that close may start, as the last poll found (backend time)

    @property
    def index(self) -> int:
        """The step being run (its segment, gripper action or settle); ``len(steps)`` when done."""
        if self.phase == "done":
            return len(self.steps)
        if self.phase != "move" or not self.ends:
            return self.last
        elapsed = self.clock.now() - self.moving_since
        k = int(np.searchsorted(np.asarray(self.ends), elapsed - 1e-9, side="left"))
        return self.first + min(k, len(self.ends) - 1)

    @property
    def current(self):
        i = self.index
        return self.steps[i] if 0 <= i < len(self.steps) else None

    @property
    def step_name(self) -> str:
        step = self.current
        return step.name if step is not None else ""

    def start(self) -> None:
        self.last = -1
        self.flight = in_flight(self.arm, self.clock.now())
        if not self.steps and self.flight is not None:  # nothing to move: the arm comes to rest first
            self.moving_since, self.moving_until = self.clock.now(), self.flight.end
            self.flight = None
            self._enter("move")
            return
        self._next_stretch()

    def _next_stretch(self) -> None:
        self.first = self.last + 1
        self.handing_over_at = None
        if self.first >= len(self.steps):
            self.phase = "done"
            return
        already_open = self._is_open()
        last = self.first
        while last < len(self.steps) - 1 and last not in self.stops and not (
                _stops(self.steps[last]) and not (already_open and self._open_on_the_way(self.steps[last]))):
            last += 1
        self.last = last
        stretch = self.steps[self.first:last + 1]
        model = self.arm.model
        flight, self.flight = self.flight, None
        now = self.clock.now()
        if flight is not None and now >= flight.end - 1e-9:
            flight = None
        segments, q_from = [], flight.trajectory.final if flight is not None else present_joints(self.arm)
        for step in stretch:
            segments.append(trajectory.step_trajectory(model, q_from, step, self.speed, self.line_speed,
                                                       self.accel))
            q_from = np.asarray(step.q, dtype=float)
        may = [float(getattr(s, "blend", 0.0)) for s in stretch[:-1]]
        if flight is None:
            traj, self.ends = trajectory.blend(model, segments, may)
        else:
            traj, self.ends = self._take_over(flight, now, segments, may, _holding(stretch[0]))
        self.gripper_since = None
        self.release_from = None
        final = stretch[-1]
        if getattr(final, "gripper", None) == "open" and not _holding(final):
            self.gripper_since = self._gripper("open")  # nothing in the hand: open on the way
        self.arm.execute(traj)
        self.moving_since = self.clock.now()
        self.moving_until = self.moving_since + traj.duration
        _FLIGHTS[self.arm] = Flight(traj, self.moving_since, _holding(final))
        swept = _SWEPT.setdefault(self.arm, [])
        swept.append((self.moving_since, traj))
        del swept[:-SWEPT_KEPT]
        self.closing_on = None
        if getattr(final, "gripper", None) == "close" and getattr(final, "closes_on", None) \
                and getattr(self.arm, "finger_speed", None):
            self.closing_on = float(final.closes_on)  # a grasp: close before arriving (_close_due)
        if self.hand_over and last == len(self.steps) - 1 and not _stops(final):
            slowing = trajectory.ramp_times(traj, model)[1]
            if slowing > 1e-6:
                self.handing_over_at = self.moving_until - slowing
        self._enter("move")

    def _close_due(self, now: float) -> float:
        """When a grasp's close may start and still leave the fingers ``close_margin`` wider than the block
        until the arm arrives: the fingers' travel to there, at the arm's finger speed, before the stretch
        ends. From the opening now: fingers still opening only make it later (a close never starts early).
        The opening is read only once the close could be due at all (on the arm every read is a bus read):
        before that, the earliest it could be, from a gripper open to its stroke and a little beyond (a reading
        overshoots it by a fraction of a millimetre)."""
        travel_at_most = self.arm.model.gripper_max + 0.005 - (self.closing_on + self.close_margin)
        earliest = self.moving_until - max(travel_at_most, 0.0) / (2.0 * self.arm.finger_speed)
        if now < earliest - 1e-9:
            return earliest
        travel = self.arm.gripper_opening() - (self.closing_on + self.close_margin)
        return self.moving_until - max(travel, 0.0) / (2.0 * self.arm.finger_speed)

    def _take_over(self, flight: Flight, now: float, segments, may, holding: bool):
        """The stretch's trajectory with the rest of ``flight`` run first and blended into its first move
        where ``clear`` passes the corner (else the flight ends, then the move starts); its per-step ends."""
        model = self.arm.model
        rest = flight.rest(now)
        holding = holding or flight.holding
        for corner in ((1.0, 0.0) if self.clear is not None else (0.0,)):
            traj, ends = trajectory.blend(model, [rest] + segments, [corner] + may)
            if corner == 0.0:
                break
            start_b = ends[1] - segments[0].duration
            window = (traj.times >= start_b - 1e-9) & (traj.times <= ends[0] + 1e-9)
            if not window.any() or self.clear(traj.positions[window][::2], holding):
                break
        return traj, ends[1:]

    def _is_open(self) -> bool:
        return not self.arm.is_holding() and self.arm.gripper_opening() >= self.arm.model.gripper_max - OPEN_TOLERANCE

    @staticmethod
    def _open_on_the_way(step) -> bool:
        """An open with nothing held and no settle: nothing to wait for when the fingers are open already."""
        return getattr(step, "gripper", None) == "open" and not _holding(step) and getattr(step, "settle", 0.0) <= 1e-9

    def _gripper(self, action: str) -> float | None:
        """Command the gripper unless it is there already; when commanded, the time it was."""
        if action == "open":
            if self._is_open():
                return None
            self.arm.open_gripper()
        elif action == "close":
            self.arm.close_gripper()
        return self.clock.now()

    def _check_still_held(self) -> None:
        """Before a release: the block must still be between the fingers. One that left them on the way (forced
        out by a knock, say, and flung off the board) would otherwise be "placed" by
        opening an empty hand, and the camera, which never sees it again, could not tell."""
        if not self.arm.is_holding():
            raise ArmbtError(f"the block is no longer in the fingers (they are {1000 * self.arm.gripper_opening():.0f} "
                             f"mm apart): it left them on the way here")

    def _enter(self, phase: str) -> None:
        self.phase = phase
        self.phase_started = self.clock.now()

    def poll(self) -> str | None:
        """Advance as far as the present moment allows; ``"done"`` when every step has finished."""
        while True:
            now = self.clock.now()
            if self.phase == "done":
                return "done"
            step = self.steps[self.last] if 0 <= self.last < len(self.steps) else None
            if self.phase == "move":
                if self.handing_over_at is not None:
                    if now < self.handing_over_at - 1e-9:
                        return None
                    self.phase = "done"  # the arm finishes the move on its own: a flight the next plan takes over
                    continue
                if self.closing_on is not None:
                    self.close_due = self._close_due(now)
                    if self.close_due <= now + 1e-9:
                        self.gripper_since = self._gripper("close")
                        self.closing_on = None
                if self.arm.is_moving():
                    return None
                action = getattr(step, "gripper", None)
                if action and self.gripper_since is None and not (action == "open" and not _holding(step)):
                    if action == "open":
                        self._check_still_held()
                        self.release_from = self.arm.gripper_opening()
                    self.gripper_since = self._gripper(action)
                self._enter("gripper" if self.gripper_since is not None else "settle")
                continue
            if self.phase == "gripper":
                elapsed = now - self.gripper_since
                if self.release_from is not None and self.arm.gripper_opening() >= self.release_from + RELEASE_CLEAR:
                    self._enter("settle")
                    continue
                if elapsed < GRIPPER_MIN_TIME or (self.arm.is_moving() and elapsed < GRIPPER_MAX_TIME):
                    return None
                self._enter("settle")
                continue
            if self.phase == "settle":
                if now - self.phase_started < getattr(step, "settle", 0.0) - 1e-9:
                    return None
                self._next_stretch()
                continue
            return None

    def next_event(self) -> float | None:
        """The backend time at which :meth:`poll` may next have something to do (None when idle or done):
        the stretch's end, the gripper's minimum time, the settle's end -- and past those (the servos
        follow late, the fingers are still closing) ``POLL_PERIOD`` later. Where the arm reports the end
        one step after the trajectory's, a step's worth is added (the sim clears a finished trajectory at
        the step after it ends)."""
        now = self.clock.now()
        step = getattr(self.clock, "resolution", 0.0)
        if self.phase == "move":
            due = self.handing_over_at if self.handing_over_at is not None else self.moving_until + step
            if self.closing_on is not None:
                due = min(due, self.close_due)  # poll's, just computed: no second read
        elif self.phase == "gripper":
            due = self.gripper_since + GRIPPER_MIN_TIME + step
        elif self.phase == "settle":
            last = self.steps[self.last] if 0 <= self.last < len(self.steps) else None
            due = self.phase_started + getattr(last, "settle", 0.0)
        else:
            return None
        return due if due > now + 1e-9 else now + POLL_PERIOD

    def stop(self) -> None:
        if self.phase not in ("idle", "done"):
            self.arm.halt()
            _FLIGHTS.pop(self.arm, None)
        self.phase = "idle"
