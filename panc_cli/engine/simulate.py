"""The batched time loop: explicit Euler (section 4), recording, divergence and statuses.

All cases of a batch share the step, the step count, the recording interval and the
network sizes; each has its own scenario, controllers and parameters. Rows are ordered
CTC, NNC, TNC so that each torque law runs on one contiguous slice of the batch.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from panc_cli.config import Case
from panc_cli.engine import knc, plant, rbf, torque
from panc_cli.engine.buffer import Buffer
from panc_cli.engine.reference import COEFFICIENTS, coefficients, reference
from panc_cli.signals import SIGNALS

TORQUES = ("ctc", "nnc", "tnc")
# Elements of the per-chunk inputs (reference, feedforward terms, disturbance) held at once.
CHUNK_ELEMENTS = 2_000_000

Progress = Callable[[int, int], None]


@dataclass
class CaseResult:
    """What one case produced. `signals[name]` is (N, components); `time` is (N,), s."""

    case: Case
    status: str
    message: str
    steps_completed: int
    time: np.ndarray
    signals: dict[str, np.ndarray]
    wall_time_s: float = 0.0


def steps_of(case: Case) -> int:
    """n = round(T / dt): the run records steps 0 ... n."""
    simulation = case.parameters.simulation
    return round(simulation.duration / simulation.dt)


def batch_key(case: Case) -> tuple[float, int, int, int, int, int]:
    """Cases with equal keys share array shapes and can advance in one time loop."""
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


def plan_batches(cases: Sequence[Case], max_batch: int = 4096) -> list[list[Case]]:
    """Group cases into batches of equal `batch_key`, at most `max_batch` cases each."""
    groups: dict[tuple[float, int, int, int, int, int], list[Case]] = {}
    for case in cases:
        groups.setdefault(batch_key(case), []).append(case)
    return [
        group[start : start + max_batch]
        for group in groups.values()
        for start in range(0, len(group), max_batch)
    ]


def record_steps(n: int, record_every: int) -> np.ndarray:
    """The recorded step indices: every `record_every`-th, and always the last, n."""
    steps = np.arange(0, n + 1, record_every)
    return steps if steps[-1] == n else np.append(steps, n)


@dataclass(frozen=True)
class _State:
    """One state of the model for the batch rows that have it, e.g. W_H for the TNC rows."""

    name: str
    rows: slice
    shape: tuple[int, ...]
    start: int
    stop: int

    @property
    def count(self) -> int:
        """How many batch rows have this state."""
        return self.rows.stop - self.rows.start


class _Layout:
    """Every state of every case in one flat buffer, each state a contiguous block.

    One Euler update and one finiteness test then cover all states, while each state
    is a contiguous (rows, ...) array, as its equations read and write it.
    """

    def __init__(self, B: int, rows: dict[str, slice], L: int, L_H: int, L_P: int) -> None:
        every = slice(0, B)
        shapes = [
            ("q", every, (3,)),
            ("v", every, (2,)),
            ("W_v", every, (2, L)),
            ("W_n", rows["nnc"], (2,)),
            ("E", rows["tnc"], (2,)),
            ("W_H", rows["tnc"], (2, L_H)),
            ("W_P", rows["tnc"], (2, L_P)),
        ]
        self.states: list[_State] = []
        start = 0
        for name, part, shape in shapes:
            stop = start + (part.stop - part.start) * math.prod(shape)
            self.states.append(_State(name, part, shape, start, stop))
            start = stop
        self.size = start

    def views(self, flat: np.ndarray) -> dict[str, np.ndarray]:
        """Each state's (rows, ...) view into a flat buffer of this layout."""
        return {s.name: flat[s.start : s.stop].reshape(s.count, *s.shape) for s in self.states}

    def own_rows(self, rows: np.ndarray) -> dict[str, np.ndarray]:
        """For each state, its own row indices of the batch rows `rows` that have it."""
        own = {}
        for s in self.states:
            mine = rows[(rows >= s.rows.start) & (rows < s.rows.stop)] - s.rows.start
            if len(mine):
                own[s.name] = mine
        return own

    def not_finite(self, views: dict[str, np.ndarray], row: int) -> list[str]:
        """The names of the states of batch row `row` that hold a NaN or an infinity."""
        own = self.own_rows(np.array([row]))
        return [name for name, r in own.items() if not np.isfinite(views[name][r]).all()]

    def finite_rows(self, views: dict[str, np.ndarray], count: int) -> np.ndarray:
        """(count,) True for each of the batch's `count` rows whose every state is finite."""
        finite = np.ones(count, dtype=bool)
        for s in self.states:
            values = views[s.name]
            finite[s.rows] &= np.isfinite(values).all(axis=tuple(range(1, values.ndim)))
        return finite


def _pairs(values: Sequence[Sequence[float]], width: int = 2) -> np.ndarray:
    return np.array(values, dtype=float).reshape(len(values), width)


def _scalars(values: Sequence[float]) -> np.ndarray:
    return np.array(values, dtype=float)


class _Batch:
    """Per-case parameter arrays of one batch, rows ordered CTC, NNC, TNC."""

    def __init__(self, cases: Sequence[Case]) -> None:
        """The arrays of `cases`, which must share one `batch_key`."""
        keys = {batch_key(case) for case in cases}
        if len(keys) != 1:
            raise ValueError("a batch needs cases of one batch_key; use plan_batches")
        order = sorted(range(len(cases)), key=lambda i: TORQUES.index(cases[i].torque))
        self.order = order
        self.cases = [cases[i] for i in order]
        first = self.cases[0].parameters
        self.dt = first.simulation.dt
        self.n = steps_of(self.cases[0])
        self.record_every = first.simulation.record_every
        counts = [sum(c.torque == t for c in self.cases) for t in TORQUES]
        edges = np.cumsum([0, *counts])
        self.rows = {t: slice(int(edges[i]), int(edges[i + 1])) for i, t in enumerate(TORQUES)}
        L = first.controllers.knc.network.neurons
        L_H = first.controllers.tnc.inertia_network.neurons
        L_P = first.controllers.tnc.robust_network.neurons
        self.layout = _Layout(len(self.cases), self.rows, L, L_H, L_P)

        ps = [c.parameters for c in self.cases]
        kn = [p.controllers.knc for p in ps]
        disturbed = [c.scenario == "disturbed" for c in self.cases]
        zero = (0.0, 0.0)
        self.k1 = _scalars([k.k1 for k in kn])
        self.k2 = _scalars([k.k2 for k in kn])
        self.k3 = _scalars([k.k3 for k in kn])
        self.Kp = _pairs([k.Kp for k in kn])
        Gamma_v = [k.Gamma if c.knc_neural else 0.0 for k, c in zip(kn, self.cases)]
        self.Gamma_v = _scalars(Gamma_v)[:, None]
        self.floor = np.array([k.on_singular == "floor" for k in kn])
        self.layer_v = rbf.Layer.of([k.network for k in kn], 2, L)
        self.H = _pairs([(p.robot.mass, p.robot.inertia) for p in ps])
        self.bound = _scalars([p.simulation.divergence_bound for p in ps])
        trajectory = _pairs([coefficients(p) for p in ps], COEFFICIENTS)
        # Many cases share a trajectory or a disturbance (the paper's twelve, a Monte
        # Carlo batch): each is computed once per distinct row, then given to its rows.
        self.trajectories, self.trajectory_of = _distinct(trajectory)
        dist = [p.disturbance for p in ps]
        offset = _pairs([d.d_v.offset if on else zero for d, on in zip(dist, disturbed)])
        amplitude = _pairs([d.d_v.amplitude if on else zero for d, on in zip(dist, disturbed)])
        frequency = _pairs([d.d_v.frequency for d in dist])
        sensed = _scalars([float(d.sensors_see_disturbance) for d in dist])[:, None]
        self.disturbances, self.disturbance_of = _distinct(
            np.hstack([offset, amplitude, frequency, sensed])
        )
        self.f_s = _pairs([d.f_s if on else zero for d, on in zip(dist, disturbed)])

        ctc = [p.controllers.ctc for p in ps[self.rows["ctc"]]]
        self.Kr = _pairs([c.Kr for c in ctc])
        nnc = [p.controllers.nnc for p in ps[self.rows["nnc"]]]
        self.Gamma_n = _pairs([c.Gamma for c in nnc])
        self.Kv = _pairs([c.Kv for c in nnc])
        tnc = [p.controllers.tnc for p in ps[self.rows["tnc"]]]
        self.tnc = torque.TncParameters(
            Lambda=_pairs([t.Lambda for t in tnc]),
            Ks=_pairs([t.Ks for t in tnc]),
            Gamma_H=_pairs([t.Gamma_H for t in tnc]),
            k_H=_scalars([t.k_H for t in tnc])[:, None],
            Gamma_P=_pairs([t.Gamma_P for t in tnc]),
            k_P=_scalars([t.k_P for t in tnc])[:, None],
            layer_H=rbf.Layer.of([t.inertia_network for t in tnc], 3, L_H),
            layer_P=rbf.Layer.of([t.robust_network for t in tnc], 2, L_P),
        )

        self.X0 = np.zeros(self.layout.size)
        initial = self.layout.views(self.X0)
        initial["q"][:] = _pairs([p.robot.q0 for p in ps], 3)
        initial["v"][:] = _pairs([p.robot.v0 for p in ps])

    def inputs(self, t: np.ndarray) -> tuple[np.ndarray, ...]:
        """What does not depend on the state, at times t (K,) s, for every row: q_r (K, B, 3),
        v_ref (K, B, 2), the feedforward's three reference terms (K, B) each, and d_v,
        d_v_dot and the d_v the sensors add to v (K, B, 2) each."""
        q_r, v_ref = reference(t, self.trajectories)
        d = self.disturbances
        d_v, d_v_dot = plant.kinematic_disturbance(t, d[:, 0:2], d[:, 2:4], d[:, 4:6])
        d_v_seen = d[:, 6:7] * d_v
        rows, more = self.trajectory_of, self.disturbance_of
        v_ref = v_ref[:, rows]
        terms = knc.reference_terms(v_ref, self.k1, self.k2, self.k3)
        return q_r[:, rows], v_ref, *terms, d_v[:, more], d_v_dot[:, more], d_v_seen[:, more]

    def steps(self, chunk: int) -> Iterator[tuple[np.ndarray, ...]]:
        """The `inputs` of steps 0 ... n in turn, computed `chunk` steps at a time."""
        for start in range(0, self.n + 1, chunk):
            t = np.arange(start, min(start + chunk, self.n + 1)) * self.dt
            yield from zip(*self.inputs(t))


def _distinct(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The distinct rows of a (B, m) array, and for each of its rows the index of its own.

    Rows are compared bit for bit, so that -0.0 and 0.0 stay apart and every case gets
    exactly its own numbers.
    """
    bits = np.ascontiguousarray(rows).view(np.int64)
    _, first, index = np.unique(bits, axis=0, return_index=True, return_inverse=True)
    return rows[first], index.reshape(-1)


def failed(cases: Sequence[Case], error: Exception) -> list[CaseResult]:
    """The results of a batch that raised `error`: every case `failed`, with no signals."""
    message = f"the batch of {len(cases)} cases failed: {type(error).__name__}: {error}"
    return [CaseResult(case, "failed", message, 0, np.zeros(0), {}) for case in cases]


def run_batch(cases: Sequence[Case], progress: Progress | None = None) -> list[CaseResult]:
    """Simulate the cases of one batch (equal `batch_key`) in one vectorised time loop.

    Returns one CaseResult per case, in the order given. `progress(k, n)` is called now
    and then with the step reached.
    """
    started = time.perf_counter()
    batch = _Batch(cases)
    with np.errstate(all="ignore"):
        results = _loop(batch, progress)
    share = (time.perf_counter() - started) / len(cases)
    out: list[CaseResult | None] = [None] * len(cases)
    for row, original in enumerate(batch.order):
        results[row].wall_time_s = share
        out[original] = results[row]
    return [r for r in out if r is not None]


class _LawRows(NamedTuple):
    """One torque law's rows of the step's signals, as views made once."""

    v_c_dot: np.ndarray
    e_c: np.ndarray
    tau: np.ndarray
    H_hat: np.ndarray


def _loop(b: _Batch, progress: Progress | None) -> list[CaseResult]:
    B, n, dt, lay = len(b.cases), b.n, b.dt, b.layout
    rows_c, rows_n, rows_t = b.rows["ctc"], b.rows["nnc"], b.rows["tnc"]
    B_t = rows_t.stop - rows_t.start
    # Every state of every case lives in the flat X (see _Layout); the names below are
    # views into it and into X_dot.
    X = b.X0.copy()
    X_dot = np.zeros_like(X)
    state, rate, initial = lay.views(X), lay.views(X_dot), lay.views(b.X0)
    q, v, W_v, W_n, E, W_H, W_P = (state[s.name] for s in lay.states)
    q_dot, v_dot, W_v_dot, W_n_dot, E_dot, W_H_dot, W_P_dot = (rate[s.name] for s in lay.states)

    # The signals of the current step, overwritten every step, with views of their
    # columns made once (see Buffer).
    q_k, cos_theta, sin_theta = np.zeros((B, 3)), np.zeros(B), np.zeros(B)
    theta = q[:, 2]
    e, z_tilde = Buffer.zeros(B, 3), Buffer.zeros(B, 3)
    trig, ff, u = Buffer.zeros(B, 2), Buffer.zeros(B, 2), Buffer.zeros(B, 2)
    # sigma, sigma* and the step before's, swapped each step for the backward differences.
    sigma, sigma_previous = Buffer.zeros(B, 2), Buffer.zeros(B, 2)
    sigma_star, sigma_star_previous = Buffer.zeros(B, 2), Buffer.zeros(B, 2)
    zeros = np.zeros((B, 2))
    v_c_dot, e_c, tau, H_hat = (np.zeros((B, 2)) for _ in range(4))
    H_true = b.H
    H_hat[rows_c] = H_true[rows_c]
    ctc_, nnc_, tnc_ = (
        _LawRows(v_c_dot[r], e_c[r], tau[r], H_hat[r]) for r in (rows_c, rows_n, rows_t)
    )
    H_ctc, q_tnc, q_dot_ = H_true[rows_c], Buffer(q[rows_t]), Buffer(q_dot)
    # A law with no rows in the batch is skipped: on no rows it costs as much as on some.
    has_ctc, has_nnc, has_tnc = (r.stop > r.start for r in (rows_c, rows_n, rows_t))
    s_t = P_hat_s = np.zeros((B_t, 2))

    steps = record_steps(n, b.record_every)
    rec = {
        s.name: np.zeros((B_t if s.tnc_only else B, len(steps), len(s.components)))
        for s in SIGNALS
    }
    active = np.ones(B, dtype=bool)
    frozen: dict[str, np.ndarray] = {}  # each state's rows of the stopped cases
    stopped: dict[int, CaseResult] = {}
    recorded = 0
    record_at = steps.tolist()
    bound_min = float(b.bound.min())

    def snapshot() -> dict[str, np.ndarray]:
        """The signals of the current step by results.md's names."""
        if k > 0:  # backward differences, only where they are recorded
            sigma_dot = (sigma.array - sigma_previous.array) / dt
            sigma_star_dot = (sigma_star.array - sigma_star_previous.array) / dt
        else:
            sigma_dot = sigma_star_dot = zeros
        return {
            "q": q_k,
            "q_r": q_r,
            "e": e.array,
            "z_tilde": z_tilde.array,
            "v_ref": v_ref,
            "sigma": sigma.array,
            "sigma_dot": sigma_dot,
            "sigma_star": sigma_star.array,
            "sigma_star_dot": sigma_star_dot,
            "v_c": v_c,
            "v": v_m,
            "e_c": e_c,
            "tau": tau,
            "H_hat": H_hat,
            "P_hat_v": P_hat_v,
            "d_v": d_v,
            "tau_p": tau_p,
            "s": s_t,
            "P_hat_s": P_hat_s,
        }

    def own_signals(row: int, now: dict | None = None) -> dict[str, np.ndarray]:
        """One case's recorded signals, with the signals of `now` appended if given."""
        own = {}
        for signal in SIGNALS:
            if signal.tnc_only and b.cases[row].torque != "tnc":
                continue
            r = row - rows_t.start if signal.tnc_only else row
            kept = rec[signal.name][r, :recorded]
            if now is not None:
                kept = np.concatenate([kept, now[signal.name][r][None]])
            own[signal.name] = kept.copy()
        return own

    def stop(row: int, status: str, message: str, step: int, now: dict | None) -> None:
        """End one case: keep what it recorded, and the signals of `now` (its step)."""
        times = steps[:recorded] * dt
        if now is not None:
            times = np.append(times, step * dt)
        stopped[row] = CaseResult(
            b.cases[row], status, message, step, times, own_signals(row, now)
        )
        active[row] = False
        # Back to its (valid) initial state, where zero rates keep it (see `freeze`): the
        # row cannot trigger the divergence test again.
        for name, own in lay.own_rows(np.array([row])).items():
            state[name][own] = initial[name][own]

    def freeze() -> None:
        """After stops: the rows of the stopped cases, whose rates are zeroed each step."""
        nonlocal frozen
        frozen = lay.own_rows(np.flatnonzero(~active))

    def check_divergence(k: int) -> None:
        """Stop every active case whose state after the update from step k is not valid."""
        finite = lay.finite_rows(state, B)
        speed = np.abs(v).max(axis=1)
        bad = (~finite | (speed > b.bound)) & active
        already = recorded > 0 and steps[recorded - 1] == k
        now = None if already else snapshot()
        for row in np.flatnonzero(bad):
            if finite[row]:
                what = f"|v| = {speed[row]:.3g} exceeds the bound {b.bound[row]:g}"
            else:
                what = f"{', '.join(lay.not_finite(state, row))} not finite"
            message = f"diverged at t = {(k + 1) * dt:.3f} s: {what}"
            stop(int(row), "diverged", message, k, now)
        freeze()

    chunk = max(1, CHUNK_ELEMENTS // (B * 14))  # inputs hold 14 numbers a row a step
    previous_term = v_c_previous = None
    for k, inputs in enumerate(b.steps(chunk)):
        q_r, v_ref, k1_v_lr, k2_v_lr, k3_omega_ar, d_v, d_v_dot, d_v_seen = inputs
        np.copyto(q_k, q)
        np.cos(theta, out=cos_theta)
        np.sin(theta, out=sin_theta)
        sigma, sigma_previous = sigma_previous, sigma
        sigma_star, sigma_star_previous = sigma_star_previous, sigma_star
        knc.posture_errors(q, q_r, cos_theta, sin_theta, e, z_tilde, trig)
        term = knc.sliding_surfaces(z_tilde, b.k1, b.k2, b.k3, sigma, sigma_star)
        bad = knc.singular(term, term if previous_term is None else previous_term)
        divisor = term
        if bad is not None and (bad := bad & active).any():
            for row in np.flatnonzero(bad & ~b.floor):
                before = f" (was {previous_term[row]:.3g} a step before)" if k else ""
                stop(
                    int(row),
                    "singular",
                    f"B0sigma singular at t = {k * dt:.3f} s: k2 x~ + k3 = {term[row]:.3g}"
                    f"{before}; set controllers.knc.on_singular: floor to go on",
                    k,
                    None,
                )
            freeze()
            divisor = np.where(bad & b.floor, knc.floored(term), term)
        previous_term = term

        xi_v = b.layer_v.features(sigma_star)
        P_hat_v = rbf.output(W_v, xi_v)  # (52)
        terms = (k1_v_lr, k2_v_lr, k3_omega_ar)
        knc.feedforward(z_tilde, trig, terms, b.k1, divisor, ff)
        v_c = knc.velocity_command(ff.array, P_hat_v, sigma_star.array, b.Kp)
        if k > 0:
            np.divide(v_c - v_c_previous, dt, out=v_c_dot)
        v_m = v + d_v_seen
        np.subtract(v_c, v_m, out=e_c)  # (60)

        if has_ctc:
            torque.ctc(ctc_.v_c_dot, ctc_.e_c, H_ctc, b.Kr, out=ctc_.tau)
        if has_nnc:
            torque.nnc(nnc_.v_c_dot, nnc_.e_c, W_n, b.Gamma_n, b.Kv, nnc_.tau, W_n_dot)
            np.copyto(nnc_.H_hat, W_n)
        if has_tnc:
            s_t, P_hat_s = torque.tnc(
                tnc_.v_c_dot,
                tnc_.e_c,
                E,
                q_tnc,
                W_H,
                W_P,
                b.tnc,
                W_H_dot,
                W_P_dot,
                tnc_.tau,
                tnc_.H_hat,
            )
            np.copyto(E_dot, tnc_.e_c)
        tau_p = plant.friction(v_m, b.f_s)

        if k == record_at[recorded]:
            for name, value in snapshot().items():
                rec[name][:, recorded] = value
            recorded += 1
        if k == n or len(stopped) == B:
            break
        v_c_previous = v_c

        plant.derivatives(
            cos_theta, sin_theta, v, d_v, d_v_dot, tau, tau_p, H_true, u, q_dot_, v_dot
        )
        knc.learning_rate(b.layer_v.xi_row, sigma_star.array, b.Gamma_v, W_v_dot)  # xi_v's rows
        for name, rows in frozen.items():  # a stopped case keeps its state
            rate[name][rows] = 0.0
        X_dot *= dt
        X += X_dot  # explicit Euler, dt = 1 ms (section 4)

        # One sum finds a NaN or an infinity anywhere; the row-wise check runs only then.
        if not math.isfinite(X.sum()) or np.abs(v).max() > bound_min:
            check_divergence(k)
        if progress is not None and k % 2048 == 0:
            progress(k, n)
    if progress is not None:
        progress(n, n)

    return [
        stopped[row]
        if row in stopped
        else CaseResult(case, "ok", "", n, steps[:recorded] * dt, own_signals(row))
        for row, case in enumerate(b.cases)
    ]
