"""Colour-only block detection (``detect(rgb, None, ...)``) on twin frames with the depth dropped:
blocks on the board at their size class's height, a stack's top at its level where the camera tells levels
apart, other stacks flagged ``uncertain``."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from armbt.vision.blocks import detect, detect_blocks
from armbt.vision.calibration import calibrate
from armbt.vision.detection import SeenBlock
from armbt.vision.faces import fold_yaw


def _frame(scene: str, seed: int):
    from armbt.drivers.sim import open_sim

    backend = open_sim(scene, seed)
    try:
        frame = backend.camera.capture()
        truth = backend.world.ground_truth()
    finally:
        backend.world.close()
    return frame, truth


def _visible(truth):
    """Top faces the camera can see: blocks with nothing on them."""
    blocks = truth["blocks"]
    return [
        b
        for b in blocks
        if not any(
            o["level"] == b["level"] + 1
            and np.hypot(o["position"][0] - b["position"][0], o["position"][1] - b["position"][1]) < 0.03
            for o in blocks
        )
    ]


def _match(truth_blocks, found, radius=0.02):
    pairs, used = [], set()
    for g in truth_blocks:
        p = np.array(g["position"][:2])
        d = [np.hypot(*(b.position[:2] - p)) if i not in used else np.inf for i, b in enumerate(found)]
        if d and min(d) < radius:
            i = int(np.argmin(d))
            used.add(i)
            pairs.append((g, found[i], d[i]))
        else:
            pairs.append((g, None, None))
    return pairs


@pytest.fixture(scope="module")
def flat_frames():
    return [_frame(scene, seed) for scene in ("event1-l1", "event1-l2") for seed in range(3)]


def test_unstacked_scenes_colour_only(flat_frames):
    errors, yaw_errors = [], []
    for frame, truth in flat_frames:
        ext = calibrate(frame.rgb, frame.intrinsics)
        det = detect(frame.rgb, None, frame.intrinsics, ext)
        assert det.distractors == []
        assert len(det.blocks) == len(truth["blocks"])
        for g, b, d in _match(truth["blocks"], det.blocks):
            assert b is not None, f"missed {g}"
            assert (b.colour, b.size, b.level) == (g["colour"], g["size"], 0)
            assert not b.uncertain, b
            assert b.position[2] == pytest.approx(g["position"][2], abs=0.001)  # the assumed height is the true one
            errors.append(d * 1000)
            yaw_errors.append(abs(math.degrees(fold_yaw(b.yaw - g["yaw"]))))
    assert np.median(errors) <= 5.0, errors
    assert max(errors) <= 8.0, errors
    assert np.median(yaw_errors) <= 3.0, yaw_errors


def test_detect_blocks_and_json_shape(flat_frames):
    frame, truth = flat_frames[0]
    ext = calibrate(frame.rgb, frame.intrinsics)
    blocks = detect_blocks(frame.rgb, None, frame.intrinsics, ext)
    assert len(blocks) == len(truth["blocks"])
    for b in blocks:
        assert set(b.to_json()) == set(truth["blocks"][0])  # the `armbt scene --json` shape
    b = SeenBlock("red", "large", np.zeros(3), 0.0, 0, 0.3, np.zeros((0, 2), np.int32), uncertain=True)
    assert b.to_json()["uncertain"] is True


def _read_or_flagged(truth, det):
    """(stacked tops read at their level, stacked tops left on the board flagged, matched); asserts that no
    block reads at a level it does not stand at"""
    tops = [b for b in _visible(truth) if b["level"] > 0]
    read = flagged = found = 0
    matched = set()
    for g, b, _ in _match(tops, det.blocks, radius=0.03):
        if b is None:
            continue  # e.g. hidden by the arm
        matched.add(id(b))
        found += 1
        assert b.level in (0, g["level"]), (g, b)  # never higher (or lower) than it stands
        read += b.level == g["level"] and not b.uncertain
        flagged += b.level == 0 and b.uncertain
    assert all(b.level == 0 for b in det.blocks if id(b) not in matched), det.blocks
    return read, flagged, found


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_a_stacks_top_is_read_at_its_level_or_flagged_uncertain(seed):
    frame, truth = _frame("event1-l3", seed)
    assert [b for b in _visible(truth) if b["level"] > 0], "event1-l3 has stacks"
    ext = calibrate(frame.rgb, frame.intrinsics)
    det = detect(frame.rgb, None, frame.intrinsics, ext)
    read, flagged, found = _read_or_flagged(truth, det)
    assert read + flagged >= 1
    # cubes on the board with nothing on or under them stay certain and accurate
    singles = [
        g for g in _visible(truth)
        if g["level"] == 0 and not any(o is not g and np.hypot(o["position"][0] - g["position"][0],
                                                              o["position"][1] - g["position"][1]) < 0.06
                                       for o in truth["blocks"])
    ]
    for g, b, d in _match(singles, det.blocks):
        if b is not None:
            assert (b.colour, b.size) == (g["colour"], g["size"]) and d < 0.005


def test_most_stacks_read_or_flagged_over_seeds():
    found = known = 0
    for seed in range(4, 8):
        frame, truth = _frame("event1-l3", seed)
        ext = calibrate(frame.rgb, frame.intrinsics)
        read, flagged, n = _read_or_flagged(truth, detect(frame.rgb, None, frame.intrinsics, ext))
        found += n
        known += read + flagged
    assert found and known / found >= 0.75, (known, found)


def test_cli_detect_without_depth(tmp_path, capsys):
    from armbt.cli import main

    img, info = tmp_path / "rgb.png", tmp_path / "cam.yaml"
    assert main(["scene", "event1-l2", "--seed", "1", "--image", str(img), "--camera-info", str(info)]) == 0
    capsys.readouterr()
    assert main(["detect", "--image", str(img), "--camera-info", str(info), "--json"]) == 0
    out = capsys.readouterr()
    assert "colour-only" in out.err
    data = json.loads(out.out)
    assert len(data["blocks"]) == 6 and all(b["level"] == 0 for b in data["blocks"])


def test_detect_skill_without_depth(tmp_path):
    from armbt.bt import run_tree
    from armbt.drivers.base import Frame
    from armbt.drivers.sim import open_sim

    class ColourOnly:  # the twin's camera with the depth dropped, like a webcam
        def __init__(self, camera):
            self.camera, self.intrinsics = camera, camera.intrinsics

        def capture(self):
            f = self.camera.capture()
            return Frame(rgb=f.rgb, depth=None, intrinsics=f.intrinsics, timestamp=f.timestamp)

        def close(self):
            pass

    tree = tmp_path / "look.yaml"
    tree.write_text("tree: look\nroot:\n  sequence:\n    - calibrate: {}\n    - detect: {}\n")
    backend = open_sim("event1-l2", 2)
    try:
        truth = backend.world.ground_truth()
        backend.camera = ColourOnly(backend.camera)
        summary = run_tree(str(tree), backend, handle_sigint=False)
    finally:
        backend.world.close()
    assert summary["status"] == "SUCCESS", summary  # before: "detect needs a depth image"
    assert truth["blocks"]


SO101_STACKS = """scene: so101-stacks
blocks:
  - {colour: red, size: large, x: -0.11, y: 0.08}
  - {colour: green, size: large, on: 0}
  - {colour: blue, size: large, on: 1}
  - {colour: yellow, size: large, x: 0.11, y: 0.17}
  - {colour: violet, size: large, on: 3}
  - {colour: orange, size: large, x: 0.09, y: 0.09}
  - {colour: blue, size: small, x: -0.06, y: 0.19}
  - {colour: red, size: small, on: 6}
  - {colour: yellow, size: small, x: 0.0, y: 0.13}
"""


def _so101_look(tmp_path, text, pose="park"):
    from armbt.drivers.sim import camera_config, open_sim
    from armbt.model import ArmModel
    from armbt.world import use_board

    so = ArmModel.named("so101")
    path = tmp_path / "stacks.yaml"
    path.write_text(text)
    empty = open_sim(None, 0, model=so, camera=camera_config(so))  # the tags in view (the stacks hide them)
    try:
        first = empty.camera.capture()
        ext = calibrate(first.rgb, first.intrinsics)
    finally:
        empty.close()
    backend = open_sim(str(path), 0, model=so, camera=camera_config(so))
    try:
        backend.world.set_joint_positions(np.array(so.named_poses[pose]))
        frame = backend.camera.capture()
        truth = backend.world.ground_truth()
        assert frame.depth is None
        det = detect(frame.rgb, None, frame.intrinsics, ext)
    finally:
        backend.close()
        use_board(None)
    return {(g["colour"], g["size"], g["level"]): (b, d) for g, b, d in _match(_visible(truth), det.blocks, 0.03)}


def test_the_so101_webcam_reads_stack_tops_at_their_level(tmp_path):
    # 700 mm under the SO-101's webcam a 38 mm cube looks 2.3 mm bigger a level up: its face's size tells the
    # level; a 25 mm one 1 mm, but 125 mm from the camera's foot point the cube under it shows a side 4.5 mm
    # deep: the stack's outline tells it
    pairs = _so101_look(tmp_path, SO101_STACKS)
    for key in [("blue", "large", 2), ("violet", "large", 1), ("orange", "large", 0), ("yellow", "small", 0),
                ("red", "small", 1)]:
        b, d = pairs[key]
        assert b is not None, key
        assert (b.colour, b.size, b.level) == key and not b.uncertain, (key, b)
        assert b.position[2] == pytest.approx((key[2] + 1) * (0.038 if key[1] == "large" else 0.025), abs=1e-6)
        assert d < 0.004, (key, d)


SO101_TAG_STACKS = """scene: so101-tag-stacks
blocks:
  - {colour: red, size: small, x: -0.16, y: 0.01, yaw: 0.3}
  - {colour: orange, size: small, on: 0}
  - {colour: yellow, size: small, on: 1}
  - {colour: green, size: small, x: 0.16, y: 0.23, yaw: -0.2}
  - {colour: blue, size: small, on: 3}
  - {colour: violet, size: small, x: 0.16, y: 0.01}
  - {colour: red, size: large, x: -0.16, y: 0.23}
  - {colour: green, size: large, on: 6}
  - {colour: orange, size: large, on: 7}
  - {colour: blue, size: small, x: 0.03, y: 0.11}
  - {colour: violet, size: small, on: 9}
"""


def test_small_stacks_on_the_so101_tags_are_read_at_their_level_and_one_under_the_camera_is_flagged(tmp_path):
    # event 2's stacks stand on the tags, 175-220 mm from the webcam's foot point: each level a band ~6 mm
    # deep; 40 mm from it the sides are under 2 mm: level 0, uncertain, never read higher than it stands
    pairs = _so101_look(tmp_path, SO101_TAG_STACKS)
    for key in [("yellow", "small", 2), ("blue", "small", 1), ("violet", "small", 0), ("orange", "large", 2)]:
        b, d = pairs[key]
        assert b is not None and (b.colour, b.size, b.level) == key and not b.uncertain, (key, b)
        assert d < 0.004, (key, d)
    b, _ = pairs[("violet", "small", 1)]
    assert b is not None and b.level == 0 and b.uncertain


SO101_ONE_COLOUR_STACKS = """scene: so101-one-colour-stacks
blocks:
  - {colour: violet, size: small, x: 0.162, y: 0.232, yaw: 0.2}
  - {colour: violet, size: small, on: 0}
  - {colour: green, size: small, x: -0.16, y: 0.01}
  - {colour: green, size: small, on: 2}
  - {colour: green, size: small, on: 3}
  - {colour: red, size: large, x: 0.16, y: 0.01}
  - {colour: red, size: large, on: 5}
"""


def test_a_stack_of_one_colour_is_read_at_its_level_not_as_one_tall_or_hidden_block(tmp_path):
    # one colour all the way down: the region is the whole stack's outline, a long hexagon no cube on the
    # board makes (a 3-high small stack's top face is about a large cube's size on the board's plane)
    pairs = _so101_look(tmp_path, SO101_ONE_COLOUR_STACKS)
    for key in [("violet", "small", 1), ("green", "small", 2), ("red", "large", 1)]:
        b, d = pairs[key]
        assert b is not None and (b.colour, b.size, b.level) == key and not b.uncertain, (key, b)
        assert d < 0.004, (key, d)


def _so101_typical_look(where: dict, seed: int = 2):
    """The SO-101 webcam's colour-only read of event2-l2 (``seed``) under typical realism, each block of ``where``
    ((colour, size) -> (x, y, top z, yaw), or a list of them for the blocks of that colour and size in the
    scene's order) set there, the arm parked."""
    from armbt.drivers.sim import open_sim
    from armbt.model import ArmModel
    from armbt.world import use_board

    so = ArmModel.named("so101")
    backend = open_sim("event2-l2", seed, model=so, realism="typical")
    poses = {k: iter(v if isinstance(v, list) else [v]) for k, v in where.items()}
    try:
        first = backend.camera.capture()
        ext = calibrate(first.rgb, first.intrinsics)
        w = backend.world
        for body, colour, size, edge in w.blocks_meta:
            if (colour, size) in poses:
                x, y, top, yaw = next(poses[(colour, size)])
                w.p.resetBasePositionAndOrientation(body, [x, y, top - edge / 2],
                                                    w.p.getQuaternionFromEuler([0, 0, yaw]),
                                                    physicsClientId=w.client)
        w.set_joint_positions(np.array(so.named_poses["park"]))
        frame = backend.camera.capture()
        assert frame.depth is None
        return detect(frame.rgb, None, frame.intrinsics, ext)
    finally:
        backend.close()
        use_board(None)


def test_a_two_high_stack_near_the_boards_far_edge_reads_at_its_level():
    # on tag 3 the orange top's image (and its sides) reach the board's outline; cut there, the region fits a
    # smaller face, which reads a level higher than the stack stands
    det = _so101_typical_look({("green", "large"): (0.163, 0.2337, 0.0383, -0.6528),
                               ("orange", "large"): (0.1672, 0.2376, 0.0764, -0.6514)})
    top = [b for b in det.blocks if b.colour == "orange" and b.size == "large"]
    assert len(top) == 1 and top[0].level == 1 and top[0].position[2] == pytest.approx(0.076)
    fits = next(r["fit_mm"] for r in det.regions if r["colour"] == "orange" and r["z_top"] > 0.05)
    assert max(abs(e - 38.0) for e in fits["large@1"]) < max(abs(e - 38.0) for e in fits["large@2"])


def test_a_three_high_stack_whose_top_projects_past_the_boards_far_edge_is_read():
    # a 114 mm top on tag 3, 6 mm and 6 deg off the cube under it: its image reaches past the board's outline
    det = _so101_typical_look({("green", "large"): (0.163, 0.2334, 0.0383, -0.6535),
                               ("orange", "large"): (0.1672, 0.2373, 0.0764, -0.6504),
                               ("red", "large"): (0.1723, 0.2401, 0.1145, -0.7627)})
    top = [b for b in det.blocks if b.colour == "red"]
    assert len(top) == 1 and (top[0].size, top[0].level) == ("large", 2)
    assert top[0].position[:2] == pytest.approx([0.1723, 0.2401], abs=0.004)


def test_a_two_high_stack_whose_region_turns_from_its_top_face_reads_at_its_level():
    # a two-high small stack on tag 3 under typical realism: the bounding rectangle of its region (the top face
    # and both cubes' sides, the top 2 mm off the cube under it) is turned ~9 deg from the top face, and at the
    # region's own yaw no stack's outline fits; touching the tag's black the region was dropped as occluded
    det = _so101_typical_look({("yellow", "small"): [(0.162155, 0.232965, 0.024898, -0.623293),
                                                     (0.164224, 0.233866, 0.049765, -0.627823)]}, seed=13)
    top = [b for b in det.blocks if b.colour == "yellow"]
    assert len(top) == 1 and (top[0].size, top[0].level) == ("small", 1), top
    assert top[0].position[:2] == pytest.approx([0.164224, 0.233866], abs=0.004)
