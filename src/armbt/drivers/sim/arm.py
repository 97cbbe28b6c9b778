"""The sim arm: follows a :class:`~armbt.drivers.base.JointTrajectory` by setting a new position target
(and its velocity) every physics step -- pybullet's motors have no velocity cap of their own."""

from __future__ import annotations

import math

import numpy as np

from ...errors import ArmbtError
from ..base import Arm, JointTrajectory
from ..safety import SafetyLimits, check_motion, check_start

#: per-joint motor force limits (N m): well above the loads, so tracking is tight like the servos' PID
POSITION_GAIN = 0.5
VELOCITY_GAIN = 1.0
GRIPPER_SPEED = 0.06  # m/s per finger (a full stroke in ~0.4 s)
GRIPPER_SETTLE = 0.08  # s of still fingers that end a gripper motion
GRIPPER_TIMEOUT = 1.5
SAFETY = SafetyLimits()  # the RX200's own (its shipped calibration overrides none of them)


def _ideal_joints(draw) -> bool:
    j = draw.joints
    return not (j.offset_deg or j.backlash_deg or j.sag_mm or j.tracking_lag_s)


class JointErrorModel:
    """How the twin's physical joints differ from what the encoders say (a realism draw's ``joints``).

    The chain, per joint: the servo drives its *motor side* so that the encoder reads the commanded angle;
    the encoder reads the motor angle plus a constant offset (a mis-assembled horn); the output follows the
    motor through a gear play of ``backlash`` (a play operator: the output stays put until the motor has taken
    up the play); the link then deflects under gravity by ``compliance x holding torque`` (link and gear
    compliance behind the encoder, so the encoder does not see it); and the whole motion runs
    ``tracking_lag_s`` late. Only the encoder side is ever reported.
    """

    def __init__(self, world, draw):
        self.world, self.p = world, world.p
        errors = draw.joints
        self.offsets = np.asarray(draw.joint_offsets, dtype=float)
        self.play = math.radians(errors.backlash_deg)
        self.lag = float(errors.tracking_lag_s)
        self._dofs = self._movable_joints()
        self.compliance = 0.0
        self.compliance = self._compliance_for(errors.sag_mm / 1000.0)
        self._motor = None  # the motor side of each joint at the last command (encoder - offset)
        self._output = None  # the output side of the play, per joint

    def _movable_joints(self) -> list[int]:
        p, w = self.p, self.world
        return [j for j in range(p.getNumJoints(w.arm, physicsClientId=w.client))
                if p.getJointInfo(w.arm, j, physicsClientId=w.client)[2] != p.JOINT_FIXED]

    def holding_torque(self, q) -> np.ndarray:
        """The torque each arm joint needs against gravity at ``q`` (fingers where they are), N m."""
        p, w = self.p, self.world
        states = p.getJointStates(w.arm, self._dofs, physicsClientId=w.client)
        positions = [s[0] for s in states]
        for k, j in enumerate(w.joint_ids):
            positions[self._dofs.index(j)] = float(q[k])
        zeros = [0.0] * len(self._dofs)
        tau = p.calculateInverseDynamics(w.arm, positions, zeros, zeros, physicsClientId=w.client)
        return np.array([tau[self._dofs.index(j)] for j in w.joint_ids])

    def sag(self, q) -> np.ndarray:
        """The gravity deflection of the links at ``q`` (rad per joint; the output droops by this)."""
        if self.compliance == 0.0:
            return np.zeros(len(q))
        return -self.compliance * self.holding_torque(q)

    def _compliance_for(self, droop: float) -> float:
        """The one compliance (rad per N m, every joint) that droops the gripper point by ``droop`` at full
        horizontal reach with an empty gripper: upper arm and forearm level, wrist straight."""
        if droop <= 0.0:
            return 0.0
        from ...kinematics import fk, stretched_level

        model = self.world.model
        q = stretched_level(model)
        tau = self.holding_torque(q)
        z = fk(model, q)[2, 3]
        z_bent = fk(model, q - 1e-3 * tau)[2, 3]  # a small compliance: the droop is linear in it
        return 1e-3 * droop / max(z - z_bent, 1e-9)

    def command(self, q_cmd) -> np.ndarray:
        """Where the output of each joint goes when the encoders are commanded ``q_cmd`` (moves the play)."""
        self._motor = np.asarray(q_cmd, dtype=float) - self.offsets
        if self._output is None:
            self._output = self._motor.copy()
        half = self.play / 2.0
        self._output = np.clip(self._output, self._motor - half, self._motor + half)
        return self._output + self.sag(self._output)

    def reported(self, q_physical) -> np.ndarray:
        """What the encoders read when the joints are physically at ``q_physical``."""
        q_physical = np.asarray(q_physical, dtype=float)
        gap = 0.0 if self._output is None else self._motor - self._output  # play the output has not taken up
        return q_physical - self.sag(q_physical) + gap + self.offsets


class SimArm(Arm):
    finger_speed = GRIPPER_SPEED  # the twin's finger motors' velocity cap

    def __init__(self, world, realism=None):
        self.world = world
        self.model = world.model
        self.p = world.p
        #: this run's joint errors, or None (ideal: the joints go exactly where commanded)
        self.errors = JointErrorModel(world, realism) if realism is not None and not _ideal_joints(realism) else None
        self._traj: JointTrajectory | None = None
        self._start = 0
        self._prev = None  # (trajectory, start step) a new one took over from, while the lag still follows it
        self._hold = self.joint_positions()  # the start pose as the encoders read it
        self._torque = True
        self._grip_cmd = "open"
        self._grip_start = 0
        self._grip_still = 0
        self._grip_moving = False
        self._weld = None
        self._parted: list = []  # pad-block collision pairs off for the step after an open (SimWorld.part_pads)
        self._parted_at = 0
        self._anchored = False  # the pads' friction is anchored (closed on a block, SimWorld.anchor_pads)
        self.max_tracking_error = 0.0  # largest |q - target| seen while following (rad), for tests
        self._send(self._hold, np.zeros(self.model.n))
        world._pre_step.append(self._before_step)

    # -- reading -----------------------------------------------------------------------------
    def joint_positions(self) -> np.ndarray:
        st = self.p.getJointStates(self.world.arm, self.world.joint_ids, physicsClientId=self.world.client)
        q = np.array([s[0] for s in st])
        return q if self.errors is None else self.errors.reported(q)

    def joint_velocities(self) -> np.ndarray:
        st = self.p.getJointStates(self.world.arm, self.world.joint_ids, physicsClientId=self.world.client)
        return np.array([s[1] for s in st])

    def gripper_opening(self) -> float:
        st = self.p.getJointStates(self.world.arm, self.world.finger_ids, physicsClientId=self.world.client)
        return self.world.opening_of(st)

    def is_moving(self) -> bool:
        return self._traj is not None or self._grip_moving

    def is_holding(self) -> bool:
        if self._grip_cmd != "close":
            return False
        if self._weld is not None:
            return True
        # the fingers stopped short of closing, or both pads touch a block: a 25 mm block squeezed
        # between the pads reads only about 2 mm above fully closed, so the opening alone is marginal
        return (self.gripper_opening() > self.model.gripper_min + 0.0015
                or bool(self.world.blocks_between_fingers()))

    # -- motion --------------------------------------------------------------------------------
    def execute(self, trajectory: JointTrajectory) -> None:
        # the real arm's check, to the letter: a tree refused there is refused here
        check_motion(self.model, SAFETY, trajectory, self.calibrated)
        check_start(self.model, SAFETY, trajectory, self.joint_positions(), self._commanded())
        if not self._torque:
            raise ArmbtError("torque is off: turn it on before moving")
        # a trajectory taking over a moving one: the servos, late by the lag, still follow the old one until
        # the new one's first sample reaches them (the command stream is delayed as a whole)
        self._prev = (self._traj, self._start) if self._traj is not None else None
        self._traj = trajectory
        self._start = self.world.steps

    def _commanded(self) -> np.ndarray | None:
        """Where the trajectory being followed puts the joints now (what the servos are told, before their
        lag), or None when none is: a trajectory that takes the motion over starts there, not at the
        lagging joints (the real arm's check the same way)."""
        if self._traj is None:
            return None
        return self._traj.sample((self.world.steps - self._start) * self.world.time_step)

    def motion_ahead(self, horizon: float | None = None, step: float = 0.05) -> np.ndarray:
        """The joints the trajectory being followed still goes through, from now to its end (or ``horizon``
        seconds on), every ``step`` seconds (rows; none at rest): where the arm is about to be."""
        if self._traj is None:
            return np.zeros((0, self.model.n))
        now = (self.world.steps - self._start) * self.world.time_step
        end = self._traj.duration if horizon is None else min(self._traj.duration, now + horizon)
        times = np.append(np.arange(now, end, step), end)
        return np.array([self._traj.sample(t) for t in times])

    def commanded_joints(self) -> np.ndarray:
        """What the servos are told to hold now: the trajectory's present sample, else the held pose."""
        commanded = self._commanded()
        return self._hold.copy() if commanded is None else commanded

    def halt(self) -> None:
        self._traj = self._prev = None
        self._hold = self.joint_positions()
        self._send(self._hold, np.zeros(self.model.n))

    def set_torque(self, enabled: bool) -> None:
        p, w = self.p, self.world
        self._torque = bool(enabled)
        self._traj = self._prev = None
        if enabled:
            self._hold = self.joint_positions()
            self._send(self._hold, np.zeros(self.model.n))
        else:
            n = self.model.n
            p.setJointMotorControlArray(w.arm, w.joint_ids, p.VELOCITY_CONTROL, targetVelocities=[0.0] * n,
                                        forces=[0.05] * n, physicsClientId=w.client)

    def _send(self, q, qd) -> None:
        p, w = self.p, self.world
        if self.errors is not None:
            q = self.errors.command(q)
        p.setJointMotorControlArray(w.arm, w.joint_ids, p.POSITION_CONTROL, targetPositions=list(map(float, q)),
                                    targetVelocities=list(map(float, qd)), forces=self.model.torque_limits.tolist(),
                                    positionGains=[POSITION_GAIN] * len(q), velocityGains=[VELOCITY_GAIN] * len(q),
                                    physicsClientId=w.client)

    def _before_step(self) -> None:
        w = self.world
        if self._traj is not None:
            dt = w.time_step
            # the servos follow late (realism): the command ends on time, the joints tracking_lag_s after
            lag = self.errors.lag if self.errors is not None else 0.0
            t = (w.steps + 1 - self._start) * dt
            traj, t_in = self._traj, t
            if self._prev is not None and t - lag < 0.0:
                traj, start = self._prev
                t_in = (w.steps + 1 - start) * dt
            else:
                self._prev = None
            q = traj.sample(t_in - lag)
            qd = (q - traj.sample(t_in - lag - dt)) / dt
            self._send(q, qd)
            if t >= self._traj.duration + lag:
                self._hold = self._traj.final.copy()
                self._traj = None
        if self._grip_moving:
            self._gripper_tick()

    # -- gripper -------------------------------------------------------------------------------
    def _command_fingers(self, opening: float) -> None:
        p, w = self.p, self.world
        self.gripper_target = opening  # the opening the fingers are told to reach (m)
        speed = GRIPPER_SPEED * 2 / len(w.finger_ids)  # the opening's rate: one jaw moves as fast as two fingers
        for j, target in zip(w.finger_ids, w.finger_targets(opening)):
            p.setJointMotorControl2(w.arm, j, p.POSITION_CONTROL, targetPosition=target,
                                    force=w.grip_force, maxVelocity=speed, physicsClientId=w.client)
        self._grip_start = w.steps
        self._grip_still = 0
        self._grip_moving = True

    @property
    def gripper_command(self) -> str:
        """What the fingers were last told: ``"open"``, ``"close"`` or ``"position"``."""
        return self._grip_cmd

    def open_gripper(self) -> None:
        self._release_weld()
        self._part()
        self._grip_cmd = "open"
        self._command_fingers(self.model.gripper_max)

    def _part(self) -> None:
        """Opening: anchors off, and the pads' held contacts dropped for one step (:meth:`SimWorld.part_pads`)."""
        if not self._anchored:
            return
        self.world.anchor_pads(False)
        self._anchored = False
        self.world.rejoin_pads(self._parted)
        self._parted, self._parted_at = self.world.part_pads(), self.world.steps

    def close_gripper(self) -> None:
        self._grip_cmd = "close"
        if not self.world.weld_grasp:  # the debug weld holds the block itself
            self.world.anchor_pads(True)
            self._anchored = True
        self._command_fingers(self.model.gripper_min - 0.004)  # squeeze: stop on the object, not the limit

    def set_gripper_opening(self, opening: float) -> None:
        """Move the fingers to ``opening`` (m, within the stroke); an extension beyond the Arm interface."""
        if not self.model.gripper_min - 1e-9 <= opening <= self.model.gripper_max + 1e-9:
            raise ArmbtError(f"gripper opening {opening * 1000:.0f} mm outside "
                             f"{self.model.gripper_min * 1000:.0f}-{self.model.gripper_max * 1000:.0f} mm")
        self._release_weld()
        self._part()
        self._grip_cmd = "position"
        self._command_fingers(opening)

    def _gripper_tick(self) -> None:
        w = self.world
        st = self.p.getJointStates(w.arm, w.finger_ids, physicsClientId=w.client)
        if self._parted and w.steps > self._parted_at:  # one step without them: their contacts are gone
            w.rejoin_pads(self._parted)
            self._parted = []
        speed = max(abs(s[1]) for s in st)
        self._grip_still = self._grip_still + 1 if speed < 2e-3 else 0
        elapsed = (w.steps - self._grip_start) * w.time_step
        if (elapsed > 0.05 and self._grip_still * w.time_step >= GRIPPER_SETTLE) or elapsed > GRIPPER_TIMEOUT:
            self._grip_moving = False
            if self._grip_cmd == "close" and w.weld_grasp:
                self._make_weld()

    def _make_weld(self) -> None:
        """Debug only (``weld_grasp=True``): glue the block between the fingers to the gripper."""
        w, p = self.world, self.p
        held = w.blocks_between_fingers()
        if not held or self._weld is not None:
            return
        body = w.blocks_meta[min(held)][0]
        gs = p.getLinkState(w.arm, w.gripper_link, computeForwardKinematics=True, physicsClientId=w.client)
        bp, bo = p.getBasePositionAndOrientation(body, physicsClientId=w.client)
        inv_p, inv_o = p.invertTransform(gs[4], gs[5])
        rel_p, rel_o = p.multiplyTransforms(inv_p, inv_o, bp, bo)
        self._weld = p.createConstraint(w.arm, w.gripper_link, body, -1, p.JOINT_FIXED, [0, 0, 0], rel_p, [0, 0, 0],
                                        rel_o, [0, 0, 0, 1], physicsClientId=w.client)
        p.changeConstraint(self._weld, maxForce=50, physicsClientId=w.client)

    def _release_weld(self) -> None:
        if self._weld is not None:
            self.p.removeConstraint(self._weld, physicsClientId=self.world.client)
            self._weld = None

    def close(self) -> None:
        self.world.close()
