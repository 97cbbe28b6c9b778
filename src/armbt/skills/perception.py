"""Looking at the board: ``calibrate`` (camera pose from the tags) and ``detect`` (the block list).

Both first park the arm out of the camera's view (unless ``park: false``), then capture one frame
from the backend's camera and run the real vision code on it -- in the sim too, on the rendered frame.
A tracer on the run context receives the frame and the detections.
"""

from __future__ import annotations

from py_trees.common import Status

from ..bt import Param, Ref
from ..errors import ArmbtError
from ..planning import layout, recipes
from ..planning.recipes import Step
from .base import DISTRACTORS, MotionSkill, named_pose, near
from .manipulation import BLOCKS

EXTRINSICS_KEY = "camera_extrinsics"


class _Looking(MotionSkill):
    """Park (a motion), then capture and interpret one frame in :meth:`look`."""

    def plan(self):
        if self.camera is None:
            raise self.error(f"{self.skill_name} needs a camera, and this backend has none")
        if not self.params["park"] or near(self.arm.joint_positions(), named_pose("park")):
            return []
        route = recipes.park_route(self.arm.model, self.arm.joint_positions(), named_pose("park"),
                                   self._obstacles())
        return [Step(name, q, settle=0.1 if name == "park" else 0.0) for name, q in route]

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
        tracer = getattr(self.context, "tracer", None)
        if tracer is None:
            return
        labelled = []
        for b in detections:  # 2-D boxes around each top face, labelled like the seed's GUI
            x0, y0 = b.contour.min(axis=0)
            x1, y1 = b.contour.max(axis=0)
            labelled.append({"bbox": (x0, y0, x1, y1), "colour": b.colour, "size": b.size,
                             "position": b.position, "yaw": b.yaw, "level": b.level,
                             "label": f"{b.colour} {b.size} L{b.level}"})
        tracer.log_frame(frame, extrinsics=extrinsics, detections=labelled)


PARK = Param("park", "bool", default=True, doc="park the arm out of the camera's view first")
#: what the park route avoids (declared, so a tree that keeps its slot under another key can say so)
AVOID = [BLOCKS, DISTRACTORS,
         Param("unexplained", "any", default=Ref("unexplained", optional=True), holds="unexplained",
               doc="foreground the last detect could not explain (default: $unexplained if set)"),
         Param("slot", "any", default=Ref("slot", optional=True), holds="slot",
               doc="a slot just placed on, not yet in the block list (default: $slot if set)")]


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


class Detect(_Looking):
    """Capture a frame and detect the blocks; writes the block list (dicts) to the blackboard.

    Uses the calibration in ``camera_extrinsics`` if a ``calibrate`` ran, else calibrates from the same
    frame. Succeeds even when no block is seen (the list is empty); coloured foreground that is neither
    a block nor a distractor goes to ``unexplained`` (dicts: colour, position, reason, area_mm2), so a
    goal check can tell an empty board from one vision could not read.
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
        blocks = [dict(b.to_json(), confidence=round(float(b.confidence), 3)) for b in found.blocks]
        self.blackboard[self.params["into"]] = blocks
        self.blackboard[self.params["distractors_into"]] = [d.to_json() for d in found.distractors]
        self.blackboard[self.params["unexplained_into"]] = [u.to_json() for u in found.unexplained]
        self.feedback_message = f"{len(blocks)} blocks"
        if found.unexplained:
            reasons = sorted({u.reason for u in found.unexplained})
            self.feedback_message += (f"; {len(found.unexplained)} unexplained coloured regions "
                                      f"({found.unexplained_area * 1e6:.0f} mm2: {', '.join(reasons)})")
        self._trace(frame, extrinsics, found.blocks)
        return Status.SUCCESS
