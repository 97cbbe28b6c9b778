"""Looking at the board: ``calibrate`` (camera pose from the tags) and ``detect`` (the block list).

Both first get the arm out of the camera's view of the board (unless ``park: false``), then capture one
frame from the backend's camera and run the real vision code on it -- in the sim too, on the rendered
frame. ``detect`` with a known camera pose looks from where the arm is when the arm hides none of the
blocks it knows of (the last block list, the slot just placed on) from the camera, else from a pose a
short clear move aside, else from the first pose on the way to the arm raised upright at its waist
angle that hides none, else from the park pose: the camera's view of the blocks is what matters, and
a park after every place costs two long moves. A look from anywhere else that leaves coloured
foreground unexplained is taken again from the park pose (once).
A tracer on the run context receives the frame and the detections.
"""

from __future__ import annotations

from py_trees.common import Status

from ..bt import Param, Ref, skill
from ..errors import ArmbtError
from ..planning import layout, recipes
from ..planning.recipes import Step
from ..planning.sight import LOOK_FRACTIONS, camera_centre, hides_any, look_aside, view_clear_at
from .base import DISTRACTORS, UNEXPLAINED, MotionSkill, named_pose, near
from .execute import PlanExecution, in_flight
from .manipulation import BLOCKS
from .verify import trace_frame

EXTRINSICS_KEY = "camera_extrinsics"


class _Looking(MotionSkill):
    """Park (a motion), then capture and interpret one frame in :meth:`look`.

    A look parks only when the arm would hide a block it knows of (else it moves aside or looks from where
    it is); with ``full_view`` (``achieve``'s look after a failed fix) it always parks: the arm hides nothing
    that may have come since."""

    full_view = False

    def setup(self, **kwargs) -> None:
        """Before the run: the tag detectors a look may need (see :class:`~armbt.bt.runner.Runner`)."""
        if self.camera is not None:
            from ..vision.calibration import prepare

            prepare()

    def plan(self):
        if self.camera is None:
            raise self.error(f"{self.skill_name} needs a camera, and this backend has none")
        q = self.resting_joints()
        self.look_at = None
        # a look move taking a moving arm over: its corner is checked as the park route's obstacles, empty-handed
        self.scene = (self._obstacles(), None, recipes.params_for("adaptive", model=self.arm.model))
        if not self.params["park"] or near(q, named_pose(self.arm.model, "park")):
            return []
        camera = self._camera_centre()
        if camera is not None and not self.full_view:
            obstacles = self._obstacles()
            if not hides_any(self.arm.model, q, camera, obstacles):
                flight = in_flight(self.arm, self.clock.now())
                if flight is not None:
                    self.look_at = view_clear_at(self.arm.model, flight, self.clock.now(), camera, obstacles)
                return []
            near_look = look_aside(self.arm.model, q, camera, obstacles)
            if near_look is not None:
                return [Step("look", near_look)]
            up = self.arm.model.pose("upright")
            up[0], up[self.arm.model.roll] = q[0], q[self.arm.model.roll]
            for f in LOOK_FRACTIONS:  # the first pose on the way up that hides nothing (the way is clear)
                look = q + f * (up - q)
                if not hides_any(self.arm.model, look, camera, obstacles):
                    return [Step("upright" if f == 1.0 else "look", look)]
        return self._park_steps(q)

    def update(self) -> Status:
        if getattr(self, "look_at", None) is not None and self.plan_error is None:
            if self.clock.now() < self.look_at - 1e-9:
                self.context.wake_at(self.look_at)
                return Status.RUNNING
            self.look_at = None  # the frame is taken while the arm finishes its move, out of the view
            return self.finish()
        return super().update()

    def _park_steps(self, q) -> list:
        route = recipes.park_route(self.arm.model, q, named_pose(self.arm.model, "park"), self._obstacles())
        return [Step(name, q, blend=name != "park")
                for name, q in route]

    def initialise(self) -> None:
        self.looked_again = False
        super().initialise()

    def _park_to_look_again(self) -> bool:
        """Start the park route when this look was taken from anywhere but the park pose, once per run of
        the skill (True: started). An arm beside the view can make a block's surroundings read higher than
        it ("occluded"): a block just placed would be hidden from the next plan."""
        q = self.arm.joint_positions()
        if self.looked_again or not self.params["park"] or near(q, named_pose(self.arm.model, "park")):
            return False
        self.looked_again = True
        self.execution = PlanExecution(self.arm, self.clock, self._park_steps(q), speed=self._speed(),
                                       line_speed=self._line_speed(), accel=self._accel())
        self.execution.start()
        return True

    def _camera_centre(self):
        """Where the camera is (world, m) when a calibration is known; None before (calibrate parks)."""
        return camera_centre(self.params["calibration"]) if "calibration" in self.params else None

    def _obstacles(self) -> list:
        """What the arm must not sweep on its way to park: its ``blocks``, ``distractors``, ``unexplained``
        and ``slot`` parameters (by default the last block list, its distractors, the foreground vision could
        not explain, and the slot a block was last placed on, which is not in the list yet)."""
        from .manipulation import _distractor

        out = [layout.as_block(b) for b in self.params["blocks"] or []]
        for key in ("distractors", "unexplained"):  # something stands there, whatever it is
            out += [layout.as_block(_distractor(d)) for d in self.params[key] or []]
        slot = self.params["slot"]
        if isinstance(slot, layout.Slot):
            out.append(layout.as_block({"colour": "placed", "size": "large", "position": list(slot.position)}))
        return out

    def finish(self) -> Status:
        try:
            frame = self.camera.capture()
            return self.look(frame)
        except ArmbtError as error:
            return self.fail(str(error))

    def look(self, frame) -> Status:  # pragma: no cover - subclasses override
        raise NotImplementedError

    def _trace(self, frame, extrinsics, detections=()) -> None:
        trace_frame(self.context, frame, extrinsics, detections)


PARK = Param("park", "bool", default=True, doc="park the arm out of the camera's view first")
#: what the park route avoids (declared, so a tree that keeps its slot under another key can say so)
AVOID = [BLOCKS, DISTRACTORS, UNEXPLAINED,
         Param("slot", "any", default=Ref("slot", optional=True), holds="slot",
               doc="a slot just placed on, not yet in the block list (default: $slot if set)")]


@skill("calibrate")
class Calibrate(_Looking):
    """Solve the camera pose from the board's AprilTags; writes it to the blackboard."""

    params = [
        PARK,
        *AVOID,
        Param(
            "into", "key", writes=True, default=EXTRINSICS_KEY, holds="extrinsics", doc="blackboard key for the pose"
        ),
    ]

    def look(self, frame) -> Status:
        from ..vision.calibration import calibrate

        extrinsics = calibrate(frame.rgb, frame.intrinsics, depth=frame.depth)
        self.blackboard[self.params["into"]] = extrinsics
        self.feedback_message = (f"{len(extrinsics.tags)} tags, {extrinsics.reprojection_error:.2f} px"
                                 + (f"; {extrinsics.note}" if extrinsics.note else ""))
        self._trace(frame, extrinsics)
        return Status.SUCCESS


@skill("detect")
class Detect(_Looking):
    """Capture a frame and detect the blocks; writes the block list (dicts) to the blackboard.

    Uses the calibration in ``camera_extrinsics`` if a ``calibrate`` ran, else calibrates from the same
    frame. Succeeds even when no block is seen (the list is empty); coloured foreground that is neither
    a block nor a distractor goes to ``unexplained`` (dicts: colour, position, reason, area_mm2), so a
    goal check can tell an empty board from one vision could not read. The run's first block list is also
    kept in ``first_into`` (written once): what the goal check counts the final blocks against.
    """

    params = [
        PARK,
        *AVOID,
        Param(
            "calibration",
            "any",
            default=Ref(EXTRINSICS_KEY, optional=True),
            holds="extrinsics",
            doc="the camera pose from calibrate (default: $camera_extrinsics if set, else calibrate from this frame)",
        ),
        Param("into", "key", writes=True, default="blocks", holds="blocks", doc="blackboard key for the block list"),
        Param(
            "distractors_into",
            "key",
            writes=True,
            default="distractors",
            holds="distractors",
            doc="blackboard key for distractors",
        ),
        Param(
            "unexplained_into",
            "key",
            writes=True,
            default="unexplained",
            holds="unexplained",
            doc="blackboard key for coloured foreground that is neither a block nor a distractor",
        ),
        Param(
            "first_into",
            "key",
            writes=True,
            default="blocks_at_start",
            holds="blocks",
            doc="blackboard key for the run's first block list (written by the first detect only)",
        ),
        Param(
            "first_distractors_into",
            "key",
            writes=True,
            default="distractors_at_start",
            holds="distractors",
            doc="blackboard key for the run's first distractor list (written with first_into)",
        ),
    ]
    writes = (EXTRINSICS_KEY,)  # when it had to calibrate from its own frame

    def look(self, frame) -> Status:
        from ..vision.blocks import detect
        from ..vision.calibration import calibrate

        extrinsics = self.params["calibration"]
        if extrinsics is None:
            extrinsics = calibrate(frame.rgb, frame.intrinsics, depth=frame.depth)
            self.blackboard[self.key(EXTRINSICS_KEY)] = extrinsics
        found = detect(frame.rgb, frame.depth, frame.intrinsics, extrinsics)  # depth None: colour-only estimate
        if found.unexplained and self._park_to_look_again():
            self.feedback_message = f"{len(found.unexplained)} unexplained coloured regions: parking to look again"
            return Status.RUNNING
        blocks = [dict(b.to_json(), confidence=round(float(b.confidence), 3)) for b in found.blocks]
        self.blackboard[self.params["into"]] = blocks
        if self.blackboard.get(self.params["first_into"]) is None:
            # the blocks the run started with: a block that later leaves the board or the camera's view is
            # missing from every list after, and only a count against this one tells the goal check so
            self.blackboard[self.params["first_into"]] = blocks
            self.blackboard[self.params["first_distractors_into"]] = [d.to_json() for d in found.distractors]
        self.blackboard[self.params["distractors_into"]] = [d.to_json() for d in found.distractors]
        self.blackboard[self.params["unexplained_into"]] = [u.to_json() for u in found.unexplained]
        self.feedback_message = f"{len(blocks)} blocks"
        if found.unexplained:
            reasons = sorted({u.reason for u in found.unexplained})
            self.feedback_message += (f"; {len(found.unexplained)} unexplained coloured regions "
                                      f"({found.unexplained_area * 1e6:.0f} mm2: {', '.join(reasons)})")
        self._trace(frame, extrinsics, found.blocks)
        return Status.SUCCESS
