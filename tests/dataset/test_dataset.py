"""Runs recorded as a LeRobotDataset v3.0, read back by an independent reader (tests/dataset/lerobot_reader.py)."""

from __future__ import annotations

import filecmp
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("av")
pytest.importorskip("pyarrow")

from lerobot_reader import Dataset  # noqa: E402

from armbt.dataset.episodes import EpisodeJob, record_many  # noqa: E402
from armbt.trials.run import run_trial  # noqa: E402

HERE = Path(__file__).parent
WAVE = str(HERE / "wave.yaml")
pytestmark = pytest.mark.sim


def _jobs(out, seeds, **kw):
    options = dict(fps=10, size=(64, 48), task="Wave the arm from home to park and back.")
    options.update(kw)
    return [EpisodeJob(WAVE, "event1-l1", seed, str(out), **options) for seed in seeds]


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    out = tmp_path_factory.mktemp("ds") / "wave"
    appended, interrupted, errors = record_many(_jobs(out, range(3)), workers=1)
    assert (appended, interrupted, errors) == (3, False, [])
    return out


def test_the_layout_is_what_lerobot_reads(recorded):
    ds = Dataset(recorded)
    info = ds.info
    assert info["codebase_version"] == "v3.0" and info["fps"] == 10 and info["robot_type"] == "rx200"
    assert info["total_episodes"] == len(ds.episodes) == 3
    assert info["total_frames"] == ds.frames.num_rows == sum(e["length"] for e in ds.episodes)
    assert ds.tasks == {0: "Wave the arm from home to park and back."}
    names = info["features"]["observation.state"]["names"]
    assert names == ["waist.pos", "shoulder.pos", "elbow.pos", "wrist_angle.pos", "wrist_rotate.pos", "gripper.pos"]
    assert set(ds.video_keys()) == {"observation.images.overhead", "observation.images.overhead_depth"}
    # episodes tile the frame index; every frame's indices agree with its episode
    index, episode, frame = ds.column("index"), ds.column("episode_index"), ds.column("frame_index")
    assert (index == np.arange(len(index))).all()
    start = 0
    for e in ds.episodes:
        assert (e["dataset_from_index"], e["dataset_to_index"]) == (start, start + e["length"])
        rows = slice(start, start + e["length"])
        assert (episode[rows] == e["episode_index"]).all()
        assert (frame[rows] == np.arange(e["length"])).all()
        start += e["length"]
    # frames on the robot clock: k / fps
    assert np.allclose(ds.column("timestamp"), frame / 10.0, atol=1e-6)


def test_every_video_frame_is_where_the_data_says(recorded):
    ds = Dataset(recorded)
    for e in ds.episodes:
        for key in ds.video_keys():
            frames = ds.decode(e, key)
            assert len(frames) == e["length"]
            assert [round(t * 10) for t, _ in frames] == list(range(e["length"]))
            assert e[f"videos/{key}/to_timestamp"] == pytest.approx(e["length"] / 10.0)
            assert frames[0][1].shape == (48, 64, 3)
    # the arm moves across the overhead view: the colour frames are not all alike
    colour = [f for _, f in ds.decode(ds.episodes[0], "observation.images.overhead")]
    assert max(np.abs(f.astype(int) - colour[0]).max() for f in colour) > 40


def test_state_and_action_follow_the_arm(recorded):
    ds = Dataset(recorded)
    state, action = ds.column("observation.state"), ds.column("action")
    e = ds.episodes[0]
    rows = slice(0, e["length"])
    # the wave goes to park (shoulder -1.0 rad = -57.3 deg) and home (0): the state passes both
    shoulder = state[rows, 1]
    assert shoulder.min() < -50 and abs(shoulder[-1]) < 1.0
    # the command leads the encoders while the arm moves, and they agree at rest
    assert np.abs(action[rows, :5] - state[rows, :5]).max() > 0.05
    assert np.allclose(action[e["length"] - 1, :5], state[e["length"] - 1, :5], atol=0.5)


def test_stats_match_the_data(recorded):
    ds = Dataset(recorded)
    for key in ("observation.state", "action"):
        values = ds.column(key).astype(np.float64)
        s = ds.stats[key]
        assert np.allclose(s["mean"], values.mean(axis=0), atol=1e-4)
        assert np.allclose(s["std"], values.std(axis=0), atol=1e-4)
        assert np.allclose(s["min"], values.min(axis=0)) and np.allclose(s["max"], values.max(axis=0))
        assert s["count"] == [len(values)]
    image = ds.stats["observation.images.overhead"]
    assert np.array(image["mean"]).shape == (3, 1, 1)
    frames = np.stack([f for e in ds.episodes for _, f in ds.decode(e, "observation.images.overhead")]) / 255.0
    # the stats are of the frames before compression: the decoded ones agree to a few levels
    assert np.allclose(np.array(image["mean"]).ravel(), frames.reshape(-1, 3).mean(axis=0), atol=0.02)


def test_extras_say_what_each_episode_was(recorded):
    ds = Dataset(recorded)
    assert [e["armbt/seed"] for e in ds.episodes] == [0, 1, 2]
    for e in ds.episodes:
        assert e["armbt/scene"] == "event1-l1" and e["armbt/arm"] == "rx200"
        assert e["armbt/success"] is True and e["armbt/false_success"] is False
        assert e["armbt/robot_seconds"] > 1.0


def test_the_same_seeds_give_the_same_files_with_any_number_of_workers(recorded, tmp_path):
    again = tmp_path / "again"
    assert record_many(_jobs(again, range(3)), workers=2)[:2] == (3, False)
    files = sorted(p.relative_to(recorded) for p in recorded.rglob("*") if p.is_file())
    assert files == sorted(p.relative_to(again) for p in again.rglob("*") if p.is_file())
    for path in files:
        assert filecmp.cmp(recorded / path, again / path, shallow=False), path


def test_with_the_cameras_errors_the_same_seed_gives_the_same_files(tmp_path):
    """Under a realism profile every frame has noise of its own (drawn from the seed and the frame number):
    recorded twice -- the painter serving both, one after the other -- the episode's files are the same."""
    runs = [tmp_path / "a", tmp_path / "b"]
    for out in runs:
        assert record_many(_jobs(out, [4], realism="typical"), workers=1)[:2] == (1, False)
    files = sorted(p.relative_to(runs[0]) for p in runs[0].rglob("*") if p.is_file())
    assert any(p.suffix == ".mp4" for p in files)
    for path in files:
        assert filecmp.cmp(runs[0] / path, runs[1] / path, shallow=False), path


def test_recording_changes_nothing_the_tree_does(tmp_path):
    from armbt.dataset.episodes import recorder_for

    plain = run_trial(WAVE, scene="event1-l1", seed=1, handle_sigint=False)
    recorder = recorder_for(_jobs(tmp_path, [1])[0])
    recorded = run_trial(WAVE, scene="event1-l1", seed=1, handle_sigint=False, hooks=[recorder])
    assert recorded["robot_seconds"] == plain["robot_seconds"] and recorded["ticks"] == plain["ticks"]
    assert len(recorder.state) == int(plain["robot_seconds"] * 10) + 1


def test_ctrl_c_keeps_the_finished_episodes_as_a_valid_dataset(tmp_path):
    out = tmp_path / "partial"
    calls = []

    def progress(result):
        calls.append(result)
        if len(calls) == 2:
            raise KeyboardInterrupt

    appended, interrupted, _ = record_many(_jobs(out, range(4)), workers=1, progress=progress)
    assert (appended, interrupted) == (2, True)
    ds = Dataset(out)
    assert ds.info["total_episodes"] == 2 and ds.frames.num_rows == ds.info["total_frames"]
    assert not (out / ".armbt-work").exists()


def test_an_unfinished_episode_is_removed_when_the_dataset_is_opened(recorded, tmp_path):
    import shutil

    from armbt.dataset.lerobot_v3 import DatasetWriter

    copy = tmp_path / "copy"
    shutil.copytree(recorded, copy)
    orphan = copy / "data/chunk-000/file-003.parquet"
    shutil.copy(copy / "data/chunk-000/file-000.parquet", orphan)  # a writer killed before info.json
    features = {k: v for k, v in Dataset(copy).info["features"].items()
                if k.startswith(("observation", "action"))}
    DatasetWriter(copy, fps=10, features=features, robot_type="rx200")
    assert not orphan.exists()


def _armbt(*args, cwd):
    return subprocess.run([sys.executable, "-m", "armbt", *args], capture_output=True, text=True, cwd=cwd)


def test_run_appends_one_episode_and_info_describes_it(recorded, tmp_path):
    import shutil

    copy = tmp_path / "copy"
    shutil.copytree(recorded, copy)
    done = _armbt("run", WAVE, "--scene", "event1-l1", "--seed", "7", "--dataset", str(copy), cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    ds = Dataset(copy)
    assert ds.info["total_episodes"] == 4 and ds.episodes[-1]["armbt/seed"] == 7
    info = _armbt("dataset", "info", str(copy), "--json", cwd=tmp_path)
    assert json.loads(info.stdout)["episodes"] == 4


@pytest.mark.parametrize("args, message", [
    (["dataset", "info", "nowhere"], "not a LeRobot dataset"),
    (["dataset", WAVE, "--scene", "event1-l1", "--out", "x", "--size", "big"], "WIDTHxHEIGHT"),
    (["dataset", WAVE, "--scene", "nosuch", "--out", "x"], "nosuch"),
    (["dataset", WAVE, "--out", "x"], "--scene"),
])
def test_bad_input_is_one_line(args, message, tmp_path):
    done = _armbt(*args, cwd=tmp_path)
    assert done.returncode != 0
    assert message in done.stderr and "Traceback" not in done.stderr
    assert len(done.stderr.strip().splitlines()) == 1


def test_a_folder_that_is_not_a_dataset_is_refused_before_anything_runs(tmp_path):
    (tmp_path / "notes.txt").write_text("mine")
    done = _armbt("run", WAVE, "--dataset", str(tmp_path), cwd=tmp_path)
    assert done.returncode != 0 and "not empty and not a LeRobot dataset" in done.stderr
    assert "ticks" not in done.stdout


def test_an_so101_dataset_uses_lerobots_so101_feature_names():
    from types import SimpleNamespace

    from armbt.dataset.recorder import EpisodeRecorder
    from armbt.model import ArmModel

    backend = SimpleNamespace(arm=SimpleNamespace(model=ArmModel.named("so101")), camera=None)
    features = EpisodeRecorder(fps=10, size=(64, 48)).features(backend)
    assert features["observation.state"]["names"] == [
        "shoulder_pan.pos", "shoulder_lift.pos", "elbow_flex.pos", "wrist_flex.pos", "wrist_roll.pos", "gripper.pos"]
    assert features["action"]["names"] == features["observation.state"]["names"]
    assert not any(key.startswith("observation.images") for key in features)  # no camera, no video


def test_a_colour_only_camera_gives_no_depth_video(tmp_path):
    from armbt.dataset.episodes import recorder_for

    recorder = recorder_for(_jobs(tmp_path, [0])[0])
    run_trial(WAVE, scene="event1-l1", seed=0, handle_sigint=False, hooks=[recorder], camera="sim-rgb")
    assert [k for k in recorder.feature_spec if k.startswith("observation.images")] == ["observation.images.overhead"]
    assert len(recorder.histograms["observation.images.overhead"]) == len(recorder.state)


def test_image_stats_from_level_counts_are_the_stats_of_every_pixel():
    from armbt.dataset import stats

    rng = np.random.default_rng(3)
    frames = [(rng.integers(0, 256, (30, 40, 3)) // (1 + i)).astype(np.uint8) for i in range(6)]
    frames.append(np.full((30, 40, 3), 201, np.uint8))
    got = stats.image_stats([stats.channel_histogram(f) for f in frames])
    want = stats.vector_stats(np.stack(frames).reshape(-1, 3) / 255.0)
    for name in ("min", "max", "mean", "std", "q01", "q10", "q50", "q90", "q99"):
        assert got[name].shape == (3, 1, 1)
        assert np.allclose(got[name].ravel(), want[name], atol=1e-12), name
    assert got["count"].tolist() == [len(frames)]
    # a grey frame counts as its three equal channels
    grey = frames[0][..., 0]
    assert (stats.channel_histogram(grey) == stats.channel_histogram(np.dstack([grey] * 3))).all()


def test_a_frame_is_downsampled_to_every_kth_pixel_of_each_row_and_column():
    from armbt.dataset import stats

    rng = np.random.default_rng(4)
    for h, w in ((480, 640), (720, 1280), (482, 642), (240, 424), (1080, 1920)):
        frame = rng.integers(0, 256, (h, w, 3)).astype(np.uint8)
        small = stats.downsample(frame)
        k = int(w / 150) if w > h else int(h / 150)
        assert np.array_equal(small, frame[::k, ::k]), (w, h)
        assert np.array_equal(stats.downsample(frame[..., 0]), frame[::k, ::k, 0]), (w, h)  # a grey frame


def test_a_grey_frame_decodes_to_its_levels_as_equal_channels(tmp_path):
    from armbt.dataset.painter import depth_levels
    from armbt.dataset.video import VideoWriter, read_frames

    depth = np.tile(np.linspace(0.45, 1.35, 64, dtype=np.float32), (48, 1))
    depth[:, :4] = 0.0  # no return
    depth[:, 4] = 0.45  # nearer than the range: its first level
    level = depth_levels(depth)
    assert level[0, 0] == 0 and level[0, 4] == 1 and level[0, -1] == 255
    writer = VideoWriter(tmp_path / "grey.mp4", 64, 48, 10)
    for _ in range(3):
        writer.write_grey(level)
    writer.close()
    frames = [f for _, f in read_frames(tmp_path / "grey.mp4")]
    assert len(frames) == 3
    for frame in frames:
        assert np.abs(frame.astype(int) - level[:, :, None]).max() <= 3  # H.264's rounding at level edges
        assert np.ptp(frame.astype(int), axis=2).max() <= 1  # grey: R = G = B
