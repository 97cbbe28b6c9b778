"""The recipes' collision check.

Clearance model (what "never sweeps a link through another block" means here)
    Every segment is sampled (``path_samples`` joint-space points for a joint move, more for a long
    one: no two :data:`SAMPLE_STEP` apart in any joint; ``line_samples`` IK points for a straight
    one). At each sample the arm is a set of points with radii, from the joint axes of the model:
    the upper arm, forearm and wrist/gripper body (segments between the axis points, radii
    ``link_radius``/``gripper_radius``), the gripper bar (``gripper_half_width`` either side along
    the finger axis), both fingertips (open, or closed on the held block), and, when
    holding, the held block's 8 corners. An obstacle is the block's square footprint (its yaw) from
    the board to its top. A point collides when its horizontal distance to the footprint is below
    ``radius + side_margin`` and its lowest point (z - radius) is below ``top + clearance``. Any point
    below the board collides with the board. The segments at the target (descend, grasp/release,
    lift/retreat) ignore the target itself and the column it stands on (or is placed on); every other
    block counts everywhere, and the arm's own base box counts for the held block. The model is
    conservative for the links (cylinders as spheres along the axis) and exact for the fingers'
    footprint; it is a planning check, not a physics check.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, Sequence

import numpy as np

from ..kinematics import base_box, ik
from .body import _Pose, _solve, body_points
from .layout import as_block, as_blocks
from .params import RecipeParams, params_for
from .plans import Held, Plan, Step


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


def _hits(P, r, boxes: list[_Box], p: RecipeParams) -> list[tuple[str | None, np.ndarray]]:
    """The clearance model's tests on body points P (..., N, 3) with radii r (N,): (what, mask (..., N)) for the
    board (what None) and each box -- one formula for a single pose and for every sample of a segment."""
    low = P[..., 2] - r
    out = [(None, low < -p.board_tolerance)]
    for b in boxes:
        c, s = math.cos(b.yaw), math.sin(b.yaw)
        dx, dy = P[..., 0] - b.cx, P[..., 1] - b.cy
        u, v = c * dx + s * dy, -s * dx + c * dy
        dxy = np.hypot(np.maximum(np.abs(u) - b.half, 0.0), np.maximum(np.abs(v) - b.half, 0.0))
        out.append((b.label, (dxy < r + p.side_margin) & (low < b.top + p.clearance)))
    return out


def _base_hits(model, P, r, names, p: RecipeParams) -> np.ndarray:
    """(S, N) mask: a corner of the held block inside the arm's base box (:func:`~armbt.kinematics.base_box`,
    the twin's own) grown by the side margin, or less than ``clearance``
    above it. A waist swing at lift height from one side of the base to the other pulls the hand in, and
    a held block can catch the base's corner, forcing the fingers open and dropping it. Only the held block:
    the links turn about axes above the base, and the gripper's own body points (fat spheres) would refuse
    the places beside the base that the twin's gripper clears."""
    size = base_box(model)
    carried = np.array([n == "held block" for n in names])
    grow = r + p.side_margin
    inside = ((np.abs(P[..., 0]) < 0.5 * size[0] + grow) & (np.abs(P[..., 1]) < 0.5 * size[1] + grow)
              & (P[..., 2] - r < size[2] + p.clearance))
    return inside & carried


def _first_collisions(model, Q, boxes: list[_Box], held: Held | None, p: RecipeParams) -> list[str]:
    """The collision reasons at the first of the joint samples Q (S, n) that collides (empty: none does),
    with every sample's body points from one batched FK."""
    if len(Q) == 0:
        return []
    P, r, names = body_points(model, Q, p, held)
    hits = _hits(P, r, boxes, p) + [("arm's base", _base_hits(model, P, r, names, p))]
    colliding = np.any([mask.any(axis=1) for _, mask in hits], axis=0)
    if not colliding.any():
        return []
    k = int(np.argmax(colliding))
    low = P[k, :, 2] - r
    reasons = []
    for label, mask in hits:
        if not mask[k].any():
            continue
        if label is None:  # the lowest point names the part below the board
            reasons.append(f"{names[int(np.argmin(low))]} below the board")
        else:
            reasons.append(f"{names[int(np.flatnonzero(mask[k])[0])]} would hit the {label}")
    return reasons


def _segment_samples(model, q0, step: Step, p: RecipeParams, prev_pose: _Pose | None) -> list[np.ndarray]:
    if step.cartesian and prev_pose is not None and step.xyz is not None:
        samples = []
        for t in np.linspace(0.0, 1.0, max(p.line_samples, 2)):
            pose = _solve(model, prev_pose.xyz + t * (step.xyz - prev_pose.xyz), step.psi, step.roll,
                          prev_pose.branch)
            samples.append(pose.q if pose is not None else np.asarray(q0) + t * (step.q - np.asarray(q0)))
        return samples
    q0 = np.asarray(q0, float)
    return [q0 + t * (step.q - q0) for t in np.linspace(0.0, 1.0, joint_move_samples(q0, step.q, p.path_samples))]


#: rad: the widest joint step between two checked samples of a joint move (about 9 mm of gripper travel at full
#: reach). A fixed count leaves 25 mm between the samples of a long waist swing, room for an open finger to pass
#: through the corner of a stack's top block unchecked and knock the stack over
SAMPLE_STEP = 0.02


def joint_move_samples(q0, q1, least: int) -> int:
    """How many samples check the joint move q0 -> q1: at least ``least``, and no two more than
    :data:`SAMPLE_STEP` apart in any joint."""
    span = float(np.max(np.abs(np.asarray(q1, float) - np.asarray(q0, float)))) if len(q0) else 0.0
    return max(least, int(math.ceil(span / SAMPLE_STEP)) + 1)


def check_segments(model, start_q, steps: Sequence[Step], poses: Sequence[_Pose | None], obstacles,
                   target_xy, exclude_radius: float, held: Held, p: RecipeParams,
                   carried: Sequence = (), start_pose: _Pose | None = None) -> list[str]:
    """Collision reasons of ``steps`` (empty = clear) under the clearance model of the module doc.

    ``carried``: obstacles that travel in the hand once a step is ``holding`` (a pickup's target: it
    stands in the way on the way in, and is gone from its spot on the way out). ``start_pose``: the IK
    pose at ``start_q`` when the steps continue a plan (a Cartesian first step is a line from it).
    Each segment's verdict depends only on its own step and the one before, so a plan's tail can be
    checked on its own.
    """
    all_boxes = _boxes(obstacles)
    carried_keys = {(b.label, round(b.top, 4)) for b in _boxes(carried)}
    far = [b for b in all_boxes if math.hypot(b.cx - target_xy[0], b.cy - target_xy[1]) > exclude_radius]
    problems = []
    q0 = np.asarray(start_q, float)
    prev_pose = start_pose
    for step, pose in zip(steps, poses):
        boxes = far if step.near_target else all_boxes
        if step.holding and carried_keys:
            boxes = [b for b in boxes if (b.label, round(b.top, 4)) not in carried_keys]
        h = held if step.holding else None
        hits = _first_collisions(model, np.array(_segment_samples(model, q0, step, p, prev_pose)), boxes, h, p)
        if hits:
            problems.append(f"{step.name}: {hits[0]}")
        q0 = step.q
        prev_pose = pose
    return problems


def check_plan(model, plan: Plan, obstacles, params: RecipeParams | None = None) -> list[str]:
    """Re-check a finished plan against ``obstacles`` (e.g. after the scene changed)."""
    p = params or params_for(plan.strategy, model=model)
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



def _joint_move_clear(model, q0, q1, boxes, p: RecipeParams) -> bool:
    q0, q1 = np.asarray(q0, float), np.asarray(q1, float)
    Q = np.array([q0 + t * (q1 - q0) for t in np.linspace(0.0, 1.0, joint_move_samples(q0, q1, 2 * p.path_samples))])
    return not _first_collisions(model, Q, boxes, None, p)



def path_collisions(model, qs, obstacles, held: Held | None, p: RecipeParams) -> list[str]:
    """Collision reasons (empty = clear) of the arm at every joint sample of ``qs``, every obstacle counted."""
    return _first_collisions(model, np.array(list(qs), dtype=float).reshape(-1, model.n), _boxes(obstacles), held, p)
