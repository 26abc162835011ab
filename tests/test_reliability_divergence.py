"""Divergence and singularity (issue: reliability 3): statuses, messages, kept signals.

The experiment files under examples/ trigger each status; a case that stops leaves the
other cases of its batch exactly as they would be alone.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import panc_process, short_text

from panc_cli.config import load_experiment, parse_experiment
from panc_cli.engine.simulate import CaseResult, plan_batches, run_batch, steps_of

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"
TIME = r"t = (\d+\.\d{3}) s"


def results_of(name: str) -> dict[str, CaseResult]:
    experiment = load_experiment(EXAMPLES / name)
    return {r.case.case_id: r for r in run_batch(list(experiment.cases))}


def assert_kept_until_stop(result: CaseResult) -> float:
    """The signals recorded before a stop are kept, finite, and end at the stop time."""
    stopped_at = float(re.search(TIME, result.message).group(1))
    assert 0 < result.steps_completed < steps_of(result.case)
    assert len(result.time) >= 2
    assert result.time[-1] <= stopped_at + 1e-12  # s
    dt = result.case.parameters.simulation.dt
    assert stopped_at == pytest.approx(result.steps_completed * dt, abs=dt * 1.001)
    for name, values in result.signals.items():
        assert values.shape[0] == len(result.time), name
        assert np.isfinite(values[:-1]).all(), name  # before the last row, nothing blew up
    return stopped_at


def assert_alone_equal(result: CaseResult) -> None:
    """The case run in a batch of its own gives bitwise the same signals."""
    (alone,) = run_batch([result.case])
    assert (alone.status, alone.message, alone.steps_completed) == (
        result.status,
        result.message,
        result.steps_completed,
    )
    np.testing.assert_array_equal(alone.time, result.time)
    assert alone.signals.keys() == result.signals.keys()
    for name, values in result.signals.items():
        np.testing.assert_array_equal(alone.signals[name], values, err_msg=name)  # bitwise


def test_a_small_divergence_bound_ends_cases_diverged_and_spares_the_others() -> None:
    results = results_of("diverged-bound.yaml")
    assert sorted(results) == [
        "bounded-ctc",
        "nominal-plain-ctc",
        "nominal-plain-nnc",
        "nominal-plain-tnc",
    ]
    for case_id in ("nominal-plain-ctc", "nominal-plain-nnc", "nominal-plain-tnc"):
        result = results[case_id]
        assert result.status == "diverged"
        assert re.fullmatch(
            rf"diverged at {TIME}: \|v\| = [0-9.e+-]+ exceeds the bound 0\.05", result.message
        ), result.message
        assert_kept_until_stop(result)
        assert np.abs(result.signals["v"]).max() <= 0.05  # m/s, rad/s: kept rows are in bounds
    bounded = results["bounded-ctc"]
    assert (bounded.status, bounded.message) == ("ok", "")
    assert bounded.steps_completed == steps_of(bounded.case)
    for result in results.values():
        assert_alone_equal(result)


def test_huge_gains_overflow_and_end_cases_diverged_naming_the_states() -> None:
    results = results_of("diverged-gains.yaml")
    assert len(results) == 3
    for result in results.values():
        assert result.status == "diverged"
        match = re.fullmatch(rf"diverged at {TIME}: ([a-zA-Z_, ]+) not finite", result.message)
        assert match, result.message
        assert set(match.group(2).split(", ")) <= {"q", "v", "W_v", "W_n", "E", "W_H", "W_P"}
        assert_kept_until_stop(result)
        assert_alone_equal(result)


def test_a_start_ahead_of_the_reference_stops_on_the_singular_knc() -> None:
    results = results_of("singular-stop.yaml")
    assert len(results) == 2
    for result in results.values():
        assert result.status == "singular", result.message
        match = re.fullmatch(
            rf"B0sigma singular at {TIME}: k2 x~ \+ k3 = (\S+) \(was (\S+) a step before\); "
            "set controllers.knc.on_singular: floor to go on",
            result.message,
        )
        assert match, result.message
        assert float(match.group(2)) * float(match.group(3)) < 0  # it changed sign
        assert_kept_until_stop(result)
        knc = result.case.parameters.controllers.knc
        term = knc.k2 * result.signals["z_tilde"][:, 0] + knc.k3  # (37)
        assert (term < 0).all()  # kept: the steps before the crossing
        assert float(match.group(3)) < 0 < float(match.group(2))
        assert_alone_equal(result)


def test_the_same_start_with_floor_goes_on_through_the_singularity() -> None:
    results = results_of("singular-floor.yaml")
    assert len(results) == 2
    for result in results.values():
        assert (result.status, result.message) == ("ok", "")
        assert result.steps_completed == steps_of(result.case)
        knc = result.case.parameters.controllers.knc
        term = knc.k2 * result.signals["z_tilde"][:, 0] + knc.k3  # (37)
        assert term[0] < 0 < term[-1]  # it crossed zero, and the case went on
        for name, values in result.signals.items():
            assert np.isfinite(values).all(), name


MIXED_CASES = """cases:
  ahead:                     # singular-stop.yaml's start, in the paper's batch
    scenario: nominal
    knc: plain
    torque: tnc
    trajectory: {kind: line, velocity: [0.1, 0.05]}
    robot: {q0: [0.3130, 0.1565, 0.4636]}
  bounded:                   # diverged-bound.yaml's bound
    scenario: disturbed
    knc: neural
    torque: nnc
    simulation: {divergence_bound: 0.05}
"""


def test_a_stopping_case_leaves_the_rest_of_its_batch_as_alone() -> None:
    """The twelve paper cases batched with a singular and a diverging case."""
    text = short_text(0.5).replace("cases: {}", MIXED_CASES)
    cases = list(parse_experiment(text, "mixed.yaml").cases)
    assert len(plan_batches(cases)) == 1
    results = {r.case.case_id: r for r in run_batch(cases)}
    assert results.pop("ahead").status == "singular"
    assert results.pop("bounded").status == "diverged"
    assert len(results) == 12
    for result in results.values():
        assert result.status == "ok"
        assert_alone_equal(result)


@pytest.mark.parametrize("torques", [["ctc"], ["nnc"], ["tnc"], ["ctc", "nnc"]])
def test_a_batch_of_one_torque_law_runs(torques: list[str]) -> None:
    text = f"name: t\nsimulation: {{duration: 0.2}}\ngrid: {{torque: {torques}}}\n"
    results = run_batch(list(parse_experiment(text).cases))
    assert [r.status for r in results] == ["ok"] * 4 * len(torques)


def test_panc_run_exits_1_and_names_the_failed_cases(tmp_path: Path) -> None:
    done = panc_process(
        "run", str(EXAMPLES / "diverged-bound.yaml"), "--results-dir", str(tmp_path)
    )
    assert done.returncode == 1, done.stderr
    err = " ".join(done.stderr.split())
    for case_id in ("nominal-plain-ctc", "nominal-plain-nnc", "nominal-plain-tnc"):
        assert re.search(rf"{case_id}: diverged: diverged at t = ", err), err
    assert "bounded-ctc" not in err and "Traceback" not in err and "Warning" not in err
    path = Path(done.stdout.strip().splitlines()[-1])
    assert path.parent == tmp_path and path.suffix == ".h5" and path.exists()


@pytest.mark.parametrize(
    ("example", "code"),
    [
        ("diverged-bound.yaml", 1),
        ("diverged-gains.yaml", 1),
        ("singular-stop.yaml", 1),
        ("singular-floor.yaml", 0),
    ],
)
def test_every_example_validates_and_runs_to_its_exit_code(
    tmp_path: Path, example: str, code: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    from panc_cli.cli import main

    monkeypatch.setattr(
        sys, "argv", ["panc", "run", str(EXAMPLES / example), "--results-dir", str(tmp_path)]
    )
    with pytest.raises(SystemExit) as exit_:
        main()
    assert exit_.value.code == code
    assert len(list(tmp_path.glob("*.h5"))) == 1
