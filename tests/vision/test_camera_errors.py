"""Vision under a real camera's errors, camera only: one case per error, each
ending in correct detections or a calibration failure that names a true reason -- never an empty
"all clear". Frames come from the twin's camera with exactly injected errors (a realism draw); the
full accuracy table over every level is ``benchmarks/vision.py --realism typical harsh``."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from armbt.vision.blocks import detect
from armbt.vision.calibration import CalibrationError, Extrinsics, calibrate

sys.path.insert(0, str(Path(__file__).parent))
import synth  # noqa: E402

SEEDS = (100, 101)  # two event1-l2 scenes


def _draw(focal=(1.0, 1.0), shift=(0.0, 0.0), noise_mm=0.0, holes=0.0, seed=7, profile=None):
    """Exactly these camera errors (``profile``: a profile's camera errors drawn from ``seed`` instead)."""
    from armbt.drivers.sim.realism import CameraErrors, RealismDraw, RealismProfile, get_profile

    if profile is not None:
        return get_profile(profile).draw(seed, 5)
    prof = RealismProfile(name="test", camera=CameraErrors(depth_noise_mm=noise_mm, depth_holes=holes))
    return RealismDraw(prof, np.zeros(5), np.array(focal), np.array(shift), np.ones(3), seed, 0)


def _frame(scene, seed, draw):
    """(rgb, depth, reported intrinsics, true camera centre, visible ground-truth blocks). Camera errors
    only: the arm and the blocks are the ideal twin's."""
    from armbt.drivers.sim import open_sim
    from armbt.drivers.sim.camera import CameraConfig, SimCamera

    backend = open_sim(scene, seed, camera=False)
    try:
        cam = SimCamera(backend.world, CameraConfig(seed=seed, realism=draw), backend.clock)
        rgb, depth = cam.render()
        truth = backend.world.ground_truth()["blocks"]
    finally:
        backend.close()
    visible = [b for b in truth if not any(o["level"] == b["level"] + 1 and np.hypot(
        *(np.array(o["position"][:2]) - b["position"][:2])) < 0.03 for o in truth)]
    return rgb, depth, cam.intrinsics, cam.world_from_camera[:3, 3], visible


def _assert_all_found(det, truth, tol=0.003):
    """Every visible block detected with its colour, size and level, within ``tol`` (3-D)."""
    assert det.unexplained == [] and len(det.blocks) == len(truth), (det.blocks, det.unexplained)
    for g in truth:
        b = min(det.blocks, key=lambda b: np.linalg.norm(b.position - g["position"]))
        assert (b.colour, b.size, b.level) == (g["colour"], g["size"], g["level"]), (b.to_json(), g)
        assert np.linalg.norm(b.position - g["position"]) < tol, (b.to_json(), g)


@pytest.mark.parametrize("seed", SEEDS)
def test_focal_and_principal_point_error(seed):
    """fx, fy x1.01 and cx, cy +4 px: the tags alone put the camera 10 mm low (every block would read
    as a distractor); the depth plane catches it and calibration refines the focal lengths."""
    rgb, depth, intr, eye, truth = _frame("event1-l2", seed, _draw((1.01, 1.01), (4.0, 4.0)))
    stale = calibrate(rgb, intr)  # no depth: what the tags alone say
    assert stale.translation[2] == pytest.approx(eye[2] - 0.0099, abs=0.0015)
    ext = calibrate(rgb, intr, depth=depth)
    assert ext.intrinsics.fx == pytest.approx(1.01 * intr.fx, rel=0.002)
    assert ext.intrinsics.fy == pytest.approx(1.01 * intr.fy, rel=0.002)
    assert ext.translation[2] == pytest.approx(eye[2], abs=0.001) and "refined" in ext.note
    _assert_all_found(detect(rgb, depth, intr, ext), truth)
    # with the stale pose the heights still come from the depth plane: right blocks, and a note why
    det = detect(rgb, depth, intr, stale)
    _assert_all_found(det, truth)
    assert any("nearer" in note for note in det.notes), det.notes
    # the refined intrinsics travel with the extrinsics file
    again = Extrinsics.from_dict(ext.to_dict())
    assert again.intrinsics == ext.intrinsics and again.depth_mismatch == pytest.approx(ext.depth_mismatch)


@pytest.mark.parametrize("seed", SEEDS)
def test_depth_noise_and_holes_at_edges(seed):
    """2 mm depth noise and zero depth at a fraction of the pixels along depth edges (0.27 % of the
    image): a pixel without a return must count as unknown, not higher, or every block reads 'occluded'."""
    rgb, depth, intr, _, truth = _frame("event1-l2", seed, _draw(noise_mm=2.0, holes=0.11))
    assert 0.0015 < np.mean(depth == 0) < 0.004
    ext = calibrate(rgb, intr, depth=depth)
    det = detect(rgb, depth, intr, ext)
    assert not [r for r in det.regions if r.get("rejected") == "occluded"]
    _assert_all_found(det, truth)


@pytest.mark.parametrize("scene, seed", [("event1-l2", 100), ("event4-l2", 101)])
def test_typical_camera(scene, seed):
    """The typical profile's camera errors (intrinsics, principal point, noise, holes, colour gain)."""
    rgb, depth, intr, _, truth = _frame(scene, seed, _draw(seed=seed, profile="typical"))
    ext = calibrate(rgb, intr, depth=depth)
    _assert_all_found(detect(rgb, depth, intr, ext), truth, tol=0.004)


@pytest.fixture(scope="module")
def synthetic():
    intr, R, t = synth.default_camera()
    blocks = [dict(colour="red", size=0.038, x=0.10, y=0.20, yaw=0.3),
              dict(colour="blue", size=0.025, x=-0.15, y=0.10, yaw=-0.5)]
    rgb, depth = synth.render(blocks, R, t, intr)
    return rgb, depth, intr


def test_foreground_vision_cannot_read_is_reported_not_dropped(synthetic, tmp_path):
    """A colour the table does not know (a gain error, a new block) is not 'nothing on the board'."""
    from armbt.vision.colours import load_colours

    rgb, depth, intr = synthetic
    table = tmp_path / "colours.yaml"
    table.write_text("colours:\n  blue: {hue: [[100, 130]]}\n")  # no red
    ext = calibrate(rgb, intr, depth=depth)
    det = detect(rgb, depth, intr, ext, load_colours(table))
    assert [b.colour for b in det.blocks] == ["blue"]
    assert len(det.unexplained) == 1
    red = det.unexplained[0]
    assert red.reason == "colour unknown" and red.colour is None
    assert np.hypot(red.position[0] - 0.10, red.position[1] - 0.20) < 0.01  # where the red block is
    assert red.to_json()["area_mm2"] > 0.8 * 38 * 38  # its top face at least
    clean = detect(rgb, depth, intr, ext)
    assert len(clean.blocks) == 2 and clean.unexplained == []


def test_calibration_fails_with_the_reason(synthetic):
    from armbt.world import BOARD_TAGS

    rgb, depth, intr = synthetic
    moved = dict(BOARD_TAGS)
    moved[3] = (BOARD_TAGS[3][0] + 0.02, BOARD_TAGS[3][1])  # the layout says tag 3 is 20 mm elsewhere
    with pytest.raises(CalibrationError, match=r"do not fit one camera: .* tag 3 does not fit the others"):
        calibrate(rgb, intr, tags=moved)
    with pytest.raises(CalibrationError, match="no board plane"):
        calibrate(rgb, intr, depth=np.zeros_like(depth))  # a depth stream with no returns
    with pytest.raises(CalibrationError, match=r"disagree by .* after refining the focal length by 2\d\.\d %"):
        calibrate(rgb, intr, depth=depth * 1.25)  # depth scale wrong by 25 %: no camera is that far off


def test_calibrate_cli_checks_against_depth(tmp_path, synthetic, capsys):
    import cv2

    from armbt.cli import main
    from armbt.drivers.camera_info import CameraInfo, depth_to_png16, write_camera_info

    rgb, depth, intr = synthetic
    cam = tmp_path / "cam.yaml"
    write_camera_info(cam, CameraInfo(intr))
    cv2.imwrite(str(tmp_path / "rgb.png"), rgb[:, :, ::-1])
    cv2.imwrite(str(tmp_path / "depth.png"), depth_to_png16(depth, 0.001))
    cv2.imwrite(str(tmp_path / "far.png"), depth_to_png16(depth * 1.25, 0.001))
    files = ["--image", str(tmp_path / "rgb.png"), "--camera-info", str(cam)]
    assert main(["calibrate", *files, "--depth", str(tmp_path / "depth.png")]) == 0
    assert "tags and depth agree" in capsys.readouterr().out
    assert main(["calibrate", *files, "--depth", str(tmp_path / "far.png")]) == 1
    err = capsys.readouterr().err
    assert "disagree" in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err


def _look_with_the_arm_over_a_block(tmp_path, steps: str):
    """Run ``steps`` (YAML sequence items) in event1-l1 seed 0 with the arm hovering 30 mm over its first block:
    (summary, blackboard, that block, how far the arm ends from its park pose in rad)."""
    import math

    from armbt.bt import RunContext, Runner, build, load_tree
    from armbt.bt.skill import Blackboard
    from armbt.drivers.sim import open_sim
    from armbt.kinematics import solve

    tree = tmp_path / "look.yaml"
    tree.write_text("root:\n  sequence:\n" + steps)
    backend = open_sim("event1-l1", 0)
    try:
        block = backend.world.blocks()[0]
        backend.world.set_joint_positions(solve(backend.arm.model, np.array(block.position) + [0.015, 0, 0.03],
                                                psis=-math.pi / 2))
        context = RunContext(backend=backend, blackboard=Blackboard())
        summary = Runner(build(load_tree(str(tree)), context), context, handle_sigint=False).run()
        parked = float(np.abs(backend.arm.joint_positions() - backend.arm.model.pose("park")).max())
    finally:
        backend.close()
    return summary, context.blackboard, block, parked


@pytest.mark.parametrize("park", [False, True])
def test_detect_skill_reports_what_it_cannot_explain(tmp_path, park):
    """The arm hovering over a block hides part of it: detect without parking cannot measure it and
    says so on the blackboard (``unexplained``) instead of reporting one block fewer; parked, the
    block is back."""
    flag = str(park).lower()
    summary, board, block, _ = _look_with_the_arm_over_a_block(
        tmp_path, f"    - calibrate: {{park: {flag}}}\n    - detect: {{park: {flag}}}\n")
    assert summary["status"] == "SUCCESS"
    colours = sorted(b["colour"] for b in board["blocks"])
    if park:
        assert colours == ["blue", "green", "red"] and board["unexplained"] == []
    else:
        assert colours == ["green", "red"]
        assert [(u["colour"], u["reason"]) for u in board["unexplained"]] == [("blue", "occluded")]
        assert np.hypot(*(np.array(board["unexplained"][0]["position"][:2]) - block.position[:2])) < 0.02


def test_board_plane_heights_do_not_depend_on_the_intrinsics(synthetic):
    """The plane is fitted in pixel coordinates: a block's height above it is the same whatever
    intrinsics the camera reports, where the tag pose's would move by 10 mm per 1 % of fx."""
    from dataclasses import replace

    from armbt.vision.plane import fit_board_plane

    rgb, depth, intr = synthetic
    rng = np.random.default_rng(3)
    noisy = (depth + rng.normal(0, 0.005, depth.shape)).astype(np.float32)
    noisy[rng.random(depth.shape) < 0.01] = 0  # holes: unknown, not used
    plane = fit_board_plane(noisy, np.ones(depth.shape, bool))
    assert plane.sigma == pytest.approx(0.005, rel=0.1)
    ext = calibrate(rgb, intr)
    u, v = np.round(ext.project([[0.10, 0.20, 0.038]], intr)[0]).astype(int)  # the red block's top centre
    for k in (intr, replace(intr, fx=intr.fx * 1.02, fy=intr.fy * 0.99, cx=intr.cx + 5, cy=intr.cy - 5)):
        scale, h = plane.height_scale(k, np.array([v]), np.array([u]))
        assert float(depth[v, u] * scale[0, 0] + h) == pytest.approx(0.038, abs=0.0005)


def _row_of_pairs(x0, y0, gap=0.011):
    """Two large yellow blocks side by side and two small red ones in front, ``gap`` apart (event1-l3's rows)."""
    from armbt.drivers.sim.scenes import scene_from_dict

    row2 = y0 + 0.019 + gap + 0.0125
    return scene_from_dict({"blocks": [
        {"colour": "yellow", "size": "large", "x": x0, "y": y0},
        {"colour": "yellow", "size": "large", "x": x0 + 0.038 + gap, "y": y0},
        {"colour": "red", "size": "small", "x": x0, "y": row2},
        {"colour": "red", "size": "small", "x": x0 + 0.025 + gap, "y": row2}]})


@pytest.mark.parametrize("x0, y0, seed", [(-0.30, 0.10, 0), (-0.30, 0.10, 1), (-0.30, 0.40, 0), (0.10, 0.40, 2)])
def test_blocks_side_by_side_are_each_found_under_typical_errors(x0, y0, seed):
    """Same-colour neighbours 11 mm apart: one colour component (their facing sides join them), measured as
    one it is an 87 x 36 mm distractor; a small block beside a large one can read as 'occluded' by the large
    one's top edge (13 mm higher, not resting on it); and a shaded strip of a block's side as a 4 mm wide
    distractor. Each block found, nothing else reported."""
    rgb, depth, intr, _, truth = _frame(_row_of_pairs(x0, y0), seed, _draw(profile="typical", seed=seed))
    det = detect(rgb, depth, intr, calibrate(rgb, intr, depth=depth))
    _assert_all_found(det, truth)
    assert det.distractors == [], [d.to_json() for d in det.distractors]


def test_the_markers_board_plane_is_fitted_along_the_rays():
    """Depth noise is along each pixel's ray: the board plane around the calibration marker fitted in depth
    puts a point 0.1 m above the board at 0.1 m on average (a total-least-squares plane tilted with the noise
    and read it 1.2 mm low), for a ring seen obliquely at typical noise (8 mm at 1 m)."""
    from armbt.vision.marker import _plane_along_rays

    rng = np.random.default_rng(0)
    errors = []
    for _ in range(200):
        angle, radius = rng.uniform(0, 2 * np.pi, 2000), rng.uniform(0.033, 0.05, 2000)
        ring = np.stack([0.3 + radius * np.cos(angle), 0.2 + radius * np.sin(angle), np.ones(2000)], axis=1)
        depth = 1.0 + rng.standard_normal(2000) * 0.003 * (1.0 / 0.6) ** 2
        normal, offset = _plane_along_rays(ring * depth[:, None])  # the board z = 1 m, noisy along the rays
        assert normal[2] < 0  # towards the camera
        errors.append(np.array([0.27, 0.18, 0.9]) @ normal - offset - 0.1)  # on the ring's ray, 0.1 m up
    assert abs(np.mean(errors)) < 0.0001 and np.std(errors) < 0.0005


def test_the_arm_calibration_refines_a_focal_error_the_tags_alone_let_pass():
    """fx 0.25 % off moves the tag pose's board by less than the 3 mm that calls for a refinement, and the
    marker 0.1-0.2 m above the board by a fraction of a millimetre: ``refine_focal`` (the arm calibration's)
    refines it anyway; the default keeps the camera's own."""
    rgb, depth, intr, _, _ = _frame("event1-l1", 100, _draw((0.9975, 1.0)))
    assert calibrate(rgb, intr, depth=depth).intrinsics is None
    refined = calibrate(rgb, intr, depth=depth, refine_focal=True).intrinsics
    assert refined.fx == pytest.approx(0.9975 * intr.fx, rel=0.0005)
    assert refined.fy == pytest.approx(intr.fy, rel=0.0005)


def test_the_arms_own_base_is_not_unexplained_foreground():
    """Harsh camera errors, event1-l2 seed 6, the arm parked: a colour gain draw under which the arm's dark
    base, 104 mm high, reads as a 57 x 52 mm blue region, "occluded" -- unexplained foreground, on which every
    goal check would fail. No block stands over the base: not unexplained,
    and every block is still found."""
    from armbt.drivers.sim import open_sim
    from armbt.drivers.sim.camera import CameraConfig, SimCamera

    backend = open_sim("event1-l2", 6, camera=False)
    try:
        backend.world.set_joint_positions(backend.arm.model.pose("park"))
        cam = SimCamera(backend.world, CameraConfig(seed=6, realism=_draw(profile="harsh", seed=6)), backend.clock)
        rgb, depth = cam.render()
        truth = backend.world.ground_truth()["blocks"]
    finally:
        backend.close()
    det = detect(rgb, depth, cam.intrinsics, calibrate(rgb, cam.intrinsics, depth=depth))
    assert det.unexplained == [] and det.distractors == [], [u.to_json() for u in det.unexplained]
    assert sorted((b.colour, b.size) for b in det.blocks) == sorted((b["colour"], b["size"]) for b in truth)


@pytest.mark.parametrize("scene, seed, xy", [
    ("event1-l2", 0, (-0.180, 0.243)), ("event2-l2", 4, (0.076, 0.249)), ("event3-l3", 0, (-0.122, 0.256))])
def test_a_small_cube_with_depth_holes_along_its_outline_is_still_a_cube(scene, seed, xy):
    """Harsh depth holes lie along a face's outline; filled from the board beside them they cut the face's edge
    short, and the small cube would read under-filled or round (a distractor: the block lost). A hole beside the
    face is the face's, and roundness is judged on the colour outline, which holes do not touch."""
    rgb, depth, intr, _, truth = _frame(scene, seed, _draw(profile="harsh", seed=seed))
    det = detect(rgb, depth, intr, calibrate(rgb, intr, depth=depth))
    g = min(truth, key=lambda b: np.hypot(*(np.array(b["position"][:2]) - xy)))
    assert np.count_nonzero(depth == 0) > 0 and np.hypot(*(np.array(g["position"][:2]) - xy)) < 0.002
    near = [b for b in det.blocks if np.linalg.norm(b.position - g["position"]) < 0.005]
    assert [(b.colour, b.size) for b in near] == [(g["colour"], g["size"])], [d.reason for d in det.distractors]


@pytest.mark.parametrize("seed", (45, 24))
def test_the_cylinder_reads_round_whatever_depth_holes_do_to_its_face(seed):
    """The 40 mm cylinder is about the large cube's size, so only its roundness tells them apart. Holes kept
    as the face's grow its face into its rectangle's corners (seed 45: a corner test reads it as a cube); its
    far colour outline still lies on a circle."""
    from armbt.drivers.sim import open_sim

    rgb, depth, intr, _, _ = _frame("event3-l3", seed, _draw(profile="harsh", seed=seed))
    backend = open_sim("event3-l3", seed, camera=False)
    try:
        cylinders = [d for d in backend.world.ground_truth()["distractors"] if d.get("kind") == "cylinder"]
    finally:
        backend.close()
    det = detect(rgb, depth, intr, calibrate(rgb, intr, depth=depth))
    assert cylinders
    for c in cylinders:
        xy = np.array(c["position"][:2])
        assert not [b.to_json() for b in det.blocks if np.hypot(*(b.position[:2] - xy)) < 0.02]
        assert any("round" in d.reason for d in det.distractors if np.hypot(*(d.position[:2] - xy)) < 0.02)


def test_a_square_outline_is_not_round_and_a_circle_is():
    """far_outline_residual on exact outlines: a disc's points lie on their fitted circle, a square's corners
    1.41 times as far out as its sides' middles do not."""
    from armbt.vision.faces import far_outline_residual, looks_round

    g = np.mgrid[-20:20.5:0.5, -20:20.5:0.5].reshape(2, -1).T / 1000.0
    square, disc = g, g[np.hypot(g[:, 0], g[:, 1]) <= 0.02]
    for foot in ((0.0, 0.0), (0.0, -0.5)):  # under the camera: the whole outline; far from it: the far side
        assert looks_round(far_outline_residual(disc, np.zeros(2), np.array(foot), 0.02))
        assert not looks_round(far_outline_residual(square, np.zeros(2), np.array(foot), 0.02))


def test_a_look_from_aside_that_leaves_foreground_unexplained_is_taken_again_from_park(tmp_path):
    """detect looks from where the arm is when the arm hides none of the blocks it knows of -- here none yet,
    the arm hovering over a block: that look cannot measure the block, so detect parks and looks again, and
    the block is back (a block just placed, read "occluded" beside the arm, would leave the next plan nothing
    to pair its partner with)."""
    import math

    summary, board, _, parked = _look_with_the_arm_over_a_block(tmp_path, "    - calibrate: {park: false}\n"
                                                                            "    - detect: {}\n")
    assert summary["status"] == "SUCCESS"
    assert sorted(b["colour"] for b in board["blocks"]) == ["blue", "green", "red"] and board["unexplained"] == []
    assert parked < math.radians(1.0)
