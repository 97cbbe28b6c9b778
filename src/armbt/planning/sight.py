"""What the camera sees past the arm: whether the arm at some joints stands in a sight line from the
camera to a block, and a short clear move that gets it out of them. ``detect`` looks from such a pose
instead of parking, and ``place`` ends its retreat at one so the next look needs no move of its own."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..kinematics import fk
from . import layout, recipes
from .body import _body_points, _solve_any_each
from .clearance import _boxes, _joint_move_clear
from .trajectory import profile_times

# No settle before a frame: the camera stands still and the look poses keep the arm SIGHT_MARGIN out of
# every sight line to a block, more than a stopped link sways; what the frame needs is that the arm has
# arrived (the executor waits for the servos, tracking lag included), not that it has stopped swaying.
#: gripper displacements (out from the waist axis, sideways, up; m) detect tries to look from
LOOK_ASIDE = tuple((dr, ds, dz) for dz in (0.0, 0.08) for dr, ds in
                   ((0.10, 0.0), (0.0, 0.10), (0.0, -0.10), (0.10, 0.10), (0.10, -0.10), (-0.10, 0.0),
                    (0.0, 0.16), (0.0, -0.16), (0.16, 0.0)))
#: how far along the joint move to the upright pose detect tries to look from (1: upright itself)
LOOK_FRACTIONS = (0.25, 0.5, 0.75, 1.0)
#: a sight line to a block passing this close to the arm's surface counts as hidden (m): the arm's
#: links are boxes around the servos, wider than the clearance model's radii
SIGHT_MARGIN = 0.025
#: s: how old a frame may be when it arrives (a real camera's latency and exposure, with margin): a look
#: taken while the arm finishes a move needs the arm out of the view since then
FRAME_AGE = 0.05
#: s between the poses checked along a move the arm is finishing
LOOK_SAMPLE = 0.01


def camera_centre(extrinsics) -> np.ndarray | None:
    """Where the camera is (world, m) from a calibration's extrinsics; None when there is none yet."""
    return None if extrinsics is None else np.asarray(extrinsics.translation, dtype=float)


def look_aside(model, q, camera, blocks):
    """Joints a short, clear joint move from ``q`` that hide none of ``blocks`` from ``camera``: the
    gripper moved ``LOOK_ASIDE`` out from the waist axis, sideways or up (the quickest such move first), or
    None. The move is checked with the park route's fat links and wide side margin."""
    p0 = fk(model, q)[:3, 3]
    radial = np.array([p0[0], p0[1], 0.0])
    if np.linalg.norm(radial) < 1e-6:
        return None
    radial /= np.linalg.norm(radial)
    side = np.array([-radial[1], radial[0], 0.0])
    up = np.array([0.0, 0.0, 1.0])
    params = replace(recipes.SEED, **recipes.PARK_CHECK)
    boxes = _boxes(blocks)  # the slot just placed on is among them: no extra height for a stale list
    found = []
    targets = [p0 + dr * radial + ds * side + dz * up for dr, ds, dz in LOOK_ASIDE]
    for pose in _solve_any_each(model, targets, params.hover_psis):
        if pose is None:
            continue
        found.append((profile_times(pose.q - q, model.velocity_limits, model.accel_limits)[0], pose.q))
    for _, cand in sorted(found, key=lambda c: c[0]):
        if not hides_any(model, cand, camera, blocks) and _joint_move_clear(model, q, cand, boxes, params):
            return cand
    return None


def hides_any(model, q, camera, blocks) -> bool:
    """True when the arm at ``q`` stands in a sight line from ``camera`` to a corner or the centre of any
    block's top face (the clearance model's body points, radii grown by ``SIGHT_MARGIN``)."""
    blocks = [layout.as_block(b) for b in blocks]
    if not blocks:
        return False
    P, r, _ = _body_points(model, q, recipes.SEED, None)
    targets = []
    for b in blocks:
        c, s_ = np.cos(b.yaw), np.sin(b.yaw)
        h = 0.5 * b.edge
        for du, dv in ((0, 0), (h, h), (h, -h), (-h, h), (-h, -h)):
            targets.append((b.position[0] + c * du - s_ * dv, b.position[1] + s_ * du + c * dv, b.top))
    T = np.asarray(targets, dtype=float)  # (M, 3)
    d = T - camera  # sight lines camera -> target
    w = P[:, None, :] - camera  # (N, M, 3)
    t = np.clip(np.einsum("nmk,mk->nm", w, d) / np.einsum("mk,mk->m", d, d), 0.0, 1.0)
    closest = camera + t[..., None] * d
    dist = np.linalg.norm(P[:, None, :] - closest, axis=2)
    return bool(np.any(dist < (r[:, None] + SIGHT_MARGIN)))


def view_clear_at(model, flight, now: float, camera, blocks) -> float | None:
    """When a frame may be taken while the arm finishes a handed-over move (``flight``: its ``trajectory``,
    ``started`` and ``end``, backend seconds): the first time from which on, :data:`FRAME_AGE` before
    included, the arm hides none of ``blocks`` from ``camera`` -- or None: only once the move has ended.
    A look that waits for the arm to stop costs its slow-down; the next move takes over from wherever the
    arm is when the frame is in."""
    times = np.arange(max(flight.started, now - FRAME_AGE), flight.end, LOOK_SAMPLE)
    hiding = [t for t in times if hides_any(model, flight.trajectory.sample(t - flight.started), camera, blocks)]
    t_clear = now if not hiding else hiding[-1] + LOOK_SAMPLE + FRAME_AGE
    return t_clear if t_clear < flight.end - 1e-9 else None
