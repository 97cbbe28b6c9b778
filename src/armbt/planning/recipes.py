"""The seed's motion recipes (§V-A pickup, §V-B place) as waypoint plans, pure functions of plain data.

A :class:`Plan` is a list of :class:`Step`: a joint target ``q`` (n,), what the gripper does on arrival
(``None`` | ``"open"`` | ``"close"``), whether the segment *into* this step should be a Cartesian
straight line (``cartesian``; the IK target ``xyz``/``psi``/``roll`` of the step lets a trajectory
generator interpolate it) and how long to wait after (``settle``). Semantics of one step: move from
the previous step's ``q`` (the plan's ``start_q`` for the first) to ``q``, then apply ``gripper``,
then wait ``settle`` seconds.

Strategies
    ``seed`` -- §V literally. Pickup: ``rotate`` (waist only, toward the block), ``hover`` 300 mm above
    the board over the block, ``approach`` 100 mm back along the first psi in -90..0 deg whose grasp,
    approach and straight line between are reachable (psi = -90: straight above; else the seed's
    staging point), ``descend`` (straight), ``grasp`` (close), ``lift`` (straight back), ``retreat`` to
    the hover point, ``over_base``. Place: ``rotate``, ``hover``, ``approach`` (vertical, else
    horizontal), ``descend``, ``release`` (open), ``retreat``, ``over_base``.

    ``adaptive`` -- the seed's conclusion: the same grasp/place geometry, but only the hops the scene
    needs. It first tries to go from where the arm is straight to the approach point (no rotate, no
    300 mm hover), then via a hop at the lowest height of ``transit_heights`` that clears everything,
    and never returns over the base between pick and place. Its approach point is 50 mm out instead
    of 100 mm, and waypoints do not settle.

Clearance model (what "never sweeps a link through another block" means here)
    Every segment is sampled (``path_samples`` joint-space points for a joint move, ``line_samples``
    IK points for a straight one). At each sample the arm is a set of points with radii, from the
    joint axes of the model: the upper arm, forearm and wrist/gripper body (segments between the axis
    points, radii ``link_radius``/``gripper_radius``), the gripper bar (``gripper_half_width`` either
    side along the finger axis), both fingertips (open, or closed on the held block), and, when
    holding, the held block's 8 corners. An obstacle is the block's square footprint (its yaw) from
    the board to its top. A point collides when its horizontal distance to the footprint is below
    ``radius + side_margin`` and its lowest point (z - radius) is below ``top + clearance``. Any point
    below the board collides with the board. The segments at the target (descend, grasp/release,
    lift/retreat) ignore the target itself and the column it stands on (or is placed on); every other
    block counts everywhere. The model is conservative for the links (cylinders as spheres along the
    axis) and exact for the fingers' footprint; it is a planning check, not a physics check.

Errors
    :class:`armbt.errors.Unreachable` with the reasons for every psi tried when no plan exists.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Callable, Iterable, Sequence

import numpy as np

from ..errors import ArmbtError, Unreachable
from ..kinematics import CUBE_SYMMETRY, DEFAULT_PSIS, fk, fold_angle, ik, joint_frames, wrap_angle
from .layout import SIZES, Slot, as_block, as_blocks

HALF_PI = 0.5 * math.pi
VERTICAL = -HALF_PI
STRATEGIES = ("seed", "adaptive")


# ---------------------------------------------------------------------------------------------
# Parameters
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class RecipeParams:
    """Every tunable constant of the recipes (metres, radians, seconds)."""

    hover_height: float = 0.30  # seed: 300 mm above the board
    hover_psis: tuple[float, ...] = DEFAULT_PSIS
    pick_psis: tuple[float, ...] = DEFAULT_PSIS  # seed: from -pi/2 toward 0
    place_psis: tuple[float, ...] = (VERTICAL, 0.0)  # seed: vertical or horizontal only
    approach_offset: float = 0.10  # seed: 100 mm back along psi
    min_approach_offset: float = 0.03  # shrink toward this when the nominal one is out of reach
    grasp_depth_fraction: float = 0.5  # grasp point = top - fraction * height
    min_grasp_z: float = 0.010
    release_gap: float = 0.004  # block bottom above its support at release
    over_base_radius: float = 0.12
    over_base_height: float = 0.25
    settle_gripper: float = 0.30
    settle_waypoint: float = 0.10
    line_samples: int = 6
    path_samples: int = 24
    transit_heights: tuple[float, ...] = (0.10, 0.14, 0.18, 0.22, 0.26, 0.30)
    # clearance model
    check_clearance: bool = True
    clearance: float = 0.010
    board_tolerance: float = 0.003  # a point may touch the board this deep (the grasped block rests on it)
    side_margin: float = 0.004
    link_radius: float = 0.020
    gripper_radius: float = 0.015
    gripper_bar_back: float = 0.039  # bar centre behind the gripper point along the gripper axis
    gripper_half_width: float = 0.045
    finger_beyond: float = 0.008
    finger_half_thickness: float = 0.004
    finger_half_width: float = 0.005  # pad points at 0 and +-5 mm (radius 4 mm) cover 18 of the pads' 20 mm width
    finger_open_half: float = 0.037
    # duration estimate (not used for planning)
    gripper_time: float = 0.4


SEED = RecipeParams()
ADAPTIVE = RecipeParams(approach_offset=0.05, settle_waypoint=0.0)


def params_for(strategy: str, params: RecipeParams | dict | None = None) -> RecipeParams:
    if strategy not in STRATEGIES:
        raise ValueError(f"unknown planning strategy {strategy!r} (known: {', '.join(STRATEGIES)})")
    base = SEED if strategy == "seed" else ADAPTIVE
    if params is None:
        return base
    if isinstance(params, RecipeParams):
        return params
    return replace(base, **dict(params))


# ---------------------------------------------------------------------------------------------
# Data
# ---------------------------------------------------------------------------------------------
@dataclass
class Step:
    name: str
    q: np.ndarray
    gripper: str | None = None
    cartesian: bool = False
    settle: float = 0.0
    xyz: np.ndarray | None = None  # intended gripper point (None for a joint-only move like ``rotate``)
    psi: float | None = None
    roll: float | None = None  # theta5 of the front-facing pose (ik's ``roll``)
    holding: bool = False  # a block is in the gripper during the move into this step
    near_target: bool = False  # segment at the target: the target column is not an obstacle

    def to_dict(self) -> dict:
        return {"name": self.name, "q": [float(v) for v in self.q], "gripper": self.gripper,
                "cartesian": self.cartesian, "settle": self.settle,
                "xyz": None if self.xyz is None else [float(v) for v in self.xyz],
                "psi": self.psi, "holding": self.holding}


@dataclass(frozen=True)
class Held:
    """What the gripper holds after a pickup: enough to place it again squarely."""

    size: str
    edge: float
    grasp_depth: float  # gripper point below the block's top face
    yaw_offset: float  # block yaw minus finger-axis yaw, folded by the cube's symmetry
    colour: str = ""
    # the gripper pitch of the grasp: a block grasped flat at psi -60 deg sits tilted 30 deg in a vertical
    # gripper, so it goes down flat only at the same psi
    psi: float = VERTICAL

    @classmethod
    def of(cls, held) -> "Held":
        if held is None:
            held = "large"
        if isinstance(held, Held):
            return held
        if isinstance(held, str):
            edge = SIZES[held]
            return cls(size=held, edge=edge, grasp_depth=0.5 * edge, yaw_offset=0.0)
        b = as_block(held)
        return cls(size=b.size, edge=b.height, grasp_depth=0.5 * b.height, yaw_offset=0.0, colour=b.colour)


@dataclass
class Plan:
    kind: str  # "pickup" | "place"
    strategy: str
    steps: list[Step]
    start_q: np.ndarray
    psi: float
    target: np.ndarray  # gripper point at the grasp / release
    held: Held
    target_xy: np.ndarray
    exclude_radius: float  # obstacles within this of target_xy are the target column
    placed_yaw: float | None = None
    approach_offset: float = 0.0
    notes: list[str] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.steps)

    def __iter__(self):
        return iter(self.steps)

    def __getitem__(self, i):
        return self.steps[i]

    @property
    def names(self) -> list[str]:
        return [s.name for s in self.steps]

    @property
    def end_q(self) -> np.ndarray:
        return self.steps[-1].q.copy()

    def joint_path(self) -> np.ndarray:
        """(len + 1, n): start_q then every step's q."""
        return np.vstack([self.start_q] + [s.q for s in self.steps])

    def joint_path_length(self) -> float:
        """Sum over segments of the Euclidean joint-space distance (rad)."""
        return float(np.linalg.norm(np.diff(self.joint_path(), axis=0), axis=1).sum())

    def duration(self, model, params: RecipeParams | None = None) -> float:
        """Rough robot seconds: per segment the slowest joint's trapezoid at the model's limits, plus
        settles and gripper actions. For comparing plans, not for scheduling."""
        p = params or SEED
        total = 0.0
        path = self.joint_path()
        v, a = np.asarray(model.velocity_limits), np.asarray(model.accel_limits)
        for i, s in enumerate(self.steps):
            d = np.abs(path[i + 1] - path[i])
            t = np.where(d > v * v / a, d / v + v / a, 2.0 * np.sqrt(d / a))
            total += float(t.max()) + s.settle + (p.gripper_time if s.gripper else 0.0)
        return total

    def to_dict(self) -> dict:
        return {"kind": self.kind, "strategy": self.strategy, "psi": self.psi,
                "target": [float(v) for v in self.target], "start_q": [float(v) for v in self.start_q],
                "placed_yaw": self.placed_yaw, "notes": list(self.notes),
                "steps": [s.to_dict() for s in self.steps]}


# ---------------------------------------------------------------------------------------------
# Geometry of the arm for the clearance model
# ---------------------------------------------------------------------------------------------
def arm_points(model, q) -> dict[str, np.ndarray]:
    """World positions of the shoulder, elbow and wrist pitch joints (:func:`armbt.kinematics.joint_frames`)
    and the gripper point, plus the gripper frame ``R`` (columns: finger axis x, approach axis y, z)."""
    F = joint_frames(model, q)
    T = fk(model, q)
    return {"shoulder": F[model.shoulder, :3, 3], "elbow": F[model.elbow, :3, 3], "wrist": F[model.wrist, :3, 3],
            "gripper": T[:3, 3].copy(), "R": T[:3, :3].copy()}


def _body_points(model, q, p: RecipeParams, held: Held | None) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Sample points (N, 3), radii (N,) and part names of the arm (and held block) at q."""
    a = arm_points(model, q)
    R = a["R"]
    xa, ya = R[:, 0], R[:, 1]
    gp = a["gripper"]
    pts, rad, names = [], [], []

    def seg(p0, p1, n, r, name):
        for t in np.linspace(0.0, 1.0, n):
            pts.append(p0 + t * (p1 - p0))
            rad.append(r)
            names.append(name)

    seg(a["shoulder"], a["elbow"], 4, p.link_radius, "upper arm")
    seg(a["elbow"], a["wrist"], 5, p.link_radius, "forearm")
    bar = gp - p.gripper_bar_back * ya
    seg(a["wrist"], bar, 3, p.gripper_radius, "wrist")
    for s in (-1.0, -0.5, 0.5, 1.0):
        pts.append(bar + s * p.gripper_half_width * xa)
        rad.append(0.012)
        names.append("gripper bar")
    half = p.finger_open_half if held is None else 0.5 * held.edge + p.finger_half_thickness
    za = R[:, 2]
    for s in (-1.0, 1.0):
        for back in (-p.finger_beyond, 0.012):  # fingertip and a point up the pad
            for across in (-p.finger_half_width, 0.0, p.finger_half_width):  # the pad is 20 mm wide
                pts.append(gp - back * ya + s * half * xa + across * za)
                rad.append(p.finger_half_thickness)
                names.append("finger")
    if held is not None:
        # the held block stays upright (fingers pinch it along their horizontal axis)
        ez = np.array([0.0, 0.0, 1.0])
        bx = np.array([xa[0], xa[1], 0.0])
        bx = bx / (np.linalg.norm(bx) or 1.0)
        by = np.cross(ez, bx)
        centre = gp + (held.grasp_depth - 0.5 * held.edge) * ez
        h = 0.5 * held.edge
        for sx in (-1, 1):
            for sy in (-1, 1):
                for sz in (-1, 1):
                    pts.append(centre + h * (sx * bx + sy * by + sz * ez))
                    rad.append(0.0)
                    names.append("held block")
    return np.array(pts), np.array(rad), names


@dataclass(frozen=True)
class _Box:
    cx: float
    cy: float
    half: float
    yaw: float
    top: float
    label: str


def _boxes(obstacles: Iterable) -> list[_Box]:
    out = []
    for o in obstacles or ():
        b = as_block(o)
        out.append(_Box(b.position[0], b.position[1], 0.5 * b.edge, b.yaw, b.top,
                        f"{b.size} {b.colour} {b.kind} at ({1000 * b.position[0]:.0f}, {1000 * b.position[1]:.0f}) mm"
                        if b.kind != "block" else
                        f"{b.size} {b.colour} block at ({1000 * b.position[0]:.0f}, {1000 * b.position[1]:.0f}) mm"))
    return out


def _collisions(P, r, names, boxes: list[_Box], p: RecipeParams) -> list[str]:
    hits = []
    low = P[:, 2] - r
    if np.any(low < -p.board_tolerance):
        i = int(np.argmin(low))
        hits.append(f"{names[i]} below the board")
    for b in boxes:
        c, s = math.cos(b.yaw), math.sin(b.yaw)
        dx, dy = P[:, 0] - b.cx, P[:, 1] - b.cy
        u, v = c * dx + s * dy, -s * dx + c * dy
        dxy = np.hypot(np.maximum(np.abs(u) - b.half, 0.0), np.maximum(np.abs(v) - b.half, 0.0))
        hit = (dxy < r + p.side_margin) & (low < b.top + p.clearance)
        if hit.any():
            i = int(np.flatnonzero(hit)[0])
            hits.append(f"{names[i]} would hit the {b.label}")
    return hits


# ---------------------------------------------------------------------------------------------
# IK helpers
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Pose:
    q: np.ndarray
    xyz: np.ndarray
    psi: float
    roll: float | None
    branch: tuple[bool, bool]  # (flipped, elbow_up)


def _solve(model, xyz, psi: float, roll: float | None, branch=None) -> _Pose | None:
    sols = ik(model, xyz, [psi], roll=roll if roll is not None else 0.0)
    for k in np.flatnonzero(sols.valid):
        br = (bool(sols.flipped[k]), bool(sols.elbow_up[k]))
        if branch is None or br == branch:
            return _Pose(sols.q[k].copy(), np.asarray(xyz, float), psi, roll, br)
    return None


def _why_not(model, xyz, psi: float) -> str:
    sols = ik(model, xyz, [psi])
    return "out of reach" if not sols.reachable.any() else "outside the joint limits"


def _solve_any(model, xyz, psis, roll=None) -> _Pose | None:
    for psi in psis:
        pose = _solve(model, xyz, psi, roll if _vertical(psi) else 0.0)
        if pose is not None:
            return pose
    return None


def _finger_yaw(model, q) -> float:
    """World yaw of the finger (sliding) axis, the gripper frame's x column."""
    R = fk(model, q)[:3, :3]
    return math.atan2(R[1, 0], R[0, 0])


def _vertical(psi: float) -> bool:
    return abs(wrap_angle(psi + HALF_PI)) < 1e-9


def _axis(theta1: float, psi: float) -> np.ndarray:
    """Unit gripper approach direction for heading theta1 (facing target) and pitch psi."""
    return np.array([-math.sin(theta1) * math.cos(psi), math.cos(theta1) * math.cos(psi), math.sin(psi)])


def _line_ok(model, a: _Pose, b: _Pose, n: int) -> list[np.ndarray] | None:
    """IK samples of the straight line a -> b on a's branch, or None if any is invalid."""
    out = []
    for t in np.linspace(0.0, 1.0, max(n, 2))[1:-1]:
        pose = _solve(model, a.xyz + t * (b.xyz - a.xyz), b.psi, b.roll, a.branch)
        if pose is None:
            return None
        out.append(pose.q)
    return out + [b.q]


def _segment_samples(model, q0, step: Step, p: RecipeParams, prev_pose: _Pose | None) -> list[np.ndarray]:
    if step.cartesian and prev_pose is not None and step.xyz is not None:
        samples = []
        for t in np.linspace(0.0, 1.0, max(p.line_samples, 2)):
            pose = _solve(model, prev_pose.xyz + t * (step.xyz - prev_pose.xyz), step.psi, step.roll,
                          prev_pose.branch)
            samples.append(pose.q if pose is not None else np.asarray(q0) + t * (step.q - np.asarray(q0)))
        return samples
    q0 = np.asarray(q0, float)
    return [q0 + t * (step.q - q0) for t in np.linspace(0.0, 1.0, p.path_samples)]


def check_segments(model, start_q, steps: Sequence[Step], poses: Sequence[_Pose | None], obstacles,
                   target_xy, exclude_radius: float, held: Held, p: RecipeParams,
                   carried: Sequence = ()) -> list[str]:
    """Collision reasons of ``steps`` (empty = clear) under the clearance model of the module doc.

    ``carried``: obstacles that travel in the hand once a step is ``holding`` (a pickup's target: it
    stands in the way on the way in, and is gone from its spot on the way out).
    """
    all_boxes = _boxes(obstacles)
    carried_keys = {(b.label, round(b.top, 4)) for b in _boxes(carried)}
    far = [b for b in all_boxes if math.hypot(b.cx - target_xy[0], b.cy - target_xy[1]) > exclude_radius]
    problems = []
    q0 = np.asarray(start_q, float)
    prev_pose = None
    for step, pose in zip(steps, poses):
        boxes = far if step.near_target else all_boxes
        if step.holding and carried_keys:
            boxes = [b for b in boxes if (b.label, round(b.top, 4)) not in carried_keys]
        h = held if step.holding else None
        for qs in _segment_samples(model, q0, step, p, prev_pose):
            P, r, names = _body_points(model, qs, p, h)
            hits = _collisions(P, r, names, boxes, p)
            if hits:
                problems.append(f"{step.name}: {hits[0]}")
                break
        q0 = step.q
        prev_pose = pose
    return problems


def check_plan(model, plan: Plan, obstacles, params: RecipeParams | None = None) -> list[str]:
    """Re-check a finished plan against ``obstacles`` (e.g. after the scene changed)."""
    p = params or params_for(plan.strategy)
    poses = [None if s.xyz is None else _Pose(s.q, s.xyz, s.psi, s.roll, (False, True)) for s in plan.steps]
    # recover each pose's branch from its q (the branch is implied by how the q was solved)
    fixed = []
    for s, pose in zip(plan.steps, poses):
        if pose is None:
            fixed.append(None)
            continue
        sols = ik(model, s.xyz, [s.psi], roll=s.roll if s.roll is not None else 0.0)
        k = int(np.argmin(np.linalg.norm(sols.q - s.q, axis=1)))
        fixed.append(_Pose(s.q, s.xyz, s.psi, s.roll, (bool(sols.flipped[k]), bool(sols.elbow_up[k]))))
    carried = []
    if plan.kind == "pickup":  # the picked block: at the grasp point, its top one grasp depth above
        top = plan.target[2] + plan.held.grasp_depth
        carried = [o for o in as_blocks(obstacles) if np.linalg.norm(o.xy - plan.target_xy) < 0.002
                   and abs(o.top - top) < 0.002]
    return check_segments(model, plan.start_q, plan.steps, fixed, obstacles, plan.target_xy, plan.exclude_radius,
                          plan.held, p, carried)


# ---------------------------------------------------------------------------------------------
# Common pieces
# ---------------------------------------------------------------------------------------------
def _start(model, start_q) -> np.ndarray:
    if start_q is None:
        return np.zeros(model.n)
    q = np.asarray(start_q, dtype=float).reshape(model.n)
    return q


def _rolls(theta1: float, yaw: float) -> list[float]:
    """Wrist-roll candidates for a vertical grasp/place of a square thing of world yaw ``yaw``: the
    fold with the smallest turn first, then the other finger orientation (a quarter turn away)."""
    base = fold_angle(theta1 - yaw, CUBE_SYMMETRY)
    alt = base - math.copysign(HALF_PI, base) if abs(base) > 1e-12 else HALF_PI
    return [base, alt] + ([-HALF_PI] if abs(base) <= 1e-12 else [])


def _over_base(model, theta1: float, p: RecipeParams) -> _Pose | None:
    xyz = np.array([-math.sin(theta1) * p.over_base_radius, math.cos(theta1) * p.over_base_radius,
                    p.over_base_height])
    return _solve_any(model, xyz, p.hover_psis)


def _hover(model, xy, z: float, p: RecipeParams, roll_vertical: float | None) -> _Pose | None:
    return _solve_any(model, (xy[0], xy[1], z), p.hover_psis, roll_vertical)


def _mk(name, pose: _Pose, **kw) -> Step:
    return Step(name=name, q=pose.q.copy(), xyz=pose.xyz.copy(), psi=pose.psi, roll=pose.roll, **kw)


def _transit_routes(model, start_q, start_pose_xyz, approach: _Pose, p: RecipeParams, strategy: str,
                    holding: bool):
    """Candidate (steps, poses, note) routes from start_q to the approach point, in preference order."""
    t1 = float(approach.q[0])
    roll_v = approach.roll if _vertical(approach.psi) else None
    if strategy == "seed":
        hov = _hover(model, approach.xyz[:2], max(p.hover_height, approach.xyz[2]), p, roll_v)
        if hov is None:
            return
        rot_q = np.asarray(start_q, float).copy()
        rot_q[0] = hov.q[0]
        steps = [Step("rotate", rot_q, holding=holding, settle=p.settle_waypoint),
                 _mk("hover", hov, holding=holding, settle=p.settle_waypoint)]
        yield steps, [None, hov], "seed route: rotate, hover 300 mm"
        return
    yield [], [], "direct to the approach point"
    for H in p.transit_heights:
        if H <= approach.xyz[2] + 1e-6:
            continue
        hov = _hover(model, approach.xyz[:2], H, p, roll_v)
        if hov is None:
            continue
        yield ([_mk("hover", hov, holding=holding)], [hov], f"hop at {1000 * H:.0f} mm over the target")
        if start_pose_xyz is not None and start_pose_xyz[2] < H:
            rise = _solve_any(model, (start_pose_xyz[0], start_pose_xyz[1], H), p.hover_psis)
            if rise is not None:
                yield ([_mk("rise", rise, holding=holding), _mk("hover", hov, holding=holding)], [rise, hov],
                       f"rise to {1000 * H:.0f} mm, hop over the target")
    del t1


def _finish(kind, strategy, steps, start_q, psi, target, held, target_xy, excl, notes, placed_yaw=None,
            approach_offset=0.0) -> Plan:
    return Plan(kind=kind, strategy=strategy, steps=steps, start_q=np.asarray(start_q, float).copy(), psi=psi,
                target=np.asarray(target, float).copy(), held=held, target_xy=np.asarray(target_xy, float).copy(),
                exclude_radius=excl, placed_yaw=placed_yaw, approach_offset=approach_offset, notes=notes)


def _offsets(p: RecipeParams) -> list[float]:
    out = [p.approach_offset]
    a = p.approach_offset
    while a - 0.01 >= p.min_approach_offset - 1e-9:
        a = round(a - 0.01, 6)
        out.append(a)
    return out


def _plan_at(model, kind, strategy, p, start_q, target_xyz, psis, roll_for, obstacles, target_xy, excl,
             held: Held, pre_near, post_steps_fn, what: str, carried: Sequence = ()):
    """Shared search: psi -> roll -> approach offset -> route. Returns (Plan pieces) or raises."""
    reasons = []
    start_q = _start(model, start_q)
    start_xyz = fk(model, start_q)[:3, 3]
    for psi in psis:
        t1_front = math.atan2(-target_xyz[0], target_xyz[1])
        rolls = roll_for(t1_front, psi)
        why = None
        for roll in rolls:
            tgt = _solve(model, target_xyz, psi, roll)
            if tgt is None:
                why = f"the {kind} point is {_why_not(model, target_xyz, psi)}"
                continue
            axis = _axis(t1_front, psi)  # the same world direction on the over-the-top branch
            for a in _offsets(p):
                app = _solve(model, np.asarray(target_xyz) - a * axis, psi, roll, tgt.branch)
                if app is None:
                    why = f"its approach point {1000 * a:.0f} mm back is {_why_not(model, np.asarray(target_xyz) - a * axis, psi)}"
                    continue
                if _line_ok(model, app, tgt, p.line_samples) is None:
                    why = "the straight line from the approach point leaves the joint limits"
                    continue
                near_steps, near_poses = pre_near(app, tgt, a)
                post_steps, post_poses = post_steps_fn(tgt, app)
                for route, route_poses, note in _transit_routes(model, start_q, start_xyz, app, p, strategy,
                                                                holding=(kind == "place")):
                    steps = route + near_steps + post_steps
                    poses = route_poses + near_poses + post_poses
                    if p.check_clearance:
                        problems = check_segments(model, start_q, steps, poses, obstacles, target_xy, excl, held, p,
                                                  carried)
                        if problems:
                            why = problems[0]
                            continue
                    notes = [note, f"psi {math.degrees(psi):.0f} deg, approach {1000 * a:.0f} mm"]
                    if a < p.approach_offset - 1e-9:
                        notes.append(f"approach shortened from {1000 * p.approach_offset:.0f} mm to reach")
                    return steps, tgt, a, notes
        reasons.append(f"psi {math.degrees(psi):.0f} deg: {why}")
    raise Unreachable(f"cannot {what}: " + "; ".join(reasons))


# ---------------------------------------------------------------------------------------------
# Pickup (seed §V-A)
# ---------------------------------------------------------------------------------------------
def grasp_point(block, params: RecipeParams = SEED) -> np.ndarray:
    """Gripper point for grasping ``block``: its top-face centre lowered by a fraction of its height."""
    b = as_block(block)
    z = max(b.top - params.grasp_depth_fraction * b.height, params.min_grasp_z)
    return np.array([b.position[0], b.position[1], z])


def plan_pickup(model, block, strategy: str = "seed", obstacles: Sequence = (), *, start_q=None,
                params: RecipeParams | dict | None = None) -> Plan:
    """Plan to grasp ``block`` (Block or dict, top-face centre given) and lift it.

    ``obstacles``: the other blocks/distractors on the board (the target itself, matched by position,
    is removed). ``start_q``: where the arm is (default: home, all zeros). Returns a :class:`Plan`
    whose ``held`` says how the block sits in the gripper (give it to :func:`plan_place`).
    """
    p = params_for(strategy, params)
    b = as_block(block)
    target = grasp_point(b, p)
    depth = b.top - target[2]
    others = [o for o in as_blocks(obstacles)
              if np.linalg.norm(np.asarray(o.position) - np.asarray(b.position)) > 0.002
              and not (b.id is not None and o.id == b.id)]
    excl = 0.5 * b.edge
    what = f"pick up the {b.size} {b.colour} block at ({', '.join(f'{1000 * v:.0f}' for v in b.position)}) mm"
    held_open = Held(b.size, b.height, depth, 0.0, b.colour)

    def roll_for(t1, psi):
        return _rolls(t1, b.yaw) if _vertical(psi) else [0.0]

    def near(app, tgt, a):
        return ([_mk("approach", app, settle=p.settle_waypoint),
                 _mk("descend", tgt, cartesian=True, near_target=True),
                 _mk("grasp", tgt, gripper="close", settle=p.settle_gripper, near_target=True),
                 _mk("lift", app, cartesian=True, holding=True, near_target=True)],
                [app, tgt, tgt, app])

    def post(tgt, app):
        if strategy != "seed":
            return [], []
        roll_v = app.roll if _vertical(app.psi) else None
        hov = _hover(model, app.xyz[:2], max(p.hover_height, app.xyz[2]), p, roll_v)
        base = _over_base(model, float(app.q[0]), p)
        steps, poses = [], []
        if hov is not None:
            steps.append(_mk("retreat", hov, holding=True, settle=p.settle_waypoint))
            poses.append(hov)
        if base is not None:
            steps.append(_mk("over_base", base, holding=True, settle=p.settle_waypoint))
            poses.append(base)
        return steps, poses

    # the target counts as an obstacle on the way in (not at the target segments), not once it is held
    obstacles_in = others + [b]
    steps, tgt, a, notes = _plan_at(model, "grasp", strategy, p, start_q, target, p.pick_psis, roll_for, obstacles_in,
                                    b.xy, excl, held_open, near, post, what, carried=[b])
    # open the gripper on the way: on the first step
    steps[0].gripper = "open" if steps[0].gripper is None else steps[0].gripper
    finger_yaw = _finger_yaw(model, tgt.q)
    held = Held(b.size, b.height, depth, fold_angle(b.yaw - finger_yaw, CUBE_SYMMETRY), b.colour, psi=tgt.psi)
    return _finish("pickup", strategy, steps, start_q if start_q is not None else np.zeros(model.n), tgt.psi, target,
                   held, b.xy, excl, notes, approach_offset=a)


# ---------------------------------------------------------------------------------------------
# Place (seed §V-B)
# ---------------------------------------------------------------------------------------------
def release_point(xy, support_height: float, held: Held, params: RecipeParams = SEED) -> np.ndarray:
    """Gripper point at release: the held block's bottom ``release_gap`` above the support."""
    return np.array([xy[0], xy[1], support_height + params.release_gap + held.edge - held.grasp_depth])


def plan_place(model, target_xyz, yaw: float = 0.0, support_height: float | None = None, strategy: str = "seed", *,
               held=None, obstacles: Sequence = (), start_q=None, params: RecipeParams | dict | None = None) -> Plan:
    """Plan to put the held block down at ``target_xyz`` and let go.

    ``target_xyz``: a :class:`~armbt.planning.layout.Slot` (its position, support height and yaw are
    used) or (x, y[, z]) where the block's centre goes; ``support_height`` is the height of the surface
    it rests on (default: a Slot's, else 0). ``yaw``: wanted world yaw of the block (the gripper turns
    to make it so for a vertical place; a horizontal place cannot turn the block and reports the yaw it
    gets in ``plan.placed_yaw``). ``held``: the pickup plan's ``held`` (or a Block / size name).
    ``obstacles``: the blocks on the board (the column under the target is the support, not an obstacle).
    """
    p = params_for(strategy, params)
    h = Held.of(held)
    if isinstance(target_xyz, Slot):
        slot = target_xyz
        xy = slot.xy
        support = slot.support_height if support_height is None else support_height
        yaw = slot.yaw if yaw == 0.0 else yaw
    else:
        xy = np.asarray(target_xyz, float)[:2]
        support = 0.0 if support_height is None else float(support_height)
    target = release_point(xy, support, h, p)
    excl = 0.5 * h.edge
    what = (f"place the {h.size} block at ({1000 * xy[0]:.0f}, {1000 * xy[1]:.0f}) mm on a support "
            f"{1000 * support:.0f} mm high")

    def roll_for(t1, psi):
        return _rolls(t1, yaw - h.yaw_offset) if _vertical(psi) else [0.0]

    def near(app, tgt, a):
        return ([_mk("approach", app, holding=True, settle=p.settle_waypoint),
                 _mk("descend", tgt, cartesian=True, holding=True, near_target=True),
                 _mk("release", tgt, gripper="open", settle=p.settle_gripper, holding=True, near_target=True),
                 _mk("retreat", app, cartesian=True, near_target=True)],
                [app, tgt, tgt, app])

    def post(tgt, app):
        if strategy != "seed":
            return [], []
        base = _over_base(model, float(app.q[0]), p)
        return ([_mk("over_base", base, settle=p.settle_waypoint)], [base]) if base is not None else ([], [])

    # the seed places vertically or horizontally; a block grasped at another pitch is tilted in the hand
    # by the difference, so its own pitch comes first
    psis = p.place_psis if _vertical(h.psi) else (h.psi,) + tuple(q for q in p.place_psis if abs(q - h.psi) > 1e-9)
    steps, tgt, a, notes = _plan_at(model, "release", strategy, p, start_q, target, psis, roll_for,
                                    as_blocks(obstacles), xy, excl, h, near, post, what)
    finger_yaw = _finger_yaw(model, tgt.q)
    placed = fold_angle(finger_yaw + h.yaw_offset, CUBE_SYMMETRY)
    return _finish("place", strategy, steps, start_q if start_q is not None else np.zeros(model.n), tgt.psi, target, h,
                   xy, excl, notes, placed_yaw=placed, approach_offset=a)


def yaw_error(a: float, b: float) -> float:
    """|a - b| folded by the cube's quarter-turn symmetry."""
    return abs(fold_angle(a - b, CUBE_SYMMETRY))


# ---------------------------------------------------------------------------------------------
# Out of the camera's view
# ---------------------------------------------------------------------------------------------
def _joint_move_clear(model, q0, q1, boxes, p: RecipeParams) -> bool:
    q0, q1 = np.asarray(q0, float), np.asarray(q1, float)
    for t in np.linspace(0.0, 1.0, 2 * p.path_samples):
        P, r, names = _body_points(model, q0 + t * (q1 - q0), p, None)
        if _collisions(P, r, names, boxes, p):
            return False
    return True


#: the park route's check is stricter than the plans' (fatter links, wider side margin): the sim's arm
#: links are boxes around the servos, and a 6-high stack knocked by an elbow passing 45 mm beside it
#: and 50 mm above it was "clear" under the plans' margins
PARK_CHECK = dict(link_radius=0.035, gripper_radius=0.025, side_margin=0.015)


def park_route(model, start_q, park_q, obstacles: Sequence = (), params: RecipeParams | None = None,
               extra_height: float = 0.06) -> list[tuple[str, np.ndarray]]:
    """Joint targets from ``start_q`` to the park pose that keep the arm clear of ``obstacles``.

    A direct joint move if it is clear (every obstacle counted ``extra_height`` taller: a block just
    placed on a known column is not in a stale block list), else ``upright`` (the arm straight up in
    the current waist direction: the model's named pose ``upright``), ``turn`` (the waist to the park
    pose's, still upright), then park:
    the folded park pose has its elbow low behind the base, and turning the waist on the way there
    sweeps it (or the upper arm) through whatever stands around the base."""
    p = replace(params or SEED, **PARK_CHECK)
    q0 = np.asarray(start_q, float)
    park_q = np.asarray(park_q, float)
    boxes = [replace(b, top=b.top + extra_height) for b in _boxes(obstacles)]
    if _joint_move_clear(model, q0, park_q, boxes, p):
        return [("park", park_q)]
    up, turn = model.pose("upright"), model.pose("upright")
    up[0], up[model.roll] = q0[0], q0[model.roll]
    turn[0], turn[model.roll] = park_q[0], park_q[model.roll]
    return [("upright", up), ("turn", turn), ("park", park_q)]


def first_placeable(choose: Callable[[list], Slot], plan: Callable[[Slot], Plan], tries: int,
                    reserved: Iterable = ()) -> tuple[Slot, Plan]:
    """The first slot ``choose(reserved)`` offers that ``plan(slot)`` can place into, with that plan.

    A slot whose plan fails is set aside (added to ``reserved`` as a point) and the next is asked for,
    up to ``tries`` slots. Raises :class:`ArmbtError`: when no slot is left (``choose`` raised) or none
    of ``tries`` could be planned, with the last refusal's reason.
    """
    reserved = list(reserved)
    problem = None
    for _ in range(tries):
        try:
            slot = choose(reserved)
        except ArmbtError as error:
            raise ArmbtError(str(error) if problem is None else f"{error} (last refused: {problem})") from None
        try:
            return slot, plan(slot)
        except ArmbtError as error:
            problem = error
            reserved.append((slot.xy, 0.001))
    raise ArmbtError(f"no slot a place plan exists for among {tries} tried: {problem}")

