"""Each equation of the engine on its own, against numbers worked out by hand.

The hand numbers start from the paper's initial pose q(0) = [0.2, -0.3, pi/3] and the
reference at t = 0: x_r = y_r = 0, x_r' = 0.1, y_r' = 0.05, x_r'' = y_r'' = 0, so
theta_r = atan2(0.05, 0.1) = 0.46364761 rad, v_lr = sqrt(0.0125) = 0.11180340 m/s and
omega_ar = 0. Intermediate values are written to 8 significant digits, hence the
relative tolerance of 1e-6 of the hand checks.

The learning laws are checked for their sign against a Lyapunov function: see each test.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml
from conftest import PAPER

from panc_cli.config import TNC, Case, Network, Parameters, PostureNetwork, parse_experiment
from panc_cli.engine import kernel
from panc_cli.engine.pack import Layer, coefficients, layer
from panc_cli.engine.pack import features as layer_features
from panc_cli.engine.simulate import CaseResult, run_batch

HAND = 1e-6  # relative tolerance of the hand-worked numbers
Q0 = np.array([[0.2, -0.3, math.pi / 3]])
K1, K2, K3 = 1.0, 1.0, 0.25
KP = np.array([[7.5, 15.0]])
H_TRUE = np.array([[22.9644, 0.4732]])

# Hand-worked at q(0), t = 0 (see the tests below for the arithmetic).
X_TILDE, Y_TILDE, THETA_TILDE = 0.15980762, 0.32320508, -0.58354994
SIGMA_STAR = (-0.15980762, -0.021015467)
V_C = (1.2432740, 0.16491137)

# The laws are scalar functions; these helpers give their values as (1, n) rows.


def reference(t: float) -> tuple[np.ndarray, np.ndarray]:
    """q_r (1, 3) and v_ref (1, 2) of the paper's figure eight at time t (21)."""
    x_r, y_r, theta_r, v_lr, omega_ar = kernel.reference(t, np.array(coefficients(Parameters())))
    return np.array([[x_r, y_r, theta_r]]), np.array([[v_lr, omega_ar]])


def at_t0() -> tuple[np.ndarray, np.ndarray]:
    return reference(0.0)


def errors(q: np.ndarray, q_r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """e and z~ (1, 3) each, for the posture q and the reference q_r, (1, 3) each."""
    (x, y, theta), (x_r, y_r, theta_r) = q[0], q_r[0]
    e_x, e_y, e_theta, _, _ = kernel.posture_errors(x, y, theta, x_r, y_r, theta_r)
    z_tilde = kernel.robot_frame(e_x, e_y, e_theta, math.cos(theta), math.sin(theta))
    return np.array([[e_x, e_y, e_theta]]), np.array([z_tilde])


def surfaces(z_tilde: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """sigma (1, 2), sigma* (1, 2) and k2 x~ + k3 (1,) at z~ (1, 3)."""
    sigma1, sigma2, D, star1, star2 = kernel.sliding_surfaces(*z_tilde[0], K1, K2, K3)
    return np.array([[sigma1, sigma2]]), np.array([[star1, star2]]), np.array([D])


def feedforward(z_tilde: np.ndarray, v_ref: np.ndarray, divisor: np.ndarray) -> np.ndarray:
    """-B0sigma^-1 A0sigma (1, 2) at z~ (1, 3), v_ref (1, 2), dividing by `divisor` (1,)."""
    theta_t = z_tilde[0, 2]
    ff = kernel.feedforward(
        z_tilde[0, 1],
        math.cos(theta_t),
        math.sin(theta_t),
        *v_ref[0],
        K1,
        K2,
        K3,
        float(divisor[0]),
    )
    return np.array([ff])


def velocity_command(
    ff: np.ndarray, P_hat_v: np.ndarray, sigma_star: np.ndarray, Kp: np.ndarray
) -> np.ndarray:
    """v_c (52), (1, 2), channel by channel."""
    return np.array(
        [
            [
                kernel.velocity_command(ff[0, k], P_hat_v[0, k], sigma_star[0, k], Kp[0, k])
                for k in (0, 1)
            ]
        ]
    )


def features(network: Network, x: np.ndarray) -> np.ndarray:
    """xi (1, L) of a network at x (1, n) (11), by the kernel's layer."""
    return layer_features(network, x[0])[None]


def outputs(W: np.ndarray, xi: np.ndarray) -> np.ndarray:
    """The outputs (1, 2) of the subnets W (1, 2, L) at xi (1, L) (12)."""
    return np.array([kernel.outputs(W[0], xi[0])])


def test_reference_at_t0() -> None:
    """(21): theta_r = atan2(0.05, 0.1), v_lr = sqrt(0.1^2 + 0.05^2), omega_ar = 0."""
    q_r, v_ref = at_t0()
    np.testing.assert_allclose(q_r, [[0.0, 0.0, 0.46364761]], rtol=HAND, atol=1e-15)
    np.testing.assert_allclose(v_ref, [[0.11180340, 0.0]], rtol=HAND, atol=1e-15)


def peaks_at(network: Network, neurons: list[int], centres: list[list[float]]) -> None:
    """Neuron l of the layer is the one at 1 (its maximum) when x is centre c_l."""
    for neuron, centre in zip(neurons, centres, strict=True):
        xi = layer_features(network, np.array(centre, dtype=float))
        assert xi.shape == (network.neurons,)
        assert xi[neuron] == pytest.approx(1.0, rel=1e-15) and np.argmax(xi) == neuron, centre


def test_rbf_centres() -> None:
    """Diagonal: centre l at -1 + 2 l / 24; grid: p points per axis, first axis slowest."""
    assert layer(Network(), 2) == Layer(-1.0, 1 / 12, 25, False)
    peaks_at(Network(), [0, 6, 12, 24], [[-1, -1], [-0.5, -0.5], [0, 0], [1, 1]])
    assert layer(Network(layout="grid"), 2) == Layer(-1.0, 0.5, 5, True)
    peaks_at(Network(layout="grid"), [0, 1, 5, 24], [[-1, -1], [-1, -0.5], [-0.5, -1], [1, 1]])
    cube = PostureNetwork(neurons=27, layout="grid", range=(-2.0, 2.0))
    assert layer(cube, 3) == Layer(-2.0, 2.0, 3, True)
    peaks_at(
        cube,
        [0, 1, 3, 9, 26],
        [[-2, -2, -2], [-2, -2, 0], [-2, 0, -2], [0, -2, -2], [2, 2, 2]],
    )


def test_rbf_features() -> None:
    """(11) xi_l(x) = exp(-||x - c_l||^2 / (2 b^2)), at sigma*(0) and at q(0).

    KNC net, b^2 = 1.5, at sigma* = [-0.15980762, -0.021015467]:
      l = 0, c = (-1, -1): ||.||^2 = 0.84019238^2 + 0.97898453^2 = 1.6643339,
                           xi = exp(-1.6643339 / 3) = 0.57419973;
      l = 12, c = (0, 0):  ||.||^2 = 0.025538476 + 0.00044165 = 0.025980126,
                           xi = exp(-0.025980126 / 3) = 0.99137735.
    TNC inertia net, b = 4, at q(0) = [0.2, -0.3, 1.0471976]:
      l = 0, c = (-1, -1, -1): 1.2^2 + 0.7^2 + 2.0471976^2 = 6.1210178,
                               xi = exp(-6.1210178 / 32) = 0.82589981;
      l = 12, c = 0: 0.04 + 0.09 + 1.0966227 = 1.2266227, xi = exp(-1.2266227 / 32) = 0.96239341.
    """
    xi = features(Network(), np.array([SIGMA_STAR]))
    assert xi.shape == (1, 25)
    np.testing.assert_allclose(xi[0, [0, 12]], [0.57419973, 0.99137735], rtol=HAND)
    # sigma* < 0: the centre just below the middle (-1/12) is nearer than the one above.
    assert xi[0, 11] > xi[0, 13]
    xi_H = features(Network(width=4.0), Q0)
    np.testing.assert_allclose(xi_H[0, [0, 12]], [0.82589981, 0.96239341], rtol=HAND)
    W = np.zeros((1, 2, 25))
    W[0, 0, 12], W[0, 1, 0] = 2.0, -1.0
    np.testing.assert_allclose(outputs(W, xi), [[2 * 0.99137735, -0.57419973]], rtol=HAND)


def test_posture_errors_and_sliding_surfaces() -> None:
    """(23), (26), (46) at q(0).

    e = q_r - q = [-0.2, 0.3, 0.46364761 - 1.0471976 = -0.58354994];
    cos(pi/3) = 0.5, sin(pi/3) = 0.86602540:
      x~ =  0.5 (-0.2) + 0.86602540 (0.3) = -0.1 + 0.25980762 = 0.15980762
      y~ = -0.86602540 (-0.2) + 0.5 (0.3) = 0.17320508 + 0.15 = 0.32320508
      th~ = -0.58354994
    sigma = [k1 x~, k2 y~ + k3 th~] = [0.15980762, 0.32320508 - 0.14588749 = 0.17731759]
    k2 x~ + k3 = 0.40980762
    sigma* = [-k1 sigma1, k1 y~ sigma1 - (k2 x~ + k3) sigma2]
           = [-0.15980762, 0.051650601 - 0.072666068 = -0.021015467]
    """
    q_r, _ = at_t0()
    e, z_tilde = errors(Q0, q_r)
    np.testing.assert_allclose(e, [[-0.2, 0.3, -0.58354994]], rtol=HAND)
    np.testing.assert_allclose(z_tilde, [[X_TILDE, Y_TILDE, THETA_TILDE]], rtol=HAND)
    sigma, sigma_star, term = surfaces(z_tilde)
    np.testing.assert_allclose(sigma, [[0.15980762, 0.17731759]], rtol=HAND)
    np.testing.assert_allclose(term, [0.40980762], rtol=HAND)
    np.testing.assert_allclose(sigma_star, [SIGMA_STAR], rtol=HAND)


def test_heading_error_is_wrapped_and_heading_is_not() -> None:
    """e_theta in (-pi, pi]: a robot that has turned twice more has the same errors."""
    q_r, _ = at_t0()
    turned = Q0 + np.array([[0.0, 0.0, 4 * math.pi]])
    e, z_tilde = errors(turned, q_r)
    np.testing.assert_allclose(e, [[-0.2, 0.3, -0.58354994]], rtol=HAND)
    np.testing.assert_allclose(z_tilde, [[X_TILDE, Y_TILDE, THETA_TILDE]], rtol=HAND)
    e, _ = errors(np.array([[0.0, 0.0, -3.0]]), np.array([[0.0, 0.0, 3.0]]))
    assert e[0, 2] == pytest.approx(6.0 - 2 * math.pi, rel=1e-12)


@pytest.mark.parametrize("t", [0.0, 7.0, 31.0])
def test_feedforward_at_zero_error_is_the_reference_velocity(t: float) -> None:
    """-B0sigma^-1 A0sigma = [v_lr, omega_ar] when q = q_r.

    With z~ = 0: A0sigma = [k1 v_lr, k3 omega_ar], B0sigma = [[-k1, 0], [0, -k3]].
    At t = 0, omega_ar = 0; at 7 s and 31 s it is not, which tests the second row.
    """
    q_r, v_ref = reference(t)
    _, z_tilde = errors(q_r, q_r)
    np.testing.assert_array_equal(z_tilde, 0.0)
    _, _, term = surfaces(z_tilde)
    np.testing.assert_allclose(feedforward(z_tilde, v_ref, term), v_ref, rtol=1e-14)
    if t > 0:
        assert abs(v_ref[0, 1]) > 1e-3


def test_velocity_command_at_the_initial_pose() -> None:
    """(36)-(38), (52) at q(0).

    A0sigma = [k1 v_lr cos th~, k2 v_lr sin th~ + k3 omega_ar]
            = [0.11180340 (0.83451193), 0.11180340 (-0.55098987)] = [0.093301271, -0.061602541]
    -B0sigma^-1 A0sigma = [A1 / k1 + y~ A2 / (k2 x~ + k3), A2 / (k2 x~ + k3)]
            = [0.093301271 - 0.019909931 / 0.40980762, -0.061602541 / 0.40980762]
            = [0.044716879, -0.15032063]
    v_c = that - P_hat_v - Kp sigma*, P_hat_v = 0
        = [0.044716879 + 7.5 (0.15980762), -0.15032063 + 15 (0.021015467)]
        = [1.2432740, 0.16491137]
    """
    q_r, v_ref = at_t0()
    _, z_tilde = errors(Q0, q_r)
    _, sigma_star, term = surfaces(z_tilde)
    ff = feedforward(z_tilde, v_ref, term)
    np.testing.assert_allclose(ff, [[0.044716879, -0.15032063]], rtol=HAND)
    v_c = velocity_command(ff, np.zeros((1, 2)), sigma_star, KP)
    np.testing.assert_allclose(v_c, [V_C], rtol=HAND)
    P_hat_v = np.array([[0.25, -0.5]])
    np.testing.assert_allclose(
        velocity_command(ff, P_hat_v, sigma_star, KP),
        [[V_C[0] - 0.25, V_C[1] + 0.5]],
        rtol=HAND,
    )


def test_first_recorded_step_of_a_run_is_the_hand_worked_one() -> None:
    """The time loop's step 0 at q(0), v(0) = 0: the same numbers, and CTC's torque.

    v_c_dot = 0 at step 0, v_m = v(0) = 0, so e_c = v_c and
    tau = H K_r e_c = [22.9644 (5) (1.2432740), 0.4732 (5) (0.16491137)] = [142.75521, 0.39018030].
    """
    data = yaml.safe_load(PAPER.read_text())
    data["simulation"].update(duration=0.001, record_every=1)
    data["grid"] = {"scenario": ["nominal"], "knc": ["plain"], "torque": ["ctc"]}
    (result,) = run_batch(parse_experiment(yaml.safe_dump(data)).cases)
    assert result.status == "ok" and len(result.time) == 2
    first = {name: values[0] for name, values in result.signals.items()}
    np.testing.assert_allclose(first["z_tilde"], [X_TILDE, Y_TILDE, THETA_TILDE], rtol=HAND)
    np.testing.assert_allclose(first["sigma_star"], SIGMA_STAR, rtol=HAND)
    np.testing.assert_allclose(first["v_c"], V_C, rtol=HAND)
    np.testing.assert_allclose(first["e_c"], V_C, rtol=HAND)
    np.testing.assert_allclose(first["tau"], [142.75521, 0.39018030], rtol=HAND)
    np.testing.assert_array_equal(first["sigma_dot"], 0.0)


# Torque laws at the initial pose: e_c = v_c(0) (v(0) = 0) and a chosen v_c_dot.
E_C = np.array([V_C])
V_C_DOT = np.array([[0.5, -2.0]])


def test_ctc_torque() -> None:
    """(85), (86): tau = H (v_c_dot + K_r e_c)
    = [22.9644 (0.5 + 5 (1.2432740)), 0.4732 (-2 + 5 (0.16491137))] = [154.23741, -0.55621970]."""
    tau = np.array([[kernel.ctc(V_C_DOT[0, k], E_C[0, k], H_TRUE[0, k], 5.0) for k in (0, 1)]])
    np.testing.assert_allclose(tau, [[154.23741, -0.55621970]], rtol=HAND)


def test_nnc_torque_and_law() -> None:
    """(88)-(90) with W = [m^, I^] = [20, 0.5]:
    tau = v_c_dot W + K_v e_c = [0.5 (20) + 45 (1.2432740), -2 (0.5) + 25 (0.16491137)]
        = [65.947330, 3.1227843];
    dW/dt = Gamma v_c_dot e_c = [120 (0.5) (1.2432740), 25 (-2) (0.16491137)]
          = [74.596440, -8.2455685]."""
    W, Gamma, Kv = np.array([[20.0, 0.5]]), np.array([[120.0, 25.0]]), np.array([[45.0, 25.0]])
    laws = [kernel.nnc(V_C_DOT[0, k], E_C[0, k], W[0, k], Kv[0, k], Gamma[0, k]) for k in (0, 1)]
    tau, W_dot = np.array([[law[0] for law in laws]]), np.array([[law[1] for law in laws]])
    np.testing.assert_allclose(tau, [[65.947330, 3.1227843]], rtol=HAND)
    np.testing.assert_allclose(W_dot, [[74.596440, -8.2455685]], rtol=HAND)


def run_tnc(tnc: TNC, E: np.ndarray, W_H: np.ndarray, W_P: np.ndarray) -> tuple[np.ndarray, ...]:
    """tau, s, H_hat, P_hat_s, W_H_dot, W_P_dot at q(0), e_c = v_c(0) and V_C_DOT, through
    the laws (61), (62), (65), (70) channel by channel; the rates as one Euler step of
    unit length, from a copy of the weights."""
    laws = [
        kernel.filtered_error(V_C_DOT[0, k], E_C[0, k], E[0, k], tnc.Lambda[k]) for k in (0, 1)
    ]
    s, v_r_dot = np.array([[law[0] for law in laws]]), np.array([[law[1] for law in laws]])
    xi_H = features(tnc.inertia_network, Q0)
    xi_P = features(tnc.robust_network, s)
    H_hat, P_hat_s = outputs(W_H, xi_H), outputs(W_P, xi_P)
    tau = np.array(
        [
            [
                kernel.tnc(H_hat[0, k], v_r_dot[0, k], s[0, k], tnc.Ks[k], P_hat_s[0, k])
                for k in (0, 1)
            ]
        ]
    )
    norm_s = math.hypot(*s[0])
    rates = []
    for W, xi, Gamma, k_e, drive in (
        (W_H, xi_H, tnc.Gamma_H, tnc.k_H, v_r_dot[0]),
        (W_P, xi_P, tnc.Gamma_P, tnc.k_P, (1.0, 1.0)),
    ):
        W_dot = np.zeros_like(W)
        for k in (0, 1):
            gain, leak = kernel.tnc_learning(Gamma[k], k_e, drive[k], s[0, k], norm_s)
            W_dot[0, k] = [kernel.weight_rate(gain, x, leak, w) for x, w in zip(xi[0], W[0, k])]
        rates.append(W_dot)
    return tau, s, H_hat, P_hat_s, *rates


def test_tnc_torque_and_laws() -> None:
    """(61), (62), (65), (70) with E = [0.1, -0.2] and one weight per subnet at centre 12.

    s = e_c + Lambda E = [1.2432740 + 0.05, 0.16491137 - 0.1] = [1.2932740, 0.06491137]
    v_r_dot = v_c_dot + Lambda e_c = [0.5 + 0.62163700, -2 + 0.082455685]
            = [1.1216370, -1.9175443]
    W_H,1 = 30, W_H,2 = 0.4 at c = 0, xi_H,12(q0) = 0.96239341:
      H_hat = [28.871802, 0.38495736]
    W_P,k = 1.5 at c = 0: ||s||^2 = 1.6725578 + 0.0042134860 = 1.6767711,
      xi_P,12 = exp(-1.6767711 / 3) = 0.57182418, P_hat_s = 1.5 (0.57182418) = 0.85773627
    tau = H_hat v_r_dot + (K_s + 1) s + P_hat_s
        = [28.871802 (1.1216370) + 21 (1.2932740) + 0.85773627,
           0.38495736 (-1.9175443) + 13 (0.06491137) + 0.85773627] = [60.400172, 0.96341128]
    ||s|| = 1.2949020;
    dW_H,k/dt = Gamma_H,k (xi_H v_r_dot,k s_k - k_H ||s|| W_H,k):
      l = 12: [3.75 (0.96239341 (1.1216370) (1.2932740) - 0.01 (1.2949020) 30),
               10 (0.96239341 (-1.9175443) (0.06491137) - 0.01 (1.2949020) 0.4)]
            = [3.7783570, -1.2496913]
      l = 0 (zero weight, xi_H,0 = 0.82589981): [4.4926388, -1.0280010]
    dW_P,k/dt = Gamma_P (xi_P s_k - k_P ||s|| W_P,k), l = 12:
      [0.5 (0.57182418 (1.2932740) - 0.01 (1.2949020) 1.5), 0.5 (0.57182418 (0.06491137) - ...)]
      = [0.36005091, 0.0088471807]
    """
    W_H, W_P = np.zeros((1, 2, 25)), np.zeros((1, 2, 25))
    W_H[0, :, 12] = [30.0, 0.4]
    W_P[0, :, 12] = 1.5
    tau, s, H_hat, P_hat_s, W_H_dot, W_P_dot = run_tnc(TNC(), np.array([[0.1, -0.2]]), W_H, W_P)
    np.testing.assert_allclose(s, [[1.2932740, 0.06491137]], rtol=HAND)
    np.testing.assert_allclose(H_hat, [[28.871802, 0.38495736]], rtol=HAND)
    np.testing.assert_allclose(P_hat_s, [[0.85773627, 0.85773627]], rtol=HAND)
    np.testing.assert_allclose(tau, [[60.400172, 0.96341128]], rtol=HAND)
    np.testing.assert_allclose(W_H_dot[0, :, 12], [3.7783570, -1.2496913], rtol=HAND)
    np.testing.assert_allclose(W_H_dot[0, :, 0], [4.4926388, -1.0280010], rtol=HAND)
    np.testing.assert_allclose(W_P_dot[0, :, 12], [0.36005091, 0.0088471807], rtol=HAND)


# ---- the sign of each learning law -------------------------------------------------


def paper_cases(duration: float) -> dict[str, Case]:
    data = yaml.safe_load(PAPER.read_text())
    data["simulation"]["duration"] = duration
    return {c.case_id: c for c in parse_experiment(yaml.safe_dump(data)).cases}


def with_gains(case: Case, controller: str, suffix: str, **gains: object) -> Case:
    """The case with gains of one controller replaced, unchecked (negative rates too).

    `model_copy` skips validation on purpose: the file refuses a negative learning rate,
    and these tests need one to show what the wrong sign does.
    """
    p = case.parameters
    changed = getattr(p.controllers, controller).model_copy(update=gains)
    controllers = p.controllers.model_copy(update={controller: changed})
    parameters = p.model_copy(update={"controllers": controllers})
    return case.model_copy(update={"case_id": case.case_id + suffix, "parameters": parameters})


def sample(result: CaseResult, t: float) -> int:
    return int(np.argmin(np.abs(result.time - t)))


def test_knc_learning_law_makes_V1_decrease() -> None:
    """(53), (56): under disturbance, 1/2 sigma^T sigma falls with the law, rises against it.

    Under CTC the friction leaves a steady e_c (P3), which acts on the kinematics like a
    disturbance; the neural term is there to cancel it. With the law as written the
    sigma part of V1 falls more than tenfold between 5 s and 10 s (measured: 1.0e-2 to
    8.6e-7); without the neural term it rises (1.0e-2 to 1.4e-2); with Gamma's sign
    flipped it rises fourfold (0.40 to 1.76). A sign error in (56), in P_hat_v's place in
    (52) or in the features would break the first assertion.
    """
    cases = paper_cases(10.0)
    neural = cases["disturbed-neural-ctc"]
    flipped = with_gains(neural, "knc", "-flipped", Gamma=-neural.parameters.controllers.knc.Gamma)
    results = run_batch([neural, cases["disturbed-plain-ctc"], flipped])
    V1 = {}
    for result in results:
        assert result.status == "ok", result.message
        sigma = result.signals["sigma"]
        V = 0.5 * np.sum(sigma * sigma, axis=1)
        V1[result.case.case_id] = (V[sample(result, 5.0)], V[-1])
    start, end = V1["disturbed-neural-ctc"]
    assert end < 0.1 * start
    start, end = V1["disturbed-plain-ctc"]
    assert end > start
    start, end = V1["disturbed-neural-ctc-flipped"]
    assert end > 2 * start


def test_nnc_learning_law_balances_its_lyapunov_function() -> None:
    """(90): V = 1/2 e_c^T H e_c + 1/2 W~^T Gamma^-1 W~, W~ = [m, I] - W, has V' = -e_c^T K_v e_c.

    Nominal, so no friction and v_m = v: H e_c' = diag(v_c_dot) W~ - K_v e_c, and the law
    cancels the cross term exactly. Over 1 s to 6 s (after the start, where the backward
    difference of v_c lags most) the change of V matches -int e_c^T K_v e_c dt to 1 %
    (measured 0.03 %). With Gamma's sign flipped, V grows in that window while the
    integral says it must fall: the cross term no longer cancels.
    """
    cases = paper_cases(6.0)
    nnc = cases["nominal-plain-nnc"]
    flipped = with_gains(nnc, "nnc", "-flipped", Gamma=(-120.0, -25.0))
    H = np.array([22.9644, 0.4732])
    Gamma, Kv = np.array([120.0, 25.0]), np.array([45.0, 25.0])
    balance = {}
    for result in run_batch([nnc, flipped]):
        assert result.status == "ok", result.message
        t, e_c = result.time, result.signals["e_c"]
        W_tilde = H - result.signals["H_hat"]
        V = 0.5 * np.sum(H * e_c * e_c, axis=1) + 0.5 * np.sum(W_tilde * W_tilde / Gamma, axis=1)
        power = np.sum(Kv * e_c * e_c, axis=1)
        window = slice(sample(result, 1.0), len(t))
        dissipated = float(
            np.sum((power[window][1:] + power[window][:-1]) * np.diff(t[window])) / 2
        )
        balance[result.case.case_id] = (V[-1] - V[window.start], dissipated)
    change, dissipated = balance["nominal-plain-nnc"]
    assert change < 0
    assert change == pytest.approx(-dissipated, rel=0.01)
    change, dissipated = balance["nominal-plain-nnc-flipped"]
    assert change > 0 and dissipated > 0


def test_tnc_learning_laws_descend_the_lyapunov_rate() -> None:
    """(70): each law is -Gamma times the gradient of d/dt (1/2 s^T H s) in its weights.

    Nominal, so H u' = tau and s' = v_r_dot - v' (61). The weights enter d/dt (1/2 s^T H s)
    = s^T H (v_r_dot - v') only through tau (62), affinely, so unit steps of each weight
    give the exact gradient. (70) with k_H = k_P = 0 must equal -Gamma_k times it: the
    law moves the weights the way that makes V2 fall, the cancellation of (68)-(70).
    """
    p = TNC(k_H=0.0, k_P=0.0)
    rng = np.random.default_rng(7)
    E = np.array([[0.1, -0.2]])
    W_H, W_P = rng.normal(size=(1, 2, 25)), rng.normal(size=(1, 2, 25))
    _, s, _, _, W_H_dot, W_P_dot = run_tnc(p, E, W_H, W_P)
    v_r_dot = V_C_DOT + np.array(p.Lambda) * E_C

    def V_rate(W_H: np.ndarray, W_P: np.ndarray) -> float:
        tau = run_tnc(p, E, W_H, W_P)[0]
        v_dot = np.array(
            [[kernel.acceleration(tau[0, k], 0.0, H_TRUE[0, k], 0.0) for k in (0, 1)]]
        )  # (82), (84), nominal: no friction, no d_v
        return float(np.sum(s * H_TRUE * (v_r_dot - v_dot)))

    base = V_rate(W_H, W_P)
    Gamma_H, Gamma_P = np.array([p.Gamma_H]), np.array([p.Gamma_P])
    for W, W_dot, Gamma, which in ((W_H, W_H_dot, Gamma_H, "H"), (W_P, W_P_dot, Gamma_P, "P")):
        gradient = np.zeros_like(W)
        for k, neuron in np.ndindex(2, 25):
            step = W.copy()
            step[0, k, neuron] += 1.0
            gradient[0, k, neuron] = (
                V_rate(step, W_P) - base if which == "H" else V_rate(W_H, step) - base
            )
        expected = -np.asarray(Gamma)[:, :, None] * gradient
        np.testing.assert_allclose(W_dot, expected, rtol=1e-9, atol=1e-9 * np.abs(expected).max())
        assert np.sum(gradient * W_dot) < 0  # the rate of V falls along the law


def test_tnc_robust_law_keeps_s_small_under_disturbance() -> None:
    """(70) for W_P on a run: with the law, 1/2 s^T H s stays small; flipped, it grows.

    disturbed-plain-tnc over 10 s, mean of 1/2 s^T H s over the second half: 0.13 with
    the law (P_hat_s learns the friction, P8), 5.2 with Gamma_P's sign flipped (measured).
    """
    case = paper_cases(10.0)["disturbed-plain-tnc"]
    flipped = with_gains(case, "tnc", "-flipped", Gamma_P=(-0.5, -0.5))
    H = np.array([22.9644, 0.4732])
    mean_V = {}
    for result in run_batch([case, flipped]):
        assert result.status == "ok", result.message
        s = result.signals["s"]
        V = 0.5 * np.sum(H * s * s, axis=1)
        mean_V[result.case.case_id] = float(np.mean(V[sample(result, 5.0) :]))
    assert mean_V["disturbed-plain-tnc"] < 0.5
    assert mean_V["disturbed-plain-tnc-flipped"] > 10 * mean_V["disturbed-plain-tnc"]
