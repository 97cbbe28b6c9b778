"""A URDF of the arm generated at run time from an :class:`~armbt.model.ArmModel`.

Every link frame is parallel to the world frame at the home pose (all joints zero), so each joint's
origin is the translation between consecutive joint points of the model (``joint_points``, the frames
of :func:`armbt.kinematics.joint_frames` at home) and each joint's axis is the screw's angular part.
The fixed link ``gripper_point`` sits at ``M``: its pose in PyBullet equals ``kinematics.fk(model, q)``
(tests/sim/test_fidelity.py checks 200 poses).

Shapes are primitive boxes and cylinders with docs/domain.md's dimensions and masses. The gripper has two
prismatic fingers sliding along the gripper's x axis; each finger joint's value is the finger's
distance from the centre line (so ``opening = 2 q`` spans ``model.gripper_min .. gripper_max``,
30-74 mm for the RX200, like the real finger joints). The pads' inner faces sit ``PAD_INSET``
inside the finger joint position, so the pad gap is ``opening - 2 * PAD_INSET`` (22-66 mm): the
real fingers also close on 25 mm blocks although their joint range ends at 30 mm.
"""

from __future__ import annotations

import numpy as np

from ...errors import ArmbtError
from ...kinematics import base_box, joint_frames
from ...model import ArmModel

#: pad inner face, measured inward from the finger joint position (m)
PAD_INSET = 0.004
#: finger pad thickness (x), length along the approach axis (y), width (z)
PAD_SIZE = (0.008, 0.036, 0.020)
#: the fingertips reach this far beyond the gripper point along the approach axis (m)
FINGERTIP_BEYOND = 0.008
FINGER_MASS = 0.012

FINGER_JOINTS = ("left_finger", "right_finger")
#: a one-jaw gripper's moving jaw (prismatic: its value is the opening) and the links of its two pads
JAW_JOINT = "jaw"
JAW_PADS = ("fixed_jaw_link", "jaw_link")
#: a one-jaw gripper's jaws reach this far back from the tip; its body behind them is the arm file's
#: ``recipe: gripper_body`` (the box the clearance model samples, so the twin and the planner share it)
JAW_LENGTH = 0.045


def finger_joints(model: ArmModel) -> tuple[str, ...]:
    """The twin's movable finger joints: two coupled fingers, or one jaw."""
    return FINGER_JOINTS if model.gripper_jaws == 2 else (JAW_JOINT,)


def pad_links(model: ArmModel) -> tuple[str, ...]:
    """The links that touch what the gripper holds: the two fingers, or the fixed and the moving jaw."""
    return tuple(f"{j}_link" for j in FINGER_JOINTS) if model.gripper_jaws == 2 else JAW_PADS
#: the Interbotix gripper (both shipped arms carry it): the gripper point sits this far past the bar's front
#: face, whose depth along the approach axis is GRIPPER_BAR
GRIPPER_POINT_PAST_BAR = 0.027575
GRIPPER_BAR = 0.023


def _bar(d: np.ndarray, width: float) -> list:
    """The boxes of a link from its joint to the next one ``d`` away (d in the arm's plane at home):
    a vertical part, then a part along y at its top (an L when both are there, like the RX200's upper arm)."""
    boxes = []
    dy, dz = float(d[1]), float(d[2])
    if abs(dz) > 1e-9:
        boxes.append(((width, width, abs(dz)), (0, 0, dz / 2)))
    if abs(dy) > 1e-9:
        boxes.append(((width, abs(dy) + (width if boxes else 0.0), width), (0, dy / 2, dz if boxes else 0)))
    return boxes


def _box_inertia(m: float, sx: float, sy: float, sz: float) -> tuple[float, float, float]:
    return (m * (sy * sy + sz * sz) / 12.0, m * (sx * sx + sz * sz) / 12.0, m * (sx * sx + sy * sy) / 12.0)


def _f(*values: float) -> str:
    return " ".join(f"{float(v):.9g}" for v in values)


def _box(name_hint: str, size, xyz, rgba) -> tuple[str, str]:
    geom = f'<geometry><box size="{_f(*size)}"/></geometry>'
    origin = f'<origin xyz="{_f(*xyz)}" rpy="0 0 0"/>'
    visual = f'<visual>{origin}{geom}<material name="{name_hint}"><color rgba="{_f(*rgba)}"/></material></visual>'
    return visual, f"<collision>{origin}{geom}</collision>"


def _link(name: str, mass: float, boxes, rgba, com=None, contact: str = "") -> str:
    """A link made of boxes [(size, centre)]; inertia from the boxes' bounding box."""
    parts = []
    if boxes:
        lo = np.min([np.asarray(c) - np.asarray(s) / 2 for s, c in boxes], axis=0)
        hi = np.max([np.asarray(c) + np.asarray(s) / 2 for s, c in boxes], axis=0)
        extent = hi - lo
        centre = (hi + lo) / 2 if com is None else np.asarray(com)
    else:
        extent, centre = np.full(3, 0.01), np.zeros(3)
    ixx, iyy, izz = _box_inertia(mass, *extent)
    parts.append(f'<inertial><origin xyz="{_f(*centre)}" rpy="0 0 0"/><mass value="{mass:.9g}"/>'
                 f'<inertia ixx="{ixx:.9g}" ixy="0" ixz="0" iyy="{iyy:.9g}" iyz="0" izz="{izz:.9g}"/></inertial>')
    for k, (size, c) in enumerate(boxes):
        vis, col = _box(f"{name}_{k}", size, c, rgba)
        parts += [vis, col]
    return f'<link name="{name}">{contact}{"".join(parts)}</link>'


def joints_before_gripper(model: ArmModel, names, origins, w) -> list[str]:
    """The arm's revolute joints, each at its joint point about its screw axis."""
    joints = []
    for i, name in enumerate(model.joint_names):
        rel = origins[i] - (origins[i - 1] if i else np.zeros(3))
        lo, hi = model.joint_limits[i]
        joints.append(
            f'<joint name="{name}" type="revolute"><parent link="{names[i]}"/><child link="{names[i + 1]}"/>'
            f'<origin xyz="{_f(*rel)}" rpy="0 0 0"/><axis xyz="{_f(*w[i])}"/>'
            f'<limit lower="{lo:.9g}" upper="{hi:.9g}" effort="10" velocity="{model.velocity_limits[i]:.9g}"/>'
            f'<dynamics damping="0.0" friction="0.0"/></joint>')
    return joints


def _one_jaw_urdf(model: ArmModel, links: list[str], joints: list[str], gp) -> str:
    """The one-jaw gripper (the SO-101's) on the arm's links and joints: in the gripper frame (M's turn about
    the approach axis, ``roll_zero``) a body behind the jaws, a fixed jaw pad whose inner face is the frame's
    y-z plane through the gripper point, and a moving jaw pad sliding along -x (its joint's value is the
    opening, ``model.gripper_min .. gripper_max``)."""
    beta = model.roll_zero
    R = np.array([[np.cos(beta), 0.0, np.sin(beta)], [0.0, 1.0, 0.0], [-np.sin(beta), 0.0, np.cos(beta)]])
    grip_len = float(gp[1])  # wrist roll -> gripper point along the approach axis
    dark = (0.15, 0.15, 0.17, 1)
    try:
        x0, x1, back0, _back1, z_half = model.recipe["gripper_body"]
    except (KeyError, ValueError):
        raise ArmbtError(f"arm model {model.name!r}: a one-jaw gripper needs recipe: gripper_body "
                         "(x min, x max, back min, back max, z half)") from None
    body_y = (-grip_len, -back0)  # back to the wrist roll
    size = (x1 - x0, body_y[1] - body_y[0], 2 * z_half)
    centre = gp + R @ np.array([(x0 + x1) / 2, sum(body_y) / 2, 0.0])
    rpy = f"0 {beta:.9g} 0"
    geom = f'<geometry><box size="{_f(*size)}"/></geometry>'
    origin = f'<origin xyz="{_f(*centre)}" rpy="{rpy}"/>'
    com = centre
    m = model.links[-1].mass
    ixx, iyy, izz = _box_inertia(m, *size)
    links.append(f'<link name="gripper_link"><inertial><origin xyz="{_f(*com)}" rpy="{rpy}"/><mass value="{m:.9g}"/>'
                 f'<inertia ixx="{ixx:.9g}" ixy="0" ixz="0" iyy="{iyy:.9g}" iyz="0" izz="{izz:.9g}"/></inertial>'
                 f'<visual>{origin}{geom}<material name="gripper_body"><color rgba="{_f(*dark)}"/></material></visual>'
                 f'<collision>{origin}{geom}</collision></link>')
    contact = ('<contact><lateral_friction value="1.0"/><rolling_friction value="0.0"/>'
               '<spinning_friction value="0.001"/></contact>')
    pad_len = JAW_LENGTH + FINGERTIP_BEYOND / 4
    pad_cy = FINGERTIP_BEYOND / 4 - pad_len / 2
    t = PAD_SIZE[0]
    # pad centres in their own frames (the gripper frame at the gripper point): the fixed one beyond x = 0,
    # the moving one below x = -opening
    for name, cx in (("fixed_jaw_link", t / 2), ("jaw_link", -t / 2)):
        links.append(_link(name, FINGER_MASS, [((t, pad_len, PAD_SIZE[2]), (cx, pad_cy, 0))], (0.1, 0.1, 0.1, 1),
                           contact=contact))
    joints.append(f'<joint name="fixed_jaw" type="fixed"><parent link="gripper_link"/><child link="fixed_jaw_link"/>'
                  f'<origin xyz="{_f(*gp)}" rpy="{rpy}"/></joint>')
    joints.append(f'<joint name="{JAW_JOINT}" type="prismatic"><parent link="gripper_link"/><child link="jaw_link"/>'
                  f'<origin xyz="{_f(*gp)}" rpy="{rpy}"/><axis xyz="-1 0 0"/>'
                  f'<limit lower="{model.gripper_min:.9g}" upper="{model.gripper_max:.9g}" effort="10" '
                  f'velocity="0.2"/></joint>')
    links.append(_link("gripper_point", 0.001, [], dark))
    joints.append(f'<joint name="gripper_point_joint" type="fixed"><parent link="gripper_link"/>'
                  f'<child link="gripper_point"/><origin xyz="{_f(*gp)}" rpy="{rpy}"/></joint>')
    return (f'<?xml version="1.0"?>\n<robot name="{model.name}">\n' + "\n".join(links) + "\n"
            + "\n".join(joints) + "\n</robot>\n")


def arm_urdf(model: ArmModel) -> str:
    """The URDF text of ``model``: its joints at :attr:`~armbt.model.ArmModel.joint_points` about their
    screw axes, its :attr:`~armbt.model.ArmModel.links` as bars between them, the Interbotix gripper."""
    home = joint_frames(model, np.zeros(model.n))  # every link frame at home: parallel to the world's
    origins = home[:-1, :3, 3]  # (n, 3) the joint points
    w = model.S[:3].T  # (n, 3) joint axes
    n = model.n
    gp = home[-1, :3, 3]  # M's point
    palette = [(0.35, 0.35, 0.38, 1), (0.6, 0.6, 0.62, 1)]
    dark = (0.15, 0.15, 0.17, 1)
    names = [f"{link.name}_link" for link in model.links[:-1]] + ["gripper_link"]
    base = model.links[0]
    base_size = base_box(model)
    links = [_link(names[0], base.mass, [(base_size, (0, 0, base_size[2] / 2))], dark)]
    for i in range(1, n):  # the link joint i - 1 turns, from its joint to joint i
        link = model.links[i]
        boxes = _bar(origins[i] - origins[i - 1], link.width or 0.03)
        links.append(_link(names[i], link.mass, boxes, palette[(i - 1) % 2]))
    if model.gripper_jaws == 1:
        return _one_jaw_urdf(model, links, joints_before_gripper(model, names, origins, w), gp - origins[-1])
    grip_len = gp[1] - origins[-1][1]  # wrist roll -> gripper point along y
    rail = max(grip_len - GRIPPER_POINT_PAST_BAR - GRIPPER_BAR, 0.01)
    bar_y = rail + GRIPPER_BAR  # bar front face, relative to the roll joint
    links.append(_link("gripper_link", model.links[-1].mass,
                       [((0.03, rail, 0.03), (0, rail / 2, 0)),
                        ((0.09, GRIPPER_BAR, 0.03), (0, rail + GRIPPER_BAR / 2, 0))],
                       dark))
    joints = joints_before_gripper(model, names, origins, w)
    # fingers: prismatic along gripper x, frames at x = -+q on the bar front
    pad_len = grip_len - GRIPPER_BAR - rail + FINGERTIP_BEYOND
    pad_len = max(pad_len, PAD_SIZE[1])
    pad_cy = grip_len + FINGERTIP_BEYOND - pad_len / 2 - bar_y
    contact = ('<contact><lateral_friction value="1.0"/><rolling_friction value="0.0"/>'
               '<spinning_friction value="0.001"/></contact>')
    for name, sign in (("left_finger", -1.0), ("right_finger", 1.0)):
        cx = sign * (PAD_SIZE[0] / 2 - PAD_INSET)  # inner face at (|q| - PAD_INSET)
        links.append(_link(f"{name}_link", FINGER_MASS,
                           [((PAD_SIZE[0], pad_len, PAD_SIZE[2]), (cx, pad_cy, 0))], (0.1, 0.1, 0.1, 1),
                           contact=contact))
        joints.append(
            f'<joint name="{name}" type="prismatic"><parent link="gripper_link"/><child link="{name}_link"/>'
            f'<origin xyz="0 {bar_y:.9g} 0" rpy="0 0 0"/><axis xyz="{sign:.0f} 0 0"/>'
            f'<limit lower="{model.gripper_min / 2:.9g}" upper="{model.gripper_max / 2:.9g}" effort="10" '
            f'velocity="0.2"/></joint>')
    # the fixed gripper point at M
    links.append(_link("gripper_point", 0.001, [], dark))
    joints.append(
        f'<joint name="gripper_point_joint" type="fixed"><parent link="gripper_link"/><child link="gripper_point"/>'
        f'<origin xyz="{_f(*(gp - origins[-1]))}" rpy="0 0 0"/></joint>')
    return (f'<?xml version="1.0"?>\n<robot name="{model.name}">\n' + "\n".join(links) + "\n"
            + "\n".join(joints) + "\n</robot>\n")
