"""Load an armbt dataset with LeRobot itself and check it as a training run would use it.

Run in an environment with LeRobot 0.4 (it pulls torch; keep it out of armbt's own):

    python -m venv /tmp/lerobot && /tmp/lerobot/bin/pip install 'lerobot==0.4.4'
    armbt dataset trees/event1.yaml --scene event1-l1 --episodes 20 --realism typical --out /tmp/ev1
    HF_HUB_OFFLINE=1 /tmp/lerobot/bin/python benchmarks/lerobot_load.py /tmp/ev1

``LeRobotDataset(repo_id, root=DIR)`` opens it; every frame is read through ``dataset[i]`` (which
decodes that frame of every video at its timestamp); ``meta.stats`` is compared with statistics
computed from the frames LeRobot returns (the state and action exactly, each video's per-channel mean
and standard deviation over every decoded pixel to 0.02). Prints episodes, frames, fps, the decode
time per frame and the largest stats differences; exits non-zero if anything does not hold.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("root")
    parser.add_argument("--video-backend", default="pyav", help="pyav (default) or torchcodec")
    args = parser.parse_args()
    import lerobot
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    t = time.perf_counter()
    ds = LeRobotDataset("armbt/local", root=args.root, video_backend=args.video_backend)
    opened = time.perf_counter() - t
    meta = ds.meta
    print(f"lerobot {lerobot.__version__}: {meta.total_episodes} episodes, {meta.total_frames} frames, "
          f"{meta.fps} fps, cameras {meta.video_keys}, robot {meta.robot_type} (opened in {opened:.2f} s)")
    problems = []
    vectors = {"observation.state": [], "action": []}
    images: dict[str, np.ndarray] = {}  # per video, per channel: sums over frames of the mean, mean square
    decode = 0.0
    seen_tasks = set()
    for i in range(len(ds)):
        t = time.perf_counter()
        item = ds[i]
        decode += time.perf_counter() - t
        for key in vectors:
            vectors[key].append(item[key].numpy())
        for key in meta.video_keys:
            frame = item[key]
            if tuple(frame.shape) != (3, *meta.features[key]["shape"][:2]):
                problems.append(f"frame {i} {key}: shape {tuple(frame.shape)}")
            pixels = frame.numpy().reshape(3, -1).astype(np.float64)
            sums = images.setdefault(key, np.zeros((3, 2)))
            sums[:, 0] += pixels.mean(axis=1)
            sums[:, 1] += (pixels ** 2).mean(axis=1)
        seen_tasks.add(item["task"])
        if abs(float(item["timestamp"]) - float(item["frame_index"]) / meta.fps) > 1e-4:
            problems.append(f"frame {i}: timestamp {float(item['timestamp'])} off the robot clock")
    print(f"read every frame: {len(ds)} frames x {len(meta.video_keys)} videos in {decode:.1f} s "
          f"({1000 * decode / max(1, len(ds)):.1f} ms a frame); tasks {sorted(seen_tasks)}")
    worst = 0.0
    for key, rows in vectors.items():
        data = np.stack(rows).astype(np.float64)
        stats = meta.stats[key]
        for name, value in (("mean", data.mean(0)), ("std", data.std(0)), ("min", data.min(0)),
                            ("max", data.max(0))):
            diff = float(np.max(np.abs(np.asarray(stats[name], dtype=np.float64) - value)))
            worst = max(worst, diff)
            if diff > 1e-3:
                problems.append(f"stats {key}/{name} differ from the data by {diff:.3g}")
    print(f"meta.stats vs the data (state, action: mean, std, min, max): largest difference {worst:.2e}")
    # the image stats are LeRobot's kind: from sampled, downsampled frames; against every decoded pixel
    # they agree to the sampling and the codec's losses
    for key, sums in images.items():
        mean = sums[:, 0] / len(ds)
        std = np.sqrt(np.maximum(sums[:, 1] / len(ds) - mean ** 2, 0.0))
        got_mean = np.asarray(meta.stats[key]["mean"], dtype=np.float64).reshape(-1)
        got_std = np.asarray(meta.stats[key]["std"], dtype=np.float64).reshape(-1)
        d_mean, d_std = float(np.max(np.abs(got_mean - mean))), float(np.max(np.abs(got_std - std)))
        print(f"meta.stats vs every decoded pixel of {key}: mean {np.round(mean, 4).tolist()} (stats "
              f"{np.round(got_mean, 4).tolist()}), largest difference mean {d_mean:.4f}, std {d_std:.4f}")
        if d_mean > 0.02 or d_std > 0.02:
            problems.append(f"stats {key}: mean or std differ from the decoded frames by more than 0.02")
    episodes = meta.episodes
    extras = [c for c in episodes.column_names if c.startswith("armbt/")]
    success = episodes["armbt/success"] if "armbt/success" in extras else []
    print(f"extras: {extras}; success {sum(bool(s) for s in success)}/{len(success)}")
    for problem in problems[:20]:
        print("PROBLEM:", problem)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
