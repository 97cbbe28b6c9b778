"""The bonus, to the sky: the tallest stack of blocks handed in one at a time."""

from __future__ import annotations

import numpy as np

from ..world import COLOURS, SIZES, BlockSpec
from . import _scenes
from ._base import Entry, Event, Score, columns


def score(final, initial) -> Score:
    cols = columns(final)
    best = max(cols, key=len) if cols else []
    out = Score("bonus", len(best), len(initial), rules=[
        "score = number of blocks in the tallest stack; max = every block handed in, in one stack"])
    for i, b in enumerate(final):
        inb = i in best
        out.breakdown.append(Entry(i, "tallest_stack", 1 if inb else 0, 1,
                                   f"level {best.index(i) + 1} of the tallest stack" if inb
                                   else "not in the tallest stack", b.colour, b.size))
    out.rules.append(f"tallest stack: {len(best)} blocks, top at "
                     f"{1000 * (final[best[-1]].top if best else 0.0):.0f} mm")
    return out


def build(name: str, level: dict, seed: int, model):
    """One large block of a random colour in the hand-in area, then ``handin`` more, each somewhere in the
    same area, handed in one at a time during the run (the sim puts the next one down once its spot is
    clear). Colours and the hand-in spots come from their own stream, so the first block's place does not
    shift them."""
    rng = np.random.default_rng([seed, 99])
    region = _scenes.region_of(level["region"])
    large = SIZES["large"]
    scene = _scenes.build(name, seed, model, region, [(str(rng.choice(COLOURS)), "large")])
    for _ in range(int(level["handin"])):
        x, y, yaw = _scenes.Placer(rng, model, region).place(_scenes.footprint_radius(large), large, large)
        scene.handin.append(BlockSpec(colour=str(rng.choice(COLOURS)), size="large", x=x, y=y, yaw=yaw))
    scene.rules = dict(level.get("rules") or {})
    return scene


EVENT = Event.from_data(__file__, score, build)
#: blocks the bonus scene hands in after the first one
HANDIN = int(EVENT.levels["bonus"]["handin"])
