"""The world model: the board, its tags, the blocks' colours and sizes, and the value types every layer
passes around -- one definition for scenes, vision, planning, scoring and the trace.

Board frame (DOMAIN.md): origin under the arm's waist axis, x to the right, y away from the arm, z up;
metres and radians.

* :class:`Block` -- a block (or distractor) as observed: top-face centre, size class, yaw, stack level.
  What the sim's ground truth, the detector and the planner exchange; :func:`as_block` reads the dict form.
* :class:`Slot` -- where a block goes: its top-face centre after the place and what it rests on.
* :class:`BlockSpec`, :class:`Distractor`, :class:`Scene` -- what is on the board when a sim run starts
  (x, y of the footprint centre, ``on`` another block).
* :func:`on_board`, :func:`clear_of_base`, :func:`clear_of_tags` -- the board checks, shared by the scene
  generator and the slot search (each with its own margin: a scene keeps further from the base).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping

import numpy as np
import yaml

from .errors import ArmbtError

#: the six block colours in rainbow (ROYGBV) order
COLOURS = ("red", "orange", "yellow", "green", "blue", "violet")
RAINBOW = {c: i for i, c in enumerate(COLOURS)}
#: cube edge by size class, metres (DOMAIN.md)
SIZES = {"large": 0.038, "small": 0.025}
#: block mass: 39 g for the large cube (DOMAIN.md), same wood density for the small one
MASSES = {"large": 0.039, "small": 0.039 * (25 / 38) ** 3}
#: rendering colours (sRGB 0-255); pink exists for distractors and detector tests
RGB = {
    "red": (200, 25, 30), "orange": (240, 110, 15), "yellow": (245, 215, 25), "green": (25, 150, 60),
    "blue": (25, 65, 190), "violet": (110, 45, 150), "pink": (240, 120, 170), "white": (235, 235, 235),
    "black": (25, 25, 25),
}
DISTRACTOR_KINDS = ("cylinder", "arch", "semicircle")

#: the board (DOMAIN.md), metres
BOARD_X = (-0.50, 0.50)
BOARD_Y = (-0.175, 0.475)
#: a block whose bottom is within this of the board rests on it (a tilted or leaning block does not): the
#: scorer's rule and the trees' "in place" alike
BOARD_Z_TOL = 0.008
#: the arm's base footprint on the board (x_min, x_max, y_min, y_max)
BASE_BOX = (-0.1245, 0.1245, -0.0515, 0.0515)
#: AprilTag id -> centre (x, y) on the board (DOMAIN.md)
BOARD_TAGS: dict[int, tuple[float, float]] = {
    1: (-0.25, -0.025),
    2: (0.25, -0.025),
    3: (0.25, 0.275),
    4: (-0.25, 0.275),
}
#: the edge of a tag's black-bordered square (the AprilTag convention), metres
TAG_SIZE = 0.025


# ---------------------------------------------------------------------------------------------
# Board checks
# ---------------------------------------------------------------------------------------------
def stack_fillings(max_blocks: int = 8) -> list[tuple[int, float]]:
    """Every way large and small cubes can stand under a top face, up to ``max_blocks``: (number of cubes, their
    height in m), fewest first. Detection's stack level and goal_met's count both read a height through it."""
    return sorted((n_large + n_small, n_large * SIZES["large"] + n_small * SIZES["small"])
                  for n_large in range(max_blocks + 1) for n_small in range(max_blocks + 1 - n_large))


def on_board(x: float, y: float, half: float) -> bool:
    """A footprint reaching ``half`` from (x, y) in x and y lies on the board."""
    return BOARD_X[0] + half <= x <= BOARD_X[1] - half and BOARD_Y[0] + half <= y <= BOARD_Y[1] - half


def box_distance(x: float, y: float, box) -> float:
    """From a point to an axis-aligned box (x_min, x_max, y_min, y_max); 0 inside."""
    x0, x1, y0, y1 = box
    return math.hypot(max(x0 - x, 0.0, x - x1), max(y0 - y, 0.0, y - y1))


def clear_of_base(x: float, y: float, radius: float, margin: float) -> bool:
    """A footprint of bounding radius ``radius`` at (x, y) keeps ``margin`` from the arm's base."""
    return box_distance(x, y, BASE_BOX) >= radius + margin


def clear_of_tags(x: float, y: float, radius: float, clearance: float) -> bool:
    """A footprint of bounding radius ``radius`` keeps its edge ``clearance`` from every tag centre: no
    block covers a tag, so calibration keeps three of them in view."""
    return all(math.hypot(x - tx, y - ty) >= radius + clearance for tx, ty in BOARD_TAGS.values())


# ---------------------------------------------------------------------------------------------
# Blocks and slots (as observed and planned)
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Block:
    """One block: colour, size class, top-face centre (m), yaw (rad), stack level (0 = on the board)."""

    colour: str
    size: str
    position: tuple[float, float, float]
    yaw: float = 0.0
    level: int = 0
    id: Any = None
    kind: str = "block"
    #: footprint edge and height for non-cube objects (distractors); None = the cube of ``size``
    footprint: float | None = None
    height_override: float | None = None

    @property
    def edge(self) -> float:
        if self.footprint is not None:
            return float(self.footprint)
        return SIZES.get(self.size, SIZES["large"])

    @property
    def height(self) -> float:
        if self.height_override is not None:
            return float(self.height_override)
        return self.edge

    @property
    def xy(self) -> np.ndarray:
        return np.array(self.position[:2], dtype=float)

    @property
    def top(self) -> float:
        return float(self.position[2])

    @property
    def bottom(self) -> float:
        return self.top - self.height

    @property
    def distance(self) -> float:
        """Horizontal distance from the arm's base axis."""
        return math.hypot(self.position[0], self.position[1])

    @property
    def rainbow(self) -> int:
        return RAINBOW.get(self.colour, len(COLOURS))

    def to_dict(self) -> dict:
        d = {"colour": self.colour, "size": self.size, "position": [float(v) for v in self.position],
             "yaw": float(self.yaw), "level": int(self.level)}
        if self.id is not None:
            d["id"] = self.id
        if self.kind != "block":
            d["kind"] = self.kind
        return d


def as_block(b) -> Block:
    """A :class:`Block` from a Block, a dict (see the module doc) or anything with those attributes."""
    if isinstance(b, Block):
        return b
    if isinstance(b, Mapping):
        get = b.get
    else:
        get = lambda k, d=None: getattr(b, k, d)  # noqa: E731
    colour = get("colour") or get("color") or "unknown"
    size = get("size") or "large"
    footprint = get("footprint")
    if isinstance(size, (int, float)):  # an edge in metres
        footprint = float(size) if footprint is None else footprint
        size = "large" if float(size) > 0.5 * (SIZES["large"] + SIZES["small"]) else "small"
    pos = get("position")
    if pos is None:
        pos = get("xyz")
    if pos is None:
        raise ArmbtError(f"block {dict(b) if isinstance(b, Mapping) else b!r} has no position")
    pos = [float(v) for v in pos]
    if len(pos) == 2:
        pos.append(SIZES.get(size, SIZES["large"]))
    return Block(colour=str(colour), size=str(size), position=tuple(pos[:3]), yaw=float(get("yaw", 0.0) or 0.0),
                 level=int(get("level", 0) or 0), id=get("id"), kind=str(get("kind", "block") or "block"),
                 footprint=None if footprint is None else float(footprint),
                 height_override=None if get("height") is None else float(get("height")))


def as_blocks(blocks: Iterable) -> list[Block]:
    return [as_block(b) for b in (blocks or ())]



@dataclass(frozen=True)
class Slot:
    """Where a block goes: its top-face centre after the place, the support under it, its yaw."""

    position: tuple[float, float, float]  # top-face centre of the placed block
    support_height: float  # z of the surface it rests on (0 = board)
    yaw: float = 0.0
    level: int = 0
    layout: str = ""
    note: str = ""

    @property
    def xy(self) -> np.ndarray:
        return np.array(self.position[:2], dtype=float)

    def to_dict(self) -> dict:
        return {"position": [float(v) for v in self.position], "support_height": float(self.support_height),
                "yaw": float(self.yaw), "level": int(self.level), "layout": self.layout, "note": self.note}


# ---------------------------------------------------------------------------------------------
# Scenes (what is on the board when a sim run starts)
# ---------------------------------------------------------------------------------------------
@dataclass
class BlockSpec:
    colour: str
    size: str  # "large" | "small"
    x: float = 0.0
    y: float = 0.0
    yaw: float = 0.0
    on: int | None = None  # index of the block this one rests on

    @property
    def edge(self) -> float:
        return SIZES[self.size]


@dataclass
class DistractorSpec:
    kind: str  # "cylinder" | "arch" | "semicircle"
    x: float = 0.0
    y: float = 0.0
    yaw: float = 0.0
    colour: str = "pink"

    @property
    def radius(self) -> float:
        """Footprint bounding-circle radius, m."""
        return {"cylinder": 0.020, "arch": 0.036, "semicircle": 0.030}[self.kind]

    @property
    def height(self) -> float:
        return {"cylinder": 0.038, "arch": 0.038, "semicircle": 0.020}[self.kind]


@dataclass
class Scene:
    name: str
    blocks: list[BlockSpec] = field(default_factory=list)
    distractors: list[DistractorSpec] = field(default_factory=list)
    seed: int | None = None
    rules: dict = field(default_factory=dict)  # what the generator promised (for tests and docs)
    #: blocks handed in one at a time during the run (bonus event): the sim puts the next one on the board
    #: at its x, y once that spot and the arm are clear of it (see SimWorld.step); ``on`` is unused
    handin: list[BlockSpec] = field(default_factory=list)

    # -- derived ---------------------------------------------------------------------------
    def resolved(self) -> list[tuple[float, float, float, int]]:
        """Per block: (x, y, bottom z, level) after following ``on`` chains (x, y of the base)."""
        out: list[tuple[float, float, float, int] | None] = [None] * len(self.blocks)

        def solve(i: int, seen: tuple[int, ...] = ()) -> tuple[float, float, float, int]:
            if out[i] is not None:
                return out[i]
            b = self.blocks[i]
            if b.on is None:
                out[i] = (b.x, b.y, 0.0, 1)
            else:
                if b.on in seen or not 0 <= b.on < len(self.blocks) or b.on == i:
                    raise ArmbtError(f"scene {self.name!r}: block {i} 'on: {b.on}' is not a valid support")
                bx, by, bz, lvl = solve(b.on, seen + (i,))
                out[i] = (bx, by, bz + self.blocks[b.on].edge, lvl + 1)
            return out[i]

        return [solve(i) for i in range(len(self.blocks))]

    def to_dict(self) -> dict:
        d: dict = {"scene": self.name}
        if self.seed is not None:
            d["seed"] = self.seed
        d["blocks"] = []
        for b in self.blocks:
            item = {"colour": b.colour, "size": b.size}
            if b.on is None:
                item.update(x=round(b.x, 6), y=round(b.y, 6))
            else:
                item["on"] = b.on
            item["yaw"] = round(b.yaw, 6)
            d["blocks"].append(item)
        if self.distractors:
            d["distractors"] = [{k: (round(v, 6) if isinstance(v, float) else v) for k, v in asdict(x).items()}
                                for x in self.distractors]
        if self.handin:
            d["handin"] = [{"colour": b.colour, "size": b.size, "x": round(b.x, 6), "y": round(b.y, 6),
                            "yaw": round(b.yaw, 6)} for b in self.handin]
        return d

    def save(self, path: str | Path) -> None:
        Path(path).write_text(yaml.safe_dump(self.to_dict(), sort_keys=False))


Distractor = DistractorSpec
