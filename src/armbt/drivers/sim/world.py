"""The PyBullet world: board with grid and AprilTag texture, the generated arm, blocks, distractors,
ground truth and arm-block contact counts. :class:`SimWorld` owns the physics client; the arm,
camera and clock in this package are views onto it.

Physics settings (checked in tests/sim): step 1/240 s, 150 solver iterations, lateral
friction 1.0 on pads and blocks, fingers coupled by a gear constraint (ratio -1, erp 0), grip force 10 N.
While the gripper is closed the pads use ``frictionAnchor`` (the blocks never do): without it a pinched
block creeps along the pads under any steady load -- 11.8 mm outwards in four full-speed 2.4 rad waist
swings (0.09 N of centrifugal pull against 20 N of pad friction), the same at 0.8 or 1.2 friction and at half
the acceleration; 1.5 mm with anchors (``tests/sim/test_grasp.py``). Rubber pads do not let a block
creep like that, and a block carried 13 mm off centre pushes the blocks placed beside its slot aside.
Opening turns the anchors off and drops the contacts the pads hold for one step (:meth:`SimWorld.part_pads`):
an anchored contact outlives its anchor and holds the parting pad.
"""

from __future__ import annotations

import math
import os
import tempfile
import time
from dataclasses import dataclass

import numpy as np

from ... import world as wm
from ...errors import ArmbtError
from ...model import ArmModel
from ...vision.tags import tag_image
from ...world import board
from .urdf import arm_urdf, finger_joints, pad_links

TIME_STEP = 1.0 / 240.0
SOLVER_ITERATIONS = 150
FRICTION = 1.0
BOARD_THICKNESS = 0.02
#: texture resolution of the board (pixels per metre): 3.2 px/mm puts whole pixels on tag cells
BOARD_PPM = 3200.0
GRID = 0.05
DEFAULT_TAG_FAMILY = "tagStandard41h12"
SETTLE_TIME = 0.25
#: hand-in (scene ``handin``): how often the spot is checked (steps), how long it must stay clear (s),
#: and the free margin around the new block's footprint (m)
HANDIN_CHECK_STEPS = 24
HANDIN_DELAY = 1.0
HANDIN_MARGIN = 0.02


def _import_pybullet():
    import sys

    if "pybullet" in sys.modules:
        return sys.modules["pybullet"]
    # pybullet's C code prints its build time at import (on stderr in 3.2.7): keep both streams clean
    # (--json on stdout, one-line errors on stderr); an ImportError still reaches us as an exception
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        os.dup2(devnull, 2)
        import pybullet
    except ImportError:  # pragma: no cover
        raise ArmbtError("the sim backend needs pybullet (pip install pybullet)") from None
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in saved + [devnull]:
            os.close(fd)
    return pybullet


@dataclass
class BlockState:
    """Ground truth of one block (the same shape ``armbt detect --json`` prints, plus extras)."""

    index: int
    colour: str
    size: str  # "large" | "small"
    edge: float
    position: np.ndarray  # top-face centre, world, m
    yaw: float  # rad, folded to (-pi/4, pi/4] (a cube repeats every quarter turn)
    level: int | None  # blocks below it: 0 = on the board, 1 = on one block, ...; None = not resting (held, tipped)
    centre: np.ndarray
    orientation: np.ndarray  # quaternion xyzw
    upright: bool  # a face points up (within 10 deg)
    body: int

    def to_dict(self) -> dict:
        return {"colour": self.colour, "size": self.size,
                "position": [round(float(v), 6) for v in self.position],
                "yaw": round(float(self.yaw), 6), "level": None if self.level is None else int(self.level)}


@dataclass
class DistractorState:
    index: int
    kind: str
    colour: str
    position: np.ndarray  # top centre
    yaw: float
    body: int

    def to_dict(self) -> dict:
        return {"kind": self.kind, "colour": self.colour,
                "position": [round(float(v), 6) for v in self.position], "yaw": round(float(self.yaw), 6)}


def _fold_quarter(a: float) -> float:
    q = math.pi / 2
    return q / 2 - math.fmod(math.fmod(q / 2 - a, q) + q, q)


def board_texture(family: str = DEFAULT_TAG_FAMILY, ppm: float = BOARD_PPM,
                  desk: "wm.Board | None" = None) -> np.ndarray:
    """RGB image of the board (``desk``, default the run's) seen from above: row 0 is the far edge (y max),
    column 0 is x min."""
    import cv2

    desk = desk or board()
    (x0, x1), (y0, y1) = desk.x, desk.y
    BOARD_TAGS, TAG_SIZE = desk.tags, desk.tag_size
    w, h = int(round((x1 - x0) * ppm)), int(round((y1 - y0) * ppm))
    img = np.full((h, w, 3), (214, 208, 196), dtype=np.uint8)  # a light wood/paper tone
    line = max(1, int(round(0.0012 * ppm)))
    for gx in np.arange(x0, x1 + 1e-9, GRID):
        c = int(round((gx - x0) * ppm))
        img[:, max(0, c - line // 2): c + (line + 1) // 2] = (120, 120, 120)
    for gy in np.arange(y0 + (-(y0) % GRID), y1 + 1e-9, GRID):  # grid through the origin
        r = int(round((y1 - gy) * ppm))
        img[max(0, r - line // 2): r + (line + 1) // 2, :] = (120, 120, 120)
    for tag_id, (tx, ty) in BOARD_TAGS.items():
        cells, frac = tag_image(tag_id, family, cell_pixels=1)
        side = int(round(TAG_SIZE / frac * ppm))  # whole image (quiet zone included)
        tag = cv2.resize(cells, (side, side), interpolation=cv2.INTER_NEAREST)
        # white backing paper, 1.5 x the tag
        pad = side // 4
        c0 = int(round((tx - x0) * ppm)) - side // 2
        r0 = int(round((y1 - ty) * ppm)) - side // 2
        img[r0 - pad: r0 + side + pad, c0 - pad: c0 + side + pad] = 255
        img[r0: r0 + side, c0: c0 + side] = tag[:, :, None]
    return img


class SimWorld:
    """One PyBullet client with the board, the arm and a scene. Stepping goes through :meth:`step`."""

    def __init__(self, scene: "wm.Scene", *, model: ArmModel | None = None, gui: bool = False,
                 realtime: bool = False, tag_family: str = DEFAULT_TAG_FAMILY, weld_grasp: bool = False,
                 time_step: float = TIME_STEP, solver_iterations: int = SOLVER_ITERATIONS,
                 grip_force: float = 10.0, settle: float = SETTLE_TIME, textures: bool = True,
                 start_pose: str | tuple = "sleep", realism=None):
        p = self.p = _import_pybullet()
        self.realism = realism  # this run's RealismDraw (None = ideal): blocks' true sizes and friction
        self.model = model or ArmModel.rx200()
        self.scene = scene
        self.gui = gui
        self.realtime = realtime
        self.time_step = float(time_step)
        self.weld_grasp = bool(weld_grasp)
        self.grip_force = float(grip_force)
        self.tag_family = tag_family
        self.client = p.connect(p.GUI if gui else p.DIRECT)
        if self.client < 0:
            raise ArmbtError("could not start the PyBullet client" + (" (is there a display?)" if gui else ""))
        cid = self.client
        if gui:
            p.configureDebugVisualizer(p.COV_ENABLE_GUI, 0, physicsClientId=cid)
            p.resetDebugVisualizerCamera(1.1, 0, -60, [0, 0.15, 0], physicsClientId=cid)
        p.setGravity(0, 0, -9.81, physicsClientId=cid)
        p.setPhysicsEngineParameter(fixedTimeStep=self.time_step, numSolverIterations=int(solver_iterations),
                                    deterministicOverlappingPairs=1, physicsClientId=cid)
        self.steps = 0
        self._pre_step = []  # callables run before every physics step (the arm's trajectory follower)
        self._wall_start = time.perf_counter()
        self._build_table(textures)
        self.start_q = (self.model.pose(start_pose) if isinstance(start_pose, str)
                        else np.array(start_pose, dtype=float))
        self._build_arm()
        self.blocks_meta: list[tuple[int, str, str, float]] = []  # (body, colour, size, edge)
        self.distractors_meta: list[tuple[int, str, str, float]] = []  # (body, kind, colour, height)
        self._shape_cache: dict = {}
        self.contact_steps: dict[int, int] = {}
        self.touches: dict[int, int] = {}
        self._in_contact: set[int] = set()
        self._body_to_block: dict[int, int] = {}
        #: blocks taken off the table during the run (``take_away``): their bodies wait far off the board,
        #: kept so that every block keeps its index; the scorer leaves them out
        self.removed: set[int] = set()
        #: blocks set on the table during the run (a hand-in, an added block): index -> ground truth on arrival
        self.arrived: dict[int, dict] = {}
        for spec, (x, y, z, _lvl) in zip(scene.blocks, scene.resolved()):
            self._spawn_block(spec, x, y, z)
        for spec in scene.distractors:
            self._spawn_distractor(spec)
        self.handin_queue = list(getattr(scene, "handin", []) or [])
        self._handin_clear_since: float | None = None
        if settle > 0:  # let stacks come to rest, then start the clock at zero
            n = int(round(settle / self.time_step))
            for _ in range(n):
                p.stepSimulation(physicsClientId=cid)
        self.reset_contacts()

    # -- construction ------------------------------------------------------------------------
    def _build_table(self, textures: bool) -> None:
        p, cid = self.p, self.client
        floor_col = p.createCollisionShape(p.GEOM_PLANE, physicsClientId=cid)
        floor_vis = p.createVisualShape(p.GEOM_BOX, halfExtents=[1.5, 1.5, 0.005], rgbaColor=[0.32, 0.3, 0.28, 1],
                                        visualFramePosition=[0, 0, -0.005], physicsClientId=cid)
        self.floor = p.createMultiBody(0, floor_col, floor_vis, basePosition=[0, 0, -BOARD_THICKNESS],
                                       physicsClientId=cid)
        (x0, x1), (y0, y1) = board().x, board().y
        cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
        hx, hy, hz = (x1 - x0) / 2, (y1 - y0) / 2, BOARD_THICKNESS / 2
        col = p.createCollisionShape(p.GEOM_BOX, halfExtents=[hx, hy, hz], physicsClientId=cid)
        # the top face as a textured quad: uv (0, 0) is the texture's bottom-left = (x min, y min)
        verts = [[-hx, -hy, hz], [hx, -hy, hz], [hx, hy, hz], [-hx, hy, hz],
                 [-hx, -hy, -hz], [hx, -hy, -hz], [hx, hy, -hz], [-hx, hy, -hz]]
        uvs = [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [1, 0], [1, 1], [0, 1]]
        normals = [[0, 0, 1]] * 4 + [[0, 0, -1]] * 4
        indices = [0, 1, 2, 0, 2, 3, 4, 6, 5, 4, 7, 6]
        vis = p.createVisualShape(p.GEOM_MESH, vertices=verts, indices=indices, uvs=uvs, normals=normals,
                                  rgbaColor=[1, 1, 1, 1], physicsClientId=cid)
        self.board = p.createMultiBody(0, col, vis, basePosition=[cx, cy, -hz], physicsClientId=cid)
        p.changeDynamics(self.board, -1, lateralFriction=0.6, physicsClientId=cid)
        if textures:
            import cv2

            img = board_texture(self.tag_family)
            fd, path = tempfile.mkstemp(suffix=".png", prefix="armbt_board_")
            os.close(fd)
            try:
                cv2.imwrite(path, cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
                tex = p.loadTexture(path, physicsClientId=cid)
            finally:
                os.unlink(path)
            p.changeVisualShape(self.board, -1, textureUniqueId=tex, rgbaColor=[1, 1, 1, 1], physicsClientId=cid)

    def _build_arm(self) -> None:
        p, cid = self.p, self.client
        fd, path = tempfile.mkstemp(suffix=".urdf", prefix="armbt_arm_")
        with os.fdopen(fd, "w") as f:
            f.write(arm_urdf(self.model))
        try:
            self.arm = p.loadURDF(path, [0, 0, 0], useFixedBase=True,
                                  flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=cid)
        finally:
            os.unlink(path)
        names = {}
        for j in range(p.getNumJoints(self.arm, physicsClientId=cid)):
            info = p.getJointInfo(self.arm, j, physicsClientId=cid)
            names[info[1].decode()] = j
            names[info[12].decode()] = j  # link name -> its index too
        self.joint_ids = [names[n] for n in self.model.joint_names]
        #: the movable finger joints (two coupled fingers, or one jaw) and the links that touch what is held
        self.finger_ids = [names[n] for n in finger_joints(self.model)]
        self.pad_ids = [names[n] for n in pad_links(self.model)]
        self.gripper_link = names["gripper_link"]
        self.gripper_point_link = names["gripper_point"]
        for j in self.pad_ids:
            p.changeDynamics(self.arm, j, lateralFriction=FRICTION, spinningFriction=0.001, rollingFriction=0.0,
                             frictionAnchor=0, physicsClientId=cid)
        self.gear = None
        if len(self.finger_ids) == 2:
            gear = p.createConstraint(self.arm, self.finger_ids[0], self.arm, self.finger_ids[1], p.JOINT_GEAR,
                                      [1, 0, 0], [0, 0, 0], [0, 0, 0], physicsClientId=cid)
            p.changeConstraint(gear, gearRatio=-1, erp=0.0, maxForce=100, physicsClientId=cid)
            self.gear = gear
        p.changeDynamics(self.arm, -1, activationState=p.ACTIVATION_STATE_DISABLE_SLEEPING, physicsClientId=cid)
        for j in self.joint_ids + self.finger_ids:
            p.changeDynamics(self.arm, j, linearDamping=0.0, angularDamping=0.0, jointDamping=0.0,
                             physicsClientId=cid)
        # start open, in the start pose
        for j, v in zip(self.finger_ids, self.finger_targets(self.model.gripper_max)):
            p.resetJointState(self.arm, j, v, physicsClientId=cid)
        for j, a in zip(self.joint_ids, self.start_q):
            p.resetJointState(self.arm, j, float(a), physicsClientId=cid)
        p.setJointMotorControlArray(self.arm, self.joint_ids, p.POSITION_CONTROL,
                                    targetPositions=[float(a) for a in self.start_q],
                                    forces=[20.0] * self.model.n, physicsClientId=cid)
        p.setJointMotorControlArray(self.arm, self.finger_ids, p.POSITION_CONTROL,
                                    targetPositions=self.finger_targets(self.model.gripper_max),
                                    forces=[self.grip_force] * len(self.finger_ids), physicsClientId=cid)

    def finger_targets(self, opening: float) -> list[float]:
        """The finger joints' values for a gripper ``opening`` (m): half each, or the one jaw's all."""
        return [opening / len(self.finger_ids)] * len(self.finger_ids)

    def opening_of(self, states) -> float:
        """The gripper's opening from the finger joints' states (``getJointStates`` of :attr:`finger_ids`)."""
        return float(sum(s[0] for s in states))

    def anchor_pads(self, on: bool) -> None:
        """Anchor the pads' friction contacts (closing on a block) or not (opening): see the module doc."""
        for j in self.pad_ids:
            self.p.changeDynamics(self.arm, j, frictionAnchor=int(on), physicsClientId=self.client)

    def part_pads(self) -> list[tuple[int, int]]:
        """The fingers start opening: drop the contacts the pads hold on blocks (their collision pairs off for one
        step; :meth:`rejoin_pads` turns them on again). Turning an anchor off does not reach a contact it holds
        already, and such a contact held the parting pad: the fingers stuck shut on a placed block (the arm lifted
        it again) or dragged it off the board."""
        p, cid, pairs = self.p, self.client, []
        for link in self.pad_ids:
            for c in p.getContactPoints(bodyA=self.arm, linkIndexA=link, physicsClientId=cid):
                if c[2] in self._body_to_block and (link, c[2]) not in pairs:
                    pairs.append((link, c[2]))
                    p.setCollisionFilterPair(self.arm, c[2], link, -1, 0, physicsClientId=cid)
        return pairs

    def rejoin_pads(self, pairs) -> None:
        """Collision back on for the pairs :meth:`part_pads` turned off (new contacts are not anchored)."""
        for link, body in pairs:
            self.p.setCollisionFilterPair(self.arm, body, link, -1, 1, physicsClientId=self.client)

    def _block_shapes(self, edge: float, colour: str):
        p, cid = self.p, self.client
        key = (edge, colour)
        if key not in self._shape_cache:
            h = edge / 2
            col = self._shape_cache.get(edge) or p.createCollisionShape(p.GEOM_BOX, halfExtents=[h, h, h],
                                                                         physicsClientId=cid)
            self._shape_cache[edge] = col
            rgb = [c / 255 for c in wm.RGB[colour]]
            vis = p.createVisualShape(p.GEOM_BOX, halfExtents=[h, h, h], rgbaColor=rgb + [1], physicsClientId=cid)
            self._shape_cache[key] = (col, vis)
        return self._shape_cache[key]

    def _spawn_block(self, spec: "wm.BlockSpec", x: float, y: float, z_bottom: float) -> int:
        p, cid = self.p, self.client
        edge, friction = wm.SIZES[spec.size], FRICTION
        if self.realism is not None:  # this block's true size and friction (its own stream: see RealismDraw)
            rng, errors = self.realism.block_rng(len(self.blocks_meta)), self.realism.blocks
            edge += rng.uniform(-1.0, 1.0) * errors.size_mm / 1000.0
            friction *= 1.0 + rng.uniform(-1.0, 1.0) * errors.friction
        col, vis = self._block_shapes(edge, spec.colour)
        body = p.createMultiBody(wm.MASSES[spec.size], col, vis, basePosition=[x, y, z_bottom + edge / 2],
                                 baseOrientation=p.getQuaternionFromEuler([0, 0, spec.yaw]), physicsClientId=cid)
        # resting blocks may sleep (bullet skips sleeping islands; contact wakes them): 2x faster, deterministic
        p.changeDynamics(body, -1, lateralFriction=friction, spinningFriction=0.001, rollingFriction=0.0,
                         frictionAnchor=0, activationState=p.ACTIVATION_STATE_ENABLE_SLEEPING,
                         physicsClientId=cid)
        self._body_to_block[body] = len(self.blocks_meta)
        self.blocks_meta.append((body, spec.colour, spec.size, edge))
        return len(self.blocks_meta) - 1

    def _spawn_distractor(self, spec: "wm.DistractorSpec") -> None:
        p, cid = self.p, self.client
        rgba = [c / 255 for c in wm.RGB[spec.colour]] + [1]
        if spec.kind == "cylinder":
            r, hgt = 0.020, spec.height
            col = p.createCollisionShape(p.GEOM_CYLINDER, radius=r, height=hgt, physicsClientId=cid)
            vis = p.createVisualShape(p.GEOM_CYLINDER, radius=r, length=hgt, rgbaColor=rgba, physicsClientId=cid)
            mass, z = 0.03, hgt / 2
        elif spec.kind == "semicircle":
            r, t = 0.030, spec.height  # a half disc lying flat, round side towards +y of its frame
            n = 16
            ring = [(r * math.cos(math.pi * k / n), r * math.sin(math.pi * k / n) - r / 2) for k in range(n + 1)]
            verts = [[a, b, -t / 2] for a, b in ring] + [[a, b, t / 2] for a, b in ring]
            m = n + 1
            idx = []
            for k in range(1, n):  # bottom and top fans
                idx += [0, k + 1, k, m, m + k, m + k + 1]
            for k in range(n):  # curved side
                idx += [k, k + 1, m + k + 1, k, m + k + 1, m + k]
            idx += [n, 0, m, n, m, m + n]  # flat side
            col = p.createCollisionShape(p.GEOM_MESH, vertices=verts, physicsClientId=cid)
            vis = p.createVisualShape(p.GEOM_MESH, vertices=verts, indices=idx, rgbaColor=rgba, physicsClientId=cid)
            mass, z = 0.02, t / 2
        elif spec.kind == "arch":  # two pillars and a lintel, 50 x 20 x 38 mm
            hx = [[0.007, 0.010, 0.0125], [0.007, 0.010, 0.0125], [0.025, 0.010, 0.0065]]
            pos = [[-0.018, 0, -0.0065], [0.018, 0, -0.0065], [0, 0, 0.0125]]
            col = p.createCollisionShapeArray([p.GEOM_BOX] * 3, halfExtents=hx, collisionFramePositions=pos,
                                              physicsClientId=cid)
            vis = p.createVisualShapeArray([p.GEOM_BOX] * 3, halfExtents=hx, visualFramePositions=pos,
                                           rgbaColors=[rgba] * 3, physicsClientId=cid)
            mass, z = 0.03, 0.019
        else:  # pragma: no cover
            raise ArmbtError(f"unknown distractor kind {spec.kind!r}")
        body = p.createMultiBody(mass, col, vis, basePosition=[spec.x, spec.y, z],
                                 baseOrientation=p.getQuaternionFromEuler([0, 0, spec.yaw]), physicsClientId=cid)
        p.changeDynamics(body, -1, lateralFriction=FRICTION, activationState=p.ACTIVATION_STATE_ENABLE_SLEEPING,
                         physicsClientId=cid)
        self.distractors_meta.append((body, spec.kind, spec.colour, spec.height))

    def add_block(self, colour: str, size: str, x: float, y: float, yaw: float = 0.0) -> int:
        """Put a new block on the board (the bonus event hands blocks in one at a time); its index."""
        if colour not in wm.RGB or size not in wm.SIZES:
            raise ArmbtError(f"no such block: {colour} {size}")
        i = self._spawn_block(wm.BlockSpec(colour=colour, size=size, x=x, y=y, yaw=yaw), x, y, 0.0)
        self.arrived[i] = self.blocks()[i].to_dict()
        return i

    #: where a block taken off the table waits: on the floor, far from the board and the camera
    SHELF = (3.0, 3.0)

    def take_away(self, i: int) -> None:
        """Take block ``i`` off the table (a person removes it): its body is frozen on a shelf far off the board,
        it keeps its index, and :attr:`removed` says it is gone."""
        p, cid = self.p, self.client
        body, _c, _s, edge = self.blocks_meta[i]
        x, y = self.SHELF[0] + 0.1 * len(self.removed), self.SHELF[1]
        p.resetBasePositionAndOrientation(body, [x, y, edge / 2 - BOARD_THICKNESS], [0, 0, 0, 1], physicsClientId=cid)
        p.resetBaseVelocity(body, [0, 0, 0], [0, 0, 0], physicsClientId=cid)
        p.changeDynamics(body, -1, mass=0.0, physicsClientId=cid)
        self.removed.add(i)

    def _hand_in(self) -> None:
        """Put the next queued block (scene ``handin``) on the board once its spot has been clear of
        blocks and of every arm link for ``HANDIN_DELAY`` seconds: a person handing blocks in one at a time."""
        spec = self.handin_queue[0]
        if self._handin_spot_clear(spec):
            if self._handin_clear_since is None:
                self._handin_clear_since = self.time
            if self.time - self._handin_clear_since >= HANDIN_DELAY:
                self.handin_queue.pop(0)
                self._handin_clear_since = None
                i = self._spawn_block(spec, spec.x, spec.y, 0.0)
                self.arrived[i] = self.blocks()[i].to_dict()
        else:
            self._handin_clear_since = None

    def _handin_spot_clear(self, spec) -> bool:
        p, cid = self.p, self.client
        r = spec.edge * math.sqrt(0.5) + HANDIN_MARGIN
        for body, _c, _s, _e in self.blocks_meta:
            pos, _ = p.getBasePositionAndOrientation(body, physicsClientId=cid)
            if math.hypot(pos[0] - spec.x, pos[1] - spec.y) < r + _e * math.sqrt(0.5) and pos[2] < 0.2:
                return False
        lo = (spec.x - r, spec.y - r, -0.01)
        hi = (spec.x + r, spec.y + r, spec.edge + HANDIN_MARGIN)
        for link in range(-1, p.getNumJoints(self.arm, physicsClientId=cid)):
            a0, a1 = p.getAABB(self.arm, link, physicsClientId=cid)
            if all(a0[k] < hi[k] and a1[k] > lo[k] for k in range(3)):
                return False
        return True

    def pending_handins(self) -> list[dict]:
        """The blocks still to be handed in, as ground-truth-shaped dicts (position: top-face centre)."""
        return [{"colour": b.colour, "size": b.size, "position": [b.x, b.y, b.edge], "yaw": b.yaw, "level": 0,
                 "pending": True} for b in self.handin_queue]

    # -- time ----------------------------------------------------------------------------------
    @property
    def time(self) -> float:
        return self.steps * self.time_step

    def step(self, n: int = 1) -> None:
        p, cid, arm = self.p, self.client, self.arm
        for _ in range(int(n)):
            for hook in self._pre_step:
                hook()
            p.stepSimulation(physicsClientId=cid)
            self.steps += 1
            # arm-block contacts: one query per step
            now = set()
            for c in p.getContactPoints(bodyA=arm, physicsClientId=cid):
                k = self._body_to_block.get(c[2])
                if k is not None:
                    now.add(k)
            for k in now:
                self.contact_steps[k] = self.contact_steps.get(k, 0) + 1
                if k not in self._in_contact:
                    self.touches[k] = self.touches.get(k, 0) + 1
            self._in_contact = now
            if self.handin_queue and self.steps % HANDIN_CHECK_STEPS == 0:
                self._hand_in()
            if self.realtime:
                lag = self._wall_start + self.steps * self.time_step - time.perf_counter()
                if lag > 0:
                    time.sleep(lag)

    # -- ground truth --------------------------------------------------------------------------
    def blocks(self) -> list[BlockState]:
        p, cid = self.p, self.client
        raw = []
        for i, (body, colour, size, edge) in enumerate(self.blocks_meta):
            pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=cid)
            R = np.array(p.getMatrixFromQuaternion(orn)).reshape(3, 3)
            up_axis = int(np.argmax(np.abs(R[2])))
            sign = float(np.sign(R[2, up_axis]))
            centre = np.array(pos)
            top = centre + sign * R[:, up_axis] * edge / 2
            upright = abs(R[2, up_axis]) > math.cos(math.radians(10))
            # yaw: heading of a horizontal body axis (one that is not the up axis), folded to a quarter
            other = R[:, (up_axis + 1) % 3]
            yaw = _fold_quarter(math.atan2(other[1], other[0]))
            raw.append((i, colour, size, edge, top, yaw, centre, np.array(orn), upright, body))
        # stack levels from support: bottom on the board -> 0; resting on a block's top -> that + 1
        levels: list[int | None] = [None] * len(raw)
        order = sorted(range(len(raw)), key=lambda i: raw[i][4][2])
        for i in order:
            _, _, _, edge, top, _, centre, _, upright, _ = raw[i]
            bottom = top[2] - edge
            if not upright:
                continue
            if abs(bottom) < 0.004:
                levels[i] = 0
                continue
            best = None
            for j in order:
                if j == i or levels[j] is None:
                    continue
                tj = raw[j][4]
                if abs(tj[2] - bottom) < 0.004 and math.hypot(*(tj[:2] - top[:2])) < (edge + raw[j][3]) / 2:
                    best = levels[j] + 1 if best is None else max(best, levels[j] + 1)
            levels[i] = best
        return [BlockState(index=i, colour=c, size=s, edge=e, position=t, yaw=y, level=levels[i], centre=ctr,
                           orientation=o, upright=u, body=b)
                for (i, c, s, e, t, y, ctr, o, u, b) in raw]

    def distractors(self) -> list[DistractorState]:
        p, cid = self.p, self.client
        out = []
        for i, (body, kind, colour, height) in enumerate(self.distractors_meta):
            pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=cid)
            yaw = p.getEulerFromQuaternion(orn)[2]
            z_top = pos[2] + (height / 2 if kind != "arch" else 0.019)
            out.append(DistractorState(i, kind, colour, np.array([pos[0], pos[1], z_top]), yaw, body))
        return out

    def ground_truth(self) -> dict:
        """``{"blocks": [...], "distractors": [...]}``: the ``armbt scene --json`` shape."""
        return {"blocks": [b.to_dict() for b in self.blocks()],
                "distractors": [d.to_dict() for d in self.distractors()]}

    # -- contacts --------------------------------------------------------------------------------
    def reset_contacts(self) -> None:
        self.contact_steps = {}
        self.touches = {}
        self._in_contact = set()

    def contacts(self) -> dict[int, int]:
        """Block index -> number of separate arm-block contact episodes since :meth:`reset_contacts`."""
        return dict(self.touches)

    def contacts_except(self, *targets: int) -> int:
        """Total contact episodes between the arm and blocks other than ``targets``."""
        return sum(n for k, n in self.touches.items() if k not in targets)

    def blocks_touching_arm(self) -> set[int]:
        """Blocks in contact with any arm link right now."""
        return set(self._in_contact)

    def blocks_between_fingers(self) -> set[int]:
        """Blocks touched by both fingers (both jaws) right now."""
        p, cid = self.p, self.client
        sets = []
        for link in self.pad_ids:
            sets.append({self._body_to_block[c[2]] for c in p.getContactPoints(bodyA=self.arm, linkIndexA=link,
                                                                               physicsClientId=cid)
                         if c[2] in self._body_to_block})
        return sets[0] & sets[1]

    # -- poses -------------------------------------------------------------------------------------
    #: the calibration marker's top-face centre in the gripper point's frame: flat on top of the gripper body
    #: (its face 30 mm above the fingers' centre line, armbt.calibration.procedure.MARKER_GUESS's height) and a few
    #: mm from where the procedure asks for it (40 mm behind the fingertips' point) -- as a user sticks one on
    MARKER_OFFSET = (0.003, -0.044, 0.030)
    MARKER_THICKNESS = 0.0005

    def attach_marker(self) -> None:
        """Stick the calibration marker (:mod:`armbt.vision.marker`) on top of the gripper: a flat magenta
        square that only the camera sees (no mass, no collision), carried with the gripper every step."""
        if getattr(self, "marker", None) is not None:
            return
        from ...vision.marker import MARKER_RGB, MARKER_SIZE

        p, cid = self.p, self.client
        half = [MARKER_SIZE / 2, MARKER_SIZE / 2, self.MARKER_THICKNESS / 2]
        vis = p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=[c / 255 for c in MARKER_RGB] + [1],
                                  physicsClientId=cid)
        self.marker = p.createMultiBody(0, -1, vis, basePosition=[0, 0, -1], physicsClientId=cid)
        self._pre_step.append(self._carry_marker)
        self._carry_marker()

    def detach_marker(self) -> None:
        if getattr(self, "marker", None) is None:
            return
        self._pre_step.remove(self._carry_marker)
        self.p.removeBody(self.marker, physicsClientId=self.client)
        self.marker = None

    def _carry_marker(self) -> None:
        T = self.gripper_pose()
        centre = np.asarray(self.MARKER_OFFSET) - [0.0, 0.0, self.MARKER_THICKNESS / 2]
        position = T[:3, :3] @ centre + T[:3, 3]
        st = self.p.getLinkState(self.arm, self.gripper_point_link, physicsClientId=self.client)
        self.p.resetBasePositionAndOrientation(self.marker, position.tolist(), st[5], physicsClientId=self.client)

    def marker_position(self) -> np.ndarray:
        """Ground truth: the marker's top-face centre (tests and the calibration benchmark)."""
        T = self.gripper_pose()
        return T[:3, :3] @ np.asarray(self.MARKER_OFFSET) + T[:3, 3]

    def gripper_pose(self) -> np.ndarray:
        """4x4 world pose of the gripper point (PyBullet's, to compare with ``kinematics.fk``)."""
        p = self.p
        st = p.getLinkState(self.arm, self.gripper_point_link, computeForwardKinematics=True,
                            physicsClientId=self.client)
        T = np.eye(4)
        T[:3, :3] = np.array(p.getMatrixFromQuaternion(st[5])).reshape(3, 3)
        T[:3, 3] = st[4]
        return T

    def set_joint_positions(self, q, opening: float | None = None) -> None:
        """Teleport the arm (no dynamics): for tests and scene setup."""
        p, cid = self.p, self.client
        for j, a in zip(self.joint_ids, q):
            p.resetJointState(self.arm, j, float(a), physicsClientId=cid)
        if opening is not None:
            for j, v in zip(self.finger_ids, self.finger_targets(opening)):
                p.resetJointState(self.arm, j, v, physicsClientId=cid)

    def close(self) -> None:
        if self.client is not None and self.client >= 0:
            try:
                self.p.disconnect(physicsClientId=self.client)
            except Exception:  # pragma: no cover - already gone
                pass
            self.client = -1
