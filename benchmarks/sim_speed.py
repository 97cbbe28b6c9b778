"""Real-time factor of the sim: 60 s of arm motion with 9 blocks, with and without a camera frame every 2 s.

    python benchmarks/sim_speed.py [--seconds 60] [--scene event1-l3] [--seed 0] [--renderers opencv tiny]

The arm sweeps between poses 150-250 mm above the board (joint moves at full servo speed, 50 Hz ticks
like the runner), so the blocks stay in the world's contact pairs without being hit. Prints the real-time
factor (simulated seconds per wall second) for each camera setting and renderer (``opencv``: the
numpy/OpenCV rasteriser of ``armbt.drivers.sim.raster``; ``tiny``: PyBullet's TinyRenderer), and the
render time per frame.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from armbt.drivers.sim import CameraConfig, open_sim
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


def _camera(frame_every, renderer):
    return False if frame_every is None else CameraConfig(renderer=renderer)


def run(scene: str, seed: int, seconds: float, frame_every: float | None, size=(1280, 720),
        renderer: str = "opencv") -> dict:
    backend = open_sim(scene, seed=seed, camera=_camera(frame_every, renderer), width=size[0], height=size[1])
    arm, clock, model = backend.arm, backend.clock, backend.arm.model
    targets = poses(model, 64, np.random.default_rng(seed))
    k, next_frame, times = 0, 0.0, []
    t0, c0 = time.perf_counter(), time.process_time()
    while clock.now() < seconds:
        if not arm.is_moving():
            arm.execute(move(model, arm.joint_positions(), targets[k % len(targets)]))
            k += 1
        if frame_every is not None and clock.now() >= next_frame:
            r0 = time.perf_counter()
            backend.camera.capture()
            times.append(time.perf_counter() - r0)
            next_frame += frame_every
        clock.advance(TICK)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    backend.close()
    return dict(sim=clock.now(), wall=wall, rtf=clock.now() / wall, rtf_cpu=clock.now() / cpu, frames=len(times),
                render_ms=1000 * float(np.mean(times)) if times else 0.0,
                render_med_ms=1000 * float(np.median(times)) if times else 0.0, moves=k)


def run_pick_place(scene: str, seed: int, seconds: float, frame_every: float | None, size=(640, 360),
                   renderer: str = "opencv") -> dict:
    """Pick-and-place cycles (blocks awake, grasps by friction) for ``seconds`` of sim time."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "sim"))
    from scripted import Runner

    backend = open_sim(scene, seed=seed, camera=_camera(frame_every, renderer), width=size[0], height=size[1])
    clock, world = backend.clock, backend.world
    stats = dict(frames=0, render=0.0, next=0.0)
    step = clock.advance

    def advance(dt):
        step(dt)
        if frame_every is not None and clock.now() >= stats["next"]:
            r0 = time.perf_counter()
            backend.camera.capture()
            stats["render"] += time.perf_counter() - r0
            stats["frames"] += 1
            stats["next"] += frame_every

    clock.advance = advance
    r = Runner(backend)
    spots = [(x, y) for y in (-0.08, -0.03) for x in (-0.28, -0.21, 0.21, 0.28)]
    spots += [(x, 0.22) for x in (-0.2, -0.1, 0.0, 0.1, 0.2)]
    picks, held, k = 0, 0, 0
    t0, c0 = time.perf_counter(), time.process_time()
    while clock.now() < seconds:
        tops = [b for b in world.blocks() if b.level is not None and not any(
            o.level == b.level + 1 and np.hypot(*(o.position[:2] - b.position[:2])) < 0.02 for o in world.blocks())]
        if not tops:  # every block tipped over or covered: nothing left to pick
            break
        block = tops[k % len(tops)]
        held += r.pick(block.position, block.edge, block.yaw)
        r.place(spots[k % len(spots)], 0.0, block.edge)
        picks += 1
        k += 1
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    backend.close()
    return dict(sim=clock.now(), wall=wall, rtf=clock.now() / wall, rtf_cpu=clock.now() / cpu, frames=stats["frames"],
                render_ms=1000 * stats["render"] / stats["frames"] if stats["frames"] else 0.0,
                picks=picks, held=held)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--scene", default="event1-l3")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--renderers", nargs="+", default=["opencv", "tiny"], choices=["opencv", "tiny"])
    args = ap.parse_args()
    cases = [("no camera", None, (1280, 720), None)]
    for size in ((1280, 720), (640, 360), (320, 180)):
        for renderer in args.renderers:
            cases.append((f"{size[0]}x{size[1]} every 2 s", 2.0, size, renderer))
    if "opencv" in args.renderers:  # the rasteriser's once-per-process set-up (board texture filtering, imports)
        for size in ((1280, 720), (640, 360), (320, 180)):
            open_sim(None, camera=CameraConfig(renderer="opencv"), width=size[0], height=size[1]).camera.capture()
    print(f"{args.seconds:.0f} s of motion, scene {args.scene} seed {args.seed} (9 blocks), 1/240 s steps, "
          f"150 solver iterations; RTF = sim s per wall s (and per CPU s of this process: steadier on a busy machine)")
    base = None
    for label, every, size, renderer in cases:
        r = run(args.scene, args.seed, args.seconds, every, size, renderer or "opencv")
        base = base or r["rtf"]
        extra = (f", {r['frames']} frames at {r['render_ms']:.1f} ms mean / {r['render_med_ms']:.1f} median"
                 if r["frames"] else "")
        print(f"  {label:<20} {renderer or '':<7} RTF {r['rtf']:6.1f}x wall {r['rtf_cpu']:6.1f}x cpu  "
              f"({r['wall']:.2f} s wall{extra}; {r['rtf'] / base:.2f} of no-camera)")
    print("pick-and-place cycles instead of free motion (blocks awake, friction grasps):")
    pp = [("no camera", None, (1280, 720), None)]
    pp += [("1280x720 every 2 s", 2.0, (1280, 720), renderer) for renderer in args.renderers]
    for label, every, size, renderer in pp:
        r = run_pick_place(args.scene, args.seed, args.seconds, every, size, renderer or "opencv")
        extra = f", {r['frames']} frames at {r['render_ms']:.1f} ms" if r["frames"] else ""
        print(f"  {label:<20} {renderer or '':<7} RTF {r['rtf']:6.1f}x wall {r['rtf_cpu']:6.1f}x cpu  "
              f"({r['wall']:.2f} s wall{extra}; {r['held']}/{r['picks']} grasps held)")


if __name__ == "__main__":
    main()
