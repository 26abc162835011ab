"""The test oracle: one case of the PANC model as a plain scalar loop (docs/model.md).

Written straight from `docs/model.md`, independently of `panc_cli.engine`, in Python floats
and the `math` module only (NumPy builds the returned arrays at the end). One line per
equation, each citing the paper's number. Speed does not matter; clarity does.

    result = simulate_case(case, steps=5000)
    result.status, result.time, result.signals["e"]

Vectors are Python lists: 2-vectors [component 1, component 2], posture [x, y, theta].
The time index is `k` (t = k dt); subnets are indexed by `j`.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np

from panc_cli.config import Case, Network

# Signal name -> number of components (docs/results.md). `s`, `P_hat_s`: TNC only.
COMPONENTS = {
    "q": 3,
    "q_measured": 3,
    "q_r": 3,
    "e": 3,
    "z_tilde": 3,
    "v_ref": 2,
    "sigma": 2,
    "sigma_dot": 2,
    "sigma_star": 2,
    "sigma_star_dot": 2,
    "v_c": 2,
    "v": 2,
    "e_c": 2,
    "tau": 2,
    "tau_applied": 2,
    "H_hat": 2,
    "P_hat_v": 2,
    "d_v": 2,
    "tau_p": 2,
    "s": 2,
    "P_hat_s": 2,
}
TNC_ONLY = ("s", "P_hat_s")

SINGULAR_TOLERANCE = 1e-9  # |k2 x_tilde + k3| below this is singular (docs/model.md)
SINGULAR_FLOOR = 1e-3  # on_singular: floor divides by at least this (docs/model.md)


@dataclass
class OracleResult:
    """What one case gives: status ("ok", "diverged", "singular"), and the recording."""

    status: str
    message: str
    time: np.ndarray
    signals: dict[str, np.ndarray] = field(default_factory=dict)


def sgn(value: float) -> float:
    """The sign, with sgn(0) = 0 (friction (81))."""
    return 1.0 if value > 0 else -1.0 if value < 0 else 0.0


def spread(low: float, high: float, index: int, count: int) -> float:
    """Point `index` of `count` evenly spaced over [low, high] (the midpoint if count = 1)."""
    if count == 1:
        return (low + high) / 2
    return low + (high - low) * index / (count - 1)


def rbf_centres(network: Network, inputs: int) -> list[tuple[float, ...]]:
    """The L centres c_l of a network over `inputs` inputs (docs/model.md, centre layout)."""
    low, high = network.range
    L = network.neurons
    if network.layout == "diagonal":
        return [(spread(low, high, index, L),) * inputs for index in range(L)]
    p = round(L ** (1 / inputs))  # grid: L = p ** inputs
    axis = [spread(low, high, i, p) for i in range(p)]
    return list(itertools.product(axis, repeat=inputs))  # first axis slowest


def rbf(x: list[float], centres: list[tuple[float, ...]], b: float) -> list[float]:
    """xi_l(x) = exp(-||x - c_l||^2 / (2 b^2)), l = 1..L."""
    return [
        math.exp(
            -sum((x_i - c_i) * (x_i - c_i) for x_i, c_i in zip(x, c, strict=True)) / (2 * b * b)
        )
        for c in centres
    ]  # (11)


def dot(W: list[float], xi: list[float]) -> float:
    """W^T xi: the output of one subnet."""
    return sum(w * x for w, x in zip(W, xi, strict=True))


def reference(trajectory, t: float) -> tuple[float, float, float, float, float]:
    """x_r, y_r, theta_r, v_lr, omega_ar at time t (21)."""
    if trajectory.kind == "figure_eight":
        a_x, a_y = trajectory.amplitude
        w_x, w_y = trajectory.frequency
        x_r, y_r = a_x * math.sin(w_x * t), a_y * math.sin(w_y * t)
        xdot_r, ydot_r = a_x * w_x * math.cos(w_x * t), a_y * w_y * math.cos(w_y * t)
        xddot_r = -a_x * w_x * w_x * math.sin(w_x * t)
        yddot_r = -a_y * w_y * w_y * math.sin(w_y * t)
    elif trajectory.kind == "circle":
        R, w = trajectory.radius, trajectory.angular_rate
        c_x, c_y = trajectory.center
        x_r, y_r = c_x + R * math.sin(w * t), c_y - R * math.cos(w * t)
        xdot_r, ydot_r = R * w * math.cos(w * t), R * w * math.sin(w * t)
        xddot_r, yddot_r = -R * w * w * math.sin(w * t), R * w * w * math.cos(w * t)
    elif trajectory.kind == "line":
        x_0, y_0 = trajectory.start
        v_x, v_y = trajectory.velocity
        x_r, y_r = x_0 + v_x * t, y_0 + v_y * t
        xdot_r, ydot_r = v_x, v_y
        xddot_r, yddot_r = 0.0, 0.0
    else:
        raise ValueError(f"unknown trajectory kind {trajectory.kind!r}")
    theta_r = math.atan2(ydot_r, xdot_r)  # (21), k = 0
    v_lr = math.hypot(xdot_r, ydot_r)  # (21)
    omega_ar = (yddot_r * xdot_r - xddot_r * ydot_r) / (xdot_r * xdot_r + ydot_r * ydot_r)  # (21)
    return x_r, y_r, theta_r, v_lr, omega_ar


def reference_at_start(p) -> tuple[float, float, float, float, float]:
    """The reference at t = 0 (21), theta_r(0) being theta_r0 when theta_r is integrated."""
    x_r, y_r, theta_r, v_lr, omega_ar = reference(p.trajectory, 0.0)
    if p.trajectory.theta_r == "integrated":
        theta_r = p.trajectory.theta_r0
    return x_r, y_r, theta_r, v_lr, omega_ar


def start(p) -> list[float]:
    """q(0): robot.q0 as [x, y, theta], or q_r(0) + [dx, dy, dtheta] for {relative: ...}."""
    q0 = p.robot.q0
    if hasattr(q0, "relative"):
        x_r, y_r, theta_r, _, _ = reference_at_start(p)
        dx, dy, dtheta = q0.relative
        return [x_r + dx, y_r + dy, theta_r + dtheta]
    return list(q0)


def sensor_noise(seed: int, j: int, std: tuple[float, ...]) -> list[float]:
    """The sensor noise of control sample j, [n_v, n_omega, n_x, n_y, n_theta] (docs/model.md):
    the Philox4x64-10 block of counter (j, c // 4, 0, 0) under key (seed, 0), drawn through
    NumPy's Philox (whose counter is advanced once before its first block), each word a
    uniform ((w >> 11) + 0.5) 2^-53, each pair of uniforms two normals (Box-Muller);
    channel c takes normal c % 4 of its block, times std[c]."""
    z = []
    for block in (0, 1):
        counter = (j + (block << 64) - 1) % 2**256  # the block before (j, block, 0, 0)
        words = np.random.Philox(
            key=np.array([seed, 0], dtype=np.uint64),
            counter=np.array([(counter >> (64 * i)) % 2**64 for i in range(4)], dtype=np.uint64),
        ).random_raw(4)
        u = [((int(w) >> 11) + 0.5) * 2.0**-53 for w in words]
        for u1, u2 in ((u[0], u[1]), (u[2], u[3])):
            r = math.sqrt(-2 * math.log(u1))
            z += [r * math.cos(2 * math.pi * u2), r * math.sin(2 * math.pi * u2)]
    return [std[c] * z[c % 4 + 4 * (c // 4)] for c in range(5)]


def simulate_case(case: Case, steps: int | None = None) -> OracleResult:
    """Simulate one case; `steps` steps (default round(T / dt)).

    The plant steps over dt, by explicit Euler or (simulation.integrator: rk4) the
    classical Runge-Kutta with tau_applied held; the controller runs at every m-th step
    and its states take an Euler step over Ts = m dt (controllers.sample_time); between
    its samples, its values (tau among them) are those of the sample before. With sensor
    noise, the controller measures v_m + n_v and q + n_q, n drawn at its samples."""
    p = case.parameters
    dt = p.simulation.dt
    n = round(p.simulation.duration / dt) if steps is None else steps
    record_every = p.simulation.record_every
    bound = p.simulation.divergence_bound
    # Sampled control: the controller runs at every m-th step, t = j Ts, Ts = m dt
    m = 1 if p.controllers.sample_time is None else round(p.controllers.sample_time / dt)
    Ts = m * dt

    # Plant (82), (83)
    H_bar = [p.robot.mass, p.robot.inertia]  # diag(m, I) (83)
    tau_max = p.robot.torque_limit  # None: unlimited, the paper's
    disturbed = case.scenario == "disturbed"
    d = p.disturbance
    f_s = list(d.f_s) if disturbed else [0.0, 0.0]  # no friction in the nominal scenario
    sensors_see_disturbance = d.sensors_see_disturbance
    rk4 = p.simulation.integrator == "rk4"
    # Sensor noise: what the controller measures, drawn at its samples, held between
    noise_std = (*p.sensors.noise.velocity, *p.sensors.noise.posture)
    noisy = any(std > 0 for std in noise_std)
    noise = [0.0] * 5

    def plant_inputs(t: float, v: list[float]) -> tuple[list[float], ...]:
        """d_v, d_v_dot (80), u = v + d_v, the measured v_m and tau_p (81) at t and v."""
        if disturbed:
            w_1, w_2 = d.d_v.frequency
            a_1, a_2 = d.d_v.amplitude
            d_v = [
                d.d_v.offset[0] + a_1 * math.sin(w_1 * t),
                d.d_v.offset[1] + a_2 * math.cos(w_2 * t),
            ]  # (80)
            d_v_dot = [a_1 * w_1 * math.cos(w_1 * t), -a_2 * w_2 * math.sin(w_2 * t)]  # (80)
        else:
            d_v, d_v_dot = [0.0, 0.0], [0.0, 0.0]
        u = [v[j] + d_v[j] for j in range(2)]  # the velocity the robot moves with
        v_m = u if sensors_see_disturbance else v
        tau_p = [f_s[j] * sgn(v_m[j]) for j in range(2)]  # (81)
        return d_v, d_v_dot, u, v_m, tau_p

    def plant_rates(
        t: float, q: list[float], v: list[float], tau_applied: list[float]
    ) -> tuple[list[float], list[float]]:
        """dq/dt (1) and dv/dt (82), (84) at t, q, v, the applied torque given."""
        _, d_v_dot, u, _, tau_p = plant_inputs(t, v)
        q_dot = [math.cos(q[2]) * u[0], math.sin(q[2]) * u[0], u[1]]  # (1)
        v_dot = [
            (tau_applied[j] - tau_p[j]) / H_bar[j] - d_v_dot[j] for j in range(2)
        ]  # (82), (84)
        return q_dot, v_dot

    # KNC (26), (52), (56)
    knc = p.controllers.knc
    k1, k2, k3 = knc.k1, knc.k2, knc.k3
    Kp = list(knc.Kp)
    neural = case.knc_neural
    centres_sigma_star = rbf_centres(knc.network, 2)
    b_sigma_star = knc.network.width
    W_sigma_star = [[0.0] * knc.network.neurons for _ in range(2)]
    sign_56 = -1.0 if knc.law == "as_printed" else 1.0  # (56) as printed, or Lyapunov's

    # Torque controllers
    torque = case.torque
    ctc, nnc, tnc = p.controllers.ctc, p.controllers.nnc, p.controllers.tnc
    W_hat = list(nnc.H_hat0)  # NNC (88): [m_hat, I_hat]
    E = [0.0, 0.0]  # TNC (61): integral of e_c
    centres_H = rbf_centres(tnc.inertia_network, 3)
    centres_P = rbf_centres(tnc.robust_network, 2)
    W_P = [[0.0] * tnc.robust_network.neurons for _ in range(2)]

    # State
    q = start(p)  # [x, y, theta], theta integrated, never wrapped
    # [v_l, omega_a], or the reference's [v_lr(0), omega_ar(0)]
    v = list(reference_at_start(p)[3:] if p.robot.v0 == "reference" else p.robot.v0)
    # TNC: every weight of W_H,j starts at H_hat0_j / sum(xi_H(q(0))), so H_hat_jj(0) = H_hat0_j
    xi_H_0 = rbf(q, centres_H, tnc.inertia_network.width)
    W_H = [[h / sum(xi_H_0) if h != 0 else 0.0] * tnc.inertia_network.neurons for h in tnc.H_hat0]
    integrated = p.trajectory.theta_r == "integrated"
    theta_r_state = p.trajectory.theta_r0  # theta_r(0) when integrated

    names = [name for name in COMPONENTS if torque == "tnc" or name not in TNC_ONLY]
    times: list[float] = []
    rows: dict[str, list[list[float]]] = {name: [] for name in names}
    status, message = "ok", ""
    previous: dict[str, list[float]] | None = None  # the sample before's sigma, sigma_star, v_c
    D_previous: float | None = None  # the sample before's k2 x_tilde + k3

    for k in range(n + 1):
        t = k * dt

        # Disturbances (80), (81), and the velocity measured (sensor option), every step
        d_v, _, _, v_m, tau_p = plant_inputs(t, v)

        # What the controller measures: v_m + n_v and q + n_q (the true values if no noise)
        if noisy and k % m == 0:
            noise = sensor_noise(p.sensors.seed, k // m, noise_std)
        v_measured = [v_m[j] + noise[j] for j in range(2)] if noisy else list(v_m)
        q_measured = [q[i] + noise[2 + i] for i in range(3)] if noisy else list(q)

        # The controller, at its samples t = j Ts; between them its values are held
        if k % m == 0:
            # Reference (21)
            x_r, y_r, theta_r, v_lr, omega_ar = reference(p.trajectory, t)
            if integrated:
                theta_r = theta_r_state
            q_r = [x_r, y_r, theta_r]
            v_ref = [v_lr, omega_ar]

            # Errors, of the measured posture
            x, y, theta = q_measured
            e_theta = math.atan2(math.sin(theta_r - theta), math.cos(theta_r - theta))
            e = [x_r - x, y_r - y, e_theta]
            x_tilde = math.cos(theta) * e[0] + math.sin(theta) * e[1]  # (23)
            y_tilde = -math.sin(theta) * e[0] + math.cos(theta) * e[1]  # (23)
            theta_tilde = e[2]  # (23)
            z_tilde = [x_tilde, y_tilde, theta_tilde]

            # Sliding surfaces
            sigma = [k1 * x_tilde, k2 * y_tilde + k3 * theta_tilde]  # (26)
            A0sigma = [
                k1 * v_lr * math.cos(theta_tilde),
                k2 * v_lr * math.sin(theta_tilde) + k3 * omega_ar,
            ]  # (36)
            D = k2 * x_tilde + k3  # B0sigma = [[-k1, k1 y_tilde], [0, -D]] (37)

            # Singularity of B0sigma (docs/model.md)
            crossed = D_previous is not None and D_previous * D < 0
            singular = abs(D) < SINGULAR_TOLERANCE or crossed
            if singular and knc.on_singular == "stop":
                why = "changed sign since the previous step" if crossed else f"= {D:.3g}"
                status = "singular"
                message = f"B0sigma is singular at t = {t:.6g} s (step {k}): k2*x_tilde + k3 {why}"
                break
            sign_D = 1.0 if D >= 0 else -1.0  # sign(0) = +1
            # on_singular: floor divides by sign * max(|D|, 1e-3) in B0sigma^-1 only
            D_divide = sign_D * max(abs(D), SINGULAR_FLOOR) if singular else D
            D_previous = D
            B0sigma_inv = [[-1 / k1, -y_tilde / D_divide], [0.0, -1 / D_divide]]  # (38)

            # New sliding surfaces sigma* = B0sigma^T sigma
            sigma_star = [-k1 * sigma[0], k1 * y_tilde * sigma[0] - D * sigma[1]]  # (46), (47)

            # KNC
            if neural:
                xi_sigma_star = rbf(sigma_star, centres_sigma_star, b_sigma_star)  # (11)
                P_hat_v = [dot(W_sigma_star[j], xi_sigma_star) for j in range(2)]  # (52)
            else:
                P_hat_v = [0.0, 0.0]
            feedforward = [
                -(B0sigma_inv[0][0] * A0sigma[0] + B0sigma_inv[0][1] * A0sigma[1]),  # (52)
                -(B0sigma_inv[1][0] * A0sigma[0] + B0sigma_inv[1][1] * A0sigma[1]),  # (52)
            ]
            v_c = [feedforward[j] - P_hat_v[j] - Kp[j] * sigma_star[j] for j in range(2)]  # (52)

            # Backward differences over Ts, zero at step 0
            if previous is None:
                v_c_dot, sigma_dot, sigma_star_dot = [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]
            else:
                v_c_dot = [(v_c[j] - previous["v_c"][j]) / Ts for j in range(2)]
                sigma_dot = [(sigma[j] - previous["sigma"][j]) / Ts for j in range(2)]
                sigma_star_dot = [
                    (sigma_star[j] - previous["sigma_star"][j]) / Ts for j in range(2)
                ]
            previous = {"v_c": v_c, "sigma": sigma, "sigma_star": sigma_star}

            # Velocity error
            e_c = [v_c[j] - v_measured[j] for j in range(2)]  # (60)

            # Torque
            if torque == "ctc":
                H_model = list(ctc.H_bar)  # CTC's nominal model, not the plant's H_bar
                tau = [
                    H_model[j] * (v_c_dot[j] + ctc.Kr[j] * e_c[j]) for j in range(2)
                ]  # (85), (86)
                H_hat = H_model
            elif torque == "nnc":
                tau = [v_c_dot[j] * W_hat[j] + nnc.Kv[j] * e_c[j] for j in range(2)]  # (88), (89)
                H_hat = list(W_hat)
            else:
                Lambda = tnc.Lambda
                s = [e_c[j] + Lambda[j] * E[j] for j in range(2)]  # (61)
                v_r_dot = [v_c_dot[j] + Lambda[j] * e_c[j] for j in range(2)]  # (61)
                xi_H = rbf(q_measured, centres_H, tnc.inertia_network.width)  # (11), q (3-D)
                H_hat = [dot(W_H[j], xi_H) for j in range(2)]  # (62): H_hat_jj
                xi_P = rbf(s, centres_P, tnc.robust_network.width)  # (11), input s
                P_hat_s = [dot(W_P[j], xi_P) for j in range(2)]  # (65)
                tau = [
                    H_hat[j] * v_r_dot[j] + (tnc.Ks[j] + 1) * s[j] + P_hat_s[j] for j in range(2)
                ]  # (62), (65)

            # The torque the plant receives: tau clipped to [-tau_max, tau_max] (82)-(84)
            tau_applied = list(tau)
            if tau_max is not None:
                tau_applied = [min(max(tau[j], -tau_max[j]), tau_max[j]) for j in range(2)]

        # Record the signals of step k
        signals = {
            "q": list(q),
            "q_measured": q_measured,
            "q_r": q_r,
            "e": e,
            "z_tilde": z_tilde,
            "v_ref": v_ref,
            "sigma": sigma,
            "sigma_dot": sigma_dot,
            "sigma_star": sigma_star,
            "sigma_star_dot": sigma_star_dot,
            "v_c": v_c,
            "v": v_measured,
            "e_c": e_c,
            "tau": tau,
            "tau_applied": tau_applied,
            "H_hat": list(H_hat),
            "P_hat_v": P_hat_v,
            "d_v": d_v,
            "tau_p": tau_p,
        }
        if torque == "tnc":
            signals["s"] = s
            signals["P_hat_s"] = P_hat_s
        recorded = k % record_every == 0 or k == n
        if recorded:
            times.append(t)
            for name in names:
                rows[name].append(signals[name])
        if k == n:
            break

        # One step of the plant: the rates at step k, and RK4's three further stages
        q_dot, v_dot = plant_rates(t, q, v, tau_applied)
        if rk4:
            q_2, v_2 = plant_rates(
                t + dt / 2,
                [q[i] + dt / 2 * q_dot[i] for i in range(3)],
                [v[j] + dt / 2 * v_dot[j] for j in range(2)],
                tau_applied,
            )
            q_3, v_3 = plant_rates(
                t + dt / 2,
                [q[i] + dt / 2 * q_2[i] for i in range(3)],
                [v[j] + dt / 2 * v_2[j] for j in range(2)],
                tau_applied,
            )
            q_4, v_4 = plant_rates(
                t + dt,
                [q[i] + dt * q_3[i] for i in range(3)],
                [v[j] + dt * v_3[j] for j in range(2)],
                tau_applied,
            )
            # q_n+1 = q_n + dt (k1 + 2 k2 + 2 k3 + k4) / 6: the slope to take over dt
            q_dot = [(q_dot[i] + 2 * q_2[i] + 2 * q_3[i] + q_4[i]) / 6 for i in range(3)]
            v_dot = [(v_dot[j] + 2 * v_2[j] + 2 * v_3[j] + v_4[j]) / 6 for j in range(2)]
        states: dict[str, list[float]] = {}
        if k % m == 0:  # the controller's states, over Ts
            if neural:
                for j in range(2):
                    dW = [
                        sign_56 * knc.Gamma * xi * sigma_star[j] for xi in xi_sigma_star
                    ]  # (56), for W_sigma_star (docs/model.md)
                    W_sigma_star[j] = [
                        w + Ts * dw for w, dw in zip(W_sigma_star[j], dW, strict=True)
                    ]
                states["W_sigma_star"] = W_sigma_star[0] + W_sigma_star[1]
            if torque == "nnc":
                W_hat_dot = [nnc.Gamma[j] * v_c_dot[j] * e_c[j] for j in range(2)]  # (90)
                W_hat = [W_hat[j] + Ts * W_hat_dot[j] for j in range(2)]
                states["W_hat"] = W_hat
            if torque == "tnc":
                norm_s = math.hypot(s[0], s[1])
                for j in range(2):
                    dW_H = [
                        tnc.Gamma_H[j] * (xi * v_r_dot[j] * s[j] - tnc.k_H * norm_s * w)
                        for xi, w in zip(xi_H, W_H[j], strict=True)
                    ]  # (70)
                    dW_P = [
                        tnc.Gamma_P[j] * (xi * s[j] - tnc.k_P * norm_s * w)
                        for xi, w in zip(xi_P, W_P[j], strict=True)
                    ]  # (70)
                    W_H[j] = [w + Ts * dw for w, dw in zip(W_H[j], dW_H, strict=True)]
                    W_P[j] = [w + Ts * dw for w, dw in zip(W_P[j], dW_P, strict=True)]
                E = [E[j] + Ts * e_c[j] for j in range(2)]  # (61)
                states["W_H"] = W_H[0] + W_H[1]
                states["W_P"] = W_P[0] + W_P[1]
                states["E"] = E
            if integrated:
                theta_r_state = theta_r + Ts * omega_ar  # d theta_r / dt = omega_ar
                states["theta_r"] = [theta_r_state]
        q = [q[i] + dt * q_dot[i] for i in range(3)]  # (1), by Euler or RK4
        v = [v[j] + dt * v_dot[j] for j in range(2)]  # (82), (84), by Euler or RK4

        # Divergence (docs/model.md): any state not finite, or |v_j| above the bound
        problem = diverged(q, v, states, bound)
        if problem:
            status = "diverged"
            message = f"diverged at t = {(k + 1) * dt:.6g} s (step {k + 1}): {problem}"
            if not recorded:  # keep the last valid step's signals
                times.append(t)
                for name in names:
                    rows[name].append(signals[name])
            break

    return OracleResult(
        status=status,
        message=message,
        time=np.array(times, dtype=float),
        signals={
            name: np.array(rows[name], dtype=float).reshape(len(times), COMPONENTS[name])
            for name in names
        },
    )


def diverged(q: list[float], v: list[float], states: dict[str, list[float]], bound: float) -> str:
    """What has diverged after an update, or "" if nothing (docs/model.md)."""
    for name, values in {"posture q": q, "velocity v": v, **states}.items():
        if not all(math.isfinite(value) for value in values):
            return f"{name} is not finite"
    for j, name in enumerate(("v_l", "omega_a")):
        if abs(v[j]) > bound:
            return f"|{name}| = {abs(v[j]):.6g} exceeds divergence_bound {bound:g}"
    return ""
