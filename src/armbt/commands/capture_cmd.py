"""``armbt capture --camera SPEC --out DIR``: save camera frames as a recording ``--camera recorded:DIR`` replays."""

from __future__ import annotations

import sys
import time

from ..errors import UsageError


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "capture", help="save camera frames (colour PNG, 16-bit depth PNG in mm, camera info) to a directory",
        description=("Capture frames from a camera into DIR: NNNNNN_rgb.png, NNNNNN_depth.png (16-bit, "
                     "millimetres; none for a webcam), camera_info.yaml (the `armbt scene --camera-info` format) "
                     "and frames.yaml (the order and timestamps). Replay them anywhere a camera is asked for "
                     "with --camera recorded:DIR. See docs/cameras.md."))
    p.add_argument("--camera", required=True, metavar="SPEC",
                   help="realsense[:SERIAL] | uvc[:INDEX|:DEVICE] | sim | recorded:DIR[:loop|:hold]")
    p.add_argument("--out", required=True, metavar="DIR", help="recording directory (created)")
    p.add_argument("--count", type=int, default=1, metavar="N", help="frames to save (default 1)")
    p.add_argument("--interval", type=float, default=0.0, metavar="S",
                   help="seconds between frames (wall time; sim time for --camera sim; default 0)")
    p.add_argument("--overwrite", action="store_true", help="replace a recording already in DIR")
    p.add_argument("--scene", metavar="NAME|FILE", help="sim scene (--camera sim; default event1-l1)")
    p.add_argument("--seed", type=int, default=0, help="sim scene seed (default 0)")
    p.add_argument("--width", type=int, help="image width (sim render size / requested webcam mode)")
    p.add_argument("--height", type=int, help="image height")
    p.add_argument("--camera-config", metavar="FILE",
                   help="RealSense stream settings YAML over the packaged realsense.yaml")
    p.add_argument("--camera-info", metavar="FILE", help="intrinsics YAML for a webcam (uvc)")
    p.add_argument("--quiet", "-q", action="store_true", help="print nothing but errors")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..drivers.cameras import open_camera, parse_spec
    from ..drivers.cameras.recorded import FrameWriter, camera_info_of

    if args.count < 1:
        raise UsageError("--count must be at least 1")
    if args.interval < 0:
        raise UsageError("--interval cannot be negative")
    kind, _, _ = parse_spec(args.camera)
    if (args.scene or args.seed) and kind != "sim":
        raise UsageError("--scene and --seed are for --camera sim")
    camera = open_camera(args.camera, config=args.camera_config, camera_info=args.camera_info,
                         scene=args.scene, seed=args.seed, width=args.width, height=args.height)
    try:
        sim_clock = getattr(getattr(camera, "backend", None), "clock", None) if kind == "sim" else None
        writer = None
        for i in range(args.count):
            if i and args.interval:
                if sim_clock is not None:
                    sim_clock.advance(args.interval)
                else:
                    time.sleep(args.interval)
            frame = camera.capture()
            if writer is None:
                writer = FrameWriter(args.out, camera_info_of(camera, frame), overwrite=args.overwrite)
            entry = writer.write(frame)
            if not args.quiet:
                depth = "" if frame.depth is None else f" + {entry['depth']}"
                print(f"frame {i}: {entry['rgb']}{depth}  t={frame.timestamp:.3f}s", file=sys.stderr)
        if not args.quiet:
            k = writer.info.intrinsics
            print(f"saved {args.count} frame(s) {k.width}x{k.height} "
                  f"({'colour + depth' if writer.entries[0]['depth'] else 'colour only'}, source "
                  f"{writer.info.source}) to {args.out}; replay with --camera recorded:{args.out}")
    finally:
        camera.close()
    return 0
