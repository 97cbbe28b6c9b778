"""Real-time factor of the sim: 60 s of arm motion with 9 blocks, with and without a camera frame every 2 s.

    python benchmarks/sim_speed.py [--seconds 60] [--scene event1-l3] [--seed 0]

The arm sweeps between poses 150-250 mm above the board (joint moves at full servo speed, 50 Hz ticks
like the runner), so the blocks stay in the world's contact pairs without being hit. Prints the real-time
factor (simulated seconds per wall second) for each camera setting, and the render time per frame.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from armbt.drivers.sim import open_sim
from armbt.kinematics import solve
from armbt.planning.trajectory import move

TICK = 0.02


def poses(model, n, rng):
    out = []
    while len(out) < n:
        r, a, z = rng.uniform(0.15, 0.33), rng.uniform(-2.0, 2.0), rng.uniform(0.15, 0.25)
        try:
            out.append(solve(model, (r * math.sin(a), r * math.cos(a), z), [-math.pi / 2, -math.pi / 4]))
        except Exception:
            continue
    return out


def run(scene: str, seed: int, seconds: float, frame_every: float | None, size=(1280, 720)) -> dict:
    backend = open_sim(scene, seed=seed, camera=frame_every is not None, width=size[0], height=size[1])
    arm, clock, model = backend.arm, backend.clock, backend.arm.model
    targets = poses(model, 64, np.random.default_rng(seed))
    k, next_frame, frames, render = 0, 0.0, 0, 0.0
    t0 = time.perf_counter()
    while clock.now() < seconds:
        if not arm.is_moving():
            arm.execute(move(model, arm.joint_positions(), targets[k % len(targets)]))
            k += 1
        if frame_every is not None and clock.now() >= next_frame:
            r0 = time.perf_counter()
            backend.camera.capture()
            render += time.perf_counter() - r0
            frames += 1
            next_frame += frame_every
        clock.advance(TICK)
    wall = time.perf_counter() - t0
    backend.close()
    return dict(sim=clock.now(), wall=wall, rtf=clock.now() / wall, frames=frames,
                render_ms=1000 * render / frames if frames else 0.0, moves=k)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--scene", default="event1-l3")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    cases = [("no camera", None, (1280, 720)), ("1280x720 every 2 s", 2.0, (1280, 720)),
             ("640x360 every 2 s", 2.0, (640, 360)), ("320x180 every 2 s", 2.0, (320, 180))]
    print(f"{args.seconds:.0f} s of motion, scene {args.scene} seed {args.seed} (9 blocks), 1/240 s steps, "
          f"150 solver iterations")
    base = None
    for label, every, size in cases:
        r = run(args.scene, args.seed, args.seconds, every, size)
        base = base or r["rtf"]
        extra = f", {r['frames']} frames at {r['render_ms']:.0f} ms" if r["frames"] else ""
        print(f"  {label:<20} RTF {r['rtf']:6.1f}x  ({r['wall']:.2f} s wall{extra}; "
              f"{r['rtf'] / base:.2f} of no-camera)")


if __name__ == "__main__":
    main()
