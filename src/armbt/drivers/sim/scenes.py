"""Scenes: what is on the board when a sim run starts (docs/scenes.md describes the file format).

A :class:`Scene` is plain data -- blocks (colour, size, x, y, yaw, optionally ``on`` another block) and
distractors -- so this module needs no pybullet. Scenes come from a YAML file (:func:`load_scene`) or
from a named, seeded generator (:func:`generate`) following the event rules of DOMAIN.md:

=========== ================================================================================
event1-l1   3 large R, G, B, unstacked, positive half-plane (y > 0)
event1-l2   6 blocks: 3 large + 3 small, random ROYGBV colours, unstacked, positive half-plane
event1-l3   9 blocks, random sizes and colours, some stacked 2 high, positive half-plane
event2-l1   3 large R, G, B inside the box bounded by tags 1-4
event2-l2   6 blocks (3 large + 3 small, random colours) inside the tag box
event2-l3   as event2-l2, some stacked 2 high
event3-l1   6 large ROYGBV (one of each), positive half-plane
event3-l2   6 large + 6 small ROYGBV, stacks up to 4 high, positive half-plane
event3-l3   as event3-l2 unstacked, plus 3 distractors (cylinder, arch, semicircle)
event4-l1   6 large ROYGBV, positive half-plane
event4-l2   6 large + 6 small ROYGBV, stacks up to 4 high, positive half-plane
bonus       1 large block in front of the arm, then 5 more handed in one at a time (``handin``)
=========== ================================================================================

Every generated block is reachable by :func:`armbt.kinematics.ik` with the vertical grasp (psi = -90 deg)
at its centre and 100 mm above its top, no two footprints come closer than ``CLEARANCE`` (room for
the open fingers), and nothing overlaps the arm's base or the gripper of the arm in its start pose. The same name and seed give the same scene.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, asdict
from pathlib import Path

import numpy as np
import yaml

from ...errors import ArmbtError
from ...yamlio import load_located
from ...kinematics import ik
from ...model import ArmModel
from ...vision.tags import BOARD_TAGS
from ...units import UnitError, to_si

COLOURS = ("red", "orange", "yellow", "green", "blue", "violet")
#: rendering colours (sRGB 0-255); pink exists for distractors and detector tests
RGB = {
    "red": (200, 25, 30), "orange": (240, 110, 15), "yellow": (245, 215, 25), "green": (25, 150, 60),
    "blue": (25, 65, 190), "violet": (110, 45, 150), "pink": (240, 120, 170), "white": (235, 235, 235),
    "black": (25, 25, 25),
}
SIZES = {"large": 0.038, "small": 0.025}
#: block mass: 39 g for the large cube (DOMAIN.md), same wood density for the small one
MASSES = {"large": 0.039, "small": 0.039 * (25 / 38) ** 3}
DISTRACTOR_KINDS = ("cylinder", "arch", "semicircle")
#: free gap between footprints (bounding circles) of separate piles, m
CLEARANCE = 0.020
BOARD_X = (-0.50, 0.50)
BOARD_Y = (-0.175, 0.475)
#: the arm's base footprint on the board (x_min, x_max, y_min, y_max), plus a margin when placing
BASE_BOX = (-0.1245, 0.1245, -0.0515, 0.0515)
BASE_MARGIN = 0.03
#: where the arm folded in its start (sleep) pose reaches down in front of the base: the open gripper
#: (fingers +-37 mm, bar +-45 mm) over y 90-130 mm. A block here is touched before the first move.
SLEEP_GRIPPER_BOX = (-0.045, 0.045, 0.05, 0.135)
SLEEP_MARGIN = 0.01
VERTICAL = -math.pi / 2
HOVER = 0.10
#: blocks the bonus scene hands in after the first one
BONUS_HANDIN = 5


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


# ---------------------------------------------------------------------------------------------
# YAML files
# ---------------------------------------------------------------------------------------------
#: what one scene file may hold: far above any event (12 blocks, 3 distractors, 5 handed in) and below what
#: slows the twin to a crawl (12 blocks already cost about 40 ms of wall time per simulated second)
MAX_BLOCKS = 40
MAX_DISTRACTORS = 12
MAX_HANDIN = 20
MAX_STACK = 8  #: blocks in one stack (8 large: 304 mm, above what the arm can top)
MAX_NAME = 200
#: how far two footprints may interpenetrate before they count as overlapping (touching faces are fine)
OVERLAP_TOL = 0.001


def _number(value, dimension: str, where: str) -> float:
    try:
        number = to_si(value, dimension)
    except UnitError as error:
        raise ArmbtError(f"{where}: {error}") from None
    if not math.isfinite(number):
        raise ArmbtError(f"{where}: {value!r} is not a finite number")
    return number


def _length(value, where: str) -> float:
    return _number(value, "length", where)


def _angle(value, where: str) -> float:
    return _number(value, "angle", where)


class _Where:
    """``file:line:col: blocks[3]`` for an item of a scene file (just ``source: blocks[3]`` for a dict)."""

    def __init__(self, source: str, doc=None):
        self.source, self.doc = source, doc

    def __call__(self, *path) -> str:
        label = str(path[0]) + "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in path[1:])
        return f"{self.doc.at(*path).loc if self.doc is not None else self.source}: {label}"


def scene_from_dict(data: dict, source: str = "<scene>", doc=None) -> Scene:
    """A :class:`Scene` from plain data, checked: kinds, counts, numbers, and geometry (every footprint on
    the board, clear of the arm's base and of every other block and distractor). ``doc``: the located value
    the data came from (:func:`load_scene`), so that errors name ``file:line:col``."""
    where = _Where(source, doc)
    head = f"{doc.loc if doc is not None else source}"
    if not isinstance(data, dict):
        raise ArmbtError(f"{head}: a scene is a YAML mapping with 'blocks' (and optionally 'distractors')")
    unknown = set(map(str, data)) - {"scene", "name", "seed", "blocks", "distractors", "handin"}
    if unknown:
        raise ArmbtError(f"{head}: unknown scene key(s) {', '.join(sorted(unknown))}")
    name = data.get("scene", data.get("name", Path(source).stem))
    if not isinstance(name, (str, int)) or len(str(name)) > MAX_NAME:
        raise ArmbtError(f"{where('scene' if 'scene' in data else 'name')}: a scene name is a string of at most {MAX_NAME} characters")
    seed = data.get("seed")
    if seed is not None and (not isinstance(seed, int) or isinstance(seed, bool) or seed < 0):
        raise ArmbtError(f"{where('seed')}: the seed is a non-negative integer")
    scene = Scene(name=str(name), seed=seed)
    lists = {}
    for key, most in (("blocks", MAX_BLOCKS), ("distractors", MAX_DISTRACTORS), ("handin", MAX_HANDIN)):
        items = data.get(key) or []
        if not isinstance(items, list):
            raise ArmbtError(f"{where(key)}: '{key}' is a list")
        if len(items) > most:
            raise ArmbtError(f"{where(key)}: {len(items)} {key}, more than the {most} a scene may hold")
        lists[key] = items
    for i, item in enumerate(lists["blocks"]):
        at = where("blocks", i)
        if not isinstance(item, dict):
            raise ArmbtError(f"{at}: a block is a mapping (colour, size, x, y, yaw, on)")
        if True in item:  # YAML 1.1 reads a bare `on:` key as the boolean true
            item = dict(item)
            item["on"] = item.pop(True)
        item = {str(k): v for k, v in item.items()}
        bad = set(item) - {"colour", "color", "size", "x", "y", "yaw", "on"}
        if bad:
            raise ArmbtError(f"{at}: unknown key(s) {', '.join(sorted(bad))}")
        colour = str(item.get("colour", item.get("color", "")))
        if colour not in RGB:
            raise ArmbtError(f"{at}: colour {colour!r} is not one of {', '.join(RGB)}")
        size = str(item.get("size", "large"))
        if size not in SIZES:
            raise ArmbtError(f"{at}: size {size!r} is not 'large' (38 mm) or 'small' (25 mm)")
        on = item.get("on")
        if on is not None and (not isinstance(on, int) or isinstance(on, bool)):
            raise ArmbtError(f"{at}: 'on' is the index of another block")
        if on is None and ("x" not in item or "y" not in item):
            raise ArmbtError(f"{at}: a block needs x and y (or 'on: <index>')")
        scene.blocks.append(BlockSpec(colour=colour, size=size,
                                      x=_length(item.get("x", 0.0), at), y=_length(item.get("y", 0.0), at),
                                      yaw=_angle(item.get("yaw", 0.0), at), on=on))
    for i, item in enumerate(lists["distractors"]):
        at = where("distractors", i)
        if not isinstance(item, dict) or item.get("kind") not in DISTRACTOR_KINDS:
            raise ArmbtError(f"{at}: a distractor needs kind: one of {', '.join(DISTRACTOR_KINDS)}")
        colour = str(item.get("colour", item.get("color", "pink")))
        if colour not in RGB:
            raise ArmbtError(f"{at}: colour {colour!r} is not one of {', '.join(RGB)}")
        scene.distractors.append(DistractorSpec(kind=item["kind"], x=_length(item.get("x", 0.0), at),
                                                y=_length(item.get("y", 0.0), at),
                                                yaw=_angle(item.get("yaw", 0.0), at), colour=colour))
    for i, item in enumerate(lists["handin"]):
        at = where("handin", i)
        if not isinstance(item, dict) or "x" not in item or "y" not in item:
            raise ArmbtError(f"{at}: a handed-in block is a mapping with colour, size, x, y (yaw)")
        bad = set(map(str, item)) - {"colour", "color", "size", "x", "y", "yaw"}
        if bad:
            raise ArmbtError(f"{at}: unknown key(s) {', '.join(sorted(bad))}")
        colour = str(item.get("colour", item.get("color", "")))
        size = str(item.get("size", "large"))
        if colour not in RGB or size not in SIZES:
            raise ArmbtError(f"{at}: colour {colour!r} / size {size!r} unknown")
        scene.handin.append(BlockSpec(colour=colour, size=size, x=_length(item["x"], at),
                                      y=_length(item["y"], at), yaw=_angle(item.get("yaw", 0.0), at)))
    try:
        levels = scene.resolved()  # validates 'on' chains
    except ArmbtError as error:
        raise ArmbtError(f"{head}: {error}") from None
    _check_geometry(scene, levels, where)
    return scene


def _check_geometry(scene: Scene, levels, where) -> None:
    """Every footprint on the board and clear of the arm's base; no two overlap; stacks one block wide."""
    supported: dict[int, int] = {}
    for i, b in enumerate(scene.blocks):
        if b.on is not None:
            if b.on in supported:
                raise ArmbtError(f"{where('blocks', i)}: blocks[{supported[b.on]}] already rests on blocks[{b.on}] "
                                 f"(a stack is one block wide)")
            supported[b.on] = i
            if levels[i][3] > MAX_STACK:
                raise ArmbtError(f"{where('blocks', i)}: a stack of more than {MAX_STACK} blocks")
    base = _rect(*BASE_BOX)
    placed: list[tuple[str, list]] = []
    for i, b in enumerate(scene.blocks):
        if b.on is not None:
            continue
        shape = _square(b.x, b.y, b.edge, b.yaw)
        _check_footprint(shape, None, where("blocks", i), base)
        for other, other_shape in placed:
            if _overlap(shape, other_shape):
                raise ArmbtError(f"{where('blocks', i)}: overlaps {other}")
        placed.append((f"blocks[{i}]", shape))
    circles: list[tuple[str, float, float, float]] = []
    for i, d in enumerate(scene.distractors):
        at = where("distractors", i)
        _check_footprint(None, (d.x, d.y, d.radius), at, base)
        for other, shape in placed:
            if _distance(d.x, d.y, shape) < d.radius - OVERLAP_TOL:
                raise ArmbtError(f"{at}: overlaps {other}")
        for other, ox, oy, r in circles:
            if math.hypot(d.x - ox, d.y - oy) < d.radius + r - OVERLAP_TOL:
                raise ArmbtError(f"{at}: overlaps {other}")
        circles.append((f"distractors[{i}]", d.x, d.y, d.radius))
    for i, b in enumerate(scene.handin):  # handed in later, where the arm left room: board and base only
        _check_footprint(_square(b.x, b.y, b.edge, b.yaw), None, where("handin", i), base)


def _check_footprint(shape, circle, at: str, base) -> None:
    if shape is not None:
        xs, ys = [p[0] for p in shape], [p[1] for p in shape]
        off = min(xs) < BOARD_X[0] or max(xs) > BOARD_X[1] or min(ys) < BOARD_Y[0] or max(ys) > BOARD_Y[1]
        centre = (sum(xs) / 4, sum(ys) / 4)
    else:
        x, y, r = circle
        off = not (BOARD_X[0] + r <= x <= BOARD_X[1] - r and BOARD_Y[0] + r <= y <= BOARD_Y[1] - r)
        centre = (x, y)
    if off:
        raise ArmbtError(f"{at}: at ({centre[0]:.3g}, {centre[1]:.3g}) m it is (partly) off the board "
                         f"(x {BOARD_X[0]:g} to {BOARD_X[1]:g} m, y {BOARD_Y[0]:g} to {BOARD_Y[1]:g} m)")
    in_base = _overlap(shape, base) if shape is not None else _distance(*circle[:2], base) < circle[2] - OVERLAP_TOL
    if in_base:
        raise ArmbtError(f"{at}: at ({centre[0]:.3f}, {centre[1]:.3f}) m it is inside the arm's base "
                         f"(x {BASE_BOX[0]:g} to {BASE_BOX[1]:g} m, y {BASE_BOX[2]:g} to {BASE_BOX[3]:g} m)")


def _square(x: float, y: float, edge: float, yaw: float) -> list[tuple[float, float]]:
    """The corners of a block's footprint, counter-clockwise."""
    c, s, h = math.cos(yaw), math.sin(yaw), edge / 2
    return [(x + c * dx - s * dy, y + s * dx + c * dy) for dx, dy in ((h, h), (-h, h), (-h, -h), (h, -h))]


def _rect(x0: float, x1: float, y0: float, y1: float) -> list[tuple[float, float]]:
    return [(x1, y1), (x0, y1), (x0, y0), (x1, y0)]


def _overlap(p: list, q: list) -> bool:
    """Two convex polygons interpenetrate by more than ``OVERLAP_TOL`` (separating-axis test)."""
    for poly in (p, q):
        for (ax, ay), (bx, by) in zip(poly, poly[1:] + poly[:1]):
            nx, ny = ay - by, bx - ax
            norm = math.hypot(nx, ny)
            pa = [(vx * nx + vy * ny) / norm for vx, vy in p]
            qa = [(vx * nx + vy * ny) / norm for vx, vy in q]
            if max(pa) - OVERLAP_TOL <= min(qa) or max(qa) - OVERLAP_TOL <= min(pa):
                return False
    return True


def _distance(x: float, y: float, poly: list) -> float:
    """From a point to a convex polygon (0 inside)."""
    best, inside = math.inf, True
    for (ax, ay), (bx, by) in zip(poly, poly[1:] + poly[:1]):
        ex, ey = bx - ax, by - ay
        if ex * (y - ay) - ey * (x - ax) < 0:
            inside = False
        t = max(0.0, min(1.0, ((x - ax) * ex + (y - ay) * ey) / (ex * ex + ey * ey)))
        best = min(best, math.hypot(x - ax - t * ex, y - ay - t * ey))
    return 0.0 if inside else best


def load_scene(path: str | Path) -> Scene:
    """A scene file, read by the bounded YAML loader and checked (:func:`scene_from_dict`)."""
    doc = load_located(path, what="scene")
    return scene_from_dict(doc.plain() if doc is not None else None, str(path), doc)


def get_scene(name_or_file: str | Scene, seed: int = 0, model: ArmModel | None = None) -> Scene:
    """A named generator (``event1-l1`` ...) with ``seed``, or a YAML file path, or a Scene as is."""
    if isinstance(name_or_file, Scene):
        return name_or_file
    if name_or_file in GENERATORS:
        return generate(name_or_file, seed, model)
    path = Path(name_or_file)
    if path.suffix in (".yaml", ".yml") or path.exists():
        return load_scene(path)
    raise ArmbtError(f"unknown scene {name_or_file!r}: not a file and not one of {', '.join(GENERATORS)}")


# ---------------------------------------------------------------------------------------------
# Reachability and placement
# ---------------------------------------------------------------------------------------------
def reachable(model: ArmModel, x: float, y: float, z_top: float, edge: float, yaw: float = 0.0) -> bool:
    """The vertical grasp reaches the block's centre and a hover 100 mm above its top."""
    for z in (z_top - edge / 2, z_top + HOVER):
        if not ik(model, (x, y, z), [VERTICAL], block_yaw=yaw).valid.any():
            return False
    return True


def _footprint_radius(edge: float) -> float:
    return edge * math.sqrt(0.5)


def _box_distance(x: float, y: float, box) -> float:
    x0, x1, y0, y1 = box
    return math.hypot(max(x0 - x, 0.0, x - x1), max(y0 - y, 0.0, y - y1))


def _clear_of_base(x: float, y: float, r: float) -> bool:
    """A footprint of radius ``r`` at (x, y) clears the base and the gripper of the sleeping arm."""
    return (_box_distance(x, y, BASE_BOX) >= r + BASE_MARGIN
            and _box_distance(x, y, SLEEP_GRIPPER_BOX) >= r + SLEEP_MARGIN)


def _on_board(x: float, y: float, r: float) -> bool:
    return BOARD_X[0] + r <= x <= BOARD_X[1] - r and BOARD_Y[0] + r <= y <= BOARD_Y[1] - r


#: half the printed tag's width (tagStandard41h12: 55 mm with its quiet border) plus a margin
TAG_CLEARANCE = 0.0275 + 0.005


def _clear_of_tags(x: float, y: float, r: float) -> bool:
    """No footprint covers a board tag: calibration needs at least three of them in view."""
    return all(math.hypot(x - tx, y - ty) >= r + TAG_CLEARANCE for tx, ty in BOARD_TAGS.values())


@dataclass
class _Region:
    x: tuple[float, float]
    y: tuple[float, float]
    inside: float = 0.0  # keep footprints this far inside the region (tag box: fully inside)


POSITIVE = _Region(x=(-0.40, 0.40), y=(0.02, 0.40))
TAG_BOX = _Region(x=(-0.25, 0.25), y=(-0.025, 0.275), inside=1.0)


class _Placer:
    def __init__(self, rng: np.random.Generator, model: ArmModel, region: _Region):
        self.rng, self.model, self.region = rng, model, region
        self.piles: list[tuple[float, float, float]] = []  # (x, y, footprint radius)

    def place(self, radius: float, height: float, edge: float, yaw_of=None) -> tuple[float, float, float]:
        reg = self.region
        margin = radius * reg.inside
        for _ in range(2000):
            x = float(self.rng.uniform(reg.x[0] + margin, reg.x[1] - margin))
            y = float(self.rng.uniform(reg.y[0] + margin, reg.y[1] - margin))
            # the footprint must clear the half-plane line too when the region is a half-plane
            if reg.inside == 0.0 and y - radius < 0.0:
                continue
            yaw = float(self.rng.uniform(-math.pi / 4, math.pi / 4))
            if not (_on_board(x, y, radius) and _clear_of_base(x, y, radius) and _clear_of_tags(x, y, radius)):
                continue
            if any(math.hypot(x - px, y - py) < radius + pr + CLEARANCE for px, py, pr in self.piles):
                continue
            if edge > 0 and not reachable(self.model, x, y, height, edge, yaw):
                continue
            if edge == 0 and not ik(self.model, (x, y, height + HOVER), [VERTICAL]).valid.any():
                continue
            self.piles.append((x, y, radius))
            return x, y, yaw
        raise ArmbtError("could not place every object without overlap (too many for the region?)")


def _build(name: str, seed: int, model: ArmModel, region: _Region, blocks: list[tuple[str, str]],
           max_height: int = 1, stack_fraction: float = 0.0, distractors: tuple[str, ...] = ()) -> Scene:
    """Place ``blocks`` [(colour, size)] in piles of 1..max_height, bigger under smaller."""
    rng = np.random.default_rng([seed, sum(map(ord, name))])
    order = list(range(len(blocks)))
    rng.shuffle(order)
    # group into piles: each block starts a pile, or (with stack_fraction) joins an open pile
    piles: list[list[int]] = []
    for i in order:
        open_piles = [p for p in piles if len(p) < max_height]
        if open_piles and rng.random() < stack_fraction:
            open_piles[int(rng.integers(len(open_piles)))].append(i)
        else:
            piles.append([i])
    if max_height > 1 and stack_fraction > 0 and all(len(p) == 1 for p in piles) and len(piles) > 1:
        piles[0].append(piles.pop()[0])  # "possibly stacked": make sure at least one stack exists
    placer = _Placer(rng, model, region)
    scene = Scene(name=name, seed=seed)
    specs: dict[int, BlockSpec] = {}
    index_of: dict[int, int] = {}
    for pile in piles:
        pile.sort(key=lambda i: -SIZES[blocks[i][1]])  # larger at the bottom
        height = sum(SIZES[blocks[i][1]] for i in pile)
        base_edge = SIZES[blocks[pile[0]][1]]
        top_edge = SIZES[blocks[pile[-1]][1]]
        x, y, yaw = placer.place(_footprint_radius(base_edge), height, top_edge)
        below = None
        for i in pile:
            colour, size = blocks[i]
            spec = BlockSpec(colour=colour, size=size, x=x, y=y, yaw=yaw, on=below)
            index_of[i] = len(scene.blocks)
            scene.blocks.append(spec)
            specs[i] = spec
            below = index_of[i]
            yaw = yaw + float(rng.uniform(-0.1, 0.1))  # stacks are not perfectly aligned
    for kind in distractors:
        d = DistractorSpec(kind=kind, colour=str(rng.choice(COLOURS)))
        d.x, d.y, d.yaw = placer.place(d.radius, d.height, 0.0)
        scene.distractors.append(d)
    for b in scene.blocks:  # stacked blocks keep their own (slightly different) yaw; x, y follow the base
        if b.on is not None:
            b.x, b.y = scene.blocks[b.on].x, scene.blocks[b.on].y
    return scene


def _random_colours(rng_seed, n: int, name: str) -> list[str]:
    rng = np.random.default_rng([rng_seed, 7, sum(map(ord, name))])
    return [str(c) for c in rng.choice(COLOURS, size=n)]


def _event(name: str, seed: int, model: ArmModel) -> Scene:
    L, S = "large", "small"
    rgb3 = [("red", L), ("green", L), ("blue", L)]
    rainbow_l = [(c, L) for c in COLOURS]
    rainbow_s = [(c, S) for c in COLOURS]
    if name == "event1-l1":
        sc = _build(name, seed, model, POSITIVE, rgb3)
        rules = dict(region="positive", count=3, sizes={L: 3}, max_level=1)
    elif name == "event1-l2":
        cols = _random_colours(seed, 6, name)
        sc = _build(name, seed, model, POSITIVE, [(c, L if i < 3 else S) for i, c in enumerate(cols)])
        rules = dict(region="positive", count=6, sizes={L: 3, S: 3}, max_level=1)
    elif name == "event1-l3":
        cols = _random_colours(seed, 9, name)
        rng = np.random.default_rng([seed, 11])
        sizes = [L if rng.random() < 0.5 else S for _ in cols]
        sc = _build(name, seed, model, POSITIVE, list(zip(cols, sizes)), max_height=2, stack_fraction=0.3)
        rules = dict(region="positive", count=9, max_level=2)
    elif name == "event2-l1":
        sc = _build(name, seed, model, TAG_BOX, rgb3)
        rules = dict(region="tag_box", count=3, sizes={L: 3}, max_level=1)
    elif name in ("event2-l2", "event2-l3"):
        cols = _random_colours(seed, 6, name)
        stacked = name.endswith("l3")
        sc = _build(name, seed, model, TAG_BOX, [(c, L if i < 3 else S) for i, c in enumerate(cols)],
                    max_height=2 if stacked else 1, stack_fraction=0.35 if stacked else 0.0)
        rules = dict(region="tag_box", count=6, sizes={L: 3, S: 3}, max_level=2 if stacked else 1)
    elif name == "event3-l1" or name == "event4-l1":
        sc = _build(name, seed, model, POSITIVE, rainbow_l)
        rules = dict(region="positive", count=6, sizes={L: 6}, colours_each=1, max_level=1)
    elif name in ("event3-l2", "event4-l2"):
        sc = _build(name, seed, model, POSITIVE, rainbow_l + rainbow_s, max_height=4, stack_fraction=0.4)
        rules = dict(region="positive", count=12, sizes={L: 6, S: 6}, colours_each=2, max_level=4)
    elif name == "event3-l3":
        sc = _build(name, seed, model, POSITIVE, rainbow_l + rainbow_s, distractors=DISTRACTOR_KINDS)
        rules = dict(region="positive", count=12, sizes={L: 6, S: 6}, colours_each=2, max_level=1,
                     distractors=3)
    elif name == "bonus":
        rng = np.random.default_rng([seed, 99])
        region = _Region(x=(-0.10, 0.10), y=(0.15, 0.25))
        sc = _build(name, seed, model, region, [(str(rng.choice(COLOURS)), L)])
        # the next ones are handed in one at a time, each somewhere in the same area: 6 in all, the
        # tallest large stack a vertical place can still top (228 mm, see docs/events.md)
        for _ in range(BONUS_HANDIN):
            x, y, yaw = _Placer(rng, model, region).place(_footprint_radius(SIZES[L]), SIZES[L], SIZES[L])
            sc.handin.append(BlockSpec(colour=str(rng.choice(COLOURS)), size=L, x=x, y=y, yaw=yaw))
        rules = dict(region="positive", count=1, sizes={L: 1}, max_level=1, handin=BONUS_HANDIN)
    else:  # pragma: no cover - GENERATORS guards this
        raise ArmbtError(f"unknown scene generator {name!r}")
    sc.rules = rules
    return sc


GENERATORS = ("event1-l1", "event1-l2", "event1-l3", "event2-l1", "event2-l2", "event2-l3",
              "event3-l1", "event3-l2", "event3-l3", "event4-l1", "event4-l2", "bonus")


def generate(name: str, seed: int = 0, model: ArmModel | None = None) -> Scene:
    """The named event-level scene for ``seed`` (see the module docstring for the rules)."""
    if name not in GENERATORS:
        raise ArmbtError(f"unknown scene generator {name!r} (known: {', '.join(GENERATORS)})")
    return _event(name, int(seed), model or ArmModel.rx200())
