"""The fit: offsets, compliance, the marker's place and the camera's lean from marker observations."""

from __future__ import annotations

import math

import numpy as np

from ..errors import ArmbtError
from .data import ArmCalibration
from .sag import holding_torques, predicted_marker


def fitted_joints(model) -> tuple[int, ...]:
    """The joints that move the gripper point, whose offsets the fit estimates: waist, shoulder, elbow, wrist."""
    return (0, model.shoulder, model.elbow, model.wrist)



#: prior widths: the marker is stuck on roughly where the procedure says (within about 10 mm), offsets are a
#: few degrees at most -- these keep the fit well posed where the poses alone leave a direction weak
MARKER_PRIOR = 0.010
OFFSET_PRIOR = math.radians(5.0)
#: prior width of the camera's lean (m of sideways error per m of height): a principal point off by 3 px at
#: f = 900 px puts a point on the board right and one 0.1 m above it 0.33 mm aside (PnP takes the error up as a
#: camera shift, exact on the board's plane only); 5 mm/m is such an error of 4.5 px
LEAN_PRIOR = 0.005


def observed_marker(predicted: np.ndarray, lean) -> np.ndarray:
    """Where a camera with a ``lean`` (see :attr:`ArmCalibration.camera_lean`) sees markers really at
    ``predicted`` (N, 3): each moved sideways by lean x its height."""
    out = np.array(predicted, dtype=float)
    out[:, :2] += out[:, 2:3] * np.asarray(lean, dtype=float)[None, :]
    return out


def fit(model, q_encoder, observed, marker_guess, *, iterations: int = 50) -> ArmCalibration:
    """Levenberg-Marquardt fit of the offsets (:func:`fitted_joints`), the compliance and the marker's place on the
    gripper's top (x, y; its height ``marker_guess[2]`` is held, see :data:`MARKER_GUESS`) to marker observations
    ``observed`` (N, 3) at encoder angles ``q_encoder`` (N, n), with weak priors (:data:`MARKER_PRIOR`,
    :data:`OFFSET_PRIOR`); observations more than 4 sigma off the first fit (a mis-detection) are dropped and
    the fit repeated. The camera's lean (:func:`observed_marker`, prior :data:`LEAN_PRIOR`) is fitted beside
    them: left out, a principal point 2-3 px off moves the shoulder's offset by 0.03-0.04 deg (twin, typical)."""
    q_encoder = np.asarray(q_encoder, dtype=float)
    observed = np.asarray(observed, dtype=float)
    n = q_encoder.shape[1]
    if len(observed) < 8:
        raise ArmbtError(f"arm calibration needs at least 8 marker observations, got {len(observed)}")
    guess = np.asarray(marker_guess, dtype=float)
    fitted = list(fitted_joints(model))
    m = len(fitted)
    torques = holding_torques(model, q_encoder)

    stiff = [False]  # the compliance held at 0: a stiff arm's fit lands on either side of it, and below is not physical

    def unpack(x):
        offsets = np.zeros(n)
        offsets[fitted] = x[:m]
        return offsets, 0.0 if stiff[0] else x[m], np.array([x[m + 1], x[m + 2], guess[2]]), x[m + 3 : m + 5]

    def seen(x, rows):
        offsets, compliance, marker, lean = unpack(x)
        return observed_marker(predicted_marker(model, q_encoder[rows], offsets, compliance, marker, torques[rows]),
                               lean)

    def solve(keep):
        def residual(x):
            _, _, marker, lean = unpack(x)
            r = (seen(x, keep) - observed[keep]).ravel()
            prior = np.concatenate([x[:m] / OFFSET_PRIOR, (marker[:2] - guess[:2]) / MARKER_PRIOR,
                                    lean / LEAN_PRIOR]) * 1e-3
            return np.concatenate([r, prior])

        x = np.concatenate([np.zeros(m), [0.0], guess[:2], [0.0, 0.0]])
        r = residual(x)
        damping = 1e-3
        for _ in range(iterations):
            J = np.empty((len(r), len(x)))
            for k in range(len(x)):
                step = np.zeros(len(x))
                step[k] = 1e-7
                J[:, k] = (residual(x + step) - r) / 1e-7
            A, g = J.T @ J, J.T @ r
            dx = np.linalg.solve(A + damping * np.diag(np.diag(A) + 1e-12), -g)
            r_new = residual(x + dx)
            if r_new @ r_new < r @ r:
                x, r, damping = x + dx, r_new, damping / 3
                if np.max(np.abs(dx)) < 1e-10:
                    break
            else:
                damping *= 5
        return x

    every = np.ones(len(observed), dtype=bool)
    keep = every
    x = solve(keep)
    errors = np.linalg.norm(seen(x, every) - observed, axis=1)
    sigma = max(float(np.sqrt(np.mean(errors[keep] ** 2))), 0.0005)
    if np.any(errors > 4 * sigma) and (errors <= 4 * sigma).sum() >= 8:
        keep = errors <= 4 * sigma
        x = solve(keep)
        errors = np.linalg.norm(seen(x, every) - observed, axis=1)
    if unpack(x)[1] < 0:  # refit the rest with the arm stiff (a file's compliance is in [0, 0.5))
        stiff[0] = True
        x = solve(keep)
        errors = np.linalg.norm(seen(x, every) - observed, axis=1)
    offsets, compliance, marker, lean = unpack(x)
    rms = float(np.sqrt(np.mean(errors[keep] ** 2)))
    return ArmCalibration(offsets=offsets, compliance=float(compliance), marker_offset=marker, residual_rms=rms,
                          poses=int(keep.sum()), camera_lean=np.asarray(lean, dtype=float))

