"""The torque controllers: CTC (85), (86), NNC (88)-(90) and TNC (61)-(70).

Each law takes the velocity command's derivative v_c_dot and the error e_c = v_c - v_m
(60), both (B, 2), and returns the torque (B, 2) in N (N m for the second channel),
with the time derivatives of its adaptive states.
"""

from __future__ import annotations

import numpy as np

from panc_cli.engine import rbf


def ctc(v_c_dot: np.ndarray, e_c: np.ndarray, H: np.ndarray, Kr: np.ndarray) -> np.ndarray:
    """tau = H (v_c_dot + K_r e_c) (85), (86), with the true H = diag(m, I) as (B, 2)."""
    return H * (v_c_dot + Kr * e_c)  # (85), (86)


def nnc(
    v_c_dot: np.ndarray, e_c: np.ndarray, W: np.ndarray, Gamma: np.ndarray, Kv: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """tau = diag(v_c_dot) W + Kv e_c (88), (89) and dW/dt = Gamma diag(v_c_dot) e_c (90).

    W = [m_hat, I_hat]: (B, 2).
    """
    tau = v_c_dot * W + Kv * e_c  # (88)
    W_dot = Gamma * v_c_dot * e_c  # (90): dW~/dt = -dW/dt
    return tau, W_dot


def tnc(
    v_c_dot: np.ndarray,
    e_c: np.ndarray,
    E: np.ndarray,
    q: np.ndarray,
    W_H: np.ndarray,
    W_P: np.ndarray,
    p: dict[str, np.ndarray],
) -> dict[str, np.ndarray]:
    """The proposed torque controller TNC: DNC plus RNC (61), (62), (65), (70).

    E: (B, 2) integral of e_c; q: (B, 3) posture as integrated; W_H: (B, 2, L_H) inertia
    weights; W_P: (B, 2, L_P) robust-term weights; p: the TNC's per-case arrays (gains,
    centres, widths). Returns tau, s, H_hat, P_hat_s and the derivatives E_dot, W_H_dot,
    W_P_dot.
    """
    Lambda = p["Lambda"]
    s = e_c + Lambda * E  # (61)
    v_r_dot = v_c_dot + Lambda * e_c  # (61)
    xi_H = rbf.features(q, p["centres_H"], p["width_H"])
    H_hat = rbf.output(W_H, xi_H)  # (62): the diagonal of H-hat
    xi_P = rbf.features(s, p["centres_P"], p["width_P"])
    P_hat_s = rbf.output(W_P, xi_P)  # (65)
    tau = H_hat * v_r_dot + (p["Ks"] + 1.0) * s + P_hat_s  # (62), C-hat = 0 since C = 0 (83)
    norm_s = np.sqrt(np.sum(s * s, axis=1))[:, None, None]
    W_H_dot = p["Gamma_H"][:, :, None] * (
        xi_H[:, None, :] * (v_r_dot * s)[:, :, None] - p["k_H"][:, None, None] * norm_s * W_H
    )  # (70)
    W_P_dot = p["Gamma_P"][:, :, None] * (
        xi_P[:, None, :] * s[:, :, None] - p["k_P"][:, None, None] * norm_s * W_P
    )  # (70)
    return {
        "tau": tau,
        "s": s,
        "H_hat": H_hat,
        "P_hat_s": P_hat_s,
        "E_dot": e_c,
        "W_H_dot": W_H_dot,
        "W_P_dot": W_P_dot,
    }
