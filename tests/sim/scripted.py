"""Scripted pick-and-place with IK-only targets (no skills): shared by the sim tests and the benchmark."""

from __future__ import annotations

import math

import numpy as np

from armbt.kinematics import fk, solve
from armbt.planning.trajectory import line, move, peak_rates

DOWN = -math.pi / 2
HOVER = 0.10


class Runner:
    """Runs trajectories on a backend, stepping its clock, and records peak joint speeds."""

    def __init__(self, backend, tick: float = 0.02):
        self.b, self.arm, self.clock, self.model = backend, backend.arm, backend.clock, backend.arm.model
        self.tick = tick
        self.peak_cmd = np.zeros(5)
        self.peak_meas = np.zeros(5)

    def wait(self, timeout: float = 10.0) -> None:
        t0 = self.clock.now()
        while self.arm.is_moving():
            self.clock.advance(self.tick)
            self.peak_meas = np.maximum(self.peak_meas, np.abs(self.arm.joint_velocities()))
            if self.clock.now() - t0 > timeout:
                raise RuntimeError("motion did not finish")

    def run(self, traj) -> None:
        v, _ = peak_rates(traj)
        self.peak_cmd = np.maximum(self.peak_cmd, v)
        self.arm.execute(traj)
        self.wait()
        self.clock.advance(0.1)  # settle

    def to(self, xyz, yaw: float = 0.0, speed: float = 1.0) -> None:
        q = solve(self.model, xyz, [DOWN], block_yaw=yaw)
        self.run(move(self.model, self.arm.joint_positions(), q, speed=speed))

    def down_to(self, xyz) -> None:
        self.run(line(self.model, self.arm.joint_positions(), xyz, psi=DOWN, speed=0.1))

    def gripper(self, close: bool) -> None:
        (self.arm.close_gripper if close else self.arm.open_gripper)()
        self.wait()

    def pick(self, top_xyz, edge: float, yaw: float = 0.0) -> bool:
        x, y, z = top_xyz
        self.gripper(False)
        self.to((x, y, z + HOVER), yaw)
        self.down_to((x, y, z - edge / 2))
        self.gripper(True)
        self.down_to((x, y, z + HOVER))
        return self.arm.is_holding()

    def place(self, xy, z_surface: float, edge: float, yaw: float = 0.0) -> None:
        x, y = xy
        self.to((x, y, z_surface + edge + HOVER), yaw)
        self.down_to((x, y, z_surface + edge / 2 + 0.002))
        self.gripper(False)
        self.down_to((x, y, z_surface + edge + HOVER))

    def gripper_xyz(self) -> np.ndarray:
        return fk(self.model, self.arm.joint_positions())[:3, 3]
