"""The torque controllers: CTC (85), (86), NNC (88)-(90) and TNC (61)-(70).

Each law takes the velocity command's derivative v_c_dot and the error e_c = v_c - v_m
(60), both (B, 2), and returns the torque (B, 2) in N (N m for the second channel),
with the time derivatives of its adaptive states.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from panc_cli.engine import rbf
from panc_cli.engine.buffer import Buffer


def ctc(
    v_c_dot: np.ndarray,
    e_c: np.ndarray,
    H: np.ndarray,
    Kr: np.ndarray,
    out: np.ndarray | None = None,
) -> np.ndarray:
    """tau = H (v_c_dot + K_r e_c) (85), (86), with the true H = diag(m, I) as (B, 2),
    into `out` if given."""
    return np.multiply(H, v_c_dot + Kr * e_c, out=out)  # (85), (86)


def nnc(
    v_c_dot: np.ndarray,
    e_c: np.ndarray,
    W: np.ndarray,
    Gamma: np.ndarray,
    Kv: np.ndarray,
    tau: np.ndarray,
    W_dot: np.ndarray,
) -> None:
    """tau = diag(v_c_dot) W + Kv e_c (88), (89) and dW/dt = Gamma diag(v_c_dot) e_c (90).

    W = [m_hat, I_hat]: (B, 2). Writes tau and W_dot, (B, 2) each.
    """
    np.add(v_c_dot * W, Kv * e_c, out=tau)  # (88)
    np.multiply(Gamma * v_c_dot, e_c, out=W_dot)  # (90): dW~/dt = -dW/dt


@dataclass(frozen=True)
class TncParameters:
    """The TNC's per-case constants for the Bt TNC cases of a batch.

    Lambda, Ks, Gamma_H, Gamma_P: (Bt, 2) diagonals; k_H, k_P: (Bt, 1); layer_H on
    q (3 inputs), layer_P on s (2 inputs). The scratch buffers below are made on first
    use and overwritten by every step.
    """

    Lambda: np.ndarray
    Ks: np.ndarray
    Gamma_H: np.ndarray
    k_H: np.ndarray
    Gamma_P: np.ndarray
    k_P: np.ndarray
    layer_H: rbf.Layer
    layer_P: rbf.Layer

    @cached_property
    def damping(self) -> np.ndarray:
        """The diagonal of K_s + I_n, the gain on s in (62), (Bt, 2)."""
        return self.Ks + 1.0

    @cached_property
    def leak_H(self) -> np.ndarray:
        """Gamma_H k_H, (Bt, 2): times ||s||, the rate at which (70) shrinks W_H."""
        return self.Gamma_H * self.k_H

    @cached_property
    def leak_P(self) -> np.ndarray:
        """Gamma_P k_P, (Bt, 2): times ||s||, the rate at which (70) shrinks W_P."""
        return self.Gamma_P * self.k_P

    @cached_property
    def s(self) -> Buffer:
        """Scratch for s (61), (Bt, 2)."""
        return Buffer.zeros(len(self.Lambda), 2)

    @cached_property
    def norm_s(self) -> Buffer:
        """Scratch for ||s||, (Bt, 1)."""
        return Buffer.zeros(len(self.Lambda), 1)

    @cached_property
    def work_H(self) -> tuple[np.ndarray, np.ndarray]:
        """Scratch for the two terms of the law of W_H (70), (Bt, 2, L_H) each."""
        return _terms(self.layer_H)

    @cached_property
    def work_P(self) -> tuple[np.ndarray, np.ndarray]:
        """Scratch for the two terms of the law of W_P (70), (Bt, 2, L_P) each."""
        return _terms(self.layer_P)


def _terms(layer: rbf.Layer) -> tuple[np.ndarray, np.ndarray]:
    """Two zero arrays (Bt, 2, L) for a layer of Bt cases and L neurons."""
    shape = (len(layer.xi), 2, layer.xi.shape[1])
    return np.zeros(shape), np.zeros(shape)


def tnc(
    v_c_dot: np.ndarray,
    e_c: np.ndarray,
    E: np.ndarray,
    q: Buffer,
    W_H: np.ndarray,
    W_P: np.ndarray,
    p: TncParameters,
    W_H_dot: np.ndarray,
    W_P_dot: np.ndarray,
    tau: np.ndarray,
    H_hat: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """The proposed torque controller TNC: DNC plus RNC (61), (62), (65), (70).

    E: (Bt, 2) integral of e_c; q: the (Bt, 3) posture as integrated, a Buffer over the
    state; W_H: (Bt, 2, L_H) inertia weights; W_P: (Bt, 2, L_P) robust-term weights.
    Writes tau and H_hat, (Bt, 2) each, and the weights' time derivatives into W_H_dot
    and W_P_dot (same shapes as the weights); returns s and P_hat_s, (Bt, 2) each, s
    being p's buffer, which the next call overwrites. E's derivative is e_c.
    """
    s = np.add(e_c, p.Lambda * E, out=p.s.array)  # (61)
    v_r_dot = v_c_dot + p.Lambda * e_c  # (61)
    xi_H = p.layer_H.features(q)
    rbf.output(W_H, xi_H, out=H_hat)  # (62): the diagonal of H-hat
    xi_P = p.layer_P.features(p.s)
    P_hat_s = rbf.output(W_P, xi_P)  # (65)
    np.add(H_hat * v_r_dot + p.damping * s, P_hat_s, out=tau)  # (62), C-hat = 0 since C = 0 (83)
    np.hypot(*p.s.columns, out=p.norm_s.columns[0])  # ||s||
    norm_s = p.norm_s.array
    _learn(xi_H, p.Gamma_H * v_r_dot * s, p.leak_H * norm_s, W_H, W_H_dot, p.work_H)  # (70)
    _learn(xi_P, p.Gamma_P * s, p.leak_P * norm_s, W_P, W_P_dot, p.work_P)  # (70)
    return s, P_hat_s


def _learn(
    xi: np.ndarray,
    gain: np.ndarray,
    leak: np.ndarray,
    W: np.ndarray,
    W_dot: np.ndarray,
    work: tuple[np.ndarray, np.ndarray],
) -> None:
    """dW_k/dt = gain_k xi - leak_k W_k, the form of both laws of (70), into W_dot.

    xi: (Bt, L); gain, leak: (Bt, 2); W, W_dot: (Bt, 2, L); work: two (Bt, 2, L) scratch.
    """
    grown, leaked = work
    # einsum forms these outer products faster than broadcasting over the short L axis.
    np.einsum("bl,bk->bkl", xi, gain, out=grown)
    np.einsum("bk,bkl->bkl", leak, W, out=leaked)
    np.subtract(grown, leaked, out=W_dot)  # (70)
