"""``armbt scene NAME|FILE``: build a sim scene, print its ground truth, optionally save a camera frame."""

from __future__ import annotations

import json
import math
import sys

from ..errors import ArmbtError


def register(subparsers) -> None:
    from ..drivers.sim.scenes import GENERATORS

    p = subparsers.add_parser(
        "scene", help="build a sim scene, print its ground truth, save a rendered RGB-D frame",
        description=("Build a scene in the PyBullet twin and print every block's colour, size, top-face "
                     "centre, yaw and stack level. NAME is one of: " + ", ".join(GENERATORS)
                     + "; or give a scene YAML file (docs/scenes.md)."))
    p.add_argument("scene", metavar="NAME|FILE")
    p.add_argument("--seed", type=int, default=0, help="generator seed (default 0)")
    p.add_argument("--json", action="store_true", help="print the ground truth as JSON")
    p.add_argument("--image", metavar="RGB.png", help="save the overhead colour image")
    p.add_argument("--depth", metavar="DEPTH.png", help="save aligned depth as a 16-bit PNG in millimetres")
    p.add_argument("--camera-info", metavar="CAM.yaml", help="save the intrinsics (and the true camera pose)")
    p.add_argument("--width", type=int, default=1280, help="image width (default 1280)")
    p.add_argument("--height", type=int, default=720, help="image height (default 720)")
    p.add_argument("--depth-noise", type=float, default=0.0, metavar="M", help="depth noise std dev, metres")
    p.add_argument("--rgb-noise", type=float, default=0.0, metavar="LEVEL", help="colour noise std dev (0-255)")
    p.add_argument("--tag-family", default=None, choices=("tagStandard41h12", "tag36h11"),
                   help="AprilTag family on the board (default tagStandard41h12, like the real board)")
    p.add_argument("--save-scene", metavar="FILE.yaml", help="write the (generated) scene as a scene file")
    p.add_argument("--gui", action="store_true", help="open a PyBullet window and keep it open until Ctrl-C")
    from .tree_cmd import add_realism_argument

    add_realism_argument(p)
    p.set_defaults(func=run)


def run(args) -> int:
    from ..drivers.camera_info import depth_to_png16, write_camera_info
    from ..drivers.sim import open_sim

    want_frame = bool(args.image or args.depth or args.camera_info)
    backend = open_sim(args.scene, seed=args.seed, gui=args.gui, camera=want_frame or args.gui,
                       width=args.width, height=args.height, depth_noise=args.depth_noise,
                       rgb_noise=args.rgb_noise, tag_family=args.tag_family, realism=args.realism)
    try:
        world = backend.world
        truth = world.ground_truth()
        if args.save_scene:
            world.scene.save(args.save_scene)
        if args.json:
            print(json.dumps(truth, indent=2))
        else:
            print(f"scene {world.scene.name} (seed {args.seed}): {len(truth['blocks'])} blocks, "
                  f"{len(truth['distractors'])} distractors; realism {backend.options['realism_profile']}")
            print(f"  {'#':>2}  {'colour':<7} {'size':<6} {'x mm':>7} {'y mm':>7} {'z mm':>6} {'yaw deg':>7}  level")
            for i, b in enumerate(truth["blocks"]):
                x, y, z = (1000 * v for v in b["position"])
                print(f"  {i:>2}  {b['colour']:<7} {b['size']:<6} {x:7.1f} {y:7.1f} {z:6.1f} "
                      f"{math.degrees(b['yaw']):7.1f}  {b['level']}")
            for d in truth["distractors"]:
                x, y, z = (1000 * v for v in d["position"])
                print(f"      {d['colour']:<7} {d['kind']:<10} {x:7.1f} {y:7.1f} {z:6.1f}")
        if want_frame:
            import cv2

            frame = backend.camera.capture()
            if args.image and not cv2.imwrite(args.image, cv2.cvtColor(frame.rgb, cv2.COLOR_RGB2BGR)):
                raise ArmbtError(f"cannot write {args.image}")
            if args.depth and not cv2.imwrite(args.depth, depth_to_png16(frame.depth, 0.001)):
                raise ArmbtError(f"cannot write {args.depth}")
            if args.camera_info:
                write_camera_info(args.camera_info, backend.camera.info())
            if not args.json:
                saved = ", ".join(x for x in (args.image, args.depth, args.camera_info) if x)
                print(f"saved {saved}", file=sys.stderr)
        if args.gui:
            import time

            print("PyBullet window open; Ctrl-C to quit", file=sys.stderr)
            while True:
                time.sleep(0.1)
    finally:
        backend.close()
    return 0
