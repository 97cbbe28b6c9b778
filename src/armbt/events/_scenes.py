"""Seeded scene generation: blocks placed at random in a region, every one reachable and clear.

An event's levels (its data file) say *what* is on the board -- which blocks, where they start, how high
they may be piled, which distractors -- and :func:`build_level` places them. Every generated block is
reachable by :func:`armbt.kinematics.ik` with the vertical grasp (psi = -90 deg) at its centre and 100 mm
above its top, no two footprints come closer than ``CLEARANCE`` (room for the open fingers), and nothing
overlaps the arm's base, the gripper of the arm in its start pose, or a tag. The same name and seed give
the same scene.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ArmbtError
from ..kinematics import ik
from ..model import ArmModel
from ..world import (
    COLOURS,
    SIZES,
    BlockSpec,
    DistractorSpec,
    Scene,
    board,
    box_distance,
    clear_of_base,
    clear_of_tags,
    on_board,
)

#: free gap between footprints (bounding circles) of separate piles, m
CLEARANCE = 0.020
#: the margin a generated footprint keeps from the arm's base (more than a slot's: nothing starts touching)
BASE_MARGIN = 0.03
#: how far a block keeps from where the folded arm reaches down in its start pose (the board's start_box)
SLEEP_MARGIN = 0.01
VERTICAL = -math.pi / 2
HOVER = 0.10


def hover(model: ArmModel) -> float:
    """How far above a block's top the vertical grasp must reach too: 100 mm, or the arm file's
    ``recipe: {approach_offset}`` when it is less (the SO-101 reaches down vertically only below 85 mm)."""
    return min(HOVER, float(model.recipe.get("approach_offset", HOVER)))


def reachable(model: ArmModel, x: float, y: float, z_top: float, edge: float, yaw: float = 0.0) -> bool:
    """The vertical grasp reaches the block's centre and a hover (:func:`hover`) above its top."""
    for z in (z_top - edge / 2, z_top + hover(model)):
        if not ik(model, (x, y, z), [VERTICAL], block_yaw=yaw).valid.any():
            return False
    return True


def footprint_radius(edge: float) -> float:
    return edge * math.sqrt(0.5)


def clear_of_start(x: float, y: float, r: float) -> bool:
    """A footprint of radius ``r`` at (x, y) clears the base and the gripper of the sleeping arm."""
    return clear_of_base(x, y, r, BASE_MARGIN) and box_distance(x, y, board().start_box) >= r + SLEEP_MARGIN


#: half the printed tag's width (tagStandard41h12: 55 mm with its quiet border) plus a margin
TAG_CLEARANCE = 0.0275 + 0.005


@dataclass
class Region:
    x: tuple[float, float]
    y: tuple[float, float]
    inside: float = 0.0  # keep footprints this far inside the region (tag box: fully inside)




class Placer:
    def __init__(self, rng: np.random.Generator, model: ArmModel, region: Region):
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
            if not (on_board(x, y, radius) and clear_of_start(x, y, radius)
                    and clear_of_tags(x, y, radius, TAG_CLEARANCE)):
                continue
            if any(math.hypot(x - px, y - py) < radius + pr + CLEARANCE for px, py, pr in self.piles):
                continue
            if edge > 0 and not reachable(self.model, x, y, height, edge, yaw):
                continue
            if edge == 0 and not ik(self.model, (x, y, height + hover(self.model)), [VERTICAL]).valid.any():
                continue
            self.piles.append((x, y, radius))
            return x, y, yaw
        raise NoRoom("could not place every object without overlap (too many for the region?)")


class NoRoom(ArmbtError):
    """A random placement left no room for the next object (the region is too small for them, or this
    draw put the first ones in the way)."""


#: fresh draws :func:`build` tries when a draw's placement gets stuck, before it gives up
REDRAWS = 20


def build(name: str, seed: int, model: ArmModel, region: Region, blocks: list[tuple[str, str]],
           max_height: int = 1, stack_fraction: float = 0.0, distractors: tuple[str, ...] = ()) -> Scene:
    """Place ``blocks`` [(colour, size)] in piles of 1..max_height, bigger under smaller. A draw whose random
    placement gets stuck (on a small arm's board a few first spots can leave no room for the rest) is drawn
    again from the seed and the attempt, so every seed gives a scene and the same scene every time."""
    for attempt in range(REDRAWS + 1):
        key = [seed, sum(map(ord, name))] + ([attempt] if attempt else [])
        try:
            return _draw(np.random.default_rng(key), name, seed, model, region, blocks, max_height,
                         stack_fraction, distractors)
        except NoRoom:
            if attempt == REDRAWS:
                raise


def _draw(rng, name, seed, model, region, blocks, max_height, stack_fraction, distractors) -> Scene:
    """One draw of :func:`build`'s scene from ``rng``."""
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
    placer = Placer(rng, model, region)
    scene = Scene(name=name, seed=seed)
    specs: dict[int, BlockSpec] = {}
    index_of: dict[int, int] = {}
    for pile in piles:
        pile.sort(key=lambda i: -SIZES[blocks[i][1]])  # larger at the bottom
        height = sum(SIZES[blocks[i][1]] for i in pile)
        base_edge = SIZES[blocks[pile[0]][1]]
        top_edge = SIZES[blocks[pile[-1]][1]]
        x, y, yaw = placer.place(footprint_radius(base_edge), height, top_edge)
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


def random_colours(rng_seed, n: int, name: str) -> list[str]:
    rng = np.random.default_rng([rng_seed, 7, sum(map(ord, name))])
    return [str(c) for c in rng.choice(COLOURS, size=n)]


def _regions() -> dict[str, Region]:
    """The start regions a level names, on the run's board: event 1's ``positive`` area and the tag box
    (footprints fully inside it)."""
    desk = board()
    (px0, px1, py0, py1), (tx0, tx1, ty0, ty1) = desk.positive, desk.tag_box
    return {"positive": Region(x=(px0, px1), y=(py0, py1)), "tag_box": Region(x=(tx0, tx1), y=(ty0, ty1), inside=1.0)}


def region_of(spec) -> Region:
    """A level's ``region``: a name (positive, tag_box) or {x: [lo, hi], y: [lo, hi]}."""
    if isinstance(spec, str):
        regions = _regions()
        if spec not in regions:
            raise ArmbtError(f"unknown start region {spec!r} (known: {', '.join(regions)})")
        return regions[spec]
    return Region(x=tuple(spec["x"]), y=tuple(spec["y"]), inside=float(spec.get("inside", 0.0)))


def build_level(name: str, level: dict, seed: int, model: ArmModel) -> Scene:
    """The scene a level's data describes, for ``seed``. Level keys:

    ``region`` (positive | tag_box | {x, y}); the blocks as ``blocks: [[colour, size], ...]`` or
    ``random_colours: [size, ...]`` (random ROYGBV colours, one per size) or ``random_colours: N`` with
    ``random_sizes: true`` (each block large or small at even odds); ``max_height`` and ``stack_fraction``
    (piles); ``distractors: [kind, ...]``; ``rules``: what the level promises (kept on the scene).
    """
    if "blocks" in level:
        blocks = [(str(c), str(s)) for c, s in level["blocks"]]
    else:
        spec = level["random_colours"]
        n = spec if isinstance(spec, int) else len(spec)
        cols = random_colours(seed, n, name)
        if level.get("random_sizes"):
            rng = np.random.default_rng([seed, 11])
            sizes = ["large" if rng.random() < 0.5 else "small" for _ in cols]
        else:
            sizes = [str(s) for s in spec]
        blocks = list(zip(cols, sizes))
    scene = build(name, seed, model, region_of(level["region"]), blocks,
                   max_height=int(level.get("max_height", 1)), stack_fraction=float(level.get("stack_fraction", 0.0)),
                   distractors=tuple(level.get("distractors", ())))
    scene.rules = dict(level.get("rules") or {})
    return scene
