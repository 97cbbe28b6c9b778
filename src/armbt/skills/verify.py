"""A skill's effect, checked with the camera: does a released block rest where it was put?

``place`` and ``unstack`` end with the arm out of the camera's view of the blocks (their retreat is planned
so), which makes one frame enough: the block of the held colour and size must be seen at the slot -- within
the layouts' in-place tolerance (:data:`~armbt.planning.layout.PLACED_TOLERANCE`) across the board and at the
slot's height. A block that slid off its stack, bounced or was knocked as the fingers opened is then a
FAILURE of the skill that put it there, not a success that the next look contradicts.

The frame decides only what it can: when coloured foreground in it is unexplained (the arm or a hand in the
view, a block hidden), or a colour-only camera must judge a raised slot (a colour-only frame cannot tell a
block's height), the verdict is left to the next look.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from py_trees.common import Status

from ..errors import ArmbtError
from ..planning import layout
from ..planning.sight import camera_centre, hides_any, view_clear_at
from .execute import in_flight


@dataclass
class Verdict:
    """The outcome of one check: ``problem`` (None: seen in place, or not decidable from this frame) and a
    line saying what the frame showed."""

    problem: str | None
    seen: str
    rests: bool = False  #: the block was seen resting at its slot (not just "the next look decides")


def trace_frame(context, frame, extrinsics, detections=()) -> None:
    """Log a frame and its detections (2-D boxes around each top face, labelled like the seed's GUI) to the
    run's tracer, when tracing is on."""
    tracer = getattr(context, "tracer", None)
    if tracer is None:
        return
    labelled = []
    for b in detections:
        x0, y0 = b.contour.min(axis=0)
        x1, y1 = b.contour.max(axis=0)
        labelled.append({"bbox": (x0, y0, x1, y1), "colour": b.colour, "size": b.size,
                         "position": b.position, "yaw": b.yaw, "level": b.level,
                         "label": f"{b.colour} {b.size} L{b.level}"})
    tracer.log_frame(frame, extrinsics=extrinsics, detections=labelled)


def rests_at(found, colour: str, size: str, slot: layout.Slot, has_depth: bool) -> Verdict:
    """Judge a detection (:class:`~armbt.vision.detection.Detection`) for a block of ``colour`` and ``size``
    released at ``slot`` (its ``position`` is the block's top-face centre as planned)."""
    where = np.asarray(slot.position[:2], dtype=float)
    top = float(slot.position[2])
    name = f"{colour} {size} block"
    mm = f"({1000 * where[0]:.0f}, {1000 * where[1]:.0f}) mm"

    def off(b) -> float:  # m across the board from the slot
        return float(np.hypot(*(np.asarray(b.position[:2], dtype=float) - where)))

    def too_low_or_high(b) -> bool:
        return has_depth and abs(float(b.position[2]) - top) > 0.5 * layout.SIZES[size]

    same = sorted((b for b in found.blocks if b.colour == colour and b.size == size), key=off)
    if any(off(b) <= layout.PLACED_TOLERANCE and not too_low_or_high(b) for b in same):
        return Verdict(None, f"the {name} rests at {mm}", rests=True)
    if found.unexplained:
        return Verdict(None, f"the {name} is not seen at {mm}, but the view is not clear "
                             f"({len(found.unexplained)} unexplained regions): the next look decides")
    over = [b for b in found.blocks if off(b) <= layout.PLACED_TOLERANCE and (b.colour, b.size) != (colour, size)
            and (not has_depth or float(b.position[2]) > top + 0.5 * layout.SIZES[b.size])]
    if over and not any(off(b) <= layout.PLACED_TOLERANCE for b in same):
        # another block stands where the released one was put (on it, set there by someone): it hides it
        return Verdict(None, f"the {over[0].colour} {over[0].size} block stands over the {name} at {mm}: "
                             "the next look decides")
    if not has_depth and slot.support_height > layout.STACK_Z_TOL:
        return Verdict(None, f"a colour-only frame cannot tell the height of the {name} at {mm}: "
                             "the next look decides")
    if not same:
        return Verdict(f"the {name} is not where it was put {mm}: none is seen", "none seen")
    nearest = same[0]
    why = (f"its top is at {1000 * float(nearest.position[2]):.0f} mm, not {1000 * top:.0f} mm"
           if off(nearest) <= layout.PLACED_TOLERANCE else f"the nearest is {1000 * off(nearest):.0f} mm away")
    return Verdict(f"the {name} is not where it was put {mm}: {why}", why)


class ReleaseCheck:
    """The last part of a skill that let a block go: wait until the arm's retreat (handed over, still
    running) no longer hides ``blocks`` from the camera, then judge one frame.

    :meth:`status` is RUNNING (a wake asked for) until then, then SUCCESS -- also when there is no camera or
    no camera pose to judge with -- or the skill's FAILURE naming where the block is instead."""

    def __init__(self, skill_, colour: str, size: str, slot: layout.Slot, extrinsics, blocks, prefix: str = "",
                 move: dict | None = None):
        self.skill, self.colour, self.size, self.slot = skill_, colour, size, slot
        self.move = move  # the run's record of this move (RunContext.note_move): gets ``seen_at`` once seen there
        self.extrinsics, self.prefix = extrinsics, prefix
        self.camera_at = camera = camera_centre(extrinsics)
        now = skill_.clock.now()
        self.due: float | None = None  # None: nothing to judge with
        if camera is not None and skill_.camera is not None:
            flight = in_flight(skill_.arm, now)
            clear = view_clear_at(skill_.arm.model, flight, now, camera, blocks) if flight is not None else now
            self.due = clear if clear is not None else flight.end

    def status(self) -> Status:
        skill_ = self.skill
        if self.due is None:
            return Status.SUCCESS
        if skill_.clock.now() < self.due - 1e-9:
            skill_.context.wake_at(self.due)
            skill_.feedback_message = "released: waiting for the arm to clear the camera's view"
            return Status.RUNNING
        released = layout.Block(self.colour, self.size, tuple(self.slot.position), float(self.slot.yaw or 0.0))
        if hides_any(skill_.arm.model, skill_.arm.joint_positions(), self.camera_at, [released]):
            # a retreat that ends over the block (no clear-view move after it): the next look moves aside
            skill_.feedback_message = "released: the arm hides the block from the camera, the next look decides"
            return Status.SUCCESS
        verdict = check_release(skill_, self.colour, self.size, self.slot, self.extrinsics)
        if verdict.problem is not None:
            if self.move is not None and verdict.seen == "none seen":
                # let go at its slot from between the fingers, and now seen nowhere: where it went since is
                # the question (a person may have taken it), not the way here
                self.move["vanished_at"] = skill_.clock.now()
            return skill_.fail(f"{self.prefix}: {verdict.problem}" if self.prefix else verdict.problem)
        if self.move is not None and verdict.rests:
            self.move["seen_at"] = skill_.clock.now()  # where it stood, and when, with the arm out of the way
        skill_.feedback_message = verdict.seen
        return Status.SUCCESS


def check_release(skill_, colour: str, size: str, slot: layout.Slot, extrinsics) -> Verdict:
    """Take one frame with the skill's camera and judge where the released block rests."""
    from ..vision.blocks import detect

    try:
        frame = skill_.camera.capture()
        found = detect(frame.rgb, frame.depth, frame.intrinsics, extrinsics)
    except ArmbtError as error:
        return Verdict(None, f"the look after the release failed ({error}): the next look decides")
    trace_frame(skill_.context, frame, extrinsics, found.blocks)
    return rests_at(found, colour, size, slot, has_depth=frame.depth is not None)
