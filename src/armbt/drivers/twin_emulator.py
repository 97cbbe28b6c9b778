"""An emulated servo bus backed by the PyBullet twin: ``armbt emulate [--arm so101] --link PATH --twin SCENE``.

The servos are those of the vendor's emulator (:mod:`armbt.drivers.dynamixel_emulator` for the RX200,
:mod:`armbt.drivers.feetech_emulator` for the SO-101: control table, profiles, faults, status return
level, ...) on the shared core; :class:`TwinBacked` (once, whatever the vendor) makes the twin's arm move
instead of a kinematic shaft model:

* **Joints.** A torqued joint servo's goal profile (the trapezoid its firmware plans from Goal Position,
  Profile Velocity and Profile Acceleration, see :class:`~armbt.drivers.dynamixel_emulator.Profile`) is the
  position and velocity target of the twin's joint motor at every physics step -- the motor plays the
  servo's PID, with the sim backend's force limits and gains. Present position, velocity and current are
  read back from the twin's physics (current from the motor torque, scaled by the servo model's stall
  torque and current), so a collision or a held block shows in what the driver reads. A limp joint
  falls to its cradle (the sleep pose) as on the kinematic bus, pushed there by the twin's motor at up
  to ``fall_speed`` with a bounded force (a block in the way stops it); waist and wrist rotate just stay.
* **Gripper.** The vendor says where its command sends the fingers and how hard
  (:meth:`TwinBacked.gripper_target`): in PWM mode (Dynamixel) a non-zero goal PWM drives them towards open
  or closed at the sim backend's gripper speed and force when the PWM is the shipped ``pwm`` (350; both
  scale with it); in position mode (Feetech) they go to the goal's opening with the torque limit's share of
  the grip force. Either way the fingers stop on a real block; no command or torque off leaves them
  passive. Its present position is the twin's finger opening through the servo section (``closed_ticks`` ..
  ``open_ticks``).
* **Camera.** The twin's overhead RGB-D camera is served on a Unix socket at ``PATH.camera`` (``PATH`` =
  the ``--link``); ``armbt run ... --backend rx200 --port PATH --camera twin:PATH`` reads it through
  :class:`armbt.drivers.cameras.twin.TwinCamera`. Protocol (one request a line): ``info`` -> one JSON line
  (intrinsics, depth scale); ``frame`` -> one JSON line ``{width, height, timestamp, rgb, depth}`` (byte
  counts) followed by the RGB bytes (uint8, H x W x 3) and the depth bytes (float32 metres, H x W; none when
  the arm's camera is colour only, as the SO-101's webcam).
  A frame is the world at the moment it was asked for: the poses are taken under the bus lock, the
  rasterising runs outside it so the servos keep answering.

Time. The twin runs in real time: twin seconds are wall seconds since the emulator started
(``time.monotonic()``), stepped in whole 1/240 s physics steps by a thread of its own as the wall clock
reaches each step; a step that falls behind is caught up at once (``behind_steps`` counts them,
``max_behind_ms`` says by how much at worst), so the twin never drifts from the wall clock the servos'
profiles use. The bus loop answers from the control table without waiting for physics, the servos read back
from the twin's joints when a packet comes after a physics step (the driver polls at ~100 Hz, the physics
runs at 240): what a servo reports is at most one physics step (4 ms) old (more
when the host starves the emulator: ``armbt emulate`` under ``chrt -f 5`` is the stand-in for servos that
no host load delays). The RX200 driver runs on its own wall clock (:class:`~armbt.drivers.base.RealClock`),
so a run's robot seconds over the bus are wall seconds -- the same seconds as the twin's and therefore comparable
to the sim backend's robot seconds
for the same scene and seed.

A test may give the emulator a ``clock`` it advances itself (as the driver's): the twin then has no thread of
its own and steps, in the bus loop, to the clock's time before each packet is answered -- every reply is the
twin at exactly that instant, however slowly a loaded host runs the threads.

Scoring. On exit (Ctrl-C, SIGTERM, or the port vanishing) the final ground-truth layout is handed to the
``score`` function the command passes in (the event's rules for the scene name's event: drivers never reach
up into the scorer) and written to ``--score-out`` as JSON.
"""

from __future__ import annotations

import json
import math
import os
import socket
import sys
import threading
import time
from collections import deque

import numpy as np

from .control_table import GOAL_PWM, MODE_PWM, PRESENT_CURRENT, PRESENT_PWM, PWM_LIMIT
from .dynamixel_emulator import Emulator
from .emulator_core import BusEmulator, FaultPlan, serve
from .feetech_emulator import FeetechEmulator

CURRENT_UNIT = 0.00269  # A per Present Current unit (X-series)
#: (stall torque N m, stall current A) at 12 V, from the X-series e-manuals
STALL = {"XM430-W350": (4.1, 2.3), "XM430-W210": (3.0, 2.3), "XL430-W250": (1.5, 1.4)}
STS_STALL_TORQUE = 1.91  # N m: the STS3215 at 7.4 V (19.5 kg cm); Present_Load is 0.1 % of it
CRADLE_RATE = 10.0  # 1/s: a limp joint near its cradle settles onto it with this rate
LIMP_FORCE = 0.05  # N m: a limp servo's gear drag
PASSIVE_FINGER_FORCE = 0.2  # N: a gripper with no PWM still has its linkage's friction
CAMERA_SUFFIX = ".camera"
CATCH_UP = 4  # physics steps at most per hold of the bus lock
YIELD = 0.0005  # s the physics thread steps aside between catch-up chunks


def camera_socket(link: str) -> str:
    """Where the twin's camera is served for a bus at ``link``."""
    return str(link) + CAMERA_SUFFIX


class TwinBacked(BusEmulator):
    """Servos on a pty whose shafts are the joints of a PyBullet twin of ``scene``/``seed`` (mixed in before
    a vendor's emulator: :class:`TwinEmulator`, :class:`FeetechTwinEmulator`).

    ``calibration``: the servo section the twin's joints are mapped through (the one the driver uses).
    ``model``: the arm (default the RX200). ``gravity``: limp joints' cradle ticks (see module doc; default:
    the twin's start pose for the pitch joints). Other keywords go to the vendor's emulator. Call
    :meth:`serve_camera` to serve the camera.
    """

    def __init__(self, link: str | None, scene: str, seed: int = 0, *, calibration=None, model=None,
                 gravity: dict[int, float] | None = None, width: int | None = None, height: int | None = None,
                 realism=None, marker: bool = False, **options):
        from . import sim as sim_pkg  # noqa: PLC0415 -- pybullet only when the twin is asked for
        from .servo_map import Calibration  # noqa: PLC0415
        from .sim.arm import GRIPPER_SPEED, POSITION_GAIN, VELOCITY_GAIN  # noqa: PLC0415

        if not isinstance(calibration, Calibration):
            from .rx200 import Calibration as RX200Calibration  # noqa: PLC0415

            calibration = RX200Calibration.load(calibration)
        self.cal = calibration
        # marker: steps 1-2 of `armbt calibrate-arm`'s procedure -- the board cleared, the marker on the gripper
        self.sim = sim_pkg.open_sim(None if marker else scene, seed=seed, width=width, height=height,
                                    realism=realism, model=model)
        self.world = w = self.sim.world
        if marker:
            w.attach_marker()
        #: the realism draw's joint errors (encoder offsets, backlash, sag, lag) between the servos' goals and
        #: readings and the twin's physical joints, as in the sim backend; None: ideal joints. The camera's and
        #: the blocks' errors are the twin's own (``open_sim`` drew them from the same seed)
        self.errors = self.sim.arm.errors
        # nothing but the servos moves the twin's arm: the sim's own trajectory follower is unhooked
        w._pre_step.remove(self.sim.arm._before_step)
        self.scene_name = self.sim.options["scene"]
        self.seed = seed
        self.initial_blocks = w.ground_truth()["blocks"]
        # the twin's motor caps are the arm model's (as the sim backend's own follower uses them)
        self._forces, self._kp, self._kd = self.sim.arm.model.torque_limits.tolist(), POSITION_GAIN, VELOCITY_GAIN
        self._finger_speed = GRIPPER_SPEED
        self._pwm_nominal = float(self.cal.gripper.get("pwm", 350))
        g = self.cal.gripper
        ticks = dict(zip(self.cal.joint_ids, (float(t) for t in self._ticks_of(self._encoders(w.start_q)))))
        if gravity is None:  # the twin starts at rest on its cradle: shoulder, elbow and wrist fall back there
            gravity = {i: ticks[i] for i in self.cal.joint_ids[1:4]}
        ticks[self.cal.gripper_id] = self.cal.gripper_ticks_for(self._opening())
        super().__init__(link, initial_ticks=ticks, gravity=gravity, gripper_id=self.cal.gripper_id,
                         gripper_stops=(int(g["closed_ticks"]), int(g["open_ticks"])), **options)
        self._hold: dict[int, float] = {}  # torqued servo without a profile: where it holds
        #: gripper commands (clock time given, command) the physics has not reached yet, and the one it has: a
        #: physics thread running late must not close the fingers before the moment they were told to (the
        #: joints follow their profiles by the same clock)
        self._grip_queue: deque = deque()
        self._grip_applied = None
        #: the wall clock: physics in a thread of its own; a test's clock: stepped in the bus loop (module doc)
        self._threaded = self.clock is time.monotonic
        self.t0 = self.clock() - w.time  # twin time = clock - t0
        self.behind_steps = 0  # physics steps run late (the twin behind the wall clock by more than 2 steps)
        self.max_behind_s = 0.0  # how far the twin fell behind the wall clock at worst
        self._late_until = 0  # the steps up to this one are counted in behind_steps
        self._stale = False  # the physics stepped since the servos were last read back from it
        self._camera_server: socket.socket | None = None
        self._render_lock = threading.Lock()
        self.frames_served = 0
        self._physics_stop = threading.Event()
        with self.lock:
            self._read_back(self.clock())

    # -- mapping ------------------------------------------------------------------------------------
    def _ticks_of(self, q) -> np.ndarray:
        """Joint angles -> each joint servo's own ticks (float; the inverse of Calibration.to_angles)."""
        return self.cal.raw_ticks(q)

    def _encoders(self, q_physical) -> np.ndarray:
        """What the servos' encoders read with the twin's joints at ``q_physical``."""
        return np.asarray(q_physical, dtype=float) if self.errors is None else self.errors.reported(q_physical)

    def _opening(self) -> float:
        w = self.world
        return w.opening_of(w.p.getJointStates(w.arm, w.finger_ids, physicsClientId=w.client))

    # -- physics ------------------------------------------------------------------------------------
    def step(self, now: float) -> None:
        """On the wall clock the bus loop's step is a no-op: the twin moves in its own thread (:meth:`_physics`),
        so a packet is answered from the control table at once instead of after the physics has caught up. On
        a test's clock it steps the twin to ``now``."""
        if not self._threaded:
            BusEmulator.step(self, now)

    def serve_forever(self) -> None:
        if not self._threaded:
            super().serve_forever()
            return
        physics = threading.Thread(target=self._physics, name="twin-physics", daemon=True)
        physics.start()
        try:
            super().serve_forever()
        finally:
            self._physics_stop.set()
            physics.join(timeout=2.0)

    def _physics(self) -> None:
        """Step the twin in real time: each physics step runs (under the bus lock) once the wall clock has
        reached it; one that is late is caught up at once, a few steps per lock so the bus keeps answering."""
        w = self.world
        while not (self._stop.is_set() or self._physics_stop.is_set()):
            now = time.monotonic()
            due = int(math.floor((now - self.t0) / w.time_step + 1e-9)) - w.steps
            if due > 0:
                if due > 2:  # each late step counted once, however many chunks it takes to catch up
                    late_until = w.steps + due - 2
                    self.behind_steps += late_until - max(self._late_until, w.steps)
                    self._late_until = late_until
                    self.max_behind_s = max(self.max_behind_s, due * w.time_step)
                with self.lock:
                    BusEmulator.step(self, min(now, self.t0 + (w.steps + CATCH_UP) * w.time_step))
                # let a waiting bus thread have the lock and the GIL: re-taking both at once when behind
                # starved it past the SDK's 34 ms reply window (timeouts on a loaded machine)
                time.sleep(YIELD)
                continue
            time.sleep(max(0.0, self.t0 + (w.steps + 1) * w.time_step - time.monotonic()))

    def _move(self, dt: float, now: float) -> None:
        w = self.world
        due = int(math.floor((now - self.t0) / w.time_step + 1e-9)) - w.steps
        if due <= 0:
            return
        for _ in range(due):
            self._drive(self.t0 + (w.steps + 1) * w.time_step, w.time_step)
            w.step(1)
        if self._threaded:  # read back when a packet asks (~100 Hz), not after every physics step (240 Hz)
            self._stale = True
        else:
            self._read_back(now)

    def _receive(self, packet: bytes) -> None:
        """Answer a packet from the twin as it is now: its joints are read into the servos first if the
        physics thread has stepped since the last read."""
        if self._stale:
            self._stale = False
            self._read_back(self.clock())
        super()._receive(packet)
        command = self.gripper_target(self.servos[self.gripper_id])
        if command != (self._grip_queue[-1][1] if self._grip_queue else self._grip_applied):
            self._grip_queue.append((self.clock(), command))

    def _gripper_command_at(self, t: float):
        """The gripper command in force at clock time ``t``: the last one given by then while later ones
        wait for the physics to reach them, else the servo's present one."""
        queue = self._grip_queue
        while queue and queue[0][0] <= t:
            self._grip_applied = queue.popleft()[1]
        if not queue:
            self._grip_applied = self.gripper_target(self.servos[self.gripper_id])
        return self._grip_applied

    def _drive(self, t: float, dt: float) -> None:
        """Set the twin's motors for the physics step ending at monotonic time ``t``."""
        w, p, cid = self.world, self.world.p, self.world.client
        q_now = [s[0] for s in p.getJointStates(w.arm, w.joint_ids, physicsClientId=cid)]
        # each joint's goal as its encoder should read it (a limp joint: where it reads now), then through the
        # joint errors to where the physical joint goes; the servos follow tracking_lag_s late
        lag = self.errors.lag if self.errors is not None else 0.0
        goal = np.full(len(q_now), np.nan)
        goal_before = goal.copy()
        driven = set()
        for k, jc in enumerate(self.cal.joints):
            s = self.servos[jc.dxl_id]
            if s.torque and not self._pwm_driven(s):
                if s.profile is not None:
                    tick, before = s.profile.at(t - lag), s.profile.at(t - lag - dt)
                else:
                    tick = before = self._hold.setdefault(s.dxl_id, s.position)
                goal[k] = jc.sign * (tick - jc.centre) * jc.tick + jc.offset
                goal_before[k] = jc.sign * (before - jc.centre) * jc.tick + jc.offset
                driven.add(k)
        if len(driven) < len(goal):  # the joint errors move every joint's play at once: limp ones where they read
            idle = np.isnan(goal)
            goal[idle] = self._encoders(q_now)[idle]
        target = goal if self.errors is None else self.errors.command(goal)
        if driven:  # one call for every torqued joint (a call per joint costs as much as the physics step)
            ks = sorted(driven)
            p.setJointMotorControlArray(w.arm, [w.joint_ids[k] for k in ks], p.POSITION_CONTROL,
                                        targetPositions=[float(target[k]) for k in ks],
                                        targetVelocities=[float(goal[k] - goal_before[k]) / dt for k in ks],
                                        forces=[self._forces[k] for k in ks], positionGains=[self._kp] * len(ks),
                                        velocityGains=[self._kd] * len(ks), physicsClientId=cid)
        for k, (jc, joint) in enumerate(zip(self.cal.joints, w.joint_ids)):
            s = self.servos[jc.dxl_id]
            if k in driven:
                continue
            self._hold.pop(s.dxl_id, None)
            if s.dxl_id in self.gravity:  # limp: falls onto its cradle, at most fall_speed, bounded force
                rest = jc.sign * (self.gravity[s.dxl_id] - jc.centre) * jc.tick + jc.offset
                d = rest - q_now[k]
                speed = math.copysign(min(self.fall_speed * jc.tick, CRADLE_RATE * abs(d)), d)
                p.setJointMotorControl2(w.arm, joint, p.VELOCITY_CONTROL, targetVelocity=speed,
                                        force=0.5 * self._forces[k], physicsClientId=cid)
            else:
                p.setJointMotorControl2(w.arm, joint, p.VELOCITY_CONTROL, targetVelocity=0.0, force=LIMP_FORCE,
                                        physicsClientId=cid)
        command = self._gripper_command_at(t)
        if command is not None:
            target, effort = command
            speed = self._finger_speed * 2 / len(w.finger_ids) * effort  # one jaw moves as fast as two fingers
            for j, joint_target in zip(w.finger_ids, w.finger_targets(target)):
                p.setJointMotorControl2(w.arm, j, p.POSITION_CONTROL, targetPosition=joint_target,
                                        force=w.grip_force * effort, maxVelocity=speed, physicsClientId=cid)
        else:
            for j in w.finger_ids:
                p.setJointMotorControl2(w.arm, j, p.VELOCITY_CONTROL, targetVelocity=0.0,
                                        force=PASSIVE_FINGER_FORCE, physicsClientId=cid)

    def gripper_target(self, g) -> tuple[float, float] | None:
        """(finger opening the gripper servo's command drives to, m; effort, 1 = the sim's grip) or None
        (passive fingers). The vendor's emulator mixed in decides (see the module doc)."""
        raise NotImplementedError

    def put_effort(self, s, fraction: float, stall_torque: float | None = None) -> None:
        """Show ``fraction`` of the servo's stall torque in its present current/load register."""
        raise NotImplementedError

    def _read_back(self, now: float) -> None:
        """Present position, velocity and current of every servo from the twin's joint states."""
        w, p, cid = self.world, self.world.p, self.world.client
        states = p.getJointStates(w.arm, w.joint_ids, physicsClientId=cid)
        encoders = self._encoders([st[0] for st in states])
        for jc, st, q in zip(self.cal.joints, states, encoders):
            s = self.servos[jc.dxl_id]
            s.position = jc.centre + jc.sign * (q - jc.offset) / jc.tick
            s.velocity = jc.sign * st[1] / jc.tick
            self._refresh(s, now)
            if s.torque:
                self.put_effort(s, jc.sign * st[3], jc.model)
        g = self.servos[self.gripper_id]
        fingers = p.getJointStates(w.arm, w.finger_ids, physicsClientId=cid)
        opening = w.opening_of(fingers)
        cal = self.cal.gripper
        per_metre = (cal["open_ticks"] - cal["closed_ticks"]) / (cal["max_opening"] - cal["min_opening"])
        g.position = self.cal.gripper_ticks_for(opening)
        g.velocity = sum(f[1] for f in fingers) * per_metre
        self._refresh(g, now)
        force = sum(abs(f[3]) for f in fingers)
        effort = force / max(w.grip_force, 1e-9)  # 1 = the nominal grip's squeeze
        self.put_gripper_effort(g, effort if force > 1e-3 else 0.0)

    # -- camera -------------------------------------------------------------------------------------
    def capture(self) -> tuple[np.ndarray, np.ndarray, float]:
        """One RGB-D frame of the twin now: (rgb, depth m, twin time)."""
        camera = self.sim.camera
        with self._render_lock:
            raster = camera.rasteriser()
            with self.lock:
                stamp = self.world.time
                poses = raster.snapshot() if raster is not None else None
                if raster is None:  # the tiny renderer calls PyBullet throughout
                    rgb, depth = camera.render()
            if raster is not None:
                rgb, depth = camera.render(poses)
            self.frames_served += 1
        return rgb, depth, stamp

    def camera_info(self) -> dict:
        k = self.sim.camera.intrinsics
        return {"width": k.width, "height": k.height, "fx": k.fx, "fy": k.fy, "cx": k.cx, "cy": k.cy,
                "depth_scale": 0.001, "source": f"twin {self.scene_name} seed {self.seed}"}

    def serve_camera(self, path: str) -> str:
        """Serve the camera on a Unix socket at ``path`` (from a thread); returns the path."""
        if os.path.exists(path):
            os.unlink(path)
        server = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        server.bind(path)
        server.listen(4)
        self._camera_server, self._camera_path = server, path
        with self._render_lock, self.lock:
            # one frame now, before any client: the first render builds the board texture and geometry
            # (~0.3 s holding the GIL on a loaded machine), which would stall the bus loop mid-run
            self.sim.camera.render()
        threading.Thread(target=self._accept, args=(server,), name="twin-camera", daemon=True).start()
        return path

    def _accept(self, server: socket.socket) -> None:
        while not self._stop.is_set():
            try:
                conn, _ = server.accept()
            except OSError:
                return
            threading.Thread(target=self._answer, args=(conn,), name="twin-camera-client", daemon=True).start()

    def _answer(self, conn: socket.socket) -> None:
        with conn, conn.makefile("rb") as requests:
            for line in requests:
                what = line.strip()
                try:
                    if what == b"info":
                        conn.sendall(json.dumps(self.camera_info()).encode() + b"\n")
                    elif what == b"frame":
                        rgb, depth, stamp = self.capture()
                        rgb = np.ascontiguousarray(rgb, dtype=np.uint8)
                        # a colour-only camera (the SO-101's webcam) sends no depth: the driver sees what the
                        # real one gives it
                        depth = np.ascontiguousarray(depth, dtype=np.float32).tobytes() \
                            if self.sim.camera.config.depth else b""
                        head = {"width": int(rgb.shape[1]), "height": int(rgb.shape[0]), "timestamp": stamp,
                                "rgb": rgb.nbytes, "depth": len(depth)}
                        conn.sendall(json.dumps(head).encode() + b"\n" + rgb.tobytes() + depth)
                    else:
                        conn.sendall(json.dumps({"error": f"unknown request {what[:40]!r}"}).encode() + b"\n")
                except OSError:
                    return

    def _close_fds(self) -> None:
        super()._close_fds()
        server, self._camera_server = self._camera_server, None
        if server is not None:
            server.close()
            try:
                os.unlink(self._camera_path)
            except OSError:
                pass

    # -- the event's score ----------------------------------------------------------------------------
    def final_score(self, score=None) -> dict:
        """The ground-truth layout now, scored by ``score(event, final, initial)`` (the scene's event's rules,
        passed in by the command; ``score`` None in the result for a scene of no event or no scorer)."""
        with self.lock:
            final = self.world.ground_truth()["blocks"]
            twin_seconds = self.world.time
        out = {"scene": self.scene_name, "seed": self.seed, "twin_seconds": round(twin_seconds, 3),
               "behind_steps": self.behind_steps, "max_behind_ms": round(1000 * self.max_behind_s, 1),
               "max_loop_gap_ms": round(1000 * self.max_loop_gap, 1),
               "frames_served": self.frames_served, "final_blocks": final,
               "score": None, "max_score": None, "goal_met": None}
        event = self.scene_name.split("-")[0] if self.scene_name.startswith(("event", "bonus")) else None
        if event and score is not None:
            result = score(event, final, self.initial_blocks)
            out.update(event=event, score=result.score, max_score=result.max_score, goal_met=bool(result.success),
                       breakdown=[e.to_dict() for e in result.breakdown if e.points < e.max_points])
        return out

    def close_twin(self) -> None:
        self.sim.close()


class TwinEmulator(TwinBacked, Emulator):
    """Seven RX200 servos (Dynamixel) on a pty, their shafts the twin's joints."""

    def gripper_target(self, g):
        """PWM mode: a non-zero goal PWM drives the fingers open or closed, effort by its share of ``pwm``."""
        pwm = 0
        if g.torque and g.mode == MODE_PWM:
            limit = g.get(PWM_LIMIT, 2)
            pwm = max(-limit, min(limit, g.get(GOAL_PWM, 2, signed=True)))
        g.put(PRESENT_PWM, 2, pwm)
        if not pwm:
            return None
        model = self.world.model
        opens = pwm * float(self.cal.gripper.get("open_sign", 1)) > 0
        # closing squeezes past the stroke's end, like SimArm.close_gripper: the fingers stop on the block
        return (model.gripper_max if opens else model.gripper_min - 0.004), abs(pwm) / self._pwm_nominal

    def put_effort(self, s, torque: float, model: str | None = None) -> None:
        stall_torque, stall_current = STALL.get(str(model), STALL["XL430-W250"])
        s.put(PRESENT_CURRENT, 2, int(round(torque / stall_torque * stall_current / CURRENT_UNIT)))

    def put_gripper_effort(self, g, effort: float) -> None:
        current = math.copysign(effort * 0.4 / CURRENT_UNIT, g.get(PRESENT_PWM, 2, True) or 1.0) if effort else 0
        g.put(PRESENT_CURRENT, 2, int(round(current)))


class FeetechTwinEmulator(TwinBacked, FeetechEmulator):
    """Six SO-101 servos (Feetech STS3215) on a pty, their shafts the twin's joints."""

    def gripper_target(self, g):
        """Position mode: the fingers go to the goal's opening (a goal at the closed end squeezes past it,
        like SimArm.close_gripper) with the torque limit's share of the grip."""
        if not (g.torque and g.value("Operating_Mode") == 0):
            return None
        model, goal = self.world.model, g.value("Goal_Position")
        closing = goal <= float(self.cal.gripper["closed_ticks"]) if self._closes_down else \
            goal >= float(self.cal.gripper["closed_ticks"])
        target = model.gripper_min - 0.004 if closing else min(model.gripper_max, self.cal.gripper_opening(goal))
        effort = g.value("Torque_Limit") / (1000.0 * float(self.cal.gripper.get("effort", 0.5)))
        return target, max(0.05, effort)

    @property
    def _closes_down(self) -> bool:
        return float(self.cal.gripper["closed_ticks"]) < float(self.cal.gripper["open_ticks"])

    def put_effort(self, s, torque: float, model: str | None = None) -> None:
        s.set("Present_Load", int(max(-1023, min(1023, round(torque / STS_STALL_TORQUE * 1000)))))

    def put_gripper_effort(self, g, effort: float) -> None:
        share = g.value("Torque_Limit") * effort * float(self.cal.gripper.get("effort", 0.5))
        g.set("Present_Load", int(max(-1023, min(1023, round(share)))))


def twin_main(link: str, scene: str, seed: int = 0, *, faults: FaultPlan | None = None, fault_seed: int = 0,
              gravity: dict[int, float] | None = None, score_out: str | None = None, quiet: bool = False,
              realism=None, marker: bool = False, score=None, emulator=TwinEmulator, title: str = "RX200",
              **options) -> int:
    """``armbt emulate [--arm ARM] --link PATH --twin SCENE``: serve the bus and the camera until Ctrl-C,
    SIGTERM or a disconnect fault; then score the final layout with ``score`` (printed, and written to
    ``score_out``). ``emulator``: the twin-backed vendor emulator class; ``options`` go to it."""
    # the camera's rasteriser holds the GIL in long stretches of Python; a waiting bus thread gets it back
    # within 1 ms instead of 5 (each lost millisecond eats into the SDK's 34 ms reply window)
    sys.setswitchinterval(0.001)
    emu = emulator(link, scene, seed, gravity=gravity, realism=realism, marker=marker, **options)
    cam = emu.serve_camera(camera_socket(link))

    def stopped(say) -> str:
        """Score the final layout, write it out, say it."""
        result = emu.final_score(score)
        for event, at in emu.fault_times:
            healthy = [i for i, s in emu.servos.items() if s.torque and i != event.dxl_id]
            end = emu.motion_end(healthy)
            result.setdefault("faults", []).append(
                {"kind": event.kind, "servo": event.dxl_id, "at": event.at,
                 "motion_ended_after_s": None if end == -math.inf else round(max(0.0, end - at), 3)})
        result["bus"] = dict(sorted(emu.stats.items()))
        if score_out:
            with open(score_out, "w") as f:
                json.dump(result, f, indent=1)
        emu.close_twin()
        scored = f"score {result['score']}/{result['max_score']}" if result["score"] is not None else "no event score"
        return f": twin {result['scene']} seed {seed}, {scored} after {result['twin_seconds']:.1f} twin s"

    realism = emu.sim.options["realism"] != "ideal"
    return serve(emu, title, quiet=quiet, faults=faults, seed=fault_seed, wall_clock=True, stopped=stopped,
                 where=f", twin {emu.scene_name} seed {seed}, camera {cam}",
                 then=f"realism: {emu.sim.options['realism_profile']}" if realism else None)
