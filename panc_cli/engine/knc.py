"""Posture errors, sliding surfaces and the kinematic controller KNC (23)-(56)."""

from __future__ import annotations

import numpy as np

# |k2 x~ + k3| below this, or a change of its sign, makes B0sigma singular (model.md).
SINGULAR_TOLERANCE = 1e-9
# With on_singular = floor, B0sigma^-1 divides by at least this instead.
SINGULAR_FLOOR = 1e-3


def posture_errors(
    q: np.ndarray,
    q_r: np.ndarray,
    cos: np.ndarray,
    sin: np.ndarray,
    e: np.ndarray,
    z_tilde: np.ndarray,
    trig: np.ndarray,
) -> None:
    """e = q_r - q with e_theta wrapped to (-pi, pi], and z~ = R(theta) e (23).

    q, q_r: (B, 3); cos, sin: (B,) of the robot's theta. Writes e and z_tilde, (B, 3)
    each, m, m, rad, and trig (B, 2): cos and sin of e_theta, which the feedforward
    needs too.
    """
    np.subtract(q_r, q, out=e)
    np.cos(e[:, 2], out=trig[:, 0])
    np.sin(e[:, 2], out=trig[:, 1])
    np.arctan2(trig[:, 1], trig[:, 0], out=e[:, 2])
    z_tilde[:, 0] = cos * e[:, 0] + sin * e[:, 1]  # (23)
    z_tilde[:, 1] = cos * e[:, 1] - sin * e[:, 0]  # (23)
    z_tilde[:, 2] = e[:, 2]


def sliding_surfaces(
    z_tilde: np.ndarray,
    k1: np.ndarray,
    k2: np.ndarray,
    k3: np.ndarray,
    sigma: np.ndarray,
    sigma_star: np.ndarray,
) -> np.ndarray:
    """sigma (26) and sigma* = B0sigma^T sigma (46), (47); returns the term k2 x~ + k3 of (37).

    z_tilde: (B, 3); gains: (B,). Writes sigma and sigma_star, (B, 2) each; term: (B,).
    """
    x_t, y_t, th_t = z_tilde[:, 0], z_tilde[:, 1], z_tilde[:, 2]
    sigma1 = sigma[:, 0]
    np.multiply(k1, x_t, out=sigma1)  # (26)
    sigma[:, 1] = k2 * y_t + k3 * th_t  # (26)
    term = k2 * x_t + k3
    sigma_star[:, 0] = -k1 * sigma1  # (46)
    sigma_star[:, 1] = k1 * y_t * sigma1 - term * sigma[:, 1]  # (46)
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
) -> np.ndarray:
    """[k1 v_lr, k2 v_lr, k3 omega_ar], the factors of A0sigma (36) that the state leaves alone.

    v_ref: (..., B, 2); gains: (B,). Returns (..., B, 3).
    """
    v_lr, omega_ar = v_ref[..., 0], v_ref[..., 1]
    return np.stack([k1 * v_lr, k2 * v_lr, k3 * omega_ar], axis=-1)


def feedforward(
    z_tilde: np.ndarray,
    trig: np.ndarray,
    terms: np.ndarray,
    k1: np.ndarray,
    divisor: np.ndarray,
    out: np.ndarray,
) -> np.ndarray:
    """-B0sigma^-1 A0sigma (36)-(38), dsigma/dt = 0, into `out` (B, 2), m/s and rad/s.

    trig: (B, 2) cos and sin of e_theta before its wrapping, those of theta~ up to
    rounding; terms: (B, 3) from `reference_terms`; `divisor`
    is k2 x~ + k3, or its floored value on a singular step.
    """
    y_t = z_tilde[:, 1]
    A1 = terms[:, 0] * trig[:, 0]  # (36)
    A2 = terms[:, 1] * trig[:, 1] + terms[:, 2]  # (36)
    np.divide(A2, divisor, out=out[:, 1])  # (38)
    out[:, 0] = A1 / k1 + y_t * out[:, 1]  # (38)
    return out


def velocity_command(
    feedforward_: np.ndarray, P_hat_v: np.ndarray, sigma_star: np.ndarray, Kp: np.ndarray
) -> np.ndarray:
    """v_c = -B0sigma^-1 A0sigma - P_hat_v(sigma*) - Kp sigma* (52). (B, 2)."""
    return feedforward_ - P_hat_v - Kp * sigma_star  # (52)


def learning_rate(
    xi: np.ndarray, sigma_star: np.ndarray, Gamma: np.ndarray, out: np.ndarray
) -> np.ndarray:
    """dW_k/dt = Gamma xi(sigma*) sigma*_k, the law of (56) written for W-hat, into `out`.

    xi: (B, L); sigma_star: (B, 2); Gamma: (B,), zero for a case without the neural
    term, whose weights then stay zero; out: (B, 2, L).
    """
    return np.multiply(xi[:, None, :], (Gamma[:, None] * sigma_star)[:, :, None], out=out)  # (56)
