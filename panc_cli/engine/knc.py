"""Posture errors, sliding surfaces and the kinematic controller KNC (23)-(56)."""

from __future__ import annotations

import numpy as np

from panc_cli.engine.buffer import Buffer

# |k2 x~ + k3| below this, or a change of its sign, makes B0sigma singular (model.md).
SINGULAR_TOLERANCE = 1e-9
# With on_singular = floor, B0sigma^-1 divides by at least this instead.
SINGULAR_FLOOR = 1e-3


def posture_errors(
    q: np.ndarray,
    q_r: np.ndarray,
    cos: np.ndarray,
    sin: np.ndarray,
    e: Buffer,
    z_tilde: Buffer,
    trig: Buffer,
) -> None:
    """e = q_r - q with e_theta wrapped to (-pi, pi], and z~ = R(theta) e (23).

    q, q_r: (B, 3); cos, sin: (B,) of the robot's theta. Writes e and z_tilde, (B, 3)
    each, m, m, rad, and trig (B, 2): cos and sin of e_theta, which the feedforward
    needs too.
    """
    e_x, e_y, e_theta = e.columns
    cos_e, sin_e = trig.columns
    np.subtract(q_r, q, out=e.array)
    np.cos(e_theta, out=cos_e)
    np.sin(e_theta, out=sin_e)
    np.arctan2(sin_e, cos_e, out=e_theta)
    x_t, y_t, theta_t = z_tilde.columns
    np.add(cos * e_x, sin * e_y, out=x_t)  # (23)
    np.subtract(cos * e_y, sin * e_x, out=y_t)  # (23)
    np.copyto(theta_t, e_theta)


def sliding_surfaces(
    z_tilde: Buffer,
    k1: np.ndarray,
    k2: np.ndarray,
    k3: np.ndarray,
    sigma: Buffer,
    sigma_star: Buffer,
) -> np.ndarray:
    """sigma (26) and sigma* = B0sigma^T sigma (46), (47); returns the term k2 x~ + k3 of (37).

    z_tilde: (B, 3); gains: (B,). Writes sigma and sigma_star, (B, 2) each; term: (B,).
    """
    x_t, y_t, theta_t = z_tilde.columns
    sigma1, sigma2 = sigma.columns
    np.multiply(k1, x_t, out=sigma1)  # (26)
    np.add(k2 * y_t, k3 * theta_t, out=sigma2)  # (26)
    term = k2 * x_t + k3
    star1, star2 = sigma_star.columns
    np.multiply(-k1, sigma1, out=star1)  # (46)
    np.subtract(k1 * y_t * sigma1, term * sigma2, out=star2)  # (46)
    return term


def singular(term: np.ndarray, previous_term: np.ndarray) -> np.ndarray | None:
    """(B,) True where B0sigma is singular at this step or was crossed since the last.

    None, the common case, when no case is.
    """
    crossing = term * previous_term
    magnitude = np.abs(term)
    if crossing.min() >= 0 and magnitude.min() >= SINGULAR_TOLERANCE:
        return None
    return (magnitude < SINGULAR_TOLERANCE) | (crossing < 0)


def floored(term: np.ndarray) -> np.ndarray:
    """sign(term) max(|term|, floor), sign(0) = +1: the `floor` option's divisor."""
    return np.where(term < 0, -1.0, 1.0) * np.maximum(np.abs(term), SINGULAR_FLOOR)


def reference_terms(
    v_ref: np.ndarray, k1: np.ndarray, k2: np.ndarray, k3: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """k1 v_lr, k2 v_lr and k3 omega_ar, the factors of A0sigma (36) that the state leaves
    alone.

    v_ref: (..., B, 2); gains: (B,). Returns three (..., B).
    """
    v_lr, omega_ar = v_ref[..., 0], v_ref[..., 1]
    return k1 * v_lr, k2 * v_lr, k3 * omega_ar


def feedforward(
    z_tilde: Buffer,
    trig: Buffer,
    terms: tuple[np.ndarray, np.ndarray, np.ndarray],
    k1: np.ndarray,
    divisor: np.ndarray,
    out: Buffer,
) -> np.ndarray:
    """-B0sigma^-1 A0sigma (36)-(38), dsigma/dt = 0, into `out` (B, 2), m/s and rad/s.

    trig: (B, 2) cos and sin of e_theta before its wrapping, those of theta~ up to
    rounding; terms: the three (B,) of `reference_terms`; `divisor` is k2 x~ + k3, or its
    floored value on a singular step. Returns out's array.
    """
    k1_v_lr, k2_v_lr, k3_omega_ar = terms
    cos_e, sin_e = trig.columns
    ff1, ff2 = out.columns
    A1 = k1_v_lr * cos_e  # (36)
    A2 = k2_v_lr * sin_e + k3_omega_ar  # (36)
    np.divide(A2, divisor, out=ff2)  # (38)
    np.add(A1 / k1, z_tilde.columns[1] * ff2, out=ff1)  # (38)
    return out.array


def velocity_command(
    feedforward_: np.ndarray, P_hat_v: np.ndarray, sigma_star: np.ndarray, Kp: np.ndarray
) -> np.ndarray:
    """v_c = -B0sigma^-1 A0sigma - P_hat_v(sigma*) - Kp sigma* (52). (B, 2)."""
    return feedforward_ - P_hat_v - Kp * sigma_star  # (52)


def learning_rate(
    xi_row: np.ndarray, sigma_star: np.ndarray, Gamma: np.ndarray, out: np.ndarray
) -> np.ndarray:
    """dW_k/dt = Gamma xi(sigma*) sigma*_k, the law of (56) written for W-hat, into `out`.

    xi_row: (B, 1, L) the features as rows; sigma_star: (B, 2); Gamma: (B, 1), zero for a
    case without the neural term, whose weights then stay zero; out: (B, 2, L).
    """
    return np.multiply(xi_row, (Gamma * sigma_star)[:, :, None], out=out)  # (56)
