"""Rerun tracing of a run: tree states, joints, gripper path, arm, blocks, camera.

This is the only module of armbt (with :mod:`armbt.trace_read`, which reads recordings back) that
imports ``rerun``; it imports it lazily, so ``import armbt.trace`` is cheap and a run without
``--trace``/``--viewer`` never loads rerun at all.

How a run uses it (the runner / ``armbt run``)::

    tracer = open_tracer(args.trace, viewer=args.viewer)      # NULL_TRACER when both are off
    tracer.start(root, model=backend.arm.model, urdf_path=urdf, backend=backend, tree_name="event1")
    try:
        while ...:
            root.tick_once()
            tracer.on_tick(tick, backend.clock.now(), root, backend)   # after the tick, before advance
            backend.clock.advance(period)
    finally:
        tracer.close(result="SUCCESS", reason=None)           # flushes; safe to call twice / from a signal

Skills and vision may add :meth:`Tracer.log_frame` (a captured camera frame with its extrinsics and
detections), :meth:`Tracer.log_blocks` (ground truth or detections as boxes) and :meth:`Tracer.log_text`.

Timelines: ``tick`` (sequence, the runner's tick number) and ``robot_time`` (duration, the backend
clock's seconds -- never wall time).

Entity layout (``trace_read`` and the default blueprint rely on it):

=========================== =============================================================
``tree/graph``              GraphNodes laid out as a tree: ids, positions, labels and GraphEdges
                            static; the status colours on the timeline (a static colour would
                            shadow every later one)
``tree/nodes/<i>_<label>``  one StateChange lane per node, numbered in tree order (static
                            StateConfiguration colours); ``run/info`` maps node paths to lanes
``log/tree``                TextLog line per status transition (WARN with the reason on a leaf's
                            FAILURE, except a loop condition's: the loop ending is INFO)
``log/run``                 TextLog: run start/end, user lines from :meth:`Tracer.log_text`
``arm/joints``              Scalars, one column per joint (rad), one row per tick
``arm/gripper``             Scalars, gripper opening (m), one row per tick (a plot of its own)
``world/ee``                Points3D, the gripper point now
``world/ee_path/<k>``       LineStrips3D pieces of the gripper-point path, coloured by running skill
``world/ee_path/legend/<skill>``  one labelled point per skill, on its first strip (the legend)
``robot/<name>``            the URDF's visual geometry (one path segment), animated by ``transforms``
                            (parent/child frames per joint); ``world/robot_mount`` joins its root
                            link's frame to ``/world``'s
``world/arm``               fallback without a URDF: the FK skeleton through the joint axes
``world/board``, ``world/tags``  the board and its AprilTags (static)
``world/blocks/<source>``   Boxes3D of blocks (``truth`` from the sim, ``detected`` from vision)
``world/camera``            Transform3D (extrinsics) + Pinhole; ``/rgb`` image, ``/detections``
``camera/depth``            depth images, only with ``depth=True`` (their own view, never over the colour)
``run/info``                static TextDocument: tree name, node list, start options
``run/result``              TextDocument logged by :meth:`Tracer.close`
=========================== =============================================================

The recording carries one blueprint (:meth:`Tracer.default_blueprint`): the same layout in a saved
file and in the live viewer.

Cost: per tick the tracer walks the tree comparing statuses (logging only transitions: a state lane
holds its value until the next change) and appends the arm sample to in-memory buffers; every
``batch_ticks`` ticks the buffers go out as columns (``send_columns``) and, at most once per
``flush_seconds`` of wall time, the recording is flushed to disk -- so a process killed hard loses
at most that much, and an interrupted run that reaches ``close()`` loses nothing.
"""

from __future__ import annotations

import atexit
import json
import math
import re
import threading
import time
import weakref
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np

from .world import BOARD_X, BOARD_Y
from .world import SIZES as BLOCK_SIZES

#: status names in lane order; py_trees.common.Status values are the first four
STATUSES = ("INVALID", "RUNNING", "SUCCESS", "FAILURE", "ERROR")
#: 0xRRGGBBAA per status (lanes and graph nodes)
STATUS_COLORS = {
    "INVALID": 0x8C8C8CFF,
    "RUNNING": 0xF2B705FF,
    "SUCCESS": 0x2EA043FF,
    "FAILURE": 0xD73A49FF,
    "ERROR": 0x8250DFFF,  # RUNNING when a fault or Ctrl-C halted the run (not a py_trees status)
}

#: named block colours (ROYGBV + pink, DOMAIN.md) as 0xRRGGBBAA
BLOCK_COLORS = {
    "red": 0xD62728FF,
    "orange": 0xFF7F0EFF,
    "yellow": 0xF5D10BFF,
    "green": 0x2CA02CFF,
    "blue": 0x1F5FD6FF,
    "violet": 0x8E44ADFF,
    "purple": 0x8E44ADFF,
    "pink": 0xF06EAAFF,
    "black": 0x202020FF,
    "white": 0xF0F0F0FF,
}
#: colours the EE path cycles through, one per skill kind (stable within a recording)
SKILL_PALETTE = (
    0x1F77B4FF, 0xFF7F0EFF, 0x2CA02CFF, 0xD62728FF, 0x9467BDFF,
    0x8C564BFF, 0xE377C2FF, 0x17BECFFF, 0xBCBD22FF, 0x7F7F7FFF,
)
IDLE_COLOR = 0xA0A0A0FF
BOARD_GRID = 0.05

TIMELINE_TICK = "tick"
TIMELINE_TIME = "robot_time"

#: the transform frame of the ``/world`` entity; the URDF's root link is attached to it
WORLD_FRAME = "tf#/world"
#: where the 3-D view's eye starts: behind and to the right of the arm, looking at the board
EYE_POSITION = (0.60, -0.75, 0.75)
EYE_TARGET = (0.0, 0.10, 0.25)
#: how far below the camera its frustum's image plane is drawn (m): long enough to reach into a
#: view framed on the board (the camera hangs about 1 m above it)
FRUSTUM_DEPTH = 0.35
#: depth images (``depth=True``) go here, outside ``/world/camera``: under the pinhole they would
#: be drawn over the colour image and as a point cloud in the 3-D view
DEPTH_ENTITY = "/camera/depth"
#: one clearly different colour per joint (waist, shoulder, elbow, wrist angle, wrist rotate, ...)
JOINT_COLORS = (0x1F77B4FF, 0xFF7F0EFF, 0x2CA02CFF, 0xD62728FF, 0x9467BDFF, 0x8C564BFF, 0xE377C2FF)


# ---------------------------------------------------------------------------------------------
# the no-op path
# ---------------------------------------------------------------------------------------------
class NullTracer:
    """Tracing off: every method does nothing and rerun is never imported.

    The runner may call it unconditionally (a method call that returns at once) or test
    ``tracer.enabled`` to skip work it would do only for the trace (e.g. rendering a frame).
    """

    enabled = False
    path: Path | None = None

    def start(self, *args, **kwargs) -> None:
        pass

    def tree_snapshot(self, *args, **kwargs) -> None:
        pass

    def on_tick(self, *args, **kwargs) -> None:
        pass

    def log_frame(self, *args, **kwargs) -> None:
        pass

    def log_blocks(self, *args, **kwargs) -> None:
        pass

    def log_detections(self, *args, **kwargs) -> None:
        pass

    def log_text(self, *args, **kwargs) -> None:
        pass

    def flush(self) -> None:
        pass

    def close(self, *args, **kwargs) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        pass


NULL_TRACER = NullTracer()


def open_tracer(path: str | Path | None = None, viewer: bool = False, **options: Any) -> "Tracer | NullTracer":
    """The tracer ``armbt run --trace FILE [--viewer]`` wants.

    ``path`` None and ``viewer`` False -> :data:`NULL_TRACER` (nothing imported, nothing logged).
    ``viewer`` True spawns the rerun viewer and streams to it live; with a ``path`` too, the same
    data is also saved. ``options`` go to :class:`Tracer` (``batch_ticks``, ``flush_seconds``,
    ``application_id``, ``recording_name``, ``images``, ``depth``).
    """
    if path is None and not viewer:
        return NULL_TRACER
    return Tracer(path=path, viewer=viewer, **options)


# ---------------------------------------------------------------------------------------------
# helpers (pure; no rerun)
# ---------------------------------------------------------------------------------------------
_SAFE = re.compile(r"[^A-Za-z0-9_\-]+")


def _segment(name: str) -> str:
    """One entity-path segment from a node name (readable, no escaping needed)."""
    seg = _SAFE.sub("_", str(name)).strip("_")
    return seg or "node"


_STATUS_NAMES: dict = {}


def _status_name(status: Any) -> str:
    # called for every node on every tick: py_trees' Status members are cached by identity
    name = _STATUS_NAMES.get(status)
    if name is None:
        value = getattr(status, "value", status)
        name = str(value) if value is not None else "INVALID"
        if len(_STATUS_NAMES) < 16:
            _STATUS_NAMES[status] = name
    return name


def _get(obj: Any, *names: str, default: Any = None) -> Any:
    """First present field among ``names`` of a dict or an object."""
    for name in names:
        if isinstance(obj, dict):
            if name in obj and obj[name] is not None:
                return obj[name]
        else:
            value = getattr(obj, name, None)
            if value is not None:
                return value
    return default


def color_u32(color: Any, default: int = 0xC0C0C0FF) -> int:
    """A colour name, 0xRRGGBBAA int, (r, g, b[, a]) 0-255 ints or 0-1 floats -> 0xRRGGBBAA."""
    if color is None:
        return default
    if isinstance(color, (int, np.integer)) and not isinstance(color, bool):
        return int(color) & 0xFFFFFFFF
    if isinstance(color, str):
        return BLOCK_COLORS.get(color.strip().lower(), default)
    try:
        c = [float(v) for v in color]
    except TypeError:
        return default
    if len(c) not in (3, 4):
        return default
    if all(v <= 1.0 for v in c):
        c = [v * 255.0 for v in c]
    if len(c) == 3:
        c.append(255.0)
    r, g, b, a = (int(round(min(max(v, 0.0), 255.0))) for v in c)
    return (r << 24) | (g << 16) | (b << 8) | a


def node_reason(node: Any) -> str:
    """Why a node ended as it did: armbt skills set ``failure_reason``; else ``reason``; else py_trees' feedback."""
    for attr in ("failure_reason", "reason", "feedback_message"):
        value = getattr(node, attr, None)
        if value:
            return str(value)
    return ""


def node_kind(node: Any) -> str:
    """Skill name of a leaf (``skill_name`` of armbt skills) or the class name."""
    return getattr(node, "skill_name", "") or type(node).__name__


@dataclass
class _Node:
    node: Any
    path: str  # the node's place in the tree, e.g. "root/pick/retry" (unique; graph node id)
    parent: int  # index of the parent node, -1 for the root
    depth: int
    kind: str
    where: str
    is_leaf: bool
    label: str = ""  # what a person reads: the name, made unique with the tree file's line
    lane: str = ""  # entity path of the node's state lane, e.g. "tree/nodes/07_pickup"
    loop_condition: str = ""  # "while"/"until" for a loop's condition node, "in" for a node below one


def index_tree(root: Any) -> list[_Node]:
    """Pre-order list of a py_trees tree with unique paths, labels and state-lane entity paths."""
    out: list[_Node] = []
    try:
        from .bt.nodes import While
    except Exception:  # pragma: no cover - bt is part of the package
        While = ()

    def visit(node: Any, parent: int, parent_path: str, depth: int, used: set, condition: str) -> None:
        seg = _segment(node.name)
        base, k = seg, 2
        while seg in used:
            seg = f"{base}_{k}"
            k += 1
        used.add(seg)
        path = f"{parent_path}/{seg}" if parent_path else seg
        children = list(getattr(node, "children", []) or [])
        child = getattr(node, "decorated", None)
        if not children and child is not None:
            children = [child]
        out.append(_Node(node, path, parent, depth, node_kind(node), str(getattr(node, "where", "") or ""),
                         not children, loop_condition=condition))
        me = len(out) - 1
        sibling_names: set = set()
        loop = ("until" if getattr(node, "until", False) else "while") if While and isinstance(node, While) else ""
        for i, c in enumerate(children):
            visit(c, me, path, depth + 1, sibling_names, loop if loop and i == 0 else "in" if condition else "")

    visit(root, -1, "", 0, set(), "")
    _name_nodes(out)
    return out


def _base_label(n: _Node) -> str:
    name = str(getattr(n.node, "name", "") or n.path.rsplit("/", 1)[-1])
    return name if n.kind in (name, type(n.node).__name__) else f"{name} [{n.kind}]"


def _name_nodes(nodes: list[_Node]) -> None:
    """Labels and lanes. A name used once is its own label; a repeated one ("detect" x3) gets the
    line of the tree file it comes from ("detect L26"), else its index. Lanes are flat entities
    numbered in tree order, so the state view lists them top-down like the file and each lane's
    title fits ("/tree/nodes/07_pickup" rather than the node's nested path)."""
    bases = [_base_label(n) for n in nodes]
    counts: dict[str, int] = {}
    for b in bases:
        counts[b] = counts.get(b, 0) + 1
    labels = []
    for i, (n, b) in enumerate(zip(nodes, bases)):
        line = n.where.rsplit(":", 2)[-2] if n.where.count(":") >= 2 else ""
        labels.append(b if counts[b] == 1 else f"{b} L{line}" if line.isdigit() else f"{b} #{i}")
    seen: dict[str, int] = {}
    for i, label in enumerate(labels):  # two nodes on one line (rare): keep labels unique anyway
        if labels.count(label) > 1:
            seen[label] = seen.get(label, 0) + 1
            labels[i] = f"{label} #{seen[label]}"
    width = len(str(max(len(nodes) - 1, 9)))
    for i, (n, label) in enumerate(zip(nodes, labels)):
        n.label = label
        n.lane = f"tree/nodes/{i:0{width}d}_{_segment(label)}"  # plain characters: the lane title is the path


def tree_layout(nodes: Sequence[_Node], dx: float = 115.0, dy: float = 34.0) -> np.ndarray:
    """(N, 2) positions for a tidy left-to-right drawing: depth along x, leaves evenly spaced down
    the view in tree order (as the file reads), each parent level with the middle of its children.
    Left to right because trees are wider than deep and the graph view is wider than tall: the
    drawing fills it at a larger scale, so the labels stay readable."""
    children: list[list[int]] = [[] for _ in nodes]
    for i, n in enumerate(nodes):
        if n.parent >= 0:
            children[n.parent].append(i)
    pos = np.zeros((len(nodes), 2))
    next_leaf = [0.0]

    def place(i: int) -> float:
        if not children[i]:
            y = next_leaf[0]
            next_leaf[0] += dy
        else:
            ys = [place(c) for c in children[i]]
            y = 0.5 * (ys[0] + ys[-1])
        pos[i] = (nodes[i].depth * dx, y)
        return y

    if nodes:
        place(0)
    return pos


def arm_axis_points(model: Any) -> np.ndarray:
    """Home-pose points of the FK skeleton: base, a point on each joint axis 2..5, gripper point.

    A point on axis i is ``w x v`` (v = -w x q for unit w). The wrist-roll axis point is taken at
    the wrist-pitch point's y so the skeleton follows the arm.
    """
    S = np.asarray(model.S, dtype=float)
    pts = [np.zeros(3)]
    for i in range(1, S.shape[1]):
        w, v = S[:3, i], S[3:, i]
        pts.append(np.cross(w, v))
    if len(pts) >= 5:  # roll axis (along y): put its point level with the wrist-pitch point
        roll = pts[4].copy()
        roll[1] = pts[3][1] + 0.5 * (np.asarray(model.M)[1, 3] - pts[3][1])
        pts[4] = roll
    pts.append(np.asarray(model.M, dtype=float)[:3, 3])
    return np.array(pts)


def _rodrigues_batch(w: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """(N,) angles about unit axis w -> (N, 3, 3) rotations."""
    K = np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])
    s, c = np.sin(theta)[:, None, None], np.cos(theta)[:, None, None]
    return np.eye(3)[None] + s * K[None] + (1.0 - c) * (K @ K)[None]


def skeleton_batch(model: Any, Q: np.ndarray) -> np.ndarray:
    """(N, 5) joint angles -> (N, 6, 3) skeleton points (PoE, vectorised over N).

    Points: base, a point on each of axes 2..5, the gripper point. The point on axis k moves with
    joints 1..k-1 (its own rotation leaves it fixed); the gripper point moves with all five, so
    the last point equals ``kinematics.fk(model, q)[:3, 3]``.
    """
    Q = np.asarray(Q, dtype=float).reshape(-1, 5)
    S = np.asarray(model.S, dtype=float)
    home = arm_axis_points(model)  # (6, 3)
    N = len(Q)
    R = np.broadcast_to(np.eye(3), (N, 3, 3)).copy()
    p = np.zeros((N, 3))
    out = np.empty((N, len(home), 3))
    out[:, 0] = home[0]
    for j in range(5):
        w, v = S[:3, j], S[3:, j]
        q_axis = np.cross(w, v)
        Rj = _rodrigues_batch(w, Q[:, j])
        tj = q_axis[None] - Rj @ q_axis  # exp([S_j] t) = (Rj, (I - Rj) q_axis)
        p = p + np.einsum("nij,nj->ni", R, tj)  # T <- T @ E_j
        R = R @ Rj
        out[:, j + 1] = p + np.einsum("nij,j->ni", R, home[j + 1])
    return out


# ---------------------------------------------------------------------------------------------
# the tracer
# ---------------------------------------------------------------------------------------------
_LIVE: "weakref.WeakSet[Tracer]" = weakref.WeakSet()


def _close_all_at_exit() -> None:
    for tracer in list(_LIVE):
        try:
            tracer.close()
        except Exception:  # pragma: no cover - interpreter shutdown
            pass


atexit.register(_close_all_at_exit)


class Tracer:
    """Writes one run to a rerun recording (a ``.rrd`` file, a live viewer, or both).

    Args:
        path: ``.rrd`` file to write (parent directories are created), or None.
        viewer: spawn the rerun viewer and stream to it.
        batch_ticks: per-tick samples (joints, gripper, EE, arm pose) are sent every this many ticks.
        flush_seconds: flush to disk at most this often (wall seconds): bounds what a hard kill loses.
        blocks_every: read the backend's ground-truth blocks (``backend.world.blocks()``, the sim) every
            this many ticks and log them when they moved (0: never).
        images: log camera RGB (JPEG-compressed); depth: also log depth images (uint16 mm, at
            :data:`DEPTH_ENTITY`, in a view of their own). Off by default: in an event-4 run they were
            42 of the 50 MB the viewer holds in memory (on disk they compress to about 9 % of the file).
        jpeg_quality: 1-100.
        recording: an existing ``rerun.RecordingStream`` to log into (tests; embedding) instead of
            making one; sinks are then the caller's business.
    """

    enabled = True

    def __init__(self, path: str | Path | None = None, viewer: bool = False, *, batch_ticks: int = 100,
                 flush_seconds: float = 1.0, blocks_every: int = 20, images: bool = True, depth: bool = False, jpeg_quality: int = 80,
                 application_id: str = "armbt", recording_name: str | None = None, recording: Any = None,
                 spawn_options: dict | None = None):
        import rerun as rr
        import rerun.blueprint  # noqa: F401  (imported here so the blueprint is ready)

        self._rr = rr
        self.path = Path(path) if path is not None else None
        self.viewer = bool(viewer)
        self.batch_ticks = max(1, int(batch_ticks))
        self.flush_seconds = float(flush_seconds)
        self.images = bool(images)
        self.depth = bool(depth)
        self.jpeg_quality = int(jpeg_quality)
        self.blocks_every = int(blocks_every)
        self._truth_key: np.ndarray | None = None
        self._lock = threading.RLock()
        self._closed = False
        self._started = False
        self._nodes: list[_Node] = []
        self._by_id: dict[int, int] = {}
        self._last: list[str | None] = []
        self._graph_pos: np.ndarray | None = None
        self._model = None
        self._urdf = None
        self._urdf_joints: list[tuple[int, Any, float]] = []  # (model joint index or -1 gripper, joint, scale)
        self._skill_colors: dict[str, int] = {}
        self._clear_buffers()
        self._path_piece = 0
        self._path_tail: np.ndarray | None = None  # last point of the path (joins pieces)
        self._last_flush = time.monotonic()
        self._tick: int | None = None
        self._time: float | None = None
        self.ticks = 0

        self._own_recording = recording is None
        if recording is not None:
            self.rec = recording
        else:
            self.rec = rr.RecordingStream(application_id)
            if recording_name:
                try:
                    self.rec.send_recording_name(recording_name)
                except Exception:  # pragma: no cover - older SDKs
                    pass
            sinks = []
            if self.viewer:
                self.rec.spawn(connect=False, **(spawn_options or {}))
                sinks.append(rr.GrpcSink())
            if self.path is not None:
                self.path.parent.mkdir(parents=True, exist_ok=True)
                sinks.append(rr.FileSink(str(self.path)))
            self.rec.set_sinks(*sinks)
            # exactly one blueprint, active: it wins over a layout the viewer remembers for "armbt"
            self.rec.send_blueprint(self.default_blueprint(depth=self.depth), make_active=True, make_default=True)
        _LIVE.add(self)

    # ---- blueprint ---------------------------------------------------------------------------
    @staticmethod
    def default_blueprint(depth: bool = False):
        """The layout a recording opens with (sent once, when the tracer opens its sinks).

        Left: the 3-D world (board, tags, blocks, arm, gripper path, camera frustum) seen from behind
        the arm, over the camera image with its detections and the text log. Right: the tree graph
        in status colours, the node-state lanes, the joints and (own scale) the gripper opening.
        With ``depth``, the depth image gets a view of its own (it is never drawn over the colour).
        """
        import rerun as rr
        import rerun.blueprint as rrb

        world = rrb.Spatial3DView(
            # the camera's image and boxes are the camera view's: drawn here they would only be a
            # thumbnail on the frustum (and a 2-D visualiser without its pinhole before calibration)
            name="world", origin="/world", contents=["+ /world/**", "+ /robot/**", "+ /transforms/**",
                                                     "- /world/camera/rgb", "- /world/camera/detections"],
            # the URDF's links and the world's entities meet in the world frame (see _start_urdf)
            spatial_information=rrb.SpatialInformation(target_frame=WORLD_FRAME),
            eye_controls=rrb.EyeControls3D(position=EYE_POSITION, look_target=EYE_TARGET, eye_up=[0.0, 0.0, 1.0]),
            # the URDF's boxes carry no fill mode: draw them solid, not as a see-through wireframe
            defaults=[rr.Boxes3D.from_fields(fill_mode="solid")],
            line_grid=False,
        )
        camera = rrb.Spatial2DView(name="camera", origin="/world/camera",
                                   contents=["+ $origin/rgb", "+ $origin/detections"])
        images = [camera, rrb.Spatial2DView(name="depth", origin=DEPTH_ENTITY)] if depth else [camera]
        log = rrb.TextLogView(
            name="log", origin="/log",
            columns=rrb.TextLogColumns(
                timeline_columns=[rrb.encodings.TimelineColumn(TIMELINE_TIME)],
                text_log_columns=[rrb.encodings.TextLogColumn(kind, visible=kind != "EntityPath")
                                  for kind in ("LogLevel", "Body", "EntityPath")]),
            rows=rrb.TextLogRows(filter_by_log_level=["INFO", "WARN", "ERROR"]),
        )
        # the whole run on the time axes, however long: a live stream otherwise leaves them on its last minute
        whole = rrb.archetypes.TimeAxis(view_range=rrb.TimeRange(start=rrb.TimeRangeBoundary.infinite(),
                                                                 end=rrb.TimeRangeBoundary.infinite()))
        return rrb.Blueprint(
            rrb.Horizontal(
                rrb.Vertical(world, rrb.Horizontal(*images, log, column_shares=[2] * len(images) + [3]),
                             row_shares=[3, 2]),
                rrb.Vertical(
                    rrb.GraphView(name="tree", origin="/tree/graph"),
                    rrb.StateTimelineView(name="node states", origin="/tree/nodes", time_view=whole),
                    rrb.Horizontal(
                        rrb.TimeSeriesView(name="joints (rad)", origin="/arm/joints", axis_x=whole),
                        rrb.TimeSeriesView(name="gripper opening (m)", origin="/arm/gripper", axis_x=whole,
                                           plot_legend=rrb.PlotLegend(visible=False)),
                        column_shares=[3, 2]),
                    row_shares=[4, 4, 2],
                ),
                column_shares=[1, 1],
            ),
            rrb.TimePanel(timeline=TIMELINE_TIME, state="collapsed"),
            rrb.BlueprintPanel(state="collapsed"),
            rrb.SelectionPanel(state="collapsed"),
        )

    # ---- start -------------------------------------------------------------------------------
    def start(self, root: Any = None, model: Any = None, urdf_path: str | Path | None = None, *,
              backend: Any = None, tree_name: str = "", board: bool = True, info: dict | None = None,
              tick: int = 0, robot_time: float | None = None) -> None:
        """Log what does not change during the run.

        ``root``: the py_trees root (node lanes, the graph). ``model``: the ArmModel (defaults to
        ``backend.arm.model``). ``urdf_path``: the arm's URDF file, or ``"auto"`` for the URDF the sim
        generates from the model (``armbt.drivers.sim.urdf.arm_urdf``, pure Python: works for the
        real arm too); None draws the arm as its FK skeleton. ``board``: draw the board and its tags.
        """
        rr = self._rr
        with self._lock:
            if self._closed:
                return
            self._started = True
            if model is None and backend is not None:
                model = getattr(getattr(backend, "arm", None), "model", None)
            self._model = model
            rec = self.rec
            if robot_time is None:
                clock = getattr(backend, "clock", None)
                robot_time = float(clock.now()) if clock is not None else 0.0
            self._tick, self._time = int(tick), float(robot_time)
            self._set_time(self._tick, self._time)
            if root is not None:
                self._index(root)
            if model is not None:
                names = list(model.joint_names)
                colors = [JOINT_COLORS[i % len(JOINT_COLORS)] for i in range(len(names))]
                rec.log("arm/joints", rr.SeriesLines(names=names, widths=[1.5] * len(names),
                                                     colors=np.array(colors, dtype=np.uint32)), static=True)
                rec.log("arm/gripper", rr.SeriesLines(names=["gripper opening"], widths=[1.5],
                                                      colors=np.array([0x444444FF], dtype=np.uint32)), static=True)
                if urdf_path == "auto":
                    text = model_urdf(model)
                    if text:
                        self._start_urdf(None, model, urdf_text=text)
                elif urdf_path is not None and Path(urdf_path).exists():
                    self._start_urdf(Path(urdf_path), model)
            if board:
                self._log_board()
            meta = {
                "tree": tree_name or (getattr(root, "name", "") if root is not None else ""),
                "backend": getattr(backend, "name", None),
                "model": getattr(model, "name", None),
                "urdf": str(urdf_path) if urdf_path is not None else None,
                "nodes": [{"path": n.path, "label": n.label, "lane": "/" + n.lane, "kind": n.kind, "where": n.where,
                           "leaf": n.is_leaf} for n in self._nodes],
                "info": info or {},
            }
            rec.log("run/info", rr.TextDocument(json.dumps(meta, indent=1, default=str), media_type="text/plain"),
                    static=True)
            rec.log("log/run", rr.TextLog(f"run started: tree {meta['tree']!r} on {meta['backend']}", level="INFO"),
                    static=False)

    def _index(self, root: Any) -> None:
        rr = self._rr
        self._nodes = index_tree(root)
        self._by_id = {id(n.node): i for i, n in enumerate(self._nodes)}
        self._last = [None] * len(self._nodes)
        self._graph_pos = tree_layout(self._nodes)
        cfg = rr.StateConfiguration(
            values=list(STATUSES),
            colors=np.array([STATUS_COLORS[s] for s in STATUSES], dtype=np.uint32),
        )
        for n in self._nodes:
            self.rec.log(n.lane, cfg, static=True)
        ids = [n.path for n in self._nodes]
        edges = [(self._nodes[n.parent].path, n.path) for n in self._nodes if n.parent >= 0]
        self.rec.log("tree/graph", rr.GraphEdges(edges, graph_type="directed"), static=True)
        # Only what never changes is static. The colours are logged on the timeline (the first
        # transitions, at the start tick, colour every node): a static colour column would shadow
        # every later one, and the graph would stay grey.
        self.rec.log("tree/graph", rr.GraphNodes(ids, positions=self._graph_pos,
                                                 labels=[n.label for n in self._nodes], show_labels=True),
                     static=True)

    def _start_urdf(self, urdf_path: Path | None, model: Any, urdf_text: str | None = None) -> None:
        rr = self._rr
        tmp = None
        try:
            if urdf_path is None:  # text only (generated from the model): UrdfTree wants a file
                import os
                import tempfile

                fd, tmp = tempfile.mkstemp(suffix=".urdf", prefix="armbt_trace_")
                with os.fdopen(fd, "w") as handle:
                    handle.write(urdf_text or "")
                urdf_path = Path(tmp)
            tree = rr.urdf.UrdfTree.from_file_path(str(urdf_path), "robot",
                                                   static_transform_entity_path="robot/joints_static")
            # one path segment: UrdfTree with "/world/robot" made one escaped segment (DESIGN.md).
            # The visual geometry and the joints' rest transforms only: the collision boxes repeat
            # the visual ones, and drawn together they made a see-through double arm.
            self.rec.send_chunks([c for c in tree.stream().to_chunks()
                                  if "/collision_geometries" not in str(c.entity_path)])
            # Join the arm's frames to the world's: the URDF's links live in frames of their own
            # ("base_link", ...), the board, blocks and camera in the implicit frames of their
            # entity paths ("tf#/world/..."); without this the 3-D view can show only one of them.
            self.rec.log("world/robot_mount", rr.Transform3D(parent_frame=WORLD_FRAME,
                                                             child_frame=tree.root_link().name), static=True)
        except Exception as error:  # a broken URDF must not stop the run: fall back to FK
            self.rec.log("log/run", rr.TextLog(f"URDF {urdf_path} not traced ({error}); using FK", level="WARN"))
            return
        finally:
            if tmp is not None:
                Path(tmp).unlink(missing_ok=True)
        self._urdf = tree
        self._joint_frames = {}
        for j in tree.joints():
            try:
                zero = j._inner.compute_transform(0.0, clamp=False)
                self._joint_frames[j.name] = (zero["parent_frame"], zero["child_frame"],
                                              np.asarray(zero["quaternion_xyzw"], float),
                                              np.asarray(zero["translation"], float))
            except Exception:
                self._joint_frames[j.name] = (j.parent_link, j.child_link, _rpy_quat(j.origin_rpy),
                                              np.asarray(j.origin_xyz, float))
        joints = {j.name: j for j in tree.joints()}
        movable = [j for j in tree.joints() if j.joint_type in ("revolute", "continuous")]
        for i, name in enumerate(model.joint_names):
            joint = joints.get(name)
            if joint is None and i < len(movable):
                joint = movable[i]
            if joint is not None:
                self._urdf_joints.append((i, joint, 1.0))
        for j in tree.joints():  # finger slides: each moves half the opening
            if j.joint_type == "prismatic" and j.mimic is None:
                self._urdf_joints.append((-1, j, 0.5))

    def _log_board(self) -> None:
        rr = self._rr
        try:
            from .world import BOARD_TAGS, TAG_SIZE
        except Exception:  # pragma: no cover - vision is part of the package
            BOARD_TAGS, TAG_SIZE = {}, 0.025
        (x0, x1), (y0, y1) = BOARD_X, BOARD_Y
        self.rec.log("world/board", rr.Boxes3D(centers=[[0.5 * (x0 + x1), 0.5 * (y0 + y1), -0.002]],
                                                half_sizes=[[0.5 * (x1 - x0), 0.5 * (y1 - y0), 0.002]],
                                                colors=np.array([0x6B4F3AFF], dtype=np.uint32),
                                                fill_mode="solid"), static=True)
        lines = [[[x, y0, 0.0005], [x, y1, 0.0005]] for x in np.arange(x0, x1 + 1e-9, BOARD_GRID)]
        lines += [[[x0, y, 0.0005], [x1, y, 0.0005]] for y in np.arange(y0, y1 + 1e-9, BOARD_GRID)]
        self.rec.log("world/board/grid", rr.LineStrips3D(lines, radii=0.0005,
                                                         colors=np.array([0x8A705AFF], dtype=np.uint32)),
                     static=True)
        if BOARD_TAGS:
            ids = sorted(BOARD_TAGS)
            self.rec.log("world/tags", rr.Boxes3D(
                centers=[[BOARD_TAGS[i][0], BOARD_TAGS[i][1], 0.001] for i in ids],
                half_sizes=[[TAG_SIZE / 2, TAG_SIZE / 2, 0.001]] * len(ids),
                colors=np.array([0x111111FF] * len(ids), dtype=np.uint32),
                labels=[f"tag {i}" for i in ids], fill_mode="solid"), static=True)

    # ---- per tick ----------------------------------------------------------------------------
    def _set_time(self, tick: int, robot_time: float) -> None:
        self.rec.set_time(TIMELINE_TICK, sequence=int(tick))
        self.rec.set_time(TIMELINE_TIME, duration=float(robot_time))

    def on_tick(self, tick: int, robot_time: float, root: Any = None, backend: Any = None, *,
                q: Any = None, gripper: float | None = None) -> None:
        """Record tick ``tick`` at backend time ``robot_time``: node transitions, arm sample.

        Call it after the tree's tick and before the clock advances. ``q`` / ``gripper`` may be
        passed when the runner has just read them (saves a second bus read on the real arm);
        otherwise they are read from ``backend.arm``.
        """
        with self._lock:
            if self._closed:
                return
            self._tick, self._time = int(tick), float(robot_time)
            self.ticks += 1
            running_kind = ""
            if root is not None:
                if not self._nodes or root is not self._nodes[0].node:
                    self._index(root)
                running_kind = self._tree_transitions(tick, robot_time)
            arm = getattr(backend, "arm", None) if backend is not None else None
            if q is None and arm is not None:
                q = arm.joint_positions()
            if gripper is None and arm is not None:
                try:
                    gripper = float(arm.gripper_opening())
                except Exception:
                    gripper = float("nan")
            if q is not None:
                if self._model is None and arm is not None:
                    self._model = getattr(arm, "model", None)
                self._buf_tick.append(int(tick))
                self._buf_time.append(float(robot_time))
                self._buf_q.append(np.asarray(q, dtype=float).reshape(-1)[:5])
                self._buf_grip.append(float("nan") if gripper is None else float(gripper))
                self._buf_skill.append(running_kind)
            if backend is not None and self.blocks_every and (self.ticks - 1) % self.blocks_every == 0:
                self._ground_truth(backend)
            if len(self._buf_tick) >= self.batch_ticks:
                self._send_buffers()
                now = time.monotonic()
                if now - self._last_flush >= self.flush_seconds:
                    self.rec.flush()
                    self._last_flush = now

    def tree_snapshot(self, tick: int, robot_time: float, root: Any, *, halted: str | None = None) -> None:
        """Log node transitions only (no arm sample): e.g. after the runner halted the tree.

        ``halted``: why the run was cut short (a fault, Ctrl-C). Nodes that were RUNNING then and
        were reset by the halt are shown as ERROR with that reason, not as a quiet return to INVALID.
        """
        with self._lock:
            if self._closed or root is None:
                return
            if not self._nodes or root is not self._nodes[0].node:
                self._index(root)
            self._tree_transitions(int(tick), float(robot_time), halted=halted)

    def _tree_transitions(self, tick: int, robot_time: float, halted: str | None = None) -> str:
        rr = self._rr
        timed = False
        changed = False
        texts: list[tuple[str, str]] = []
        running_kind = ""
        nodes, last = self._nodes, self._last
        for i, n in enumerate(nodes):
            st = _status_name(n.node.status)
            if n.is_leaf and st == "RUNNING" and not running_kind:
                running_kind = n.kind
            prev = last[i]
            if halted is not None and prev == "RUNNING" and st == "INVALID":
                st = "ERROR"
            if st == prev:
                continue
            if not timed:
                self._set_time(tick, robot_time)
                timed = True
            last[i] = st
            changed = True
            self.rec.log(n.lane, rr.StateChange(state=st))
            if prev is None and st == "INVALID":
                continue  # the initial state of nodes not yet ticked: no log line
            texts.append(self._transition_line(n, prev or "INVALID", st, halted))
        if changed:
            self.rec.log("tree/graph", rr.GraphNodes.from_fields(colors=np.array(
                [STATUS_COLORS.get(s or "INVALID", STATUS_COLORS["INVALID"]) for s in last], dtype=np.uint32)))
        for text, level in texts:  # buffered: sent with the batch (one call), or at flush/close
            self._buf_text.append((int(tick), float(robot_time), text, level))
        return running_kind

    @staticmethod
    def _transition_line(n: _Node, prev: str, st: str, halted: str | None) -> tuple[str, str]:
        """The log line and level of one transition. A leaf's FAILURE is a WARN with its reason and
        place in the tree file, except within a loop's condition: there a FAILURE answers the loop's
        question (for ``while`` the loop ends as it should, for ``until`` it goes on)."""
        line = f"{n.label}: {prev} -> {st}"
        if st == "ERROR":
            return f"{line}: halted ({halted})" if halted else line, "WARN" if n.is_leaf else "INFO"
        if st == "FAILURE":
            reason = node_reason(n.node)
            if reason:
                line += f": {reason}"
            if n.where:
                line += f" ({n.where})"
            if n.loop_condition:
                ending = {"while": "the loop ends", "until": "the loop goes on"}.get(n.loop_condition)
                return f"{line}: {ending}" if ending else line, "INFO"
            return line, "WARN" if n.is_leaf else "INFO"
        if st in ("SUCCESS", "RUNNING"):
            return line, "INFO" if n.is_leaf else "DEBUG"
        return line, "DEBUG"

    def _clear_buffers(self) -> None:
        self._buf_tick: list[int] = []
        self._buf_time: list[float] = []
        self._buf_q: list[np.ndarray] = []
        self._buf_grip: list[float] = []
        self._buf_skill: list[str] = []
        self._buf_text: list[tuple] = getattr(self, "_buf_text", [])

    def _skill_color(self, kind: str, key: str) -> int:
        """The path colour of a skill kind (``""``: no skill running), fixed at its first use."""
        color = self._skill_colors.get(key)
        if color is None:
            color = SKILL_PALETTE[len(self._skill_colors) % len(SKILL_PALETTE)] if kind else IDLE_COLOR
            self._skill_colors[key] = color
        return color

    def _send_text(self) -> None:
        if not self._buf_text:
            return
        rr = self._rr
        rows, self._buf_text = self._buf_text, []
        self.rec.send_columns(
            "log/tree",
            indexes=[rr.TimeColumn(TIMELINE_TICK, sequence=np.array([r[0] for r in rows], dtype=np.int64)),
                     rr.TimeColumn(TIMELINE_TIME, duration=np.array([r[1] for r in rows]))],
            columns=rr.TextLog.columns(text=[r[2] for r in rows], level=[r[3] for r in rows]))

    def _send_buffers(self) -> None:
        self._send_text()
        if not self._buf_tick:
            return
        rr = self._rr
        ticks = np.asarray(self._buf_tick, dtype=np.int64)
        times = np.asarray(self._buf_time, dtype=float)
        Q = np.vstack(self._buf_q)
        grip = np.asarray(self._buf_grip, dtype=float)
        skills = self._buf_skill
        self._clear_buffers()
        idx = [rr.TimeColumn(TIMELINE_TICK, sequence=ticks), rr.TimeColumn(TIMELINE_TIME, duration=times)]
        rec = self.rec
        rec.send_columns("arm/joints", indexes=idx, columns=rr.Scalars.columns(scalars=Q))
        rec.send_columns("arm/gripper", indexes=idx, columns=rr.Scalars.columns(scalars=grip))
        model = self._model
        if model is None or Q.shape[1] != 5:
            return
        if self._urdf is not None:
            from .kinematics import fk_batch

            ee = fk_batch(model, Q)[:, :3, 3]
        else:
            skel = skeleton_batch(model, Q)  # (N, 6, 3)
            ee = skel[:, -1, :]
        rec.send_columns("world/ee", indexes=idx, columns=rr.Points3D.columns(positions=ee))
        if self._urdf is not None and self._urdf_joints:
            # all joints in one call: rows joint-major, the time columns tiled per joint
            quats, trans, parents, childs = [], [], [], []
            for i, joint, scale in self._urdf_joints:
                values = Q[:, i] if i >= 0 else np.nan_to_num(grip) * scale
                parent, child, q0, t0 = self._joint_frames[joint.name]
                axis = np.asarray(joint.axis, dtype=float)
                if joint.joint_type == "prismatic":
                    quats.append(np.broadcast_to(q0, (len(values), 4)))
                    trans.append(t0[None] + np.outer(values, _quat_rotate(q0, axis)))
                else:
                    half = 0.5 * values
                    qa = np.column_stack([np.outer(np.sin(half), axis), np.cos(half)])
                    quats.append(_quat_mul(q0, qa))
                    trans.append(np.broadcast_to(t0, (len(values), 3)))
                parents += [parent] * len(values)
                childs += [child] * len(values)
            k = len(self._urdf_joints)
            rec.send_columns("transforms", indexes=[
                rr.TimeColumn(TIMELINE_TICK, sequence=np.tile(ticks, k)),
                rr.TimeColumn(TIMELINE_TIME, duration=np.tile(times, k))],
                columns=rr.Transform3D.columns(translation=np.vstack(trans), quaternion=np.vstack(quats),
                                               parent_frame=parents, child_frame=childs))
        else:
            rec.send_columns("world/arm", indexes=idx, columns=rr.LineStrips3D.columns(
                strips=list(skel)).partition(np.ones(len(ticks), dtype=np.int64)))
        self._log_path(ticks, times, ee, skills)

    def _log_path(self, ticks: np.ndarray, times: np.ndarray, ee: np.ndarray, skills: list[str]) -> None:
        """One EE-path piece per batch, its own entity ``world/ee_path/<k>``: a strip per run of ticks
        under the same skill, in its colour. The piece is logged again at the end of each strip, with
        the strips so far, so scrubbing shows the path up to the last skill change, not only up to the
        last batch. The strips carry no labels (a label per piece buried the view in "pickup"); the
        first strip of each skill gets a labelled point at its middle, ``world/ee_path/legend/<skill>``:
        one legend entry per skill."""
        rr = self._rr
        entity = f"world/ee_path/{self._path_piece:05d}"
        strips, colors = [], []
        start, n = 0, len(ticks)
        for k in range(1, n + 1):
            if k < n and skills[k] == skills[start]:
                continue
            pts = ee[start:k]
            if self._path_tail is not None:  # join to the previous strip so the path has no gaps
                pts = np.vstack([self._path_tail[None], pts])
            kind = skills[start] or "idle"
            new_kind = kind not in self._skill_colors
            strips.append(pts)
            colors.append(self._skill_color(skills[start], kind))
            self._path_tail = ee[k - 1].copy()
            self._set_time(int(ticks[k - 1]), float(times[k - 1]))
            self.rec.log(entity, rr.LineStrips3D(strips, colors=np.array(colors, dtype=np.uint32), radii=0.002))
            if new_kind:
                self.rec.log(f"world/ee_path/legend/{_segment(kind)}", rr.Points3D(
                    [pts[len(pts) // 2]], colors=np.array([colors[-1]], dtype=np.uint32), radii=0.004,
                    labels=[kind], show_labels=True))
            start = k
        self._path_piece += 1
        if self._tick is not None and self._time is not None:
            self._set_time(self._tick, self._time)

    # ---- world -------------------------------------------------------------------------------
    def _at(self, tick: int | None, robot_time: float | None) -> None:
        if tick is not None or robot_time is not None:
            self._set_time(self._tick if tick is None else tick, self._time if robot_time is None else robot_time)
        elif self._tick is not None:
            self._set_time(self._tick, self._time or 0.0)

    def log_blocks(self, blocks: Iterable[Any], source: str = "truth", *, tick: int | None = None,
                   robot_time: float | None = None, static: bool = False) -> None:
        """Blocks as Boxes3D at ``world/blocks/<source>``.

        Each block is a dict or object (the sim's ``BlockState``, vision's ``Block``, or their
        ``to_dict()``/``to_json()``) with: ``centre``/``center`` (m), or else ``position`` -- armbt's
        convention, the **top-face centre** (the box is drawn half an edge below it); ``edge`` (m)
        or ``size`` (``"large"``/``"small"``, an edge in m, or 3 edges); ``orientation`` (xyzw) or
        ``yaw`` (rad about z); ``colour``/``color`` (name, 0xRRGGBBAA or RGB); optional ``label``.
        The sim logs its ground truth (``source="truth"``), the real arm the last detection.
        """
        rr = self._rr
        centers, halves, quats, colors, labels = [], [], [], [], []
        for b in blocks or []:
            size = _get(b, "size", "size_class", default="large")
            edge = _get(b, "edge")
            if edge is not None and float(edge) > 0:
                edges = np.full(3, float(edge))
            elif isinstance(size, str):
                edges = np.full(3, BLOCK_SIZES.get(size.lower(), BLOCK_SIZES["large"]))
            else:
                edges = np.broadcast_to(np.asarray(size, dtype=float).reshape(-1), (3,)).astype(float)
            centre = _get(b, "centre", "center")
            if centre is None:
                top = _get(b, "position", "xyz", "world_xyz", "pos")
                if top is None:
                    continue
                centre = np.asarray(top, dtype=float).reshape(3) - [0.0, 0.0, edges[2] / 2.0]
            orientation = _get(b, "orientation", "quaternion")
            if orientation is not None:
                quat = [float(v) for v in orientation]
            else:
                yaw = float(_get(b, "yaw", default=0.0))
                quat = [0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)]
            color = _get(b, "colour", "color")
            centers.append(np.asarray(centre, dtype=float).reshape(3))
            halves.append(edges / 2.0)
            quats.append(rr.Quaternion(xyzw=quat))
            colors.append(color_u32(color))
            label = _get(b, "label", "name")
            if label is None:
                label = " ".join(str(v) for v in (color if isinstance(color, str) else "",
                                                  size if isinstance(size, str) else "") if v)
            labels.append(str(label))
        with self._lock:
            if self._closed:
                return
            if not static:
                self._at(tick, robot_time)
            entity = f"world/blocks/{_segment(source)}"
            if not centers:
                self.rec.log(entity, rr.Clear(recursive=False), static=static)
                return
            truth = source == "truth"  # the blocks themselves: solid; what vision saw: outlines, labelled
            self.rec.log(entity, rr.Boxes3D(
                centers=centers, half_sizes=halves, quaternions=quats, colors=np.array(colors, dtype=np.uint32),
                labels=labels, show_labels=not truth, fill_mode="solid" if truth else "majorwireframe",
                radii=None if truth else 0.001), static=static)

    def _ground_truth(self, backend: Any) -> None:
        """Every ``blocks_every`` ticks: the sim's blocks, logged when any moved more than 0.5 mm."""
        world = getattr(backend, "world", None)
        blocks_fn = getattr(world, "blocks", None)
        if not callable(blocks_fn):
            return
        try:
            blocks = blocks_fn()
        except Exception:
            return
        key = np.array([np.r_[np.asarray(_get(b, "centre", "center", "position", default=np.zeros(3)), dtype=float),
                              np.asarray(_get(b, "orientation", default=np.zeros(4)), dtype=float)]
                        for b in blocks]) if blocks else np.zeros((0, 7))
        last = self._truth_key
        if last is not None and last.shape == key.shape and (not len(key) or np.max(np.abs(last - key)) < 5e-4):
            return
        self._truth_key = key
        self.log_blocks(blocks, source="truth")

    def log_detections(self, detections: Iterable[Any], **kwargs: Any) -> None:
        """Detected blocks (with world positions) as boxes at ``world/blocks/detected``."""
        self.log_blocks(detections, source="detected", **kwargs)

    def log_frame(self, frame: Any, extrinsics: Any = None, detections: Iterable[Any] | None = None, *,
                  tick: int | None = None, robot_time: float | None = None) -> None:
        """A captured camera frame: RGB (JPEG), depth, the Pinhole placed by ``extrinsics``, 2-D boxes.

        ``frame`` is an :class:`armbt.drivers.base.Frame`. ``extrinsics`` is the camera's pose in the
        world, a 4x4 ``world_from_camera`` (camera frame: x right, y down, z forward, as OpenCV);
        an object with ``world_from_camera`` or ``camera_from_world`` attributes works too.
        ``detections``: dicts/objects with ``bbox`` (x0, y0, x1, y1 pixels) and optional ``label``/``color``;
        those with a world ``position`` are also logged as 3-D boxes (``world/blocks/detected``).
        """
        rr = self._rr
        with self._lock:
            if self._closed:
                return
            self._at(tick, robot_time)
            rec = self.rec
            intr = frame.intrinsics
            T = _world_from_camera(extrinsics)
            if T is not None:
                rec.log("world/camera", rr.Transform3D(translation=T[:3, 3], mat3x3=T[:3, :3]))
            rec.log("world/camera", rr.Pinhole(image_from_camera=intr.matrix, resolution=[intr.width, intr.height],
                                               camera_xyz=rr.ViewCoordinates.RDF, image_plane_distance=FRUSTUM_DEPTH))
            if self.images and frame.rgb is not None:
                rec.log("world/camera/rgb", _encode_rgb(rr, frame.rgb, self.jpeg_quality))
            if self.depth and frame.depth is not None:
                mm = np.clip(np.nan_to_num(np.asarray(frame.depth, dtype=np.float32)) * 1000.0, 0, 65535)
                rec.log(DEPTH_ENTITY, rr.DepthImage(mm.astype(np.uint16), meter=1000.0))
            if detections is not None:
                dets = list(detections)
                boxes, labels, colors, with_world = [], [], [], []
                for d in dets:
                    bbox = _get(d, "bbox", "box", "rect")
                    if bbox is not None:
                        x0, y0, x1, y1 = (float(v) for v in bbox)
                        boxes.append([x0, y0, x1 - x0, y1 - y0])
                        color = _get(d, "color", "colour")
                        labels.append(str(_get(d, "label", default=f"{color or ''} {_get(d, 'size', 'size_class', default='')}".strip())))
                        colors.append(color_u32(color))
                    if _get(d, "position", "xyz", "world_xyz", "center") is not None:
                        with_world.append(d)
                if boxes:
                    rec.log("world/camera/detections", rr.Boxes2D(array=boxes, array_format=rr.Box2DFormat.XYWH,
                                                                  labels=labels, colors=np.array(colors, dtype=np.uint32)))
                else:
                    rec.log("world/camera/detections", rr.Clear(recursive=False))
                if with_world:
                    self.log_blocks(with_world, source="detected", tick=tick, robot_time=robot_time)

    def log_text(self, text: str, level: str = "INFO", *, entity: str = "log/run") -> None:
        """A line in the run's text log at the current tick."""
        with self._lock:
            if self._closed:
                return
            self._at(None, None)
            self.rec.log(entity, self._rr.TextLog(str(text), level=level))

    # ---- end ---------------------------------------------------------------------------------
    def flush(self) -> None:
        """Send buffered samples and write everything so far to the sinks (blocking, bounded)."""
        with self._lock:
            if self._closed:
                return
            self._send_buffers()
            self.rec.flush(timeout_sec=5.0)
            self._last_flush = time.monotonic()

    def close(self, result: str | None = None, reason: str | None = None) -> None:
        """Finish the recording: buffered samples, the result line, flush, disconnect.

        Idempotent and safe from ``finally`` blocks, ``atexit`` and signal handlers (the lock is
        re-entrant, so a signal arriving inside another tracer call still closes cleanly).
        """
        with self._lock:
            if self._closed:
                return
            self._closed_now()
            rr = self._rr
            try:
                self._send_buffers()
                if result is not None or reason is not None:
                    self._at(None, None)
                    text = f"run ended: {result or '?'}" + (f": {reason}" if reason else "")
                    level = "INFO" if (result or "").upper() == "SUCCESS" else "ERROR"
                    self.rec.log("log/run", rr.TextLog(text, level=level))
                    self.rec.log("run/result", rr.TextDocument(json.dumps(
                        {"result": result, "reason": reason, "ticks": self.ticks,
                         "last_tick": self._tick, "robot_time": self._time}), media_type="text/plain"))
            finally:
                self.rec.flush(timeout_sec=5.0)
                try:
                    self.rec.disconnect()
                except Exception:  # pragma: no cover
                    pass
                _LIVE.discard(self)

    def _closed_now(self) -> None:
        self._closed = True

    @property
    def closed(self) -> bool:
        return self._closed

    def __enter__(self) -> "Tracer":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        else:
            self.close(result="INTERRUPTED" if issubclass(exc_type, KeyboardInterrupt) else "ERROR",
                       reason=str(exc) or exc_type.__name__)


def _world_from_camera(extrinsics: Any) -> np.ndarray | None:
    if extrinsics is None:
        return None
    for attr in ("matrix", "world_from_camera", "T_world_camera", "pose"):  # vision.Extrinsics.matrix first
        value = getattr(extrinsics, attr, None)
        if value is not None:
            return np.asarray(value, dtype=float).reshape(4, 4)
    inv = getattr(extrinsics, "camera_from_world", None)
    if inv is not None:
        return np.linalg.inv(np.asarray(inv, dtype=float).reshape(4, 4))
    return np.asarray(extrinsics, dtype=float).reshape(4, 4)


def _encode_rgb(rr: Any, rgb: np.ndarray, quality: int) -> Any:
    rgb = np.ascontiguousarray(rgb[..., :3])
    try:
        import cv2

        ok, buf = cv2.imencode(".jpg", rgb[..., ::-1], [int(cv2.IMWRITE_JPEG_QUALITY), quality])
        if ok:
            return rr.EncodedImage(contents=buf.tobytes(), media_type="image/jpeg")
    except Exception:  # pragma: no cover - cv2 is a dependency; fall back to rerun's encoder
        pass
    return rr.Image(rgb).compress(jpeg_quality=quality)


def install_signal_flush(tracer: "Tracer | NullTracer", signals: Sequence[int] | None = None) -> None:
    """Make SIGTERM (and the given signals) close the tracer before the default action.

    SIGINT is left to Python (it raises KeyboardInterrupt, and the runner's ``finally`` closes the
    tracer). Call from the main thread.
    """
    import signal

    if not getattr(tracer, "enabled", False):
        return
    for sig in signals or (signal.SIGTERM,):
        previous = signal.getsignal(sig)

        def handler(signum, frame, previous=previous):
            tracer.close(result="INTERRUPTED", reason=f"signal {signum}")
            if callable(previous):
                previous(signum, frame)
            else:
                raise SystemExit(128 + signum)

        signal.signal(sig, handler)


def model_urdf(model: Any) -> str | None:
    """The URDF text the sim builds from ``model`` (None if that generator is unavailable)."""
    try:
        from .drivers.sim.urdf import arm_urdf
    except Exception:
        return None
    try:
        return arm_urdf(model)
    except Exception:
        return None


# ---------------------------------------------------------------------------------------------
# the runner's side
# ---------------------------------------------------------------------------------------------
class TraceHook:
    """Connects a :class:`Tracer` to :class:`armbt.bt.Runner` (its ``on_start/on_tick/on_end`` hooks).

    ``Runner(root, context, hooks=[TraceHook(tracer)])`` or ``run_tree(..., hooks=hooks_for(tracer))``.
    The tick logged is ``runner.context.tick`` (the number of the tick just run) at
    ``runner.clock.now()``; ``on_end`` records the statuses after the halt and closes the tracer
    with the summary's status and reason (``close_at_end=False`` only flushes).
    """

    def __init__(self, tracer: "Tracer", *, urdf_path: str | Path | None = "auto", model: Any = None,
                 info: dict | None = None, close_at_end: bool = True):
        self.tracer = tracer
        self.urdf_path = urdf_path
        self.model = model
        self.info = info
        self.close_at_end = close_at_end

    def on_start(self, runner: Any) -> None:
        backend = runner.context.backend
        model = self.model or getattr(getattr(backend, "arm", None), "model", None)
        self.tracer.start(runner.root, model=model, urdf_path=self.urdf_path if model is not None else None,
                          backend=backend, tree_name=getattr(runner, "tree_name", ""),
                          info={"rate": getattr(runner, "rate", None), **(self.info or {})},
                          tick=runner.ticks, robot_time=runner.clock.now())

    def on_tick(self, runner: Any) -> None:
        tick = getattr(runner.context, "tick", None)
        if tick is None:
            tick = runner.ticks - 1
        self.tracer.on_tick(tick, runner.clock.now(), runner.root, runner.context.backend)

    def on_end(self, runner: Any, summary: dict) -> None:
        tick = max(0, runner.ticks - 1)
        # a tree that finished keeps its statuses; one the runner halted (timeout, fault, Ctrl-C) was reset
        finished = _status_name(getattr(runner.root, "status", None)) in ("SUCCESS", "FAILURE")
        halted = None if finished else (summary.get("reason") or str(summary.get("status")))
        self.tracer.tree_snapshot(tick, runner.clock.now(), runner.root, halted=halted)
        for failure in summary.get("failures") or []:
            if failure.get("node") == "runner" or str(failure.get("reason", "")).startswith("driver fault"):
                self.tracer.log_text(f"{failure.get('node')}: {failure.get('reason')}", level="ERROR")
        if self.close_at_end:
            self.tracer.close(result=summary.get("status"), reason=summary.get("reason"))
        else:
            self.tracer.flush()


def hooks_for(tracer: "Tracer | NullTracer", **options: Any) -> list:
    """``[TraceHook(tracer, **options)]``, or ``[]`` when tracing is off (no per-tick call at all)."""
    if not getattr(tracer, "enabled", False):
        return []
    return [TraceHook(tracer, **options)]


def add_trace_arguments(parser: Any) -> None:
    """``--trace FILE`` and ``--viewer`` for ``armbt run`` (and any command that runs a tree)."""
    parser.add_argument("--trace", metavar="FILE.rrd", default=None,
                        help="write a rerun recording of the run (open it with `rerun FILE.rrd`)")
    parser.add_argument("--viewer", action="store_true",
                        help="spawn the rerun viewer and stream the run live (also saves with --trace)")


def tracer_from_args(args: Any, **options: Any) -> "Tracer | NullTracer":
    """:func:`open_tracer` from parsed ``--trace``/``--viewer`` arguments."""
    return open_tracer(getattr(args, "trace", None), viewer=bool(getattr(args, "viewer", False)), **options)


def _rpy_quat(rpy) -> np.ndarray:
    """URDF origin rpy (fixed axes x, y, z) -> quaternion xyzw."""
    r, p, y = (0.5 * float(v) for v in rpy)
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array([sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
                     cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy])


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a (4,) xyzw times b (N, 4) xyzw -> (N, 4)."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b[:, 0], b[:, 1], b[:, 2], b[:, 3]
    return np.column_stack([aw * bx + ax * bw + ay * bz - az * by,
                            aw * by - ax * bz + ay * bw + az * bx,
                            aw * bz + ax * by - ay * bx + az * bw,
                            aw * bw - ax * bx - ay * by - az * bz])


def _quat_rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    x, y, z, w = q
    u = np.array([x, y, z])
    return v + 2.0 * np.cross(u, np.cross(u, v) + w * v)
