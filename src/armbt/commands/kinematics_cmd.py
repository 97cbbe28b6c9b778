"""``armbt fk`` and ``armbt ik``: the shared kinematics from the command line."""

from __future__ import annotations

import argparse
import json
import math

import numpy as np

from .. import kinematics
from ..errors import ArmbtError, Unreachable, UsageError
from ..model import ArmModel
from ..units import UnitError, to_si


def _model(args) -> ArmModel:
    from ..drivers.arm_file import check_servos

    try:
        model = ArmModel.named(args.arm)
        check_servos(args.arm, model)
        return model
    except ArmbtError as error:
        raise UsageError(f"--arm {args.arm}: {error}") from None


def _number(text: str, dimension: str, default_unit: float = 1.0) -> float:
    """A plain number in the default unit (its SI factor given), or a unit string like '250mm'."""
    try:
        return float(text) * default_unit
    except ValueError:
        pass
    try:
        return to_si(text, dimension)
    except UnitError as error:
        raise UsageError(str(error)) from None


def _add_model_option(parser: argparse.ArgumentParser) -> None:
    from ..model import DEFAULT_ARM, shipped_arms

    parser.add_argument("--arm", "--model", dest="arm", default=DEFAULT_ARM, metavar="NAME|FILE",
                        help=f"the arm: a shipped model ({', '.join(shipped_arms())}) or an arm model YAML "
                             f"(default {DEFAULT_ARM})")


def register(sub) -> None:
    fk = sub.add_parser(
        "fk", help="forward kinematics: joint angles -> gripper pose",
        description="Gripper-point position and ZXY Euler angles (seed §III) for one angle per joint "
                    "(the RX200's five: waist shoulder elbow wrist_angle wrist_rotate). "
                    "Angles are radians unless --deg; each may also carry a unit, e.g. 90deg.")
    fk.add_argument("q", nargs="+", metavar="Q", help="one angle per joint of the arm, waist first")
    fk.add_argument("--deg", action="store_true", help="plain numbers are degrees")
    fk.add_argument("--json", action="store_true", help="print one JSON object (metres, radians)")
    _add_model_option(fk)
    fk.set_defaults(func=run_fk)

    ik = sub.add_parser(
        "ik", help="inverse kinematics: gripper position -> every joint-angle candidate",
        description="All IK candidates (seed §IV: elbow up/down for each wrist angle psi, plus the "
                    "over-the-top branch; the arm's solver, geometric or numeric) with reachable / "
                    "within-limits flags, and the chosen one. "
                    "Coordinates are metres unless they carry a unit (250mm). Exit 1 if unreachable.")
    ik.add_argument("xyz", nargs=3, metavar="X", help="target x y z of the gripper point")
    ik.add_argument("--psi", action="append", metavar="DEG",
                    help="wrist angle from horizontal, degrees, in order of preference (repeatable; "
                         "default -90 -60 -30 0)")
    ik.add_argument("--block-yaw", metavar="DEG", help="block yaw for the vertical grasp's wrist roll")
    ik.add_argument("--eta", type=float, default=0.0, help="seed's gravity adjustment (default 0)")
    ik.add_argument("--json", action="store_true", help="print one JSON object (metres, radians)")
    _add_model_option(ik)
    ik.set_defaults(func=run_ik)


def run_fk(args) -> int:
    model = _model(args)
    factor = math.pi / 180.0 if args.deg else 1.0
    q = np.array([_number(v, "angle", factor) for v in args.q])
    if len(q) != model.n:
        raise UsageError(f"the {model.name} has {model.n} joints ({' '.join(model.joint_names)}); got {len(q)} angles")
    T = kinematics.fk(model, q)
    theta, psi, phi = kinematics.euler_zxy(T[:3, :3])
    inside = bool(model.within_limits(q))
    if args.json:
        print(json.dumps({
            "q": q.tolist(), "position": T[:3, 3].tolist(), "rotation": T[:3, :3].tolist(),
            "euler_zxy": {"theta": theta, "psi": psi, "phi": phi}, "within_limits": inside,
        }))
        return 0
    x, y, z = 1000 * T[:3, 3]
    print(f"gripper point  x {x:9.3f} mm   y {y:9.3f} mm   z {z:9.3f} mm")
    print(f"euler ZXY      theta {math.degrees(theta):8.3f} deg   psi {math.degrees(psi):8.3f} deg   "
          f"phi {math.degrees(phi):8.3f} deg")
    if not inside:
        print("note: these joint angles are outside the arm's joint limits")
    return 0


def run_ik(args) -> int:
    model = _model(args)
    target = np.array([_number(v, "length") for v in args.xyz])
    degree = math.pi / 180.0
    psis = tuple(_number(p, "angle", degree) for p in (args.psi or [])) or None
    yaw = None if args.block_yaw is None else _number(args.block_yaw, "angle", degree)
    sols = kinematics.ik(model, target, psis, block_yaw=yaw, eta=args.eta)
    try:
        chosen = kinematics.choose(sols, target)
        reason = None
    except Unreachable as error:
        chosen, reason = None, str(error)
    rows = []
    for k in range(len(sols.q)):
        rows.append({
            "psi": float(sols.psi[k]), "elbow": "up" if sols.elbow_up[k] else "down",
            "branch": "over-the-top" if sols.flipped[k] else "front", "q": sols.q[k].tolist(),
            "reachable": bool(sols.reachable[k]), "within_limits": bool(sols.within_limits[k]),
        })
    if args.json:
        print(json.dumps({"target": target.tolist(), "candidates": rows,
                          "chosen": None if chosen is None else chosen.tolist(), "error": reason}))
    elif chosen is not None:
        print("  psi   elbow  branch      " + "".join(f"{name[:9]:>10}" for name in model.joint_names)
              + "   reach  limits")
        for row in rows:
            angles = "".join(f"{math.degrees(a):10.2f}" for a in row["q"])
            print(f"{math.degrees(row['psi']):5.0f}   {row['elbow']:<5}  {row['branch']:<12}{angles}"
                  f"   {'yes' if row['reachable'] else 'no':>5}  {'ok' if row['within_limits'] else 'out':>6}")
        print("chosen (deg): " + " ".join(f"{math.degrees(a):.2f}" for a in chosen))
    if reason:
        if any(_is_bare(v) for v in args.xyz) and np.max(np.abs(target)) > 2.0:  # millimetres meant
            as_mm = " ".join(f"{v}mm" if _is_bare(v) else v for v in args.xyz)
            as_m = " ".join(f"{float(v) / 1000:g}" if _is_bare(v) else v for v in args.xyz)
            reason += f" (bare numbers are metres: write {as_mm} or {as_m})"
        raise ArmbtError(reason)
    return 0


def _is_bare(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True

