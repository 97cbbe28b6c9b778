"""Rotations and the seed's Euler ZXY angles (§III: theta about z, then psi about x, then phi about y),
scalar and batched; angle wrapping and folding."""

from __future__ import annotations

import math

import numpy as np

PI = math.pi
TWO_PI = 2.0 * math.pi
HALF_PI = 0.5 * math.pi

#: a cube looks the same every quarter turn
CUBE_SYMMETRY = HALF_PI

def rot_x(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rotation_zxy(theta: float, psi: float, phi: float) -> np.ndarray:
    """R = Rz(theta) Rx(psi) Ry(phi), the inverse of :func:`euler_zxy`."""
    return rot_z(theta) @ rot_x(psi) @ rot_y(phi)


def euler_zxy(R) -> tuple[float, float, float]:
    """(theta, psi, phi) with R = Rz(theta) Rx(psi) Ry(phi), psi in [-pi/2, pi/2].

    From R's third row (-cos psi sin phi, sin psi, cos psi cos phi) and second column
    (-sin theta cos psi, cos theta cos psi, sin psi). At psi = +-pi/2 (gripper straight down or up)
    only theta -+ phi is defined; we then report phi = 0 and put the whole turn in theta.
    """
    R = np.asarray(R)
    c_psi = math.hypot(R[0, 1], R[1, 1])
    psi = math.atan2(R[2, 1], c_psi)
    if c_psi > 1e-9:
        theta = math.atan2(-R[0, 1], R[1, 1])
        phi = math.atan2(-R[2, 0], R[2, 2])
    else:  # gimbal lock: R = Rz(theta +- phi) Rx(+-pi/2)
        theta = math.atan2(R[1, 0], R[0, 0])
        phi = 0.0
    return theta, psi, phi


def rotation_zxy_batch(angles) -> np.ndarray:
    """(N, 3) of (theta, psi, phi) -> (N, 3, 3) rotations Rz(theta) Rx(psi) Ry(phi)."""
    a = np.asarray(angles, dtype=float).reshape(-1, 3)
    ct, st_ = np.cos(a[:, 0]), np.sin(a[:, 0])
    cs, ss = np.cos(a[:, 1]), np.sin(a[:, 1])
    cf, sf = np.cos(a[:, 2]), np.sin(a[:, 2])
    R = np.empty((len(a), 3, 3))
    R[:, 0, 0] = ct * cf - st_ * ss * sf
    R[:, 0, 1] = -st_ * cs
    R[:, 0, 2] = ct * sf + st_ * ss * cf
    R[:, 1, 0] = st_ * cf + ct * ss * sf
    R[:, 1, 1] = ct * cs
    R[:, 1, 2] = st_ * sf - ct * ss * cf
    R[:, 2, 0] = -cs * sf
    R[:, 2, 1] = ss
    R[:, 2, 2] = cs * cf
    return R


def euler_zxy_batch(R) -> np.ndarray:
    """(N, 3, 3) -> (N, 3) of (theta, psi, phi); same conventions as :func:`euler_zxy`."""
    R = np.asarray(R)
    c_psi = np.hypot(R[:, 0, 1], R[:, 1, 1])
    psi = np.arctan2(R[:, 2, 1], c_psi)
    locked = c_psi <= 1e-9
    theta = np.where(locked, np.arctan2(R[:, 1, 0], R[:, 0, 0]), np.arctan2(-R[:, 0, 1], R[:, 1, 1]))
    phi = np.where(locked, 0.0, np.arctan2(-R[:, 2, 0], R[:, 2, 2]))
    return np.stack([theta, psi, phi], axis=1)


def wrap_angle(a):
    """Wrap to (-pi, pi]; works on floats and arrays."""
    if isinstance(a, np.ndarray):
        return PI - np.mod(PI - a, TWO_PI)
    return PI - math.fmod(math.fmod(PI - a, TWO_PI) + TWO_PI, TWO_PI)


def fold_angle(a: float, period: float) -> float:
    """The angle congruent to ``a`` modulo ``period`` closest to zero, in (-period/2, period/2]."""
    half = 0.5 * period
    return half - math.fmod(math.fmod(half - a, period) + period, period)


def square_rolls(theta1: float, yaw: float, zero: float = 0.0) -> list[float]:
    """Wrist-roll candidates for a vertical grasp/place of a square thing of world yaw ``yaw`` at heading
    ``theta1``: the fold with the smallest turn of the roll joint (whose zero is the gripper frame's roll
    ``zero``, :attr:`~armbt.model.ArmModel.roll_zero`) first, then the other finger orientation (a quarter
    turn away)."""
    base = fold_angle(theta1 - yaw - zero, CUBE_SYMMETRY)
    alt = base - math.copysign(HALF_PI, base) if abs(base) > 1e-12 else HALF_PI
    return [zero + r for r in [base, alt] + ([-HALF_PI] if abs(base) <= 1e-12 else [])]
