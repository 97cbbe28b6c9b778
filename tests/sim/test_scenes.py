"""Scene generators obey the event rules over 50 seeds; scene files load; ground truth matches the spec."""

import math

import pytest

from armbt.drivers.sim import scenes as sc
from armbt.errors import ArmbtError
from armbt.model import ArmModel

MODEL = ArmModel.rx200()
SEEDS = range(50)


#: the generators' rules from docs/domain.md / docs/scenes.md, written out here (not read from the generator):
#: block count, per-size counts, colours, how high a pile may be, the start region, distractors
RGB = ["blue", "green", "red"]
RULES = {
    "event1-l1": dict(region="positive", count=3, sizes={"large": 3}, colours=RGB, high=1),
    "event1-l2": dict(region="positive", count=6, sizes={"large": 3, "small": 3}, high=1),
    "event1-l3": dict(region="positive", count=9, high=2),
    "event2-l1": dict(region="tag_box", count=3, sizes={"large": 3}, colours=RGB, high=1),
    "event2-l2": dict(region="tag_box", count=6, sizes={"large": 3, "small": 3}, high=1),
    "event2-l3": dict(region="tag_box", count=6, sizes={"large": 3, "small": 3}, high=2),
    "event3-l1": dict(region="positive", count=6, sizes={"large": 6}, roygbv_per_size=True, high=1),
    "event3-l2": dict(region="positive", count=12, sizes={"large": 6, "small": 6}, roygbv_per_size=True, high=4),
    "event3-l3": dict(region="positive", count=12, sizes={"large": 6, "small": 6}, roygbv_per_size=True, high=1,
                      distractors={"cylinder", "arch", "semicircle"}),
    "event4-l1": dict(region="positive", count=6, sizes={"large": 6}, roygbv_per_size=True, high=1),
    "event4-l2": dict(region="positive", count=12, sizes={"large": 6, "small": 6}, roygbv_per_size=True, high=4),
    "bonus": dict(region="positive", count=1, sizes={"large": 1}, high=1),
}
ROYGBV = ["red", "orange", "yellow", "green", "blue", "violet"]
EDGE = {"large": 0.038, "small": 0.025}
BOARD = (-0.50, 0.50, -0.175, 0.475)
BASE = (-0.1245, 0.1245, -0.0515, 0.0515)  # the base box, 249 x 103 mm, centred on the origin
TAG_BOX = (-0.25, 0.25, -0.025, 0.275)


def _inside(box, x, y, r):
    return box[0] <= x - r and x + r <= box[1] and box[2] <= y - r and y + r <= box[3]


def _gap_to_box(box, x, y):
    return math.hypot(max(box[0] - x, 0.0, x - box[1]), max(box[2] - y, 0.0, y - box[3]))


def _vertical_reach(x, y, z):
    from armbt.kinematics import ik

    return bool(ik(MODEL, (x, y, z), [-math.pi / 2]).valid.any())


def test_the_rules_table_names_every_competition_level():
    from armbt import events

    competition = {lvl for name in ("event1", "event2", "event3", "event4", "bonus") for lvl in events.get(name).levels}
    assert set(RULES) == competition and competition <= set(sc.GENERATORS)


@pytest.mark.parametrize("name", sorted(RULES))
def test_generator_obeys_the_event_rules(name):
    rule = RULES[name]
    for seed in SEEDS:
        scene = sc.generate(name, seed, MODEL)
        blocks = scene.blocks
        assert len(blocks) == rule["count"], (name, seed)
        for size, n in rule.get("sizes", {}).items():
            assert sum(b.size == size for b in blocks) == n, (name, seed)
        assert all(b.colour in ROYGBV and b.size in EDGE for b in blocks)
        if "colours" in rule:
            assert sorted(b.colour for b in blocks) == rule["colours"]
        if rule.get("roygbv_per_size"):
            for size in rule["sizes"]:
                assert sorted(b.colour for b in blocks if b.size == size) == sorted(ROYGBV), (name, seed)
        assert {d.kind for d in scene.distractors} == rule.get("distractors", set())
        # piles from the geometry: a block's (x, y, bottom z); on top of another when it sits on its top face
        resolved = scene.resolved()
        xyz = [(x, y, z) for x, y, z, _lvl in resolved]
        below = {}
        for i, (b, (x, y, z)) in enumerate(zip(blocks, xyz)):
            if z > 1e-6:
                j = next(j for j, (o, (ox, oy, oz)) in enumerate(zip(blocks, xyz))
                         if abs(oz + EDGE[o.size] - z) < 1e-6 and math.hypot(ox - x, oy - y) < 0.5 * EDGE[o.size])
                assert EDGE[blocks[j].size] >= EDGE[b.size], (name, seed)  # bigger never on smaller
                below[i] = j
        for i in range(len(blocks)):
            height, k = 1, i
            while k in below:
                height, k = height + 1, below[k]
            assert height <= rule["high"], (name, seed)
        # every pile's footprint circle on the board, in the start region, 20 mm clear of the base and the others
        piles = [(x, y, EDGE[b.size] / math.sqrt(2)) for i, (b, (x, y, z)) in enumerate(zip(blocks, xyz))
                 if i not in below]
        for x, y, r in piles:
            if rule["region"] == "positive":
                assert y - r > 0.0, (name, seed, x, y)
            else:
                assert _inside(TAG_BOX, x, y, r), (name, seed, x, y)
        piles += [(d.x, d.y, d.radius) for d in scene.distractors]
        for i, (xi, yi, ri) in enumerate(piles):
            assert _inside(BOARD, xi, yi, ri) and _gap_to_box(BASE, xi, yi) >= ri, (name, seed)
            for xj, yj, rj in piles[i + 1:]:
                assert math.hypot(xi - xj, yi - yj) >= ri + rj + 0.020 - 1e-9, (name, seed)
        # the top of every pile: the vertical grasp reaches its centre and 100 mm above its top
        tops = [i for i in range(len(blocks)) if i not in below.values()]
        for i in tops:
            x, y, z = xyz[i]
            e = EDGE[blocks[i].size]
            assert _vertical_reach(x, y, z + e / 2) and _vertical_reach(x, y, z + e + 0.1), (name, seed, x, y)


def test_generators_are_seeded():
    a = sc.generate("event3-l2", 7).to_dict()
    assert a == sc.generate("event3-l2", 7).to_dict()
    assert a != sc.generate("event3-l2", 8).to_dict()


def test_possibly_stacked_levels_do_stack():
    assert any(max(lvl for *_r, lvl in sc.generate("event1-l3", s).resolved()) == 2 for s in range(10))
    assert any(max(lvl for *_r, lvl in sc.generate("event4-l2", s).resolved()) >= 3 for s in range(10))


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
    from armbt.drivers.sim.scenes import generate, scene_from_dict
    from armbt.events.bonus import HANDIN as BONUS_HANDIN

    scene = generate("bonus", 3)
    assert len(scene.blocks) == 1 and len(scene.handin) == BONUS_HANDIN
    assert all(b.size == "large" and -0.1 <= b.x <= 0.1 and 0.15 <= b.y <= 0.25 for b in scene.handin)
    again = scene_from_dict(scene.to_dict())
    assert [(b.colour, round(b.x, 5)) for b in again.handin] == [(b.colour, round(b.x, 5)) for b in scene.handin]


@pytest.mark.sim
def test_no_block_touches_the_arm_in_its_start_pose(sim):
    # a stack generated against the sleeping gripper is a contact before the first move (seed 11's scene has
    # a stack beside it)
    for seed in range(12):
        backend = sim("event1-l3", seed, camera=False)
        backend.clock.advance(0.2)
        assert not backend.world.blocks_touching_arm(), seed
        backend.close()


def test_a_draw_with_no_room_left_is_drawn_again_and_every_seed_gives_its_scene():
    # on the SO-101's small board, seed 48's first draw of event2-l2 leaves no room for its last block
    from armbt import events
    from armbt.events import _scenes
    from armbt.world import use_board

    so101 = ArmModel.named("so101")
    ev = events.get("event2")
    use_board(so101.board)
    try:
        scene = ev.scene("event2-l2", 48, so101)
        assert len(scene.blocks) == 6 and scene == ev.scene("event2-l2", 48, so101)
        redraws = _scenes.REDRAWS
        _scenes.REDRAWS = 0  # the first draw only
        try:
            with pytest.raises(_scenes.NoRoom):
                ev.scene("event2-l2", 48, so101)
            first = [ev.scene("event2-l2", seed, so101) for seed in range(5)]
        finally:
            _scenes.REDRAWS = redraws
        # a seed whose first draw fits is that draw, as it always was
        assert first == [ev.scene("event2-l2", seed, so101) for seed in range(5)]
    finally:
        use_board(None)
