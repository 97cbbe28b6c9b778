"""The overhead camera: intrinsics match the render, depth is metric, files round-trip, the CLI works."""

import json

import numpy as np
import pytest

from armbt.drivers.camera_info import CameraInfo, depth_to_png16, png16_to_depth, read_camera_info, write_camera_info
from armbt.drivers.sim.scenes import RGB, scene_from_dict

pytestmark = pytest.mark.sim

SCENE = {"blocks": [{"colour": "red", "size": "large", "x": 0.20, "y": 0.30},
                    {"colour": "blue", "size": "small", "x": -0.25, "y": 0.05},
                    {"colour": "green", "size": "large", "x": 0.0, "y": 0.25},
                    {"colour": "yellow", "size": "small", "on": 2}]}


@pytest.mark.parametrize("size", [(640, 360), (1280, 720)])
def test_projected_top_faces_land_on_their_colour_and_depth(sim, size):
    backend = sim(scene_from_dict(SCENE), width=size[0], height=size[1])
    cam = backend.camera
    frame = cam.capture()
    k = frame.intrinsics
    assert (k.width, k.height) == size
    assert k.fx == pytest.approx(900 * size[1] / 720) and k.cx == size[0] / 2 and k.cy == size[1] / 2 - 1
    assert frame.rgb.shape == (size[1], size[0], 3) and frame.depth.dtype == np.float32
    for block in backend.world.blocks():
        if block.colour == "green":  # covered by the yellow one
            continue
        u, v = cam.project([block.position])[0]
        # centroid of the top face: the pixels shaded like the one under the projection (a flat face
        # renders in one colour; the side faces are darker)
        top = frame.rgb[int(round(v)), int(round(u))].astype(float)
        hue = np.array(RGB[block.colour], dtype=float)
        assert np.argmax(top) == np.argmax(hue)
        r = int(0.03 * k.fx)
        y0, x0 = int(v) - r, int(u) - r
        patch = frame.rgb[y0:y0 + 2 * r, x0:x0 + 2 * r].astype(float)
        mask = np.abs(patch - top).max(axis=2) <= 6
        ys, xs = np.nonzero(mask)
        assert len(xs) > 20
        assert abs(xs.mean() + x0 - u) < 1.0 and abs(ys.mean() + y0 - v) < 1.0, (block.colour, u, v)
        # depth at the top face = camera height - top z
        z_cam = cam.world_from_camera[2, 3] - block.position[2]
        assert frame.depth[int(round(v)), int(round(u))] == pytest.approx(z_cam, abs=0.002)
    assert frame.timestamp == backend.clock.now()


def test_depth_png_and_camera_info_round_trip(tmp_path, sim):
    backend = sim(None, width=320, height=180, depth_noise=0.001)
    frame = backend.camera.capture()
    raw = depth_to_png16(frame.depth)
    assert raw.dtype == np.uint16
    assert np.allclose(png16_to_depth(raw), frame.depth, atol=0.0006)
    info = backend.camera.info()
    write_camera_info(tmp_path / "cam.yaml", info)
    back = read_camera_info(tmp_path / "cam.yaml")
    assert back.intrinsics == info.intrinsics and back.depth_scale == 0.001
    assert np.allclose(back.world_from_camera, info.world_from_camera)
    assert isinstance(CameraInfo.from_dict({"width": 2, "height": 2, "fx": 1, "fy": 1, "cx": 1, "cy": 1}), CameraInfo)


def test_scene_command_json_and_files(tmp_path, capsys):
    import cv2

    from armbt.cli import main

    files = [tmp_path / "rgb.png", tmp_path / "depth.png", tmp_path / "cam.yaml"]
    assert main(["scene", "event1-l2", "--seed", "3", "--json", "--width", "320", "--height", "180",
                 "--image", str(files[0]), "--depth", str(files[1]), "--camera-info", str(files[2])]) == 0
    truth = json.loads(capsys.readouterr().out)
    assert len(truth["blocks"]) == 6 and truth["distractors"] == []
    assert set(truth["blocks"][0]) == {"colour", "size", "position", "yaw", "level"}
    depth = cv2.imread(str(files[1]), cv2.IMREAD_UNCHANGED)
    assert depth.dtype == np.uint16 and depth.shape == (180, 320) and 900 < np.median(depth) < 1100
    assert read_camera_info(files[2]).intrinsics.width == 320
    assert main(["scene", "no-such-scene"]) == 1


# --- realism: camera errors below the Camera interface ---------------------------------------------

def _draw(focal=(1.0, 1.0), shift=(0.0, 0.0), gains=(1.0, 1.0, 1.0), noise_mm=0.0, holes=0.0, seed=5):
    """A realism draw with exactly these camera errors (a profile draws them at random)."""
    from armbt.drivers.sim.realism import CameraErrors, RealismDraw, RealismProfile

    profile = RealismProfile(name="test", camera=CameraErrors(depth_noise_mm=noise_mm, depth_holes=holes))
    return RealismDraw(profile, np.zeros(5), np.array(focal), np.array(shift), np.array(gains), seed, 0)


def _camera(backend, draw):
    from armbt.drivers.sim.camera import CameraConfig, SimCamera

    return SimCamera(backend.world, CameraConfig(realism=draw), backend.clock)


def test_a_draw_without_errors_renders_as_ideal(sim):
    backend = sim(scene_from_dict(SCENE))
    rgb, depth = backend.camera.render()
    rgb2, depth2 = _camera(backend, _draw()).render()
    assert np.array_equal(rgb, rgb2) and np.array_equal(depth, depth2)


@pytest.mark.parametrize("renderer", ["opencv", "tiny"])
def test_renders_with_the_true_intrinsics_and_reports_the_nominal_ones(sim, renderer):
    from armbt.drivers.sim.camera import CameraConfig, SimCamera

    backend = sim(scene_from_dict(SCENE))
    nominal = backend.camera.intrinsics
    cam = SimCamera(backend.world, CameraConfig(realism=_draw((1.02, 0.99), (6.0, -4.0)), renderer=renderer))
    assert cam.intrinsics == nominal and cam.info().intrinsics == nominal and cam.capture().intrinsics == nominal
    k = cam.true_intrinsics
    assert (k.fx, k.fy, k.cx, k.cy) == pytest.approx(
        (nominal.fx * 1.02, nominal.fy * 0.99, nominal.cx + 6, nominal.cy - 4)
    )
    rgb, _ = cam.render()
    T = np.linalg.inv(cam.world_from_camera)
    for block in backend.world.blocks():
        if block.colour == "green":  # covered by the yellow one
            continue
        pc = T[:3, :3] @ block.position + T[:3, 3]
        true_uv = np.array([k.fx * pc[0] / pc[2] + k.cx, k.fy * pc[1] / pc[2] + k.cy])
        said_uv = np.array([nominal.fx * pc[0] / pc[2] + nominal.cx, nominal.fy * pc[1] / pc[2] + nominal.cy])
        assert np.linalg.norm(true_uv - said_uv) > 5  # the error is visible at this block ...
        r = int(0.008 * k.fx)  # ... and its top face's colour is where the true intrinsics put it
        u, v = np.round(true_uv).astype(int)
        patch = rgb[v - r : v + r + 1, u - r : u + r + 1].reshape(-1, 3).astype(int)
        assert np.all(np.argmax(patch, axis=1) == np.argmax(RGB[block.colour])), block.colour


def test_depth_holes_only_near_depth_edges(sim):
    from armbt.drivers.sim.camera import CameraErrorModel

    backend = sim(scene_from_dict(SCENE))
    _, clean = backend.camera.render()
    _, depth = _camera(backend, _draw(holes=0.3)).render()
    near = CameraErrorModel.near_edges(clean)
    holes = (depth == 0) & (clean > 0)
    assert holes.any() and not (holes & ~near).any()
    assert np.mean(holes[near]) == pytest.approx(0.3, abs=0.03)
    assert np.array_equal(depth[~holes], clean[~holes])  # no noise asked for: the rest is untouched


def test_depth_noise_grows_with_distance_squared_and_repeats_per_seed(sim):
    backend = sim(scene_from_dict(SCENE))
    _, clean = backend.camera.render()
    cam = _camera(backend, _draw(noise_mm=2.0))
    _, first = cam.render()
    _, second = cam.render()
    _, again = _camera(backend, _draw(noise_mm=2.0)).render()
    board = np.abs(clean - 1.0) < 1e-4  # the board top, 1.0 m from the camera
    sigma = float(np.std((first - clean)[board]))
    assert sigma == pytest.approx(0.002 * (1.0 / 0.6) ** 2, rel=0.05)
    assert np.array_equal(first, again)  # same seed, same frame number: same noise
    assert not np.array_equal(first, second)  # a new frame, new noise


def test_colour_gain_per_channel(sim):
    backend = sim(scene_from_dict(SCENE))
    rgb, _ = backend.camera.render()
    gained, _ = _camera(backend, _draw(gains=(1.1, 0.9, 1.0))).render()
    board = np.all(rgb == rgb[100, 640], axis=2)  # the plain board (y = 0.44 m), far from tags and blocks
    assert board.sum() > 1000
    before, after = rgb[board][0].astype(float), gained[board][0].astype(float)
    assert after == pytest.approx(np.minimum(np.round(before * [1.1, 0.9, 1.0]), 255), abs=1)


def test_colour_gain_rounds_and_clips_every_level():
    """The lookup table against the product it stands for, on every 8-bit level of each channel."""
    from armbt.drivers.sim.camera import CameraErrorModel

    levels = np.repeat(np.arange(256, dtype=np.uint8)[:, None, None], 3, axis=2)  # (256, 1, 3)
    gains = (1.13, 0.87, 1.0)
    gained = CameraErrorModel.apply_gains(levels, np.array(gains))
    for c, g in enumerate(gains):
        assert gained[:, 0, c].tolist() == [min(255, int(np.rint(np.float32(v) * np.float32(g)))) for v in range(256)]
    assert gained[255, 0, 0] == 255 and gained[255, 0, 1] == round(255 * 0.87)
