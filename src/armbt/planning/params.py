"""Every tunable constant of the motion recipes, and the two strategies' defaults.

Strategies
    ``seed`` -- §V literally. Pickup: ``rotate`` (waist only, toward the block), ``hover`` 300 mm above
    the board over the block, ``approach`` 100 mm back along the first psi in -90..0 deg whose grasp,
    approach and straight line between are reachable (psi = -90: straight above; else the seed's
    staging point), ``descend`` (straight), ``grasp`` (close), ``lift`` (straight back), ``retreat`` to
    the hover point, ``over_base``. Place: ``rotate``, ``hover``, ``approach`` (vertical, else
    horizontal), ``descend``, ``release`` (open), ``retreat``, ``over_base``.

    ``adaptive`` -- the seed's conclusion: the same grasp/place geometry, but only the hops the scene
    needs. It first tries to go from where the arm is straight to the approach point (no rotate, no
    300 mm hover), then via a hop at the lowest height of ``transit_heights`` that clears everything,
    and never returns over the base between pick and place. Its approach point is 50 mm out instead
    of 100 mm, and neither waypoints nor gripper actions settle (the executor waits for the fingers).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

from ..errors import ArmbtError
from ..kinematics import DEFAULT_PSIS

HALF_PI = 0.5 * math.pi
VERTICAL = -HALF_PI
STRATEGIES = ("seed", "adaptive")


@dataclass(frozen=True)
class RecipeParams:
    """Every tunable constant of the recipes (metres, radians, seconds)."""

    hover_height: float = 0.30  # seed: 300 mm above the board
    hover_psis: tuple[float, ...] = DEFAULT_PSIS
    pick_psis: tuple[float, ...] = DEFAULT_PSIS  # seed: from -pi/2 toward 0
    place_psis: tuple[float, ...] = (VERTICAL, 0.0)  # seed: vertical or horizontal only
    approach_offset: float = 0.10  # seed: 100 mm back along psi
    min_approach_offset: float = 0.03  # shrink toward this when the nominal one is out of reach
    grasp_depth_fraction: float = 0.5  # grasp point = top - fraction * height
    min_grasp_z: float = 0.010
    release_gap: float = 0.004  # block bottom above its support at release
    #: how far a new layer may sit from the top block below it, towards its stack's spot (layout.stack_slot): more
    #: than one place's landing offset, or the offsets add up layer by layer
    recentre: float = 0.004
    over_base_radius: float = 0.12
    over_base_height: float = 0.25
    settle_gripper: float = 0.30
    settle_waypoint: float = 0.10
    line_samples: int = 6
    path_samples: int = 24
    transit_heights: tuple[float, ...] = (0.10, 0.14, 0.18, 0.22, 0.26, 0.30)
    # clearance model
    check_clearance: bool = True
    clearance: float = 0.010
    board_tolerance: float = 0.003  # a point may touch the board this deep (the grasped block rests on it)
    side_margin: float = 0.004
    link_radius: float = 0.020
    gripper_radius: float = 0.015
    gripper_bar_back: float = 0.039  # bar centre behind the gripper point along the gripper axis
    gripper_half_width: float = 0.045
    finger_beyond: float = 0.008
    finger_half_thickness: float = 0.004
    finger_half_width: float = 0.005  # pad points at 0 and +-5 mm (radius 4 mm) cover 18 of the pads' 20 mm width
    finger_open_half: float = 0.037
    #: a one-jaw gripper's body behind its jaws as a box in the gripper frame, (x min, x max, back min, back max,
    #: z half) m: x the closing axis, back along the approach axis behind the gripper point, z across; sampled by
    #: the clearance model beside the bar's points. Empty: the bar alone (the Interbotix gripper)
    gripper_body: tuple[float, ...] = ()
    # duration estimate (not used for planning)
    gripper_time: float = 0.4


SEED = RecipeParams()
ADAPTIVE = RecipeParams(approach_offset=0.05, settle_waypoint=0.0, settle_gripper=0.0)


def params_for(strategy: str, params: RecipeParams | dict | None = None, model=None) -> RecipeParams:
    """The strategy's constants, changed by the arm file's ``recipe:`` (``model.recipe``, when a model is
    given), then by ``params`` (a tree's; a :class:`RecipeParams` is taken as it is)."""
    if strategy not in STRATEGIES:
        raise ValueError(f"unknown planning strategy {strategy!r} (known: {', '.join(STRATEGIES)})")
    if isinstance(params, RecipeParams):
        return params
    base = SEED if strategy == "seed" else ADAPTIVE
    recipe = dict(getattr(model, "recipe", None) or {})
    if recipe:
        known = {f.name for f in fields(RecipeParams)}
        unknown = sorted(set(recipe) - known)
        if unknown:
            raise ArmbtError(f"arm model {model.name!r}: recipe has no constant {unknown[0]!r}")
        base = replace(base, **recipe)
    if params is None:
        return base
    return replace(base, **dict(params))

