"""Claims on made-up cases: a wrong kind of case, zero denominators, option notes."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest
from conftest import short_text

from panc_cli.claims import NOT_APPLICABLE, evaluate_claims
from panc_cli.config import parse_experiment
from panc_cli.record import CaseData
from panc_cli.signals import SIGNALS


def paper_cases(value: float = 0.0) -> dict[str, CaseData]:
    """The twelve paper cases with constant signals, ok, over 30 s."""
    time = np.linspace(0.0, 30.0, 31)
    out = {}
    for case in parse_experiment(short_text(30.0), "s.yaml").cases:
        signals = {s.name: np.full((31, len(s.components)), value) for s in SIGNALS}
        config = json.loads(case.config_json())
        out[case.case_id] = CaseData(case.case_id, "ok", time, signals, config)
    return out


def outcome(results: list, claim: str) -> object:
    return next(r for r in results if r.id == claim)


def test_zero_signals_give_answers_not_errors() -> None:
    results = evaluate_claims(paper_cases(0.0))
    assert len(results) == 13
    p4 = outcome(results, "P4")
    assert [np.isnan(c.measured) for c in p4.checks] == [True, True]  # 0 / 0
    assert p4.outcome == "not reproduced"
    assert outcome(results, "P1").outcome == "reproduced"  # zero error tracks


def test_a_case_of_another_kind_under_a_paper_id_makes_its_claims_not_applicable() -> None:
    cases = paper_cases(0.0)
    wrong = copy.deepcopy(cases["disturbed-plain-ctc"].config)
    wrong["torque"] = "tnc"
    cases["disturbed-plain-ctc"].config = wrong
    results = evaluate_claims(cases)
    p3 = outcome(results, "P3")
    assert p3.outcome == NOT_APPLICABLE
    assert "C(disturbed-plain-ctc) (not the paper's case of that name)" in p3.note


def test_inertia_claims_use_the_cases_own_robot() -> None:
    cases = paper_cases(0.0)
    nnc = cases["nominal-plain-nnc"]
    nnc.config["parameters"]["robot"].update(mass=10.0, inertia=2.0)
    nnc.signals["H_hat"][:] = [10.5, 2.1]
    r1 = outcome(evaluate_claims(cases), "R1")
    assert [c.measured for c in r1.checks] == pytest.approx([0.05, 0.05])
    assert r1.outcome == "reproduced"


def test_a_non_default_layout_is_noted() -> None:
    cases = paper_cases(0.0)
    network = cases["disturbed-plain-tnc"].config["parameters"]["controllers"]["tnc"]
    network["robust_network"]["layout"] = "grid"
    p8 = outcome(evaluate_claims(cases), "P8")
    assert "controllers.tnc.robust_network.layout = grid in C(disturbed-plain-tnc)" in p8.note


def test_no_friction_makes_p8_not_reproduced_rather_than_an_error() -> None:
    """P8 divides by f_s: with f_s = 0 its checks measure inf (or NaN), and it fails."""
    cases = paper_cases(1.0)
    for case_id in ("disturbed-plain-tnc", "disturbed-neural-tnc"):
        cases[case_id].config["parameters"]["disturbance"]["f_s"] = [0.0, 0.0]
    p8 = outcome(evaluate_claims(cases), "P8")
    assert p8.outcome == "not reproduced"
    assert all(not np.isfinite(check.measured) for check in p8.checks)
