"""The plan types of the recipes: steps, what the gripper holds, whole plans.

A :class:`Plan` is a list of :class:`Step`: a joint target ``q`` (n,), what the gripper does on arrival
(``None`` | ``"open"`` | ``"close"``), whether the segment *into* this step should be a Cartesian
straight line (``cartesian``; the IK target ``xyz``/``psi``/``roll`` of the step lets a trajectory
generator interpolate it) and how long to wait after (``settle``). Semantics of one step: move from
the previous step's ``q`` (the plan's ``start_q`` for the first) to ``q``, then apply ``gripper``,
then wait ``settle`` seconds. ``blend`` > 0 lets the executor pass the step's pose without stopping
(:func:`armbt.planning.recipes.blend_where_clear` sets it where the rounded corner is clear).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .layout import SIZES, as_block
from .params import SEED, VERTICAL, RecipeParams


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
    blend: float = 0.0  # how much of the ramps into and out of this pose may overlap (0: stop here, 1: a via point)
    closes_on: float | None = None  # a grasp's: the block's width between the fingers (m), when known

    def to_dict(self) -> dict:
        return {"name": self.name, "q": [float(v) for v in self.q], "gripper": self.gripper,
                "cartesian": self.cartesian, "settle": self.settle,
                "xyz": None if self.xyz is None else [float(v) for v in self.xyz],
                "psi": self.psi, "holding": self.holding, "blend": self.blend}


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

