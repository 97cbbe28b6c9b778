"""Scene generators obey the event rules over 50 seeds; scene files load; ground truth matches the spec."""

import math

import numpy as np
import pytest

from armbt.drivers.sim import scenes as sc
from armbt.errors import ArmbtError
from armbt.model import ArmModel

MODEL = ArmModel.rx200()
SEEDS = range(50)


def _in_region(scene, x, y, r):
    region = scene.rules["region"]
    if region == "positive":
        return y - r > 0.0
    x0, x1, y0, y1 = -0.25, 0.25, -0.025, 0.275
    return x0 <= x - r and x + r <= x1 and y0 <= y - r and y + r <= y1


@pytest.mark.parametrize("name", sc.GENERATORS)
def test_generator_obeys_the_event_rules(name):
    for seed in SEEDS:
        scene = sc.generate(name, seed, MODEL)
        rules = scene.rules
        assert len(scene.blocks) == rules["count"], (name, seed)
        for size, n in rules.get("sizes", {}).items():
            assert sum(b.size == size for b in scene.blocks) == n, (name, seed)
        assert all(b.colour in sc.COLOURS for b in scene.blocks)
        if name.endswith("-l1") and name[5] in "12":
            assert sorted(b.colour for b in scene.blocks) == ["blue", "green", "red"]
        if "colours_each" in rules:
            for c in sc.COLOURS:
                assert sum(b.colour == c for b in scene.blocks) == rules["colours_each"], (name, seed)
        resolved = scene.resolved()
        assert max(lvl for *_x, lvl in resolved) <= rules["max_level"], (name, seed)
        assert len(scene.distractors) == rules.get("distractors", 0)
        # bigger never on smaller; every pile footprint inside the region, on the board, apart from the others
        piles = []
        for b, (x, y, z, lvl) in zip(scene.blocks, resolved):
            if b.on is not None:
                assert scene.blocks[b.on].edge >= b.edge
                continue
            r = b.edge / math.sqrt(2)
            assert _in_region(scene, x, y, r), (name, seed, x, y)
            piles.append((x, y, r))
        piles += [(d.x, d.y, d.radius) for d in scene.distractors]
        for i, (xi, yi, ri) in enumerate(piles):
            assert sc._on_board(xi, yi, ri) and sc._clear_of_base(xi, yi, ri)
            for xj, yj, rj in piles[i + 1:]:
                assert math.hypot(xi - xj, yi - yj) >= ri + rj + sc.CLEARANCE - 1e-9, (name, seed)
        # the top of every pile is reachable with the vertical grasp, at its centre and 100 mm above
        tops = {}
        for i, (b, (x, y, z, lvl)) in enumerate(zip(scene.blocks, resolved)):
            tops[(round(x, 9), round(y, 9))] = (z + b.edge, b.edge, b.yaw)
        for (x, y), (z_top, edge, yaw) in tops.items():
            assert sc.reachable(MODEL, x, y, z_top, edge, yaw), (name, seed, x, y)


def test_generators_are_seeded():
    a = sc.generate("event3-l2", 7).to_dict()
    assert a == sc.generate("event3-l2", 7).to_dict()
    assert a != sc.generate("event3-l2", 8).to_dict()


def test_possibly_stacked_levels_do_stack():
    assert any(max(l for *_r, l in sc.generate("event1-l3", s).resolved()) == 2 for s in range(10))
    assert any(max(l for *_r, l in sc.generate("event4-l2", s).resolved()) >= 3 for s in range(10))


def test_scene_file_round_trip(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(
        "scene: mine\n"
        "blocks:\n"
        "  - {colour: red, size: large, x: '250 mm', y: '10 cm', yaw: '30 deg'}\n"
        "  - {colour: blue, size: small, on: 0}\n"
        "distractors:\n"
        "  - {kind: arch, x: -0.3, y: 0.2}\n")
    scene = sc.load_scene(path)
    assert scene.name == "mine"
    assert scene.blocks[0].x == pytest.approx(0.25) and scene.blocks[0].y == pytest.approx(0.10)
    assert scene.blocks[0].yaw == pytest.approx(math.radians(30))
    assert scene.resolved()[1] == pytest.approx((0.25, 0.10, 0.038, 2))
    scene.save(tmp_path / "t.yaml")
    again = sc.load_scene(tmp_path / "t.yaml")
    assert again.to_dict() == scene.to_dict()


@pytest.mark.parametrize("text, message", [
    ("blocks: [{colour: teal, size: large, x: 0, y: 0.2}]", "colour 'teal'"),
    ("blocks: [{colour: red, size: huge, x: 0, y: 0.2}]", "size 'huge'"),
    ("blocks: [{colour: red, x: 0}]", "needs x and y"),
    ("blocks: [{colour: red, on: 0}]", "not a valid support"),
    ("blocks: [{colour: red, x: '3 deg', y: 0}]", "is a angle"),
    ("bricks: []", "unknown scene key"),
])
def test_bad_scene_files_say_why(tmp_path, text, message):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ArmbtError, match=message):
        sc.load_scene(path)


def test_bonus_hands_blocks_in_one_at_a_time():
    from armbt.drivers.sim.scenes import BONUS_HANDIN, generate, scene_from_dict

    scene = generate("bonus", 3)
    assert len(scene.blocks) == 1 and len(scene.handin) == BONUS_HANDIN
    assert all(b.size == "large" and -0.1 <= b.x <= 0.1 and 0.15 <= b.y <= 0.25 for b in scene.handin)
    again = scene_from_dict(scene.to_dict())
    assert [(b.colour, round(b.x, 5)) for b in again.handin] == [(b.colour, round(b.x, 5)) for b in scene.handin]


@pytest.mark.sim
def test_no_block_touches_the_arm_in_its_start_pose(sim):
    # event1-l3 seed 11 once stood a stack against the sleeping gripper: a contact before the first move
    for seed in range(12):
        backend = sim("event1-l3", seed, camera=False)
        backend.clock.advance(0.2)
        assert not backend.world.blocks_touching_arm(), seed
        backend.close()
