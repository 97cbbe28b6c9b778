"""The painter process: it renders the twin's frames from the poses grabbed at each instant, as the
dataset camera renders them in the run's own process, also after bodies came onto the board."""

from __future__ import annotations

import pickle
from types import SimpleNamespace

import numpy as np
import pytest

pytest.importorskip("av")

from armbt.dataset import painter as painting  # noqa: E402
from armbt.dataset.recorder import _SimGrabber  # noqa: E402
from armbt.dataset.video import read_frames  # noqa: E402

pytestmark = pytest.mark.sim


def test_the_painter_renders_what_the_dataset_camera_renders_also_after_a_block_arrives(tmp_path):
    from armbt.drivers import open_backend

    backend = open_backend("sim", scene="event1-l1", seed=0)
    grabber = _SimGrabber(backend, (160, 120))
    painter = painting.painter()
    key = "observation.images.overhead"
    paths = {key: tmp_path / "colour.mp4", key + "_depth": tmp_path / "depth.mp4"}
    painter.start(grabber.developer(), list(paths), paths, (160, 120), 10)
    here = []  # the same frames rendered in this process, by the camera the painter has a copy of
    for step in range(3):
        if step == 2:  # a block put on the board between two frames (a disturbance does this)
            backend.world.add_block("red", "large", 0.0, 0.15)
        grabbed = grabber.grab(painter)
        painter.frame(grabbed)
        poses = painting.unpacked_poses(grabbed)
        snapshot = grabber.raster.snapshot()  # (nothing moved since the grab: the same poses)
        assert poses.keys() == snapshot.keys() and all(
            np.array_equal(poses[k][0], snapshot[k][0]) and np.array_equal(poses[k][1], snapshot[k][1]) for k in poses)
        here.append(grabber.camera.render(poses, painted=True))
    result = painter.end()
    assert result["frames"] == {key: 3, key + "_depth": 3} and len(result["histograms"][key]) == 3
    decoded = [f for _, f in read_frames(paths[key])]
    depth = [f for _, f in read_frames(paths[key + "_depth"])]
    for (rgb, metres), colour, grey in zip(here, decoded, depth):
        assert np.abs(colour.astype(int) - rgb).mean() < 4.0  # (H.264's losses at quantiser 30)
        assert np.abs(grey[..., 0].astype(int) - painting.depth_levels(metres)).mean() < 3.0
    # the block shows in the painter's last frame, where the camera renders it
    changed = np.abs(here[2][0].astype(int) - here[1][0]).max(axis=2) > 60
    assert changed.sum() > 20
    assert np.abs(decoded[2].astype(int) - decoded[1]).max(axis=2)[changed].mean() > 40


def test_a_painter_failure_is_raised_at_the_episodes_end(tmp_path):
    painter = painting.painter()
    painter.start(pickle.dumps(SimpleNamespace()), ["observation.images.overhead"],
                  {"observation.images.overhead": tmp_path / "x.mp4"}, (64, 48), 10)
    painter.frame(None)
    with pytest.raises(RuntimeError, match="painter failed"):
        painter.end()
    # and the painter serves the next episode
    painter.start(pickle.dumps(painting.Resize((64, 48))), ["observation.images.overhead"],
                  {"observation.images.overhead": tmp_path / "y.mp4"}, (64, 48), 10)
    painter.frame((np.zeros((96, 128, 3), np.uint8), None))
    assert painter.end()["frames"] == {"observation.images.overhead": 1}


def test_a_hardware_cameras_frames_are_resized_by_the_painter(tmp_path):
    """A camera that is not the twin's: the recorder sends its frames, the painter writes them at the
    dataset's size, colour and depth."""
    from armbt.dataset.recorder import _CameraGrabber

    rgb = np.zeros((96, 128, 3), np.uint8)
    rgb[:, 64:] = (200, 40, 10)  # the right half red
    depth = np.full((96, 128), 0.9, np.float32)
    depth[:48] = 0.0  # the top half: no return
    camera = SimpleNamespace(capture=lambda: SimpleNamespace(rgb=rgb, depth=depth))
    grabber = _CameraGrabber(SimpleNamespace(camera=camera), (64, 48))
    key = "observation.images.overhead"
    paths = {key: tmp_path / "colour.mp4", key + "_depth": tmp_path / "depth.mp4"}
    painter = painting.painter()
    painter.start(grabber.developer(), list(paths), paths, (64, 48), 10)
    for _ in range(2):
        painter.frame(grabber.grab(painter))
    assert painter.end()["frames"] == {key: 2, key + "_depth": 2}
    colour = [f for _, f in read_frames(paths[key])]
    grey = [f for _, f in read_frames(paths[key + "_depth"])]
    assert colour[0].shape == grey[0].shape == (48, 64, 3)
    assert np.abs(colour[0][24, 48].astype(int) - (200, 40, 10)).max() < 12 and colour[0][24, 8].max() < 12
    assert grey[0][8, 32].max() < 4 and abs(int(grey[0][40, 32, 0]) - int(painting.depth_levels(depth)[90, 64])) < 4
