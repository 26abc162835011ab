"""The reference trajectory (21), generated from analytic coordinates.

Every trajectory of the experiment file is, per axis, p(t) = p0 + c t + a sin(w t + phi):
the figure eight (section 4), a circle and a straight line are choices of these five
numbers. theta_r, v_lr and omega_ar then follow from (21).
"""

from __future__ import annotations

import math

import numpy as np

from panc_cli.config import Circle, FigureEight, Line, Parameters

# Columns of a trajectory's coefficient row: for x then y, (p0, c, a, w, phi).
COEFFICIENTS = 10


def coefficients(parameters: Parameters) -> np.ndarray:
    """The (10,) coefficients (p0, c, a, w, phi) of x_r then y_r for one case."""
    path = parameters.trajectory
    if isinstance(path, FigureEight):
        (a_x, a_y), (w_x, w_y) = path.amplitude, path.frequency
        rows = [(0.0, 0.0, a_x, w_x, 0.0), (0.0, 0.0, a_y, w_y, 0.0)]
    elif isinstance(path, Circle):
        c_x, c_y = path.center
        r, w = path.radius, path.angular_rate
        rows = [(c_x, 0.0, r, w, 0.0), (c_y, 0.0, r, w, -math.pi / 2)]
    elif isinstance(path, Line):
        (x_0, y_0), (v_x, v_y) = path.start, path.velocity
        rows = [(x_0, v_x, 0.0, 0.0, 0.0), (y_0, v_y, 0.0, 0.0, 0.0)]
    else:  # pragma: no cover - the config admits no other kind
        raise TypeError(f"unknown trajectory {path!r}")
    return np.array(rows, dtype=float).reshape(COEFFICIENTS)


def reference(t: np.ndarray, coeffs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Reference posture and velocities at times `t`.

    t: (K,) s; coeffs: (B, 10) from `coefficients`.
    Returns q_r (K, B, 3) [m, m, rad] and v_ref (K, B, 2) [m/s, rad/s].
    """
    t = t[:, None]
    axes = []
    for start in (0, 5):
        p0, c, a, w, phi = (coeffs[None, :, start + i] for i in range(5))
        angle = w * t + phi
        sin, cos = np.sin(angle), np.cos(angle)
        axes.append((p0 + c * t + a * sin, c + a * w * cos, -a * w * w * sin))
    (x_r, x_dot, x_ddot), (y_r, y_dot, y_ddot) = axes
    speed2 = x_dot * x_dot + y_dot * y_dot
    theta_r = np.arctan2(y_dot, x_dot)  # (21), k = 0: forward motion
    v_lr = np.sqrt(speed2)  # (21)
    omega_ar = (y_ddot * x_dot - x_ddot * y_dot) / speed2  # (21)
    return np.stack([x_r, y_r, theta_r], axis=-1), np.stack([v_lr, omega_ar], axis=-1)
