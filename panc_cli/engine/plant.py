"""The robot: kinematics (1), dynamics (82)-(84), disturbances (80), (81)."""

from __future__ import annotations

import numpy as np

from panc_cli.engine.buffer import Buffer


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
    u: Buffer,
    q_dot: Buffer,
    v_dot: np.ndarray,
) -> None:
    """Writes q_dot (B, 3) from (1) and v_dot (B, 2) from (82), (84).

    cos, sin: (B,) of the robot's theta. The robot moves with u = v + d_v, (B, 2), which
    is written too; H = diag(m, I) as (B, 2); C = 0 (83).
    """
    np.add(v, d_v, out=u.array)
    u_l, omega = u.columns
    x_dot, y_dot, theta_dot = q_dot.columns
    np.multiply(u_l, cos, out=x_dot)  # (1)
    np.multiply(u_l, sin, out=y_dot)  # (1)
    np.copyto(theta_dot, omega)  # (1)
    np.subtract(
        (tau - tau_p) / H, d_v_dot, out=v_dot
    )  # (82), (84): H v_dot = tau - H d_v_dot - tau_p
