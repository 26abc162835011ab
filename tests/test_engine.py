"""The compiled engine against the scalar oracle of tests/oracle.py, against itself (batch
sizes, threads, chunks of steps), against the retired NumPy engine, and Euler's order."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import PAPER
from oracle import rbf, rbf_centres, simulate_case

from panc_cli.config import (
    MAX_NEURONS,
    Case,
    Network,
    PostureNetwork,
    load_experiment,
    parse_experiment,
)
from panc_cli.engine import kernel, simulate
from panc_cli.engine.pack import features, step_work
from panc_cli.engine.simulate import (
    CaseResult,
    plan_batches,
    record_steps,
    run_batch,
    schedule,
    steps_of,
)

NUMPY_ENGINE = Path(__file__).parent / "data" / "numpy_engine_paper_suite.npz"


def paper_with(duration: float, **changes: dict) -> dict:
    """The paper's experiment file as a mapping, shortened, with top-level sections merged."""
    data = yaml.safe_load(PAPER.read_text())
    data["name"] = "test"
    data["simulation"]["duration"] = duration
    for section, values in changes.items():
        data[section] = {**(data.get(section) or {}), **values}
    return data


def cases_of(data: dict) -> tuple[Case, ...]:
    return parse_experiment(yaml.safe_dump(data), "test.yaml").cases


def assert_equals_oracle(results: list[CaseResult]) -> float:
    """Every case equals the oracle: status, times, signal names, every signal to 1e-12.

    The tolerance is absolute, scaled by the signal's largest value (at least 1): the two
    loops round differently (factored gains, hypot against sqrt, cos of the unwrapped
    e_theta, the circle's phase), nothing more.
    Returns the worst scaled difference seen.
    """
    worst = 0.0
    for result in results:
        oracle = simulate_case(result.case)
        assert result.status == oracle.status, (result.case.case_id, oracle.message)
        np.testing.assert_array_equal(result.time, oracle.time)
        assert sorted(result.signals) == sorted(oracle.signals), result.case.case_id
        for name, expected in oracle.signals.items():
            scale = max(1.0, float(np.max(np.abs(expected)))) if expected.size else 1.0
            np.testing.assert_allclose(
                result.signals[name],
                expected,
                rtol=0,
                atol=1e-12 * scale,
                err_msg=f"{result.case.case_id}: {name}",
            )
            if expected.size:
                difference = np.max(np.abs(result.signals[name] - expected))
                worst = max(worst, float(difference) / scale)
    return worst


@pytest.fixture(scope="module")
def twelve() -> tuple[Case, ...]:
    """The paper's twelve cases over 1 s of simulated time."""
    return cases_of(paper_with(1.0))


@pytest.fixture(scope="module")
def batch_of_twelve(twelve: tuple[Case, ...]) -> list[CaseResult]:
    return run_batch(twelve)


def test_the_twelve_cases_run_in_one_batch(twelve: tuple[Case, ...]) -> None:
    assert len(twelve) == 12
    assert [len(batch) for batch in plan_batches(twelve)] == [12]


def test_batch_of_twelve_equals_the_oracle(batch_of_twelve: list[CaseResult]) -> None:
    assert [r.status for r in batch_of_twelve] == ["ok"] * 12
    # 1 s at dt = 1 ms, every 10th step and the last: steps 0, 10, ..., 1000.
    assert all(len(r.time) == 101 for r in batch_of_twelve)
    worst = assert_equals_oracle(batch_of_twelve)
    print(f"worst scaled difference, engine vs oracle, twelve cases: {worst:.2e}")


def assert_bitwise_equal(a: CaseResult, b: CaseResult) -> None:
    """Two results of one case are the same, bit for bit: status, message, every signal."""
    assert a.case.case_id == b.case.case_id
    assert (a.status, a.message, a.steps_completed) == (b.status, b.message, b.steps_completed)
    assert np.array_equal(a.time, b.time)
    assert sorted(a.signals) == sorted(b.signals)
    for name, values in b.signals.items():
        assert a.signals[name].tobytes() == values.tobytes(), f"{a.case.case_id}: {name}"


def test_batch_of_twelve_equals_each_case_run_alone(
    twelve: tuple[Case, ...], batch_of_twelve: list[CaseResult]
) -> None:
    """Robots of a batch do not interact: bitwise the same as a batch of one."""
    for case, batched in zip(twelve, batch_of_twelve, strict=True):
        (alone,) = run_batch([case])
        assert_bitwise_equal(alone, batched)


def renamed(case: Case, index: int) -> Case:
    return case.model_copy(update={"case_id": f"{case.case_id}-{index}"})


def test_a_robot_alone_equals_itself_among_a_thousand() -> None:
    """A batch of one equals the same robot in a batch of 1000 of every kind of the mixed
    batch below (every torque law and option, over and over), bit for bit, on one thread
    and on two."""
    kinds = parse_experiment(MIXED.replace("duration: 1.0", "duration: 0.3"), "m.yaml").cases
    many = [renamed(kinds[i % len(kinds)], i) for i in range(1000)]
    assert len(plan_batches(many)) == 1
    try:
        for threads in (1, 2):
            kernel.set_threads(threads)
            crowd = run_batch(many)
            for index in (0, 4, 5, 6, 7, 16, 17, 999):
                (alone,) = run_batch([many[index]])
                assert_bitwise_equal(alone, crowd[index])
            if threads == 1:
                on_one = crowd
        for one, two in zip(on_one, crowd, strict=True):
            assert_bitwise_equal(one, two)
    finally:
        kernel.set_threads(2)


def test_the_threads_share_the_work_out_evenly(twelve: tuple[Case, ...]) -> None:
    """Each running robot goes to one thread, the costliest first, back and forth: the
    paper's twelve (work 25 for the four plain ctc and nnc robots, 50 for the four neural
    ones, 75 and 100 for the plain and the neural tnc pairs) split into two halves of equal
    work; a stopped robot goes to no thread; with more threads than robots, some have none."""
    work = np.array([step_work(case) for case in twelve])
    assert sorted(work) == [25] * 4 + [50] * 4 + [75] * 2 + [100] * 2
    order, starts = schedule(work, np.ones(12, dtype=bool), 2)
    assert sorted(order) == list(range(12)) and list(starts) == [0, 6, 12]
    assert work[order[:6]].sum() == work[order[6:]].sum() == work.sum() / 2
    running = np.ones(12, dtype=bool)
    running[[0, 5]] = False
    order, starts = schedule(work, running, 2)
    assert sorted(order) == [i for i in range(12) if i not in (0, 5)] and starts[-1] == 10
    order, starts = schedule(work[:2], np.ones(2, dtype=bool), 3)
    assert sorted(order) == [0, 1] and list(np.diff(starts)) == [1, 1, 0]


MIXED = """
name: mixed
simulation: {dt: 0.001, duration: 1.0, record_every: 7}
controllers:
  tnc: {inertia_network: {neurons: 27, width: 4.0, layout: grid}}
cases:
  hidden-disturbance-tnc:
    scenario: disturbed
    knc: neural
    torque: tnc
    disturbance: {sensors_see_disturbance: false}
    controllers:
      knc: {network: {layout: grid}}
      tnc: {robust_network: {layout: grid, range: [-2.0, 2.0]}}
  hidden-disturbance-ctc:
    scenario: disturbed
    knc: neural
    torque: ctc
    disturbance: {sensors_see_disturbance: false}
  circle-nnc:
    scenario: disturbed
    knc: neural
    torque: nnc
    trajectory: {kind: circle, radius: 1.0, angular_rate: 0.2, center: [0.2, 0.7]}
  line-tnc:
    scenario: nominal
    knc: plain
    torque: tnc
    trajectory: {kind: line, start: [0.1, 0.0], velocity: [0.2, 0.1]}
    controllers: {tnc: {inertia_network: {neurons: 27, width: 4.0, layout: diagonal}}}
  singular-stop-ctc:
    scenario: nominal
    knc: plain
    torque: ctc
    robot: {q0: [0.6, 0.0, 0.0]}
  singular-floor-ctc:
    scenario: nominal
    knc: neural
    torque: ctc
    robot: {q0: [0.6, 0.0, 0.0]}
    controllers: {knc: {on_singular: floor}}
  diverged-nnc:
    scenario: disturbed
    knc: plain
    torque: nnc
    simulation: {divergence_bound: 0.5}
  readings-tnc:
    scenario: disturbed
    knc: neural
    torque: tnc
    trajectory: {kind: figure_eight, theta_r: integrated}
    robot: {v0: reference}
    controllers: {knc: {law: as_printed}, tnc: {H_hat0: [20.0, 0.4]}}
  readings-nnc:
    scenario: nominal
    knc: neural
    torque: nnc
    trajectory: {kind: circle, theta_r: integrated, theta_r0: 0.1}
    robot: {q0: {relative: [0.1, -0.1, 0.2]}, v0: reference}
    controllers: {nnc: {H_hat0: [20.0, 0.5]}}
  limited-tnc:
    scenario: disturbed
    knc: neural
    torque: tnc
    robot: {torque_limit: [100.0, 3.0]}
  limited-ctc:
    scenario: nominal
    knc: plain
    torque: ctc
    robot: {torque_limit: [60.0, 0.2]}
  sampled-tnc:
    scenario: disturbed
    knc: neural
    torque: tnc
    controllers: {sample_time: 0.005}
  sampled-limited-nnc:
    scenario: disturbed
    knc: neural
    torque: nnc
    robot: {torque_limit: [150.0, 3.0]}
    controllers: {sample_time: 0.005}
  sampled-singular-stop-ctc:
    scenario: nominal
    knc: plain
    torque: ctc
    robot: {q0: [0.6, 0.0, 0.0]}
    controllers: {sample_time: 0.01}
  rk4-tnc:
    scenario: disturbed
    knc: neural
    torque: tnc
    simulation: {integrator: rk4}
    disturbance: {sensors_see_disturbance: false}
  rk4-sampled-limited-nnc:
    scenario: disturbed
    knc: neural
    torque: nnc
    simulation: {integrator: rk4}
    robot: {torque_limit: [150.0, 3.0]}
    controllers: {sample_time: 0.005}
  noisy-tnc:
    scenario: disturbed
    knc: neural
    torque: tnc
    sensors:
      noise: {velocity: [0.01, 0.02], posture: [0.0002, 0.0002, 0.0005]}
      seed: 12345678901234567890
  noisy-rk4-sampled-limited-nnc:
    scenario: disturbed
    knc: neural
    torque: nnc
    simulation: {integrator: rk4}
    robot: {torque_limit: [150.0, 3.0]}
    controllers: {sample_time: 0.005}
    sensors: {noise: {velocity: [0.02, 0.0], posture: [0.0, 0.005, 0.01]}, seed: 7}
"""


def test_steps_in_many_chunks_give_the_same_run(
    monkeypatch: pytest.MonkeyPatch, twelve: tuple[Case, ...], batch_of_twelve: list[CaseResult]
) -> None:
    """The kernel is called a chunk of steps at a time: chunks of a step or a few (a chunk
    shrinks to fit CHUNK_SECONDS) give the run of one chunk, bit for bit."""
    monkeypatch.setattr(simulate, "CHUNK_SECONDS", 1e-9)
    calls: list[int] = []
    chunked = run_batch(twelve, lambda k, n: calls.append(k))
    assert len(calls) > 500
    for one, whole in zip(chunked, batch_of_twelve, strict=True):
        assert_bitwise_equal(one, whole)


def test_mixed_batch_with_options_equals_the_oracle() -> None:
    """Non-default options side by side in one batch, each case against the oracle.

    From q0 = [0.6, 0, 0], k2 x~ + k3 starts at -0.35 and crosses zero near t = 0.32 s:
    `stop` ends that case, `floor` carries on through it. A divergence bound of 0.5 ends the last
    case within its first steps. The odd recording interval (7) makes the last step an
    extra sample. The two `limited` cases hold both torques at their limits for part of
    the run (TNC: 15 % and 7 % of the samples; CTC: 13 % and 17 %). A limit far below
    TNC's demand (40 N) winds its integral E up until tau is 20 times the limit: tau's
    rounding, 2e-13 of its scale, is then 4e-12 of tau_applied's, which is why the limits
    here are nearer the demand. The two `sampled` cases run their controller every 5 ms
    (every 5th step), the recording every 7th: most rows fall between two samples; the
    limited one is at its limits on 6 % and 8 % of the samples. Sampled every 10 ms, the
    singular `stop` case meets the crossing at the sample of t = 0.32 s, against the one
    of the sample before. The two `rk4` cases step their plant by RK4, d_v and friction at
    each stage (on the true velocity in the first, on the one the sensors see in the
    second); the second is sampled and torque-limited as `sampled-limited-nnc` is. The two
    `noisy` cases measure v and q with noise, the oracle drawing it through NumPy's Philox:
    at every step (a seed above 2^63, whose int64 bits are negative; 1 ms backward
    differences amplify posture noise of 1 mm into a divergence in 0.17 s, hence 0.2 mm),
    and every 5 ms under rk4 and a torque limit, a deviation of 0 on some channels.
    """
    cases = parse_experiment(MIXED, "mixed.yaml").cases
    assert [len(batch) for batch in plan_batches(cases)] == [len(cases)]
    results = run_batch(cases)
    statuses = {r.case.case_id: r.status for r in results}
    assert statuses == {
        "hidden-disturbance-tnc": "ok",
        "hidden-disturbance-ctc": "ok",
        "circle-nnc": "ok",
        "line-tnc": "ok",
        "singular-stop-ctc": "singular",
        "singular-floor-ctc": "ok",
        "diverged-nnc": "diverged",
        "readings-tnc": "ok",
        "readings-nnc": "ok",
        "limited-tnc": "ok",
        "limited-ctc": "ok",
        "sampled-tnc": "ok",
        "sampled-limited-nnc": "ok",
        "sampled-singular-stop-ctc": "singular",
        "rk4-tnc": "ok",
        "rk4-sampled-limited-nnc": "ok",
        "noisy-tnc": "ok",
        "noisy-rk4-sampled-limited-nnc": "ok",
    }
    floor = next(r for r in results if r.case.case_id == "singular-floor-ctc")
    term = floor.signals["z_tilde"][:, 0] + 0.25  # k2 x~ + k3, k2 = 1, k3 = 0.25
    assert term[0] < 0 < term[-1], "the floor case must pass through the singularity"
    sampled = next(r for r in results if r.case.case_id == "sampled-singular-stop-ctc")
    assert sampled.steps_completed == 320 and "a sample before" in sampled.message
    for limited in (r for r in results if r.case.parameters.robot.torque_limit):
        tau_max = np.array(limited.case.parameters.robot.torque_limit)
        at_limit = np.abs(limited.signals["tau_applied"]) == tau_max
        assert at_limit.any(axis=0).all() and not at_limit.all(axis=0).any(), limited.case.case_id
        assert (np.abs(limited.signals["tau_applied"]) <= tau_max).all()
    for noisy in (r for r in results if r.case.parameters.sensors.noisy):
        n_q = noisy.signals["q_measured"] - noisy.signals["q"]
        std = np.array(noisy.case.parameters.sensors.noise.posture)
        assert ((n_q != 0) == (std > 0)).all(axis=0).all(), noisy.case.case_id
    ok = next(r for r in results if r.status == "ok")
    assert ok.time[-1] == pytest.approx(1.0, abs=1e-12) and ok.time[-2] == pytest.approx(0.994)
    worst = assert_equals_oracle(results)
    print(f"worst scaled difference, engine vs oracle, mixed batch: {worst:.2e}")


def test_euler_is_first_order() -> None:
    """Halving dt divides the error of q by 7/3 against a reference run at dt/8.

    With a global error C dt^p, err(dt) / err(dt/2) = (1 - 8^-p) / (2^-p - 8^-p):
    7/3 for p = 1, 4.2 for p = 2. Measured on nominal-plain-tnc over 2 s (every state:
    posture, velocity, E, both TNC networks): 2.329. The tolerance of 0.05 keeps
    second-order (4.2) and non-converging (about 1) methods out. q, not v_c_dot: the
    backward difference is not a state of the integrator.
    """
    dt = 1e-3
    runs = {}
    for divisor in (1, 2, 8):
        data = paper_with(
            2.0,
            simulation={"dt": dt / divisor, "record_every": 10 * divisor},
            grid={"scenario": ["nominal"], "knc": ["plain"], "torque": ["tnc"]},
        )
        (result,) = run_batch(cases_of(data))
        assert result.status == "ok"
        runs[divisor] = result
    # Samples every 10 ms in all three runs.
    for divisor in (1, 2):
        np.testing.assert_allclose(runs[divisor].time, runs[8].time, rtol=0, atol=1e-12)
    error = {
        divisor: float(np.max(np.abs(runs[divisor].signals["q"] - runs[8].signals["q"])))
        for divisor in (1, 2)
    }
    ratio = error[1] / error[2]
    print(f"Euler: err(dt) = {error[1]:.4e}, err(dt/2) = {error[2]:.4e}, ratio {ratio:.4f}")
    assert 1e-4 < error[1] < 1e-2, "the reference run should be close, not equal"
    assert ratio == pytest.approx(7 / 3, abs=0.05)


LAYERS = {
    "diagonal, 2-D": Network(),
    "grid, 2-D": Network(layout="grid", range=(-2.0, 2.0)),
    "diagonal, 3-D": PostureNetwork(width=4.0),
    "grid, 3-D": PostureNetwork(neurons=27, width=4.0, layout="grid"),
    "diagonal, L = 1": Network(neurons=1),
    "grid, 3-D, L = 1": PostureNetwork(neurons=1, layout="grid"),
    "diagonal, narrow": Network(neurons=400, width=0.05, range=(-3.0, 5.0)),
    "diagonal, dense": Network(neurons=1000),  # long walks of values near the peak's
    "diagonal, the most": Network(neurons=MAX_NEURONS),  # its walks need their restarts
}


@pytest.mark.parametrize("name", LAYERS)
def test_gaussian_layer_equals_11(name: str) -> None:
    """The kernel's layer (a recurrence on the diagonal, per-axis factors on a grid) equals
    (11) written out neuron by neuron, as the oracle does, to 1e-12 of the layer's largest
    value (its scale, at least 1e-300).

    Inputs near the centres, around them, and far outside their range, where the
    Gaussians underflow: there (11) gives 0 or a value below 1e-300 and so must the layer.
    """
    network = LAYERS[name]
    n = PostureNetwork.inputs if isinstance(network, PostureNetwork) else Network.inputs
    centres = rbf_centres(network, n)
    rng = np.random.default_rng(11)
    underflowed = values = 0
    worst = 0.0
    for spread in (0.5, 3.0, 50.0, 1e3):
        for x in rng.normal(0.0, spread, (max(10, min(100, 4000 // network.neurons)), n)):
            expected = np.array(rbf(list(x), centres, network.width))  # (11)
            scale = max(float(np.max(expected)), 1e-300)
            xi = features(network, x)
            np.testing.assert_allclose(xi, expected, rtol=0, atol=1e-12 * scale, err_msg=f"{x}")
            worst = max(worst, float(np.max(np.abs(xi - expected))) / scale)
            underflowed, values = underflowed + int(np.sum(expected == 0.0)), values + len(xi)
    assert underflowed > values / 4, "the far inputs must reach the underflow"
    print(f"{name}: worst difference / the layer's largest value: {worst:.1e}")


def test_steps_cover_the_duration() -> None:
    """n = round(T / dt): the paper's T = 40 pi s gives 125664 steps, recorded to the end."""
    (case, *_) = cases_of(paper_with(40 * math.pi))
    n = steps_of(case)
    assert n == 125664
    steps = record_steps(n, 10)
    assert steps[0] == 0 and steps[-1] == n and steps[-2] == 125660


def test_the_paper_suite_equals_the_numpy_engine() -> None:
    """The full-length paper suite against the NumPy engine that this kernel replaced.

    tests/data/numpy_engine_paper_suite.npz holds that engine's signals of the twelve
    cases (at commit 24ffd95, T = 40 pi s) every 5 s and at the last step. Each signal is
    equal to 1e-12 of its largest value (at least 1); measured: 4.4e-13. That engine had
    no torque limit: its plant received tau, which tau_applied is compared with.
    """
    expected = np.load(NUMPY_ENGINE)
    worst = 0.0
    for result in run_batch(load_experiment(PAPER).cases):
        case_id = result.case.case_id
        assert result.status == "ok", result.message
        kept = np.unique(np.r_[np.arange(0, len(result.time), 500), len(result.time) - 1])
        np.testing.assert_array_equal(result.time[kept], expected[f"{case_id}/time"])
        for name, values in result.signals.items():
            # That engine had neither torque limit nor sensor noise.
            stored = {"tau_applied": "tau", "q_measured": "q"}.get(name, name)
            reference = expected[f"{case_id}/{stored}"]
            scale = max(1.0, float(np.max(np.abs(reference))))
            difference = float(np.max(np.abs(values[kept] - reference))) / scale
            assert difference <= 1e-12, f"{case_id}: {name}: {difference:.2e}"
            worst = max(worst, difference)
    print(f"worst scaled difference, kernel vs NumPy engine, paper suite: {worst:.2e}")


def test_the_recorded_columns_follow_the_signals() -> None:
    """The kernel's recorded row is the time, then every signal in panc_cli.signals' order."""
    from panc_cli.signals import SIGNALS

    start = 1
    for signal in SIGNALS:
        assert kernel.R[signal.name] == start, signal.name
        start += len(signal.components)
    assert kernel.R["_width"] == start


def test_one_compiled_kernel_serves_every_batch(
    batch_of_twelve: list[CaseResult],
) -> None:
    """Every batch (one case, twelve, the mixed options) calls the same specialisation: no
    second compilation for other array shapes or layouts."""
    run_batch(parse_experiment(MIXED, "mixed.yaml").cases[:1])
    assert len(kernel.advance.signatures) == 1


def test_ctc_uses_its_own_model_of_the_inertia() -> None:
    """controllers.ctc.H_bar is CTC's nominal model (85): a heavier robot than CTC assumes
    equals the oracle, records CTC's model as H_hat, and gives other torques than a model
    that knows the robot."""
    text = """
name: uncertain
simulation: {duration: 2.0}
robot: {mass: 30.0, inertia: 0.6}
grid: {scenario: [disturbed], knc: [plain], torque: [ctc]}
cases:
  knows-the-robot:
    scenario: disturbed
    knc: plain
    torque: ctc
    controllers: {ctc: {H_bar: [30.0, 0.6]}}
"""
    results = run_batch(parse_experiment(text, "u.yaml").cases)
    assert_equals_oracle(results)
    wrong, right = results
    np.testing.assert_array_equal(wrong.signals["H_hat"][-1], [22.9644, 0.4732])
    np.testing.assert_array_equal(right.signals["H_hat"][-1], [30.0, 0.6])
    assert not np.array_equal(wrong.signals["tau"], right.signals["tau"])
