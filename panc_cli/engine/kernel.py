"""The compiled engine: the paper's laws as scalar functions, and the kernel that steps robots.

Each law is a small `@njit` function of plain floats (and of arrays for the RBF networks),
named and numbered as in the paper (docs/model.md), callable from Python with hand-worked
numbers. `advance` strings them together for one robot and runs the robots of a batch in
parallel (`prange`), the time loop inside. No `fastmath`: every robot's arithmetic is the
same, bit for bit, whatever the batch, the thread count or the chunking of the steps.

The laws and the kernel share this one file on purpose: numba keys a cached kernel to the
source file that defines it, and does not notice a change in a function it calls from
another file. Everything the compiled code reads (laws, layouts, constants) is here, but
for the recorded signals' order and the torque laws' codes, written out here too and
checked against `panc_cli.signals` and `panc_cli.laws` at import.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba import njit, prange

from panc_cli import laws
from panc_cli.signals import SIGNALS

# Every compiled function: cached on disk, and IEEE arithmetic (a division by zero gives an
# infinity, which the divergence test then reports, not an exception), as NumPy's.
law = njit(cache=True, error_model="numpy")

# |k2 x~ + k3| below this, or a change of its sign, makes B0sigma singular (docs/model.md).
SINGULAR_TOLERANCE = 1e-9
# With on_singular = floor, B0sigma^-1 divides by at least this instead.
SINGULAR_FLOOR = 1e-3

# A robot's status. RUNNING until it ends; the other three are its result
# (panc_cli.status words them, through engine/simulate.py).
RUNNING, OK, DIVERGED, SINGULAR = 0, 1, 2, 3
# The option value of each torque law's branch in `_robot`: panc_cli.laws' codes.
CTC, NNC, TNC = 0, 1, 2
BRANCHES = (laws.CTC, CTC), (laws.NNC, NNC), (laws.TNC, TNC)
if {law for law, _ in BRANCHES} != set(laws.LAWS) or any(law.code != c for law, c in BRANCHES):
    raise RuntimeError("kernel: every torque law of panc_cli.laws needs a branch of its code")


def _columns(names_widths: tuple[tuple[str, int], ...]) -> dict[str, int]:
    """The first column of each named block laid out one after another."""
    start, out = 0, {}
    for name, width in names_widths:
        out[name] = start
        start += width
    out["_width"] = start
    return out


# A robot's parameters: one float64 row, laid out by name. The trajectory is the ten
# coefficients (p0, c, a, w, phi) of x_r then y_r (see `reference`); c_v, c_H, c_P are
# each network's centre coordinates on an axis, a + i h: (a, h), h = 0 for one point;
# tau_max is the torque limit per channel, inf for none (the paper's unlimited torque);
# noise_std the sensor noise's standard deviations (sigma_v, sigma_omega, sigma_x, sigma_y,
# sigma_theta), the channels of `sensor_noise` in order.
NOISE_CHANNELS = 5
PARAMETERS = (
    ("k1", 1),
    ("k2", 1),
    ("k3", 1),
    ("Kp", 2),
    ("Gamma_v", 1),
    ("b_v", 1),
    ("Kr", 2),
    ("H_bar", 2),
    ("Gamma_n", 2),
    ("Kv", 2),
    ("Lambda", 2),
    ("Ks", 2),
    ("b_H", 1),
    ("Gamma_H", 2),
    ("k_H", 1),
    ("b_P", 1),
    ("Gamma_P", 2),
    ("k_P", 1),
    ("H", 2),
    ("tau_max", 2),
    ("noise_std", NOISE_CHANNELS),
    ("bound", 1),
    ("trajectory", 10),
    ("d_v_offset", 2),
    ("d_v_amplitude", 2),
    ("d_v_frequency", 2),
    ("f_s", 2),
    ("c_v", 2),
    ("c_H", 2),
    ("c_P", 2),
)
P = _columns(PARAMETERS)
P_K1, P_K2, P_K3, P_KP = P["k1"], P["k2"], P["k3"], P["Kp"]
P_GAMMA_V, P_B_V, P_KR, P_GAMMA_N, P_KV = P["Gamma_v"], P["b_v"], P["Kr"], P["Gamma_n"], P["Kv"]
P_H_BAR = P["H_bar"]
P_LAMBDA, P_KS, P_B_H, P_GAMMA_H, P_K_H = P["Lambda"], P["Ks"], P["b_H"], P["Gamma_H"], P["k_H"]
P_B_P, P_GAMMA_P, P_K_P, P_H, P_BOUND = P["b_P"], P["Gamma_P"], P["k_P"], P["H"], P["bound"]
P_TAU_MAX, P_NOISE_STD = P["tau_max"], P["noise_std"]
P_TRAJECTORY, P_OFFSET = P["trajectory"], P["d_v_offset"]
P_AMPLITUDE, P_FREQUENCY, P_F_S = P["d_v_amplitude"], P["d_v_frequency"], P["f_s"]
P_C_V, P_C_H, P_C_P = P["c_v"], P["c_H"], P["c_P"]

# A robot's discrete options: one int64 row.
# `integrated`: theta_r is a state from theta_r(0), not (21)'s formula; `as_printed`: the
# sign of (56) as printed (docs/model.md, readings); `sample_every`: the controller runs
# at every this many steps, Ts = sample_every dt (1: every step, the paper's); `rk4`: the
# plant by the classical Runge-Kutta (0: explicit Euler, the paper's); `noisy`: the
# sensors add noise (a deviation of noise_std above 0), whose `seed` is the 64 bits of an
# unsigned integer read as int64 (a float64 column would round it); p_v, p_H, p_P: each
# network's centres per axis (L on the diagonal, L = p^n on a grid); grid_v, grid_H,
# grid_P: 1 for a grid.
OPTIONS = (
    "torque",
    "neural",
    "floor",
    "disturbed",
    "sensed",
    "integrated",
    "as_printed",
    "sample_every",
    "rk4",
    "noisy",
    "seed",
    "p_v",
    "p_H",
    "p_P",
    "grid_v",
    "grid_H",
    "grid_P",
)
O_TORQUE, O_NEURAL, O_FLOOR, O_DISTURBED, O_SENSED, O_INTEGRATED, O_AS_PRINTED = range(7)
O_SAMPLE_EVERY, O_RK4, O_NOISY, O_SEED = 7, 8, 9, 10
O_P_V, O_P_H, O_P_P, O_GRID_V, O_GRID_H, O_GRID_P = range(11, len(OPTIONS))

# What a step integrates, in this order (the divergence message names them so).
STATES = ("q", "v", "W_v", "W_n", "E", "W_H", "W_P", "theta_r")
# A recorded row: the time, then every signal of panc_cli.signals in its order. Written
# out here, not built from SIGNALS, because numba caches the kernel against this file
# alone: a change of the signals must change this file too (checked below).
RECORDED = (
    ("time", 1),
    ("q", 3),
    ("q_measured", 3),
    ("q_r", 3),
    ("e", 3),
    ("z_tilde", 3),
    ("v_ref", 2),
    ("sigma", 2),
    ("sigma_dot", 2),
    ("sigma_star", 2),
    ("sigma_star_dot", 2),
    ("v_c", 2),
    ("v", 2),
    ("e_c", 2),
    ("tau", 2),
    ("tau_applied", 2),
    ("H_hat", 2),
    ("P_hat_v", 2),
    ("d_v", 2),
    ("tau_p", 2),
    ("s", 2),
    ("P_hat_s", 2),
)
if RECORDED[1:] != tuple((s.name, len(s.components)) for s in SIGNALS):
    raise RuntimeError("kernel.RECORDED must list panc_cli.signals.SIGNALS in order")
R = _columns(RECORDED)
# The columns a step writes itself; the controller's come from the held block (HOLDS).
R_T, R_Q, R_Q_M, R_V = R["time"], R["q"], R["q_measured"], R["v"]
R_D_V, R_TAU_P = R["d_v"], R["tau_p"]

# After the STATES, a robot's state row holds what the controller computed at its last
# sample, held until the next (the torque by zero-order hold, the rest as recorded) and
# read there by the backward differences (v_c, sigma, sigma*) and the singularity test
# (D = k2 x~ + k3): in the state row, so that a chunk of steps may start between two
# samples. Its recorded signals are laid out as the spans of RECORDED from the first to
# the last named, and a recorded row copies each span (HOLDS: row column, held column,
# width) from the held block.
HELD_SPANS = (("q_r", "v_c"), ("e_c", "P_hat_v"), ("s", "P_hat_s"))
_RECORDED_NAMES = [name for name, _ in RECORDED]
_SPANS = tuple(
    RECORDED[_RECORDED_NAMES.index(first) : _RECORDED_NAMES.index(last) + 1]
    for first, last in HELD_SPANS
)
HELD = (*(entry for span in _SPANS for entry in span), ("D", 1), ("noise", NOISE_CHANNELS))
M = _columns(HELD)
HOLDS = tuple((R[span[0][0]], M[span[0][0]], sum(w for _, w in span)) for span in _SPANS)
M_V_C, M_SIGMA, M_STAR, M_D, M_Q_R = M["v_c"], M["sigma"], M["sigma_star"], M["D"], M["q_r"]
M_E, M_Z, M_V_REF, M_SIGMA_DOT = M["e"], M["z_tilde"], M["v_ref"], M["sigma_dot"]
M_STAR_DOT, M_E_C, M_TAU, M_TAU_A = M["sigma_star_dot"], M["e_c"], M["tau"], M["tau_applied"]
M_H_HAT, M_P_V, M_S, M_P_S, M_NOISE = M["H_hat"], M["P_hat_v"], M["s"], M["P_hat_s"], M["noise"]
HELD_WIDTH = M["_width"]
_OWN = ("time", "q", "q_measured", "v", "d_v", "tau_p")  # the columns R_* above
if sorted([*_OWN, *(name for span in _SPANS for name, _ in span)]) != sorted(_RECORDED_NAMES):
    raise RuntimeError("kernel: a recorded row's columns are its own or held, each once")

FLOAT_MAX = float(np.finfo(np.float64).max)  # |x| <= this: x is neither NaN nor infinite

# A stopped robot's details, for its message: the step, then for a singular one D and
# the step before's D, for a diverged one max |v_k| and a bit mask of the STATES not finite.
INFO_WIDTH = 4


@law
def state_layout(
    L: int, L_H: int, L_P: int
) -> tuple[int, int, int, int, int, int, int, int, int, int]:
    """Where each of STATES starts in a robot's state row, where the integrated part ends
    and where the row ends: (q, v, W_v, W_n, E, W_H, W_P, theta_r, integrated, width)."""
    o_q = 0
    o_v = o_q + 3
    o_W_v = o_v + 2
    o_W_n = o_W_v + 2 * L
    o_E = o_W_n + 2
    o_W_H = o_E + 2
    o_W_P = o_W_H + 2 * L_H
    o_theta_r = o_W_P + 2 * L_P
    integrated = o_theta_r + 1
    width = integrated + HELD_WIDTH
    return o_q, o_v, o_W_v, o_W_n, o_E, o_W_H, o_W_P, o_theta_r, integrated, width


# ---------------------------------------------------------------- reference and plant


@law
def axis(
    t: float, p0: float, c: float, a: float, w: float, phi: float
) -> tuple[float, float, float]:
    """One coordinate of the reference, p(t) = p0 + c t + a sin(w t + phi), and its first
    and second time derivatives. The figure eight (21), a circle and a line are choices
    of these five numbers per axis."""
    angle = w * t + phi
    sin, cos = math.sin(angle), math.cos(angle)
    return p0 + c * t + a * sin, c + a * w * cos, -a * w * w * sin


@law
def reference(t: float, coefficients: np.ndarray) -> tuple[float, float, float, float, float]:
    """(x_r, y_r, theta_r, v_lr, omega_ar) at time t (21), m, m, rad, m/s, rad/s.

    coefficients: (10,), (p0, c, a, w, phi) of x_r then y_r. theta_r takes k = 0 of the
    paper's + k pi: forward motion.
    """
    c = coefficients
    x_r, x_dot, x_ddot = axis(t, c[0], c[1], c[2], c[3], c[4])
    y_r, y_dot, y_ddot = axis(t, c[5], c[6], c[7], c[8], c[9])
    speed2 = x_dot * x_dot + y_dot * y_dot
    theta_r = math.atan2(y_dot, x_dot)  # (21)
    v_lr = math.sqrt(speed2)  # (21)
    omega_ar = (y_ddot * x_dot - x_ddot * y_dot) / speed2  # (21)
    return x_r, y_r, theta_r, v_lr, omega_ar


@law
def kinematic_disturbance(
    t: float, offset: float, amplitude: float, frequency: float, cosine: bool
) -> tuple[float, float]:
    """One channel of d_v (80) and its analytic derivative at time t.

    d_v,1 = offset + amplitude sin(w t), d_v,2 = offset + amplitude cos(w t) (`cosine`).
    """
    angle = frequency * t
    if cosine:
        return offset + amplitude * math.cos(angle), amplitude * frequency * -math.sin(angle)
    return offset + amplitude * math.sin(angle), amplitude * frequency * math.cos(angle)  # (80)


@law
def friction(v_m: float, f_s: float) -> float:
    """Coulomb friction tau_p = f_s sgn(v_m) (81), with sgn(0) = 0; N or N m."""
    if v_m > 0.0:
        return f_s
    if v_m < 0.0:
        return -f_s
    return 0.0


@law
def applied_torque(tau: float, tau_max: float) -> float:
    """One channel of the torque the plant receives, tau_a = clip(tau, -tau_max, tau_max)
    in (82)-(84); N or N m. tau_max = inf (no limit) gives tau itself, NaN included."""
    if tau > tau_max:
        return tau_max
    if tau < -tau_max:
        return -tau_max
    return tau


@law
def acceleration(tau: float, tau_p: float, H: float, d_v_dot: float) -> float:
    """dv/dt of one channel from H v_dot = tau - H d_v_dot - tau_p (82), (84); C = 0 (83)."""
    return (tau - tau_p) / H - d_v_dot


@law
def plant_inputs(
    t: float, v1: float, v2: float, p: np.ndarray, disturbed: bool, sensed: bool
) -> tuple[float, float, float, float, float, float, float, float, float, float]:
    """What the plant's right-hand side reads at time t and velocity v = [v_l, omega_a]:
    (d_v1, d_v2, d_v_dot1, d_v_dot2, u1, u2, v_m1, v_m2, tau_p1, tau_p2).

    d_v and its derivative (80) when `disturbed` (else zero), u = v + d_v the velocity the
    robot moves with, v_m the measured velocity (u when the sensors see d_v, else v) and
    the friction (81) on v_m when `disturbed`. p: the robot's parameter row.
    """
    d_v1 = d_v2 = d_v_dot1 = d_v_dot2 = tau_p1 = tau_p2 = 0.0
    if disturbed:
        d_v1, d_v_dot1 = kinematic_disturbance(
            t, p[P_OFFSET], p[P_AMPLITUDE], p[P_FREQUENCY], False
        )
        d_v2, d_v_dot2 = kinematic_disturbance(
            t, p[P_OFFSET + 1], p[P_AMPLITUDE + 1], p[P_FREQUENCY + 1], True
        )
    u1, u2 = v1 + d_v1, v2 + d_v2
    v_m1, v_m2 = v1, v2
    if sensed:
        v_m1, v_m2 = u1, u2
    if disturbed:
        tau_p1, tau_p2 = friction(v_m1, p[P_F_S]), friction(v_m2, p[P_F_S + 1])
    return d_v1, d_v2, d_v_dot1, d_v_dot2, u1, u2, v_m1, v_m2, tau_p1, tau_p2


@law
def plant_rates(
    cos_theta: float,
    sin_theta: float,
    u1: float,
    u2: float,
    tau_a1: float,
    tau_a2: float,
    tau_p1: float,
    tau_p2: float,
    H1: float,
    H2: float,
    d_v_dot1: float,
    d_v_dot2: float,
) -> tuple[float, float, float, float, float]:
    """The plant's right-hand side, (dx/dt, dy/dt, dtheta/dt) by (1) with u = v + d_v and
    (dv_l/dt, domega_a/dt) by (82)-(84) with the applied torque tau_a; m/s, rad/s, m/s^2,
    rad/s^2. cos_theta, sin_theta: of the robot's theta."""
    return (
        u1 * cos_theta,  # (1)
        u1 * sin_theta,  # (1)
        u2,  # (1)
        acceleration(tau_a1, tau_p1, H1, d_v_dot1),  # (82), (84)
        acceleration(tau_a2, tau_p2, H2, d_v_dot2),  # (82), (84)
    )


@law
def stage_rates(
    t: float,
    theta: float,
    v1: float,
    v2: float,
    tau_a1: float,
    tau_a2: float,
    p: np.ndarray,
    disturbed: bool,
    sensed: bool,
) -> tuple[float, float, float, float, float]:
    """`plant_rates` at time t and state (theta, v): d_v, its derivative and the friction
    evaluated there (`plant_inputs`), tau_a held."""
    _, _, d_v_dot1, d_v_dot2, u1, u2, _, _, tau_p1, tau_p2 = plant_inputs(
        t, v1, v2, p, disturbed, sensed
    )
    return plant_rates(
        math.cos(theta),
        math.sin(theta),
        u1,
        u2,
        tau_a1,
        tau_a2,
        tau_p1,
        tau_p2,
        p[P_H],
        p[P_H + 1],
        d_v_dot1,
        d_v_dot2,
    )


@law
def shifted(
    x0: tuple[float, float, float, float, float],
    h: float,
    rates: tuple[float, float, float, float, float],
) -> tuple[float, float, float, float, float]:
    """The plant's state (x, y, theta, v_l, omega_a) x0 moved by h along `rates`."""
    return (
        x0[0] + h * rates[0],
        x0[1] + h * rates[1],
        x0[2] + h * rates[2],
        x0[3] + h * rates[3],
        x0[4] + h * rates[4],
    )


@law
def rk4_plant(
    t: float,
    dt: float,
    X: np.ndarray,
    o_q: int,
    o_v: int,
    rates: tuple[float, float, float, float, float],
    tau_a1: float,
    tau_a2: float,
    p: np.ndarray,
    disturbed: bool,
    sensed: bool,
) -> None:
    """One classical four-stage Runge-Kutta step of the plant, q by (1) and v by (82)-(84),
    over dt from time t, tau_a held; X's q (3) at o_q and v (2) at o_v are advanced in
    place. rates: `plant_rates` at (t, X), the first stage's, which the Euler step uses."""
    x0 = (X[o_q], X[o_q + 1], X[o_q + 2], X[o_v], X[o_v + 1])
    half = 0.5 * dt
    k_1 = rates
    _, _, theta, v1, v2 = shifted(x0, half, k_1)
    k_2 = stage_rates(t + half, theta, v1, v2, tau_a1, tau_a2, p, disturbed, sensed)
    _, _, theta, v1, v2 = shifted(x0, half, k_2)
    k_3 = stage_rates(t + half, theta, v1, v2, tau_a1, tau_a2, p, disturbed, sensed)
    _, _, theta, v1, v2 = shifted(x0, dt, k_3)
    k_4 = stage_rates(t + dt, theta, v1, v2, tau_a1, tau_a2, p, disturbed, sensed)
    sixth = dt / 6.0
    X[o_q] = x0[0] + sixth * (k_1[0] + 2.0 * k_2[0] + 2.0 * k_3[0] + k_4[0])
    X[o_q + 1] = x0[1] + sixth * (k_1[1] + 2.0 * k_2[1] + 2.0 * k_3[1] + k_4[1])
    X[o_q + 2] = x0[2] + sixth * (k_1[2] + 2.0 * k_2[2] + 2.0 * k_3[2] + k_4[2])
    X[o_v] = x0[3] + sixth * (k_1[3] + 2.0 * k_2[3] + 2.0 * k_3[3] + k_4[3])
    X[o_v + 1] = x0[4] + sixth * (k_1[4] + 2.0 * k_2[4] + 2.0 * k_3[4] + k_4[4])


# ---------------------------------------------------------------- KNC (23)-(56)


@law
def posture_errors(
    x: float, y: float, theta: float, x_r: float, y_r: float, theta_r: float
) -> tuple[float, float, float, float, float]:
    """e = q_r - q, with e_theta wrapped to (-pi, pi]; returns (e_x, e_y, e_theta, cos, sin),
    cos and sin being those of e_theta before its wrapping (equal up to rounding), which
    the feedforward (36) needs too."""
    e_x, e_y = x_r - x, y_r - y
    cos_e, sin_e = math.cos(theta_r - theta), math.sin(theta_r - theta)
    return e_x, e_y, math.atan2(sin_e, cos_e), cos_e, sin_e


@law
def robot_frame(
    e_x: float, e_y: float, e_theta: float, cos_theta: float, sin_theta: float
) -> tuple[float, float, float]:
    """z~ = [x~, y~, theta~] = R(theta) e (23), with cos and sin of the robot's theta."""
    x_t = cos_theta * e_x + sin_theta * e_y  # (23)
    y_t = cos_theta * e_y - sin_theta * e_x  # (23)
    return x_t, y_t, e_theta


@law
def sliding_surfaces(
    x_t: float, y_t: float, theta_t: float, k1: float, k2: float, k3: float
) -> tuple[float, float, float, float, float]:
    """(sigma_1, sigma_2, D, sigma*_1, sigma*_2): sigma (26), D = k2 x~ + k3 of B0sigma (37)
    and sigma* = B0sigma^T sigma (46), (47)."""
    sigma1 = k1 * x_t  # (26)
    sigma2 = k2 * y_t + k3 * theta_t  # (26)
    D = k2 * x_t + k3  # (37)
    return sigma1, sigma2, D, -k1 * sigma1, k1 * y_t * sigma1 - D * sigma2  # (46)


@law
def singular(D: float, D_previous: float) -> bool:
    """B0sigma is singular at this step, or was crossed since the step before (docs/model.md)."""
    return abs(D) < SINGULAR_TOLERANCE or D * D_previous < 0.0


@law
def floored(D: float) -> float:
    """sign(D) max(|D|, 1e-3), sign(0) = +1: what `on_singular: floor` divides by."""
    sign = -1.0 if D < 0.0 else 1.0
    return sign * max(abs(D), SINGULAR_FLOOR)


@law
def feedforward(
    y_t: float,
    cos_e: float,
    sin_e: float,
    v_lr: float,
    omega_ar: float,
    k1: float,
    k2: float,
    k3: float,
    divisor: float,
) -> tuple[float, float]:
    """-B0sigma^-1 A0sigma (36)-(38), with dsigma/dt = 0; m/s and rad/s.

    cos_e, sin_e: of theta~; `divisor` is D = k2 x~ + k3, or its floored value.
    """
    A1 = k1 * v_lr * cos_e  # (36)
    A2 = k2 * v_lr * sin_e + k3 * omega_ar  # (36)
    ff2 = A2 / divisor  # (38)
    return A1 / k1 + y_t * ff2, ff2  # (38)


@law
def velocity_command(
    feedforward_k: float, P_hat_v_k: float, sigma_star_k: float, Kp_k: float
) -> float:
    """One channel of v_c = -B0sigma^-1 A0sigma - P_hat_v(sigma*) - Kp sigma* (52)."""
    return feedforward_k - P_hat_v_k - Kp_k * sigma_star_k  # (52)


# ---------------------------------------------------------------- RBF networks (11), (12)


@law
def walk_ratio(n: int, h: float, b: float) -> float:
    """g = exp(-n h^2 / b^2): the ratio of two successive ratios xi_(l+1) / xi_l of
    Gaussians (11) whose centres step by h along the diagonal of n inputs; a constant of
    the layer."""
    return math.exp(-n * h * h / (b * b))


# Steps of a walk of `gaussian_line` between exact values: a walk's rounding grows as the
# square of its steps (32: a few hundred ulps at most).
RESTART = 32


@law
def gaussian(x: np.ndarray, c: float, scale: float) -> tuple[float, float]:
    """xi = exp(-||x - c 1||^2 scale) (11), scale = 1 / (2 b^2), and d = sum_j (x_j - c)."""
    squared = d = 0.0
    for j in range(x.shape[0]):
        difference = x[j] - c
        squared += difference * difference
        d += difference
    return math.exp(-squared * scale), d  # (11)


@law
def walk(
    xi: np.ndarray, i: int, step: int, count: int, xi_i: float, r: float, g: float
) -> tuple[float, float]:
    """`count` steps of the recurrence xi_(i+step) = xi_i r, r <- r g, from neuron i of
    value xi_i; returns the last value and ratio. The value stays in a register: no step
    waits for its store."""
    for _ in range(count):
        i += step
        xi_i *= r
        xi[i] = xi_i
        r *= g
    return xi_i, r


@law
def gaussian_line(
    x: np.ndarray, a: float, h: float, p: int, b: float, g: float, xi: np.ndarray
) -> None:
    """xi_l(x) = exp(-||x - c_l||^2 / (2 b^2)) (11) for centres on the diagonal,
    c_l = (a + l h) 1, l = 0 ... p - 1, into xi[:p]; three `exp` for p up to RESTART + 1.

    x: (n,) the input; g = walk_ratio(n, h, b). The exponent is a quadratic in l, so
    xi_(l+1) = xi_l r_l with r_(l+1) = r_l g. The walk starts at the centre l* nearest
    the peak S / n (S = sum_j x_j) and goes both ways at once: every product then falls,
    and nothing underflows before the values it stands for do. Every RESTART steps it
    takes an exact value again.
    """
    n = x.shape[0]
    S = 0.0
    for j in range(n):
        S += x[j]
    l_star = 0  # also when S is NaN
    if p > 1:
        u = (S / n - a) / h
        if u >= p - 1:
            l_star = p - 1
        elif u > 0.0:
            l_star = int(u + 0.5)
    scale = 0.5 / (b * b)
    xi_star, d = gaussian(x, a + l_star * h, scale)
    xi[l_star] = xi_star
    up, down = min(RESTART, p - 1 - l_star), min(RESTART, l_star)
    r_up = math.exp(-h * scale * (n * h - 2.0 * d))  # xi_(l*+1) / xi_l*, by (11)
    r_down = math.exp(-h * scale * (n * h + 2.0 * d))  # xi_(l*-1) / xi_l*, by (11)
    both = min(up, down)
    xi_up = xi_down = xi_star
    for k in range(1, both + 1):  # two chains side by side
        xi_up *= r_up
        xi_down *= r_down
        xi[l_star + k] = xi_up
        xi[l_star - k] = xi_down
        r_up *= g
        r_down *= g
    walk(xi, l_star + both, 1, up - both, xi_up, r_up, g)
    walk(xi, l_star - both, -1, down - both, xi_down, r_down, g)
    for step in (1, -1):  # beyond RESTART steps (L > RESTART + 1): exact, then a walk
        i = l_star + step * RESTART
        while 0 <= i + step < p:
            xi[i], d = gaussian(x, a + i * h, scale)
            r = math.exp(-h * scale * (n * h - step * 2.0 * d))  # xi_(i+step) / xi_i
            count = min(RESTART, p - 1 - i if step > 0 else i)
            walk(xi, i, step, count, xi[i], r, g)
            i += step * count


@law
def gaussian_layer(
    x: np.ndarray,
    a: float,
    h: float,
    p: int,
    grid: bool,
    b: float,
    g: float,
    f: np.ndarray,
    xi: np.ndarray,
) -> None:
    """The layer xi (L,) of (11) at x (n,), its centres' coordinates a + i h, i = 0 ... p - 1,
    on every axis.

    Diagonal (L = p): `gaussian_line` over all n inputs, g = walk_ratio(n, h, b). Grid
    (L = p^n, first axis slowest): xi is the product over the axes of one-input factors
    exp(-(x_j - c_i)^2 / (2 b^2)), each axis a `gaussian_line` of one input into f[j]
    (f: (n, at least p) scratch), g = walk_ratio(1, h, b).
    """
    if not grid:
        gaussian_line(x, a, h, p, b, g, xi)
        return
    n = x.shape[0]
    for j in range(n):
        gaussian_line(x[j : j + 1], a, h, p, b, g, f[j])
    for i in range(p):
        xi[i] = f[n - 1, i]
    size = p  # xi[:size] holds the last axes' products; prepend the axes before them
    for j in range(n - 2, -1, -1):
        for i in range(p - 1, -1, -1):
            for rest in range(size):
                xi[i * size + rest] = f[j, i] * xi[rest]
        size *= p


@law
def outputs(W: np.ndarray, xi: np.ndarray) -> tuple[float, float]:
    """The outputs W_k^T xi (12) of the two subnets: W (2, L), xi (L,)."""
    first = second = 0.0
    for i in range(xi.shape[0]):
        first += W[0, i] * xi[i]
        second += W[1, i] * xi[i]
    return first, second


@law
def weight_rate(gain: float, xi_l: float, leak: float, W_kl: float) -> float:
    """dW_kl/dt = gain xi_l - leak W_kl: the form of the laws (56) and (70)."""
    return gain * xi_l - leak * W_kl  # (56), (70)


@law
def learn(W: np.ndarray, k: int, xi: np.ndarray, gain: float, leak: float, dt: float) -> None:
    """One Euler step of subnet k's weights W[k] (L,) under `weight_rate`, in place."""
    for i in range(xi.shape[0]):
        W[k, i] += dt * weight_rate(gain, xi[i], leak, W[k, i])


# ---------------------------------------------------------------- torque laws (60)-(90)


@law
def ctc(v_c_dot: float, e_c: float, H_bar: float, Kr: float) -> float:
    """One channel of CTC, tau = H_bar (v_c_dot + K_r e_c) (85), (86), with CTC's nominal
    model H_bar (controllers.ctc.H_bar; the plant's own by default)."""
    return H_bar * (v_c_dot + Kr * e_c)  # (85), (86)


@law
def nnc(v_c_dot: float, e_c: float, W: float, Kv: float, Gamma: float) -> tuple[float, float]:
    """One channel of NNC: tau = diag(v_c_dot) W + Kv e_c (88), (89), and dW/dt =
    Gamma diag(v_c_dot) e_c (90), W being [m_hat, I_hat]."""
    return v_c_dot * W + Kv * e_c, Gamma * v_c_dot * e_c  # (88), (90)


@law
def filtered_error(v_c_dot: float, e_c: float, E: float, Lambda: float) -> tuple[float, float]:
    """One channel of TNC's s = e_c + Lambda E and v_r_dot = v_c_dot + Lambda e_c (61)."""
    return e_c + Lambda * E, v_c_dot + Lambda * e_c  # (61)


@law
def tnc_learning(
    Gamma: float, k: float, v_r_dot: float, s: float, norm_s: float
) -> tuple[float, float]:
    """The gain and leak of one subnet's law (70), dW_k/dt = Gamma_k (xi v_r_dot,k s_k -
    k ||s|| W_k) for W_H (k = k_H); W_P's (k = k_P) has no v_r_dot: pass 1. ||s||: Euclidean."""
    return Gamma * v_r_dot * s, Gamma * k * norm_s  # (70)


@law
def tnc(H_hat: float, v_r_dot: float, s: float, Ks: float, P_hat_s: float) -> float:
    """One channel of TNC, tau = diag(H_hat) v_r_dot + (K_s + I) s + P_hat_s (62), (65);
    C_hat = 0 since C = 0 (83)."""
    return H_hat * v_r_dot + (Ks + 1.0) * s + P_hat_s  # (62)


# ---------------------------------------------------------------- sensor noise

# Philox4x64-10 (Salmon, Moraes, Dror and Shaw, "Parallel random numbers: as easy as 1, 2,
# 3", SC 2011): a counter-based generator, each block of four 64-bit words a function of
# its key and counter alone. Its multipliers and key increments are the paper's. Every
# operand is uint64: mixed with an int64, numba would compute in float64.
PHILOX_M0, PHILOX_M1 = np.uint64(0xD2E7470EE14C6C93), np.uint64(0xCA5A826395121157)
PHILOX_W0, PHILOX_W1 = np.uint64(0x9E3779B97F4A7C15), np.uint64(0xBB67AE8584CAA73B)
PHILOX_ROUNDS = 10
LOW_32, SHIFT_32, SHIFT_11 = np.uint64(0xFFFFFFFF), np.uint64(32), np.uint64(11)
WORD_ZERO = np.uint64(0)
UNIT_53 = 2.0**-53  # a uniform's spacing: 53 bits of a word


@law
def mulhilo(a: np.uint64, b: np.uint64) -> tuple[np.uint64, np.uint64]:
    """The high and the low 64-bit words of the 128-bit product a b, from 32-bit halves
    (no sum of partial products passes 2^64)."""
    a_low, a_high = a & LOW_32, a >> SHIFT_32
    b_low, b_high = b & LOW_32, b >> SHIFT_32
    low = a_low * b_low
    middle = a_high * b_low + (low >> SHIFT_32)
    cross = a_low * b_high + (middle & LOW_32)
    return a_high * b_high + (middle >> SHIFT_32) + (cross >> SHIFT_32), a * b


@law
def philox(
    c0: np.uint64, c1: np.uint64, c2: np.uint64, c3: np.uint64, k0: np.uint64, k1: np.uint64
) -> tuple[np.uint64, np.uint64, np.uint64, np.uint64]:
    """The Philox4x64-10 block of counter (c0, c1, c2, c3) under key (k0, k1): ten rounds,
    the key bumped by the Weyl increments after each."""
    for _ in range(PHILOX_ROUNDS):
        high0, low0 = mulhilo(PHILOX_M0, c0)
        high1, low1 = mulhilo(PHILOX_M1, c2)
        c0, c1, c2, c3 = high1 ^ c1 ^ k0, low1, high0 ^ c3 ^ k1, low0
        k0 += PHILOX_W0
        k1 += PHILOX_W1
    return c0, c1, c2, c3


@law
def uniform(word: np.uint64) -> float:
    """A uniform in (0, 1) from a word's top 53 bits, ((word >> 11) + 1/2) 2^-53: never 0
    nor 1, so that its logarithm is finite."""
    return (float(word >> SHIFT_11) + 0.5) * UNIT_53


@law
def box_muller(u1: float, u2: float) -> tuple[float, float]:
    """Two independent standard normals from two uniforms in (0, 1) (Box and Muller 1958)."""
    radius = math.sqrt(-2.0 * math.log(u1))
    angle = 2.0 * math.pi * u2
    return radius * math.cos(angle), radius * math.sin(angle)


@law
def normals(seed: np.uint64, j: int, block: int) -> tuple[float, float, float, float]:
    """Four standard normals of control sample j: the Philox block of counter
    (j, block, 0, 0) under key (seed, 0), its words as two Box-Muller pairs."""
    w0, w1, w2, w3 = philox(np.uint64(j), np.uint64(block), WORD_ZERO, WORD_ZERO, seed, WORD_ZERO)
    z0, z1 = box_muller(uniform(w0), uniform(w1))
    z2, z3 = box_muller(uniform(w2), uniform(w3))
    return z0, z1, z2, z3


@law
def sensor_noise(
    seed: np.uint64, j: int, std: np.ndarray
) -> tuple[float, float, float, float, float]:
    """The sensor noise n at control sample j, (n_v, n_omega, n_x, n_y, n_theta): m/s,
    rad/s, m, m, rad. Channel c is normal c % 4 of block c // 4 (`normals`) times its
    standard deviation std[c] (std: (NOISE_CHANNELS,), noise_std)."""
    z0, z1, z2, z3 = normals(seed, j, 0)
    z4 = normals(seed, j, 1)[0]
    return std[0] * z0, std[1] * z1, std[2] * z2, std[3] * z3, std[4] * z4


# ---------------------------------------------------------------- the kernel


@law
def _robot(
    k0: int,
    k1: int,
    n: int,
    record_every: int,
    dt: float,
    p: np.ndarray,
    o: np.ndarray,
    X: np.ndarray,
    out: np.ndarray,
    count: int,
    info: np.ndarray,
) -> tuple[int, int]:
    """Steps k0 ... k1 - 1 of one robot (docs/model.md, one time step); returns its status
    and how many rows it has recorded.

    Long on purpose: it is one step in the paper's order, a law a line, every value a
    local that the compiler keeps in registers; split, its parts would trade a dozen
    values each way. The controller runs at the steps k = j sample_every (t = j Ts, every
    step by default); between them its values, the torque among them, are the held ones.

    p, o: its parameter and option rows; X: its state row, advanced in place; out (rows,
    len(RECORDED)): its recording, a row written for each recorded step and for the last
    step of a robot that diverges; info: its INFO_WIDTH details, written when it stops.
    """
    p_v, p_H, p_P = o[O_P_V], o[O_P_H], o[O_P_P]
    grid_v, grid_H, grid_P = o[O_GRID_V] != 0, o[O_GRID_H] != 0, o[O_GRID_P] != 0
    L = p_v * p_v if grid_v else p_v
    L_H = p_H * p_H * p_H if grid_H else p_H
    L_P = p_P * p_P if grid_P else p_P
    o_q, o_v, o_W_v, o_W_n, o_E, o_W_H, o_W_P, o_theta_r, integrated, _ = state_layout(L, L_H, L_P)
    held = X[integrated : integrated + HELD_WIDTH]  # the last sample's values
    W_v = X[o_W_v : o_W_v + 2 * L].reshape((2, L))
    W_H = X[o_W_H : o_W_H + 2 * L_H].reshape((2, L_H))
    W_P = X[o_W_P : o_W_P + 2 * L_P].reshape((2, L_P))
    xi_v, xi_H, xi_P = np.empty(L), np.empty(L_H), np.empty(L_P)
    f = np.empty((3, max(p_v, p_H, p_P)))  # a grid layer's factors per axis
    a_v, h_v, b_v = p[P_C_V], p[P_C_V + 1], p[P_B_V]
    a_H, h_H, b_H = p[P_C_H], p[P_C_H + 1], p[P_B_H]
    a_P, h_P, b_P = p[P_C_P], p[P_C_P + 1], p[P_B_P]
    g_v = walk_ratio(1 if grid_v else 2, h_v, b_v)
    g_H = walk_ratio(1 if grid_H else 3, h_H, b_H)
    g_P = walk_ratio(1 if grid_P else 2, h_P, b_P)
    x_v, x_P, q_n = np.empty(2), np.empty(2), np.empty(3)
    torque, neural, floor = o[O_TORQUE], o[O_NEURAL] != 0, o[O_FLOOR] != 0
    disturbed, sensed, rk4 = o[O_DISTURBED] != 0, o[O_SENSED] != 0, o[O_RK4] != 0
    integrated_theta_r = o[O_INTEGRATED] != 0
    noisy, seed = o[O_NOISY] != 0, np.uint64(o[O_SEED])  # the seed's bits, unsigned
    noise_std = p[P_NOISE_STD : P_NOISE_STD + NOISE_CHANNELS]
    sign_v = -1.0 if o[O_AS_PRINTED] != 0 else 1.0  # of (56)
    k1_, k2, k3 = p[P_K1], p[P_K2], p[P_K3]
    H1, H2 = p[P_H], p[P_H + 1]

    sample_every = o[O_SAMPLE_EVERY]
    Ts = sample_every * dt  # the controller's sample time, s
    # Read only at a sample, where they are set first.
    v_r_dot1 = v_r_dot2 = W_n_dot1 = W_n_dot2 = 0.0

    for k in range(k0, k1):
        t = k * dt
        x, y, theta, v1, v2 = X[o_q], X[o_q + 1], X[o_q + 2], X[o_v], X[o_v + 1]
        cos_theta, sin_theta = math.cos(theta), math.sin(theta)
        # d_v (80), the velocity u the robot moves with, the measured v_m, friction (81)
        inputs = plant_inputs(t, v1, v2, p, disturbed, sensed)
        d_v1, d_v2, d_v_dot1, d_v_dot2, u1, u2, v_m1, v_m2, tau_p1, tau_p2 = inputs

        sampled = k % sample_every == 0  # the controller runs at t = j Ts
        # What the controller measures: v_n = v_m + n_v and q_n = q + n_q, the noise drawn
        # at a sample and held until the next; v_m and q themselves without noise.
        v_n1, v_n2, x_n, y_n, theta_n = v_m1, v_m2, x, y, theta
        if noisy:
            if sampled:
                n_v1, n_v2, n_x, n_y, n_theta = sensor_noise(seed, k // sample_every, noise_std)
                held[M_NOISE], held[M_NOISE + 1], held[M_NOISE + 2] = n_v1, n_v2, n_x
                held[M_NOISE + 3], held[M_NOISE + 4] = n_y, n_theta
            v_n1, v_n2 = v_m1 + held[M_NOISE], v_m2 + held[M_NOISE + 1]
            x_n, y_n, theta_n = (
                x + held[M_NOISE + 2],
                y + held[M_NOISE + 3],
                theta + held[M_NOISE + 4],
            )
        if sampled:
            x_r, y_r, theta_r, v_lr, omega_ar = reference(t, p[P_TRAJECTORY : P_TRAJECTORY + 10])
            if integrated_theta_r:
                theta_r = X[o_theta_r]
            e_x, e_y, e_theta, cos_e, sin_e = posture_errors(x_n, y_n, theta_n, x_r, y_r, theta_r)
            cos_n, sin_n = cos_theta, sin_theta  # the rotation of (23), of the measured theta
            if noisy:
                cos_n, sin_n = math.cos(theta_n), math.sin(theta_n)
            x_t, y_t, theta_t = robot_frame(e_x, e_y, e_theta, cos_n, sin_n)
            sigma1, sigma2, D, star1, star2 = sliding_surfaces(x_t, y_t, theta_t, k1_, k2, k3)
            D_previous = held[M_D] if k > 0 else D  # the sample before's
            divisor = D
            if singular(D, D_previous):
                if not floor:
                    info[0], info[1], info[2] = k, D, D_previous
                    return SINGULAR, count
                divisor = floored(D)

            P_hat_v1 = P_hat_v2 = 0.0
            if neural:
                x_v[0], x_v[1] = star1, star2
                gaussian_layer(x_v, a_v, h_v, p_v, grid_v, b_v, g_v, f, xi_v)
                P_hat_v1, P_hat_v2 = outputs(W_v, xi_v)  # (52)
            ff1, ff2 = feedforward(y_t, cos_e, sin_e, v_lr, omega_ar, k1_, k2, k3, divisor)
            v_c1 = velocity_command(ff1, P_hat_v1, star1, p[P_KP])
            v_c2 = velocity_command(ff2, P_hat_v2, star2, p[P_KP + 1])
            # Backward differences over one sample, zero at the first.
            v_c_dot1 = v_c_dot2 = sigma_dot1 = sigma_dot2 = star_dot1 = star_dot2 = 0.0
            if k > 0:
                v_c_dot1 = (v_c1 - held[M_V_C]) / Ts
                v_c_dot2 = (v_c2 - held[M_V_C + 1]) / Ts
                sigma_dot1 = (sigma1 - held[M_SIGMA]) / Ts
                sigma_dot2 = (sigma2 - held[M_SIGMA + 1]) / Ts
                star_dot1, star_dot2 = (star1 - held[M_STAR]) / Ts, (star2 - held[M_STAR + 1]) / Ts
            e_c1, e_c2 = v_c1 - v_n1, v_c2 - v_n2  # (60)

            s1 = s2 = P_hat_s1 = P_hat_s2 = 0.0
            if torque == CTC:
                H_hat1, H_hat2 = p[P_H_BAR], p[P_H_BAR + 1]
                tau1 = ctc(v_c_dot1, e_c1, H_hat1, p[P_KR])
                tau2 = ctc(v_c_dot2, e_c2, H_hat2, p[P_KR + 1])
            elif torque == NNC:
                H_hat1, H_hat2 = X[o_W_n], X[o_W_n + 1]
                tau1, W_n_dot1 = nnc(v_c_dot1, e_c1, H_hat1, p[P_KV], p[P_GAMMA_N])
                tau2, W_n_dot2 = nnc(v_c_dot2, e_c2, H_hat2, p[P_KV + 1], p[P_GAMMA_N + 1])
            else:
                s1, v_r_dot1 = filtered_error(v_c_dot1, e_c1, X[o_E], p[P_LAMBDA])
                s2, v_r_dot2 = filtered_error(v_c_dot2, e_c2, X[o_E + 1], p[P_LAMBDA + 1])
                q_n[0], q_n[1], q_n[2] = x_n, y_n, theta_n  # the network's input: q measured
                gaussian_layer(q_n, a_H, h_H, p_H, grid_H, b_H, g_H, f, xi_H)
                H_hat1, H_hat2 = outputs(W_H, xi_H)  # (62)
                x_P[0], x_P[1] = s1, s2
                gaussian_layer(x_P, a_P, h_P, p_P, grid_P, b_P, g_P, f, xi_P)
                P_hat_s1, P_hat_s2 = outputs(W_P, xi_P)  # (65)
                tau1 = tnc(H_hat1, v_r_dot1, s1, p[P_KS], P_hat_s1)
                tau2 = tnc(H_hat2, v_r_dot2, s2, p[P_KS + 1], P_hat_s2)
            tau_a1 = applied_torque(tau1, p[P_TAU_MAX])
            tau_a2 = applied_torque(tau2, p[P_TAU_MAX + 1])
            held[M_Q_R], held[M_Q_R + 1], held[M_Q_R + 2] = x_r, y_r, theta_r
            held[M_E], held[M_E + 1], held[M_E + 2] = e_x, e_y, e_theta
            held[M_Z], held[M_Z + 1], held[M_Z + 2] = x_t, y_t, theta_t
            held[M_V_REF], held[M_V_REF + 1] = v_lr, omega_ar
            held[M_SIGMA], held[M_SIGMA + 1] = sigma1, sigma2
            held[M_SIGMA_DOT], held[M_SIGMA_DOT + 1] = sigma_dot1, sigma_dot2
            held[M_STAR], held[M_STAR + 1] = star1, star2
            held[M_STAR_DOT], held[M_STAR_DOT + 1] = star_dot1, star_dot2
            held[M_V_C], held[M_V_C + 1], held[M_D] = v_c1, v_c2, D
            held[M_E_C], held[M_E_C + 1] = e_c1, e_c2
            held[M_TAU], held[M_TAU + 1] = tau1, tau2
            held[M_TAU_A], held[M_TAU_A + 1] = tau_a1, tau_a2
            held[M_H_HAT], held[M_H_HAT + 1] = H_hat1, H_hat2
            held[M_P_V], held[M_P_V + 1] = P_hat_v1, P_hat_v2
            held[M_S], held[M_S + 1] = s1, s2
            held[M_P_S], held[M_P_S + 1] = P_hat_s1, P_hat_s2
        else:  # between samples: the last sample's torque held (zero-order hold)
            tau_a1, tau_a2 = held[M_TAU_A], held[M_TAU_A + 1]

        recorded = k % record_every == 0 or k == n
        stopped, speed = False, 0.0  # stopped: diverged in the step, step k kept
        if k < n:
            # One step of the plant over dt (explicit Euler, or RK4 with tau_a held), and
            # at a sample one explicit Euler step of the controller's states over Ts.
            rates = plant_rates(
                cos_theta,
                sin_theta,
                u1,
                u2,
                tau_a1,
                tau_a2,
                tau_p1,
                tau_p2,
                H1,
                H2,
                d_v_dot1,
                d_v_dot2,
            )
            if rk4:
                rk4_plant(t, dt, X, o_q, o_v, rates, tau_a1, tau_a2, p, disturbed, sensed)
            else:
                X[o_q] = x + dt * rates[0]  # (1)
                X[o_q + 1] = y + dt * rates[1]  # (1)
                X[o_q + 2] = theta + dt * rates[2]  # (1)
                X[o_v] = v1 + dt * rates[3]  # (82), (84)
                X[o_v + 1] = v2 + dt * rates[4]  # (82), (84)
            if sampled:
                if integrated_theta_r:
                    X[o_theta_r] = theta_r + Ts * omega_ar
                if neural:  # (56), for W-hat: dW_k/dt = +-Gamma xi(sigma*) sigma*_k
                    learn(W_v, 0, xi_v, sign_v * p[P_GAMMA_V] * star1, 0.0, Ts)
                    learn(W_v, 1, xi_v, sign_v * p[P_GAMMA_V] * star2, 0.0, Ts)
                if torque == NNC:
                    X[o_W_n] = H_hat1 + Ts * W_n_dot1  # (90)
                    X[o_W_n + 1] = H_hat2 + Ts * W_n_dot2  # (90)
                elif torque == TNC:
                    norm_s = math.hypot(s1, s2)
                    k_H, k_P = p[P_K_H], p[P_K_P]
                    gain, leak = tnc_learning(p[P_GAMMA_H], k_H, v_r_dot1, s1, norm_s)
                    learn(W_H, 0, xi_H, gain, leak, Ts)  # (70)
                    gain, leak = tnc_learning(p[P_GAMMA_H + 1], k_H, v_r_dot2, s2, norm_s)
                    learn(W_H, 1, xi_H, gain, leak, Ts)  # (70)
                    gain, leak = tnc_learning(p[P_GAMMA_P], k_P, 1.0, s1, norm_s)
                    learn(W_P, 0, xi_P, gain, leak, Ts)  # (70)
                    gain, leak = tnc_learning(p[P_GAMMA_P + 1], k_P, 1.0, s2, norm_s)
                    learn(W_P, 1, xi_P, gain, leak, Ts)  # (70)
                    X[o_E] += Ts * e_c1  # (61)
                    X[o_E + 1] += Ts * e_c2  # (61)
            finite = True  # an and of comparisons, which the compiler may vectorise
            for i in range(integrated):
                finite &= abs(X[i]) <= FLOAT_MAX
            speed = max(abs(X[o_v]), abs(X[o_v + 1]))
            stopped = not finite or speed > p[P_BOUND]
        if recorded or stopped:  # only a kept step's row is written
            row = out[count]
            row[R_T] = t
            row[R_Q], row[R_Q + 1], row[R_Q + 2] = x, y, theta
            row[R_Q_M], row[R_Q_M + 1], row[R_Q_M + 2] = x_n, y_n, theta_n
            row[R_V], row[R_V + 1] = v_n1, v_n2
            row[R_D_V], row[R_D_V + 1] = d_v1, d_v2
            row[R_TAU_P], row[R_TAU_P + 1] = tau_p1, tau_p2
            for r0, m0, width in HOLDS:  # the controller's values, of this step's sample
                for i in range(width):  # not a slice assignment: it compiles 5 s slower
                    row[r0 + i] = held[m0 + i]
            count += 1
        if k == n:
            return OK, count
        if stopped:
            mask = 0
            starts = (o_q, o_v, o_W_v, o_W_n, o_E, o_W_H, o_W_P, o_theta_r, integrated)
            for j in range(len(STATES)):
                for i in range(starts[j], starts[j + 1]):
                    if not math.isfinite(X[i]):
                        mask |= 1 << j
                        break
            info[0], info[1], info[2], info[3] = k, speed, 0.0, mask
            return DIVERGED, count
    return RUNNING, count


@njit(parallel=True, cache=True, error_model="numpy")
def advance(
    k0: int,
    k1: int,
    n: int,
    record_every: int,
    dt: float,
    parameters: np.ndarray,
    options: np.ndarray,
    X: np.ndarray,
    out: np.ndarray,
    count: np.ndarray,
    status: np.ndarray,
    info: np.ndarray,
    order: np.ndarray,
    starts: np.ndarray,
) -> None:
    """Advance every running robot of a batch through steps k0 ... k1 - 1 of 0 ... n.

    parameters (B, len P), options (B, len OPTIONS), state X (B, width of state_layout);
    out (B, rows, len(RECORDED)), the recording; count (B,) rows recorded; status (B,)
    RUNNING until a robot ends; info (B, INFO_WIDTH) the details of a robot that stopped.
    Every array but the inputs is updated in place; a robot never reads another's rows.
    Thread t steps the robots order[starts[t] : starts[t + 1]] (order, starts: int64), one
    after another: numba gives each thread one block of a `prange`, so the blocks are
    the schedule.
    """
    for t in prange(starts.shape[0] - 1):
        for i in range(starts[t], starts[t + 1]):
            b = order[i]
            if status[b] != RUNNING:
                continue
            status[b], count[b] = _robot(
                k0,
                k1,
                n,
                record_every,
                dt,
                parameters[b],
                options[b],
                X[b],
                out[b],
                count[b],
                info[b],
            )


def set_threads(count: int) -> int:
    """Use at most `count` threads in `advance` (at least 1, at most numba's pool);
    returns the number set."""
    count = max(1, min(count, numba.config.NUMBA_NUM_THREADS))
    numba.set_num_threads(count)
    return count
