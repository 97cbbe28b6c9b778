"""The arm as data: the seed's PoE model (M, S), the geometric-IK lengths, and the servo limits.

Frames (seed §III, DOMAIN.md): space frame at the arm's base on the board, +x right, +y forward,
+z up, metres. Joint angles use the **seed's sign convention** (positive elbow raises the forearm);
the real-arm driver maps servo angles to this convention with per-joint signs held in its
calibration file.

An :class:`ArmModel` holds numbers only. ``ArmModel.rx200()`` is the ReactorX-200 of DOMAIN.md;
``ArmModel.load(path)`` reads another arm of the same shape (waist about z, three pitch joints about
x, a wrist roll) from YAML, and ``save`` writes one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from .errors import ArmbtError
from .yamlio import load_yaml

JOINT_NAMES = ("waist", "shoulder", "elbow", "wrist_angle", "wrist_rotate")


@dataclass
class ArmModel:
    """A 5-DOF arm of the RX200's shape, plus its gripper.

    Attributes:
        M: (4, 4) home pose of the gripper point (all joints at zero), seed §III.
        S: (6, 5) space-frame screw axes, one column per joint, rows (wx, wy, wz, vx, vy, vz).
        l0..l4: the geometric-IK lengths of seed §IV (Fig. 4): shoulder height, shoulder->elbow
            vertical and horizontal parts, elbow->wrist, wrist pitch axis->gripper point.
        joint_limits: (5, 2) [lower, upper] rad, seed convention.
        velocity_limits, accel_limits: (5,) rad/s and rad/s^2 per joint.
        gripper_min, gripper_max: finger opening range, metres.
    """

    name: str
    M: np.ndarray
    S: np.ndarray
    l0: float
    l1: float
    l2: float
    l3: float
    l4: float
    joint_limits: np.ndarray
    velocity_limits: np.ndarray
    accel_limits: np.ndarray
    gripper_min: float
    gripper_max: float
    joint_names: tuple[str, ...] = JOINT_NAMES
    link_masses: dict[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.M = np.asarray(self.M, dtype=float).reshape(4, 4)
        self.S = np.asarray(self.S, dtype=float).reshape(6, 5)
        self.joint_limits = np.asarray(self.joint_limits, dtype=float).reshape(5, 2)
        self.velocity_limits = np.asarray(self.velocity_limits, dtype=float).reshape(5)
        self.accel_limits = np.asarray(self.accel_limits, dtype=float).reshape(5)
        self.joint_names = tuple(self.joint_names)
        for name in ("l0", "l1", "l2", "l3", "l4", "gripper_min", "gripper_max"):
            setattr(self, name, float(getattr(self, name)))
        if np.any(self.joint_limits[:, 0] >= self.joint_limits[:, 1]):
            raise ArmbtError(f"arm model {self.name!r}: every joint's lower limit must be below its upper")

    # -- derived quantities (computed, never stored twice) -------------------------------------
    @property
    def upper_arm_length(self) -> float:
        """sqrt(l1^2 + l2^2): the shoulder->elbow distance of seed §IV."""
        return math.hypot(self.l1, self.l2)

    @property
    def reach(self) -> float:
        """Furthest wrist-centre distance from the shoulder (seed §IV reachability test)."""
        return self.upper_arm_length + self.l3

    def within_limits(self, q, tol: float = 1e-9) -> np.ndarray:
        """True where every joint of ``q`` ((5,) or (N, 5)) lies inside its limits."""
        q = np.asarray(q, dtype=float)
        lo, hi = self.joint_limits[:, 0], self.joint_limits[:, 1]
        return np.all((q >= lo - tol) & (q <= hi + tol), axis=-1)

    # -- the default arm ------------------------------------------------------------------------
    @classmethod
    def rx200(cls) -> "ArmModel":
        """The ReactorX-200 with the precise values of DOMAIN.md (seed §III rounded them)."""
        l0, l1, l2, l3, l4 = 0.10457, 0.20, 0.05, 0.20, 0.158575
        z_home = l0 + l1  # 0.30457: upper arm vertical, forearm horizontal at q = 0
        M = np.eye(4)
        M[1, 3] = l2 + l3 + l4  # 0.408575
        M[2, 3] = z_home
        # Columns S_i = (w_i, v_i) with v_i = -w_i x q_i for a point q_i on the axis (seed §III).
        S = np.array([
            [0, -1, 1, 1, 0],
            [0, 0, 0, 0, 1],
            [1, 0, 0, 0, 0],
            [0, 0, 0, 0, -z_home],
            [0, -l0, z_home, z_home, 0],
            [0, 0, -l2, -(l2 + l3), 0],
        ], dtype=float)
        deg = math.pi / 180.0
        limits = np.array([[-180, 180], [-108, 113], [-93, 108], [-123, 100], [-180, 180]]) * deg
        return cls(
            name="rx200",
            M=M,
            S=S,
            l0=l0, l1=l1, l2=l2, l3=l3, l4=l4,
            joint_limits=limits,
            # Interbotix caps joint velocity at pi rad/s; accelerations are ours (a 0.25 s ramp to cap).
            velocity_limits=np.full(5, math.pi),
            accel_limits=np.full(5, 4 * math.pi),
            gripper_min=0.030,
            gripper_max=0.074,
            link_masses={"base": 0.766, "shoulder": 0.258, "upper_arm": 0.298, "forearm": 0.259,
                         "wrist": 0.085, "gripper": 0.073},
        )

    # -- YAML round trip ------------------------------------------------------------------------
    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "joint_names": list(self.joint_names),
            "M": self.M.tolist(),
            "S": self.S.tolist(),
            "ik_lengths": {"l0": self.l0, "l1": self.l1, "l2": self.l2, "l3": self.l3, "l4": self.l4},
            "joint_limits_deg": np.degrees(self.joint_limits).round(9).tolist(),
            "velocity_limits": self.velocity_limits.tolist(),
            "accel_limits": self.accel_limits.tolist(),
            "gripper": {"min_opening": self.gripper_min, "max_opening": self.gripper_max},
            "link_masses": dict(self.link_masses),
        }

    @classmethod
    def from_dict(cls, data: dict, source: str = "<dict>") -> "ArmModel":
        try:
            lengths = data["ik_lengths"]
            return cls(
                name=data.get("name", Path(source).stem),
                M=data["M"],
                S=data["S"],
                l0=lengths["l0"], l1=lengths["l1"], l2=lengths["l2"], l3=lengths["l3"], l4=lengths["l4"],
                joint_limits=np.radians(np.asarray(data["joint_limits_deg"], dtype=float)),
                velocity_limits=data["velocity_limits"],
                accel_limits=data["accel_limits"],
                gripper_min=data["gripper"]["min_opening"],
                gripper_max=data["gripper"]["max_opening"],
                joint_names=data.get("joint_names", JOINT_NAMES),
                link_masses=data.get("link_masses", {}),
            )
        except KeyError as missing:
            raise ArmbtError(f"{source}: arm model lacks the key {missing}") from None
        except (TypeError, ValueError, OverflowError) as bad:
            raise ArmbtError(f"{source}: malformed arm model ({bad})") from None

    @classmethod
    def load(cls, path: str | Path) -> "ArmModel":
        data = load_yaml(path, what="arm model")
        if not isinstance(data, dict):
            raise ArmbtError(f"{path}: an arm model is a YAML mapping")
        return cls.from_dict(data, source=str(path))

    def save(self, path: str | Path) -> None:
        Path(path).write_text(yaml.safe_dump(self.to_dict(), sort_keys=False))
