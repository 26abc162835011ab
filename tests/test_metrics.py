"""Metrics against numbers worked by hand on small made-up signals."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import write_run

from panc_cli.config import parse_experiment
from panc_cli.metrics import METRIC_NAMES, compute_metrics, settling_time, tail_mask
from panc_cli.store import ResultsFile


def signals(e_x: list[float], tau_1: list[float]) -> dict[str, np.ndarray]:
    n = len(e_x)
    e = np.zeros((n, 3))
    e[:, 0] = e_x
    tau = np.zeros((n, 2))
    tau[:, 0] = tau_1
    return {"e": e, "e_c": np.zeros((n, 2)), "tau": tau, "H_hat": np.ones((n, 2))}


def test_integrals_effort_and_total_variation() -> None:
    time = np.array([0.0, 1.0, 2.0])
    m = compute_metrics(time, signals([1.0, 0.0, 2.0], [0.0, 3.0, -1.0]))
    # Trapezoids over |e| = 1, 0, 2: (1 + 0)/2 + (0 + 2)/2 = 1.5.
    assert m["iae_e_pos"] == pytest.approx(1.5, rel=1e-12)
    # e^2 = 1, 0, 4: 0.5 + 2 = 2.5.
    assert m["ise_e_pos"] == pytest.approx(2.5, rel=1e-12)
    # t |e| = 0, 0, 4: 0 + 2 = 2.
    assert m["itae_e_pos"] == pytest.approx(2.0, rel=1e-12)
    # tau^T tau = 0, 9, 1: 4.5 + 5 = 9.5.
    assert m["effort"] == pytest.approx(9.5, rel=1e-12)
    # |3 - 0| + |-1 - 3| = 7 over 2 s.
    assert m["tv_tau_1"] == pytest.approx(3.5, rel=1e-12)
    assert m["tv_tau_2"] == 0.0
    assert m["max_e_pos"] == 2.0 and m["final_e_pos"] == 2.0
    assert m["rms_e_pos"] == pytest.approx(np.sqrt(5 / 3), rel=1e-12)
    assert set(m) == set(METRIC_NAMES)


def test_tail_is_the_last_window_seconds_inclusive() -> None:
    time = np.arange(0.0, 30.5, 0.5)  # 0 ... 30 s
    tail = tail_mask(time, 25.0)
    assert time[tail][0] == 5.0 and time[tail][-1] == 30.0
    assert tail.sum() == 51


def test_settling_time_is_the_first_time_after_which_the_error_stays_in_the_band() -> None:
    time = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    assert settling_time(time, np.array([0.5, 0.01, 0.03, 0.02, 0.0])) == 3.0
    assert settling_time(time, np.array([0.01, 0.01, 0.0, 0.02, 0.0])) == 0.0
    assert np.isnan(settling_time(time, np.array([0.5, 0.01, 0.0, 0.0, 0.03])))


def test_the_stored_tail_metrics_use_the_cases_tail_window(tmp_path: Path) -> None:
    text = "name: t\nsimulation: {duration: 2.0}\nmetrics: {tail_window: 0.5}\n"
    text += "cases: {one: {scenario: disturbed, knc: neural, torque: tnc}}\n"
    path = write_run(parse_experiment(text, "t.yaml"), tmp_path)
    with ResultsFile(path) as results:
        case = results.case_data("one")
        stored = results.metrics("one")
    assert (
        stored["rms_e_pos_tail"] == compute_metrics(case.time, case.signals, 0.5)["rms_e_pos_tail"]
    )
    assert (
        stored["rms_e_pos_tail"]
        != compute_metrics(case.time, case.signals, 25.0)["rms_e_pos_tail"]
    )


def test_metric_names_are_what_compute_metrics_returns_in_order() -> None:
    """METRIC_NAMES and METRIC_UNITS are the list of docs/results.md; compute_metrics keeps to
    it."""
    signals = {name: np.zeros((2, 3)) for name in ("e", "e_c", "tau", "H_hat")}
    assert tuple(compute_metrics(np.array([0.0, 1.0]), signals)) == METRIC_NAMES
