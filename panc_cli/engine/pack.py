"""Cases into the kernel's arrays: the one module of the engine that reads the config.

`pack(cases)` lays out each case's parameters, options (the RBF centres among them) and
initial state as one row of the arrays that `kernel.advance` reads (the layouts are the
kernel's).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from panc_cli.config import Case, Circle, FigureEight, Line, Network, Parameters, RelativeStart
from panc_cli.engine import kernel
from panc_cli.laws import LAW


def steps_of(case: Case) -> int:
    """n = round(T / dt): the run records steps 0 ... n."""
    return case.parameters.simulation.steps


def record_steps(n: int, record_every: int) -> np.ndarray:
    """The recorded step indices: every `record_every`-th, and always the last, n."""
    steps = np.arange(0, n + 1, record_every)
    return steps if steps[-1] == n else np.append(steps, n)


@dataclass(frozen=True)
class Layer:
    """Where a network's centres are, as `kernel.gaussian_layer` reads them: each axis has
    the p coordinates a + i h, i = 0 ... p - 1 (one point: the midpoint, h = 0).

    `diagonal` (grid False): centre l has every component a + l h, L = p; `grid`: every
    combination of the p coordinates, L = p^n, the first axis slowest.
    """

    a: float
    h: float
    p: int
    grid: bool


def layer(network: Network, dimension: int) -> Layer:
    """The centres of `network` over `dimension` inputs, spread evenly over its range."""
    low, high = network.range
    grid = network.layout == "grid"
    p = network.points_per_axis(dimension) if grid else network.neurons
    if p == 1:
        return Layer((low + high) / 2, 0.0, 1, grid)
    return Layer(low, (high - low) / (p - 1), p, grid)


def features(network: Network, x: np.ndarray) -> np.ndarray:
    """xi (L,) of `network` at x (n,) (11), by the kernel's own layer."""
    centres = layer(network, len(x))
    xi, f = np.empty(network.neurons), np.empty((len(x), centres.p))
    b = network.width
    g = kernel.walk_ratio(1 if centres.grid else len(x), centres.h, b)
    kernel.gaussian_layer(
        np.asarray(x, dtype=np.float64), centres.a, centres.h, centres.p, centres.grid, b, g, f, xi
    )
    return xi


def coefficients(parameters: Parameters) -> tuple[float, ...]:
    """The ten coefficients (p0, c, a, w, phi) of x_r then y_r for `kernel.reference`."""
    path = parameters.trajectory
    if isinstance(path, FigureEight):
        (a_x, a_y), (w_x, w_y) = path.amplitude, path.frequency
        return (0.0, 0.0, a_x, w_x, 0.0, 0.0, 0.0, a_y, w_y, 0.0)
    if isinstance(path, Circle):
        (c_x, c_y), r, w = path.center, path.radius, path.angular_rate
        return (c_x, 0.0, r, w, 0.0, c_y, 0.0, r, w, -math.pi / 2)
    if isinstance(path, Line):
        (x_0, y_0), (v_x, v_y) = path.start, path.velocity
        return (x_0, v_x, 0.0, 0.0, 0.0, y_0, v_y, 0.0, 0.0, 0.0)
    raise TypeError(f"unknown trajectory {path!r}")  # pragma: no cover - config admits none


def initial_reference(parameters: Parameters) -> tuple[float, float, float, float, float]:
    """(x_r, y_r, theta_r, v_lr, omega_ar) at t = 0 from the kernel's own law (21), with
    theta_r(0) = `trajectory.theta_r0` when theta_r is integrated."""
    x_r, y_r, theta_r, v_lr, omega_ar = kernel.reference(0.0, np.array(coefficients(parameters)))
    if parameters.trajectory.theta_r == "integrated":
        theta_r = parameters.trajectory.theta_r0
    return x_r, y_r, theta_r, v_lr, omega_ar


def initial_posture(parameters: Parameters) -> tuple[float, float, float]:
    """q(0), m, m, rad: `robot.q0` as written, or, for {relative: [dx, dy, dtheta]}, the
    reference's pose at t = 0 plus the offset."""
    q0 = parameters.robot.q0
    if not isinstance(q0, RelativeStart):
        return q0
    x_r, y_r, theta_r, _, _ = initial_reference(parameters)
    dx, dy, dtheta = q0.relative
    return (x_r + dx, y_r + dy, theta_r + dtheta)


def initial_velocity(parameters: Parameters) -> tuple[float, float]:
    """v(0) = [v_l, omega_a], m/s and rad/s: `robot.v0` as written, or for `reference`
    the reference's [v_lr(0), omega_ar(0)] (21)."""
    v0 = parameters.robot.v0
    if v0 == "reference":
        return initial_reference(parameters)[3:]
    return v0


def initial_inertia_weights(parameters: Parameters, q0: tuple[float, float, float]) -> np.ndarray:
    """TNC's W_H(0) (2, L_H): every weight of subnet k is H_hat0_k / sum_l xi_H,l(q(0)), so
    that H_hat_kk(0) = W_H,k^T xi_H(q(0)) = H_hat0_k (62); zero when H_hat0_k is."""
    tnc = parameters.controllers.tnc
    network = tnc.inertia_network
    if not any(tnc.H_hat0):  # the default: no network to evaluate
        return np.zeros((2, network.neurons))
    xi = features(network, np.array(q0))
    total = float(np.sum(xi))
    weights = [h / total if h != 0 else 0.0 for h in tnc.H_hat0]
    return np.repeat(np.array(weights)[:, None], network.neurons, axis=1)


def _parameters(case: Case) -> list[float]:
    """One row of kernel.PARAMETERS for `case`, in its order."""
    p = case.parameters
    knc, ctc, nnc, tnc = (getattr(p.controllers, name) for name in ("knc", "ctc", "nnc", "tnc"))
    d_v = p.disturbance.d_v
    c_v, c_H, c_P = _layers(p)
    values = {
        "k1": [knc.k1],
        "k2": [knc.k2],
        "k3": [knc.k3],
        "Kp": knc.Kp,
        "Gamma_v": [knc.Gamma],
        "b_v": [knc.network.width],
        "Kr": ctc.Kr,
        "H_bar": ctc.H_bar,
        "Gamma_n": nnc.Gamma,
        "Kv": nnc.Kv,
        "Lambda": tnc.Lambda,
        "Ks": tnc.Ks,
        "b_H": [tnc.inertia_network.width],
        "Gamma_H": tnc.Gamma_H,
        "k_H": [tnc.k_H],
        "b_P": [tnc.robust_network.width],
        "Gamma_P": tnc.Gamma_P,
        "k_P": [tnc.k_P],
        "H": (p.robot.mass, p.robot.inertia),
        "tau_max": p.robot.torque_limit or (math.inf, math.inf),
        "noise_std": p.sensors.noise.deviations,
        "bound": [p.simulation.divergence_bound],
        "trajectory": coefficients(p),
        "d_v_offset": d_v.offset,
        "d_v_amplitude": d_v.amplitude,
        "d_v_frequency": d_v.frequency,
        "f_s": p.disturbance.f_s,
        "c_v": (c_v.a, c_v.h),
        "c_H": (c_H.a, c_H.h),
        "c_P": (c_P.a, c_P.h),
    }
    row = []
    for name, width in kernel.PARAMETERS:
        if len(values[name]) != width:  # a wrong width would shift every later column
            raise ValueError(f"parameter {name}: {len(values[name])} values, not {width}")
        row += [float(x) for x in values[name]]
    return row


def _options(case: Case) -> list[int]:
    """One row of kernel.OPTIONS for `case`, in its order."""
    p = case.parameters
    c_v, c_H, c_P = _layers(p)
    values = {
        "torque": LAW[case.torque].code,
        "neural": case.knc_neural,
        "floor": p.controllers.knc.on_singular == "floor",
        "disturbed": case.scenario == "disturbed",
        "sensed": p.disturbance.sensors_see_disturbance,
        "integrated": p.trajectory.theta_r == "integrated",
        "as_printed": p.controllers.knc.law == "as_printed",
        "sample_every": p.sample_every,
        "rk4": p.simulation.integrator == "rk4",
        "noisy": p.sensors.noisy,
        "seed": np.uint64(p.sensors.seed).view(np.int64),  # its 64 bits, as the kernel reads
        "p_v": c_v.p,
        "p_H": c_H.p,
        "p_P": c_P.p,
        "grid_v": c_v.grid,
        "grid_H": c_H.grid,
        "grid_P": c_P.grid,
    }
    return [int(values[name]) for name in kernel.OPTIONS]


def _layers(p: Parameters) -> tuple[Layer, Layer, Layer]:
    """The centres of the KNC, TNC inertia and TNC robust-term networks."""
    tnc = p.controllers.tnc
    return (
        layer(p.controllers.knc.network, 2),
        layer(tnc.inertia_network, 3),
        layer(tnc.robust_network, 2),
    )


# A robot-step's work in neurons' worth (one neuron: its Gaussian (11), its outputs' terms
# (12) and its weights' update): the laws outside the networks take about as long as this
# many (measured on the paper suite's robots, one thread).
FIXED_WORK = 25


def step_work(case: Case) -> int:
    """How much work a step of `case` is, in neurons' worth: what the threads share out."""
    p = case.parameters
    tnc = p.controllers.tnc
    work = FIXED_WORK + (p.controllers.knc.network.neurons if case.knc_neural else 0)
    if LAW[case.torque].code == kernel.TNC:
        work += tnc.inertia_network.neurons + tnc.robust_network.neurons
    return work


def batch_key(case: Case) -> tuple[float, int, int, int, int, int]:
    """Cases with equal keys share array shapes and can advance in one kernel call."""
    p = case.parameters
    c = p.controllers
    return (
        p.simulation.dt,
        steps_of(case),
        p.simulation.record_every,
        c.knc.network.neurons,
        c.tnc.inertia_network.neurons,
        c.tnc.robust_network.neurons,
    )


@dataclass(frozen=True)
class Packed:
    """The kernel's inputs for a batch of B cases of one `batch_key`.

    parameters (B, len P) and options (B, len OPTIONS): one row per case, its networks'
    centres among them; X0 (B, state width): its initial state; work (B,): a step's
    `step_work`; dt (s), n (steps) and record_every shared by the batch.
    """

    parameters: np.ndarray
    options: np.ndarray
    X0: np.ndarray
    work: np.ndarray
    dt: float
    n: int
    record_every: int

    @property
    def rows(self) -> int:
        """How many rows each case's recording has room for: every recorded step."""
        return len(record_steps(self.n, self.record_every))


def pack(cases: Sequence[Case]) -> Packed:
    """The arrays of `cases`, which must share one `batch_key`."""
    if len({batch_key(case) for case in cases}) != 1:
        raise ValueError("a batch needs cases of one batch_key; use plan_batches")
    first = cases[0].parameters
    tnc = first.controllers.tnc
    L = first.controllers.knc.network.neurons
    L_H, L_P = tnc.inertia_network.neurons, tnc.robust_network.neurons
    layout = kernel.state_layout(L, L_H, L_P)
    X0 = np.zeros((len(cases), layout[-1]))
    o_q, o_v, _, o_W_n, _, o_W_H, _, o_theta_r = layout[:8]
    for row, case in enumerate(cases):
        p = case.parameters
        q0 = initial_posture(p)
        X0[row, o_q : o_q + 3] = q0
        X0[row, o_v : o_v + 2] = initial_velocity(p)
        X0[row, o_W_n : o_W_n + 2] = p.controllers.nnc.H_hat0
        X0[row, o_W_H : o_W_H + 2 * L_H] = initial_inertia_weights(p, q0).ravel()
        X0[row, o_theta_r] = p.trajectory.theta_r0  # read only when theta_r is integrated
    return Packed(
        parameters=np.array([_parameters(case) for case in cases], dtype=np.float64),
        options=np.array([_options(case) for case in cases], dtype=np.int64),
        X0=X0,
        work=np.array([step_work(case) for case in cases], dtype=np.int64),
        dt=first.simulation.dt,
        n=steps_of(cases[0]),
        record_every=first.simulation.record_every,
    )
