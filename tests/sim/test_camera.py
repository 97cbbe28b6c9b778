"""The overhead camera: intrinsics match the render, depth is metric, files round-trip, the CLI works."""

import json

import numpy as np
import pytest

from armbt.drivers.camera_info import (CameraInfo, depth_to_png16, png16_to_depth, read_camera_info,
                                       write_camera_info)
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
