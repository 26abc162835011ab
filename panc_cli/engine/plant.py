"""The robot: kinematics (1), dynamics (82)-(84), disturbances (80), (81)."""

from __future__ import annotations

import numpy as np


def kinematic_disturbance(
    t: np.ndarray, offset: np.ndarray, amplitude: np.ndarray, frequency: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """d_v (80) and its analytic derivative at times `t`.

    t: (K,) s; offset, amplitude, frequency: (B, 2). Returns d_v and d_v_dot, (K, B, 2),
    in m/s and rad/s (per second for the derivative). Zero amplitude and offset: nominal.
    """
    angle = frequency[None] * t[:, None, None]
    wave = np.stack([np.sin(angle[..., 0]), np.cos(angle[..., 1])], axis=-1)
    wave_dot = np.stack([np.cos(angle[..., 0]), -np.sin(angle[..., 1])], axis=-1)
    d_v = offset[None] + amplitude[None] * wave  # (80)
    d_v_dot = amplitude[None] * frequency[None] * wave_dot
    return d_v, d_v_dot


def friction(v_m: np.ndarray, f_s: np.ndarray) -> np.ndarray:
    """Coulomb friction tau_p = f_s * sgn(v_m) (81), sgn(0) = 0. (B, 2), N."""
    return f_s * np.sign(v_m)  # (81)


def derivatives(
    cos: np.ndarray,
    sin: np.ndarray,
    v: np.ndarray,
    d_v: np.ndarray,
    d_v_dot: np.ndarray,
    tau: np.ndarray,
    tau_p: np.ndarray,
    H: np.ndarray,
    q_dot: np.ndarray,
    v_dot: np.ndarray,
) -> None:
    """Writes q_dot (B, 3) from (1) and v_dot (B, 2) from (82), (84).

    cos, sin: (B,) of the robot's theta. The robot moves with u = v + d_v;
    H = diag(m, I) as (B, 2); C = 0 (83).
    """
    u = v + d_v
    q_dot[:, 0] = u[:, 0] * cos  # (1)
    q_dot[:, 1] = u[:, 0] * sin  # (1)
    q_dot[:, 2] = u[:, 1]  # (1)
    np.subtract(
        (tau - tau_p) / H, d_v_dot, out=v_dot
    )  # (82), (84): H v_dot = tau - H d_v_dot - tau_p
