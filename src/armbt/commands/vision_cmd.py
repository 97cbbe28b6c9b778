"""``armbt calibrate`` and ``armbt detect``: the vision pipeline on saved frames (sim or real camera)."""

from __future__ import annotations

import json
import math

import numpy as np

from ..errors import ArmbtError


def _read_rgb(path: str) -> np.ndarray:
    from ..drivers.cameras.recorded import read_png_rgb

    return read_png_rgb(path)  # a bounded regular file, its size checked from the PNG header first


def _read_depth(path: str, depth_scale: float) -> np.ndarray:
    from ..drivers.cameras.recorded import read_png_depth

    return read_png_depth(path, depth_scale)


def _camera(path: str):
    from ..drivers.camera_info import read_camera_info

    return read_camera_info(path)


def _calibrate(rgb, info, depth=None):
    """Extrinsics from the tags; with ``depth`` also checked against (and the focal lengths refined
    from) the board plane in depth."""
    from ..vision.calibration import calibrate

    if (rgb.shape[1], rgb.shape[0]) != (info.intrinsics.width, info.intrinsics.height):
        raise ArmbtError(
            f"image is {rgb.shape[1]}x{rgb.shape[0]} but the camera info says "
            f"{info.intrinsics.width}x{info.intrinsics.height}"
        )
    return calibrate(rgb, info.intrinsics, depth=depth)


def _frame(args, want_depth: bool):
    """(rgb, depth or None, camera info) from ``--camera SPEC`` (one live capture) or saved files."""
    from ..errors import UsageError

    if args.camera:
        if args.image or args.camera_info or getattr(args, "depth", None):
            raise UsageError("give either --camera or --image/--depth/--camera-info, not both")
        from ..drivers.cameras import camera_info_of, open_camera

        camera = open_camera(args.camera)
        try:
            frame = camera.capture()
            info = camera_info_of(camera, frame)
        finally:
            camera.close()
        return frame.rgb, frame.depth if want_depth else None, info
    if not (args.image and args.camera_info):
        raise UsageError("give --image and --camera-info (saved frames), or --camera SPEC (a live camera)")
    info = _camera(args.camera_info)
    rgb = _read_rgb(args.image)
    depth = _read_depth(args.depth, info.depth_scale) if want_depth and args.depth else None
    return rgb, depth, info


def cmd_calibrate(args) -> int:
    rgb, depth, info = _frame(args, want_depth=True)
    ext = _calibrate(rgb, info, depth)
    c = ext.translation
    print(
        f"family {ext.family}, tags {', '.join(map(str, ext.tags))}; reprojection error {ext.reprojection_error:.3f} px"
    )
    print(f"camera centre (world) x={c[0]:.4f} y={c[1]:.4f} z={c[2]:.4f} m")
    if depth is None:
        print("no depth: the focal length was not checked against the board plane (give --depth)")
    else:
        print(ext.note or f"tags and depth agree ({1000 * ext.depth_mismatch:.1f} mm at the tag corners)")
    if args.out:
        ext.save(args.out)
        print(f"wrote {args.out}")
    return 0


def cmd_detect(args) -> int:
    from ..vision.blocks import detect
    from ..vision.calibration import Extrinsics
    from ..vision.colours import load_colours

    rgb, depth, info = _frame(args, want_depth=True)
    ext = Extrinsics.load(args.extrinsics) if args.extrinsics else _calibrate(rgb, info, depth)
    colours = load_colours(args.colours) if args.colours else None
    det = detect(rgb, depth, info.intrinsics, ext, colours)
    if depth is None:
        import sys

        print("note: no --depth: colour-only estimate (every block assumed on the board at its size class's "
              "height; stacks cannot be measured, 'uncertain' marks blocks that do not fit)", file=sys.stderr)
    if args.json:
        print(json.dumps({"blocks": [b.to_json() for b in det.blocks],
                          "distractors": [d.to_json() for d in det.distractors],
                          "unexplained": [u.to_json() for u in det.unexplained]}, indent=2))
    else:
        print(f"{'colour':8} {'size':6} {'x mm':>8} {'y mm':>8} {'z mm':>7} {'yaw deg':>8} {'level':>5} {'conf':>5}")
        for b in det.blocks:
            x, y, z = b.position * 1000
            print(
                f"{b.colour:8} {b.size:6} {x:8.1f} {y:8.1f} {z:7.1f} {math.degrees(b.yaw):8.1f} {b.level:5d} "
                f"{b.confidence:5.2f}"
                + ("  uncertain" if b.uncertain else "")
            )
        for d in det.distractors:
            x, y, z = d.position * 1000
            print(f"distractor {d.colour or '?'} at {x:.0f}, {y:.0f}, {z:.0f} mm ({d.reason})")
        for u in det.unexplained:
            x, y, z = u.position * 1000
            print(f"unexplained {u.colour or '?'} foreground at {x:.0f}, {y:.0f}, {z:.0f} mm, {u.area * 1e6:.0f} mm2 "
                  f"({u.reason})")
        for note in det.notes:
            print(f"note: {note}")
        if not det.blocks:
            print("no blocks found" + (" -- but the board shows foreground vision could not explain"
                                       if det.unexplained else ""))
    if args.tune:
        print("regions (OpenCV HSV: H 0-179, S/V 0-255):")
        for r in det.regions:
            print(
                f"  {r['colour']:8} px={r['pixels']:5d} z={r['z_top'] * 1000:5.1f} mm"
                f"{'?' if r.get('z_assumed') else ''}  H/S/V median {r['hsv_median']} "
                f"p10 {r['hsv_p10']} p90 {r['hsv_p90']}  {r.get('rejected', 'block')}"
            )
    if args.out:
        import cv2

        img = np.ascontiguousarray(rgb[:, :, ::-1])
        for b in det.blocks:
            cv2.drawContours(img, [b.contour.reshape(-1, 1, 2)], -1, (0, 255, 0), 2)
            x, y = b.contour.min(axis=0)
            label = (f"{b.colour} {b.size[0].upper()} {b.position[0] * 1000:.0f},{b.position[1] * 1000:.0f} "
                     f"{math.degrees(b.yaw):.0f}d L{b.level}")
            label += "?" if b.uncertain else ""
            cv2.putText(img, label, (int(x), int(y) - 4), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 1, cv2.LINE_AA)
        for d in det.distractors:
            cv2.drawContours(img, [d.contour.reshape(-1, 1, 2)], -1, (0, 0, 255), 2)
        if not cv2.imwrite(str(args.out), img):
            raise ArmbtError(f"cannot write {args.out}")
    return 0


def register(sub) -> None:
    camera_help = ("capture one frame from this camera instead of reading files: realsense | uvc[:INDEX] | "
                   "recorded:DIR | sim (the twin's default scene)")
    p = sub.add_parser(
        "calibrate", help="camera extrinsics from the board's AprilTags in one image",
        description="Find the camera's pose over the board from the AprilTags in one image (files, or one frame "
        "from --camera), print it and with --out write it as the extrinsics YAML `armbt detect` reads.")
    p.add_argument("--image", help="RGB image (PNG/JPEG)")
    p.add_argument("--depth", help="16-bit depth PNG aligned to the image: check the tag pose against the board "
                                   "plane in depth, refine the focal lengths when they disagree, fail if they still do")
    p.add_argument("--camera-info", help="camera-info YAML (as `armbt scene --camera-info` writes)")
    p.add_argument("--camera", metavar="SPEC", help=camera_help)
    p.add_argument("--out", help="write the extrinsics YAML here")
    p.set_defaults(func=cmd_calibrate)

    p = sub.add_parser(
        "detect", help="detect blocks in an RGB-D frame (or a colour-only estimate without --depth)",
        description="Detect the blocks in one RGB-D frame (files, or one frame from --camera) and print each "
        "block's colour, size, position, yaw and stack level, with the distractors and any foreground left "
        "unexplained; --out writes the image annotated, --json the list.")
    p.add_argument("--image", help="RGB image")
    p.add_argument("--depth", help="16-bit depth PNG aligned to the image (depth_scale from camera info); without it "
                                   "a colour-only estimate (blocks assumed on the board, stacks flagged uncertain)")
    p.add_argument("--camera-info", help="camera-info YAML")
    p.add_argument("--camera", metavar="SPEC", help=camera_help)
    p.add_argument("--extrinsics", help="extrinsics YAML from `armbt calibrate` (default: calibrate from this image)")
    p.add_argument("--colours", help="colour table YAML (default: the packaged one)")
    p.add_argument("--out", help="write an annotated image here")
    p.add_argument("--json", action="store_true", help="print JSON in the `armbt scene --json` shape")
    p.add_argument("--tune", action="store_true", help="print per-region HSV statistics for fitting colour thresholds")
    p.set_defaults(func=cmd_detect)
