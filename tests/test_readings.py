"""The readings of docs/model.md that a file may choose (initial estimates, v(0), theta_r,
the sign of (56)): what each one means at the first steps, checked on the engine's own
signals. That the engine equals the oracle under every one is tests/test_engine.py's mixed
batch."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import PAPER
from test_engine import cases_of, paper_with

from panc_cli.config import ConfigError, parse_experiment
from panc_cli.engine.simulate import CaseResult, run_batch

DURATION = 0.05  # s: 51 recorded samples


def run(case_id: str, **changes: dict) -> CaseResult:
    """One paper case over DURATION with the given top-level sections merged in, every step
    recorded."""
    data = paper_with(DURATION, **changes)
    data["simulation"]["record_every"] = 1
    (case,) = [c for c in cases_of(data) if c.case_id == case_id]
    (result,) = run_batch([case])
    assert result.status == "ok"
    return result


def test_nnc_starts_from_its_initial_estimates() -> None:
    """W(0) = [m_hat_0, I_hat_0] is H_hat at t = 0, and (90) moves it from there."""
    result = run("nominal-plain-nnc", controllers={"nnc": {"H_hat0": [20.0, 0.5]}})
    np.testing.assert_array_equal(result.signals["H_hat"][0], [20.0, 0.5])
    assert not np.array_equal(result.signals["H_hat"][-1], [20.0, 0.5])


def test_tnc_starts_from_its_initial_estimates() -> None:
    """Every weight of W_H,k at H_hat0_k / sum xi_H(q(0)) gives H_hat_kk(0) = H_hat0_k (62)."""
    result = run("disturbed-neural-tnc", controllers={"tnc": {"H_hat0": [22.9644, 0.4732]}})
    np.testing.assert_allclose(result.signals["H_hat"][0], [22.9644, 0.4732], rtol=1e-14)
    default = run("disturbed-neural-tnc")
    np.testing.assert_array_equal(default.signals["H_hat"][0], [0.0, 0.0])


def test_v0_reference_starts_at_the_reference_velocity() -> None:
    """v(0) = [v_lr(0), omega_ar(0)] (21): the figure eight's (sqrt(0.0125), 0)."""
    result = run("nominal-plain-ctc", robot={"v0": "reference"})
    np.testing.assert_array_equal(result.signals["v"][0], result.signals["v_ref"][0])
    assert result.signals["v"][0] == pytest.approx([math.sqrt(0.0125), 0.0], abs=1e-15)


def test_theta_r_integrated_from_its_printed_start() -> None:
    """theta_r(0) = pi/6 as printed, then one Euler step of d theta_r / dt = omega_ar a
    step; the formula's theta_r(0) is atan2(0.05, 0.1) = 0.4636 rad."""
    result = run("nominal-plain-ctc", trajectory={"theta_r": "integrated"})
    theta_r = result.signals["q_r"][:, 2]
    omega_ar = result.signals["v_ref"][:, 1]
    assert theta_r[0] == math.pi / 6
    np.testing.assert_array_equal(theta_r[1:], theta_r[:-1] + 0.001 * omega_ar[:-1])
    formula = run("nominal-plain-ctc")
    assert formula.signals["q_r"][0, 2] == pytest.approx(math.atan2(0.05, 0.1), abs=1e-15)


def test_the_printed_sign_of_56_moves_the_weights_the_other_way() -> None:
    """From zero weights, one step of (56) gives W(dt) = +-dt Gamma xi sigma*: the two
    signs give opposite P_hat_v at step 1, from the same posture and velocity."""
    lyapunov = run("disturbed-neural-ctc")
    printed = run("disturbed-neural-ctc", controllers={"knc": {"law": "as_printed"}})
    np.testing.assert_array_equal(printed.signals["P_hat_v"][1], -lyapunov.signals["P_hat_v"][1])
    assert np.all(lyapunov.signals["P_hat_v"][1] != 0)
    for name in ("q", "v", "sigma_star"):
        np.testing.assert_array_equal(printed.signals[name][:2], lyapunov.signals[name][:2])


@pytest.mark.parametrize(
    ("line", "bad", "where", "says"),
    [
        ("  v0: [0.0, 0.0]", "  v0: refrence", "robot.v0", "write [v_l, omega_a] or reference"),
        (
            "    Kp: [7.5, 15.0]",
            "    Kp: [7.5, 15.0]\n    law: printed",
            "controllers.knc.law",
            "'lyapunov' or 'as_printed'",
        ),
    ],
)
def test_a_misspelt_reading_is_refused(line: str, bad: str, where: str, says: str) -> None:
    """A reading's value is one of its choices; a near miss is named, with its key path."""
    text = PAPER.read_text()
    assert line in text
    with pytest.raises(ConfigError) as refused:
        parse_experiment(text.replace(line, bad, 1), "experiments.yaml")
    (problem,) = refused.value.problems
    assert f": {where}: " in problem and says in problem and "did you mean" in problem
