"""The experiment file: the paper's twelve cases, strict keys, located errors, overrides."""

from __future__ import annotations

import itertools
import math
from typing import Any

import pytest
from conftest import PAPER

from panc_cli.config import ConfigError, Parameters, load_experiment, parse_experiment

TEXT = PAPER.read_text()
# The twelve ids of docs/results.md, `<scenario>-<knc>-<torque>`.
PAPER_IDS = {
    f"{scenario}-{knc}-{torque}"
    for scenario, knc, torque in itertools.product(
        ("nominal", "disturbed"), ("plain", "neural"), ("ctc", "nnc", "tnc")
    )
}


def edited(old: str, new: str) -> str:
    """The paper's file with one exact piece of text replaced (it must be there once)."""
    assert TEXT.count(old) == 1, old
    return TEXT.replace(old, new)


def refusal(text: str) -> str:
    with pytest.raises(ConfigError) as caught:
        parse_experiment(text, "experiments.yaml")
    return str(caught.value)


def line_of(text: str, fragment: str) -> int:
    """The 1-based line of `text` on which `fragment` stands (once)."""
    lines = [i for i, line in enumerate(text.splitlines(), start=1) if fragment in line]
    assert len(lines) == 1, fragment
    return lines[0]


def test_paper_file_expands_to_the_twelve_cases() -> None:
    experiment = load_experiment(PAPER)
    ids = [case.case_id for case in experiment.cases]
    assert len(ids) == 12 and set(ids) == PAPER_IDS
    for case in experiment.cases:
        scenario, knc, torque = case.case_id.split("-")
        assert (case.scenario, case.knc_neural, case.torque) == (scenario, knc == "neural", torque)
        control = {"ctc": "Control 1", "nnc": "Control 2", "tnc": "Control 3"}[torque]
        assert case.label.startswith(control)


def test_paper_file_writes_out_the_model_defaults() -> None:
    """Every parameter in experiments.yaml is at the value of docs/model.md (the defaults)."""
    experiment = load_experiment(PAPER)
    for case in experiment.cases:
        assert case.parameters == Parameters(), case.case_id
    p = experiment.cases[0].parameters
    assert (p.simulation.dt, p.simulation.record_every) == (0.001, 10)
    assert p.simulation.duration == pytest.approx(40 * math.pi, rel=1e-15)
    assert (p.robot.mass, p.robot.inertia) == (22.9644, 0.4732)
    assert p.robot.q0 == pytest.approx((0.2, -0.3, math.pi / 3), rel=1e-15)
    knc = p.controllers.knc
    assert (knc.k1, knc.k2, knc.k3, knc.Kp, knc.Gamma) == (1.0, 1.0, 0.25, (7.5, 15.0), 0.37)
    assert knc.network.width == pytest.approx(math.sqrt(1.5), rel=1e-15)
    tnc = p.controllers.tnc
    assert (tnc.Ks, tnc.Gamma_H, tnc.inertia_network.width) == ((20.0, 12.0), (3.75, 10.0), 4.0)
    assert (p.controllers.nnc.Gamma, p.controllers.nnc.Kv) == ((120.0, 25.0), (45.0, 25.0))
    assert p.disturbance.f_s == (1.5, 1.5) and p.disturbance.sensors_see_disturbance


@pytest.mark.parametrize(
    ("old", "new", "path", "right"),
    [
        ("\ngrid:", "\ngird:", "gird", "grid"),
        ("  record_every: 10", "  record_evry: 10", "simulation.record_evry", "record_every"),
        ("  amplitude: [1.0, 1.0]", "  amplitud: [1.0, 1.0]", "trajectory.amplitud", "amplitude"),
        ("  mass: 22.9644", "  mas: 22.9644", "robot.mas", "mass"),
        ("    offset: [0.5, 0.8]", "    ofset: [0.5, 0.8]", "disturbance.d_v.ofset", "offset"),
        ("    Kp: [7.5, 15.0]", "    KP: [7.5, 15.0]", "controllers.knc.KP", "Kp"),
        (
            "      width: 4.0",
            "      widht: 4.0",
            "controllers.tnc.inertia_network.widht",
            "width",
        ),
        (
            "overrides: {}",
            "overrides: {disturbed-neural-tnc: {controllers: {tnc: {Kss: [25.0, 12.0]}}}}",
            "overrides.disturbed-neural-tnc.controllers.tnc.Kss",
            "Ks",
        ),
        (
            "overrides: {}",
            "overrides: {disturbed-neural-tnk: {}}",
            "overrides.disturbed-neural-tnk",
            "disturbed-neural-tnc",
        ),
        (
            "cases: {}",
            "cases: {extra: {scenario: nominal, knc: plain, torque: ctc, robto: {}}}",
            "cases.extra.robto",
            "robot",
        ),
    ],
)
def test_misspelt_key_is_refused_with_a_suggestion(
    old: str, new: str, path: str, right: str
) -> None:
    message = refusal(edited(old, new))
    assert f"{path}: " in message, message
    assert f'did you mean "{right}"?' in message, message


@pytest.mark.parametrize(
    ("old", "new", "path"),
    [
        ("  dt: 0.001", "  dt: -0.001", "simulation.dt"),
        ("  mass: 22.9644", "  mass: 0.0", "robot.mass"),
        ("    Ks: [20.0, 12.0]", "    Ks: [20.0, twelve]", "controllers.tnc.Ks"),
        (
            "sensors_see_disturbance: true",
            "sensors_see_disturbance: maybe",
            "disturbance.sensors_see_disturbance",
        ),
        ("    on_singular: stop", "    on_singular: skip", "controllers.knc.on_singular"),
        ("  kind: figure_eight", "  kind: figure_nine", "trajectory.kind"),
    ],
)
def test_bad_value_is_refused_naming_its_path_and_line(old: str, new: str, path: str) -> None:
    text = edited(old, new)
    message = refusal(text)
    line = line_of(text, new.strip())
    assert f"experiments.yaml:{line}:" in message, message
    assert path in message, message


def test_bad_value_in_an_override_names_the_override() -> None:
    text = edited(
        "overrides: {}",
        "overrides: {disturbed-neural-tnc: {controllers: {tnc: {Ks: [-25.0, 12.0]}}}}",
    )
    message = refusal(text)
    assert "overrides.disturbed-neural-tnc.controllers.tnc.Ks" in message
    assert f"experiments.yaml:{line_of(text, 'overrides:')}:" in message


def differences(a: Any, b: Any, path: str = "") -> list[str]:
    """The key paths at which two resolved configurations differ."""
    if isinstance(a, dict) and isinstance(b, dict):
        return [
            found
            for key in sorted(set(a) | set(b))
            for found in differences(a.get(key), b.get(key), f"{path}.{key}".lstrip("."))
        ]
    return [] if a == b else [path]


def test_override_changes_exactly_that_case() -> None:
    plain = {c.case_id: c for c in load_experiment(PAPER).cases}
    text = edited(
        "overrides: {}",
        "overrides:\n  disturbed-neural-tnc: {controllers: {tnc: {Ks: [25.0, 12.0]}}}",
    )
    changed = {c.case_id: c for c in parse_experiment(text, "experiments.yaml").cases}
    assert set(changed) == set(plain) == PAPER_IDS
    for case_id in PAPER_IDS:
        found = differences(
            plain[case_id].model_dump(mode="json"), changed[case_id].model_dump(mode="json")
        )
        if case_id == "disturbed-neural-tnc":
            assert found == ["parameters.controllers.tnc.Ks"]
            assert changed[case_id].parameters.controllers.tnc.Ks == (25.0, 12.0)
            assert changed[case_id].config_sha256() != plain[case_id].config_sha256()
        else:
            assert found == [], case_id
            assert changed[case_id].config_sha256() == plain[case_id].config_sha256()


def test_extra_case_sits_beside_the_grid() -> None:
    text = edited(
        "cases: {}",
        "cases:\n  circle-tnc: {scenario: disturbed, knc: neural, torque: tnc,\n"
        "               trajectory: {kind: circle, radius: 2.0}}",
    )
    cases = {c.case_id: c for c in parse_experiment(text, "experiments.yaml").cases}
    assert set(cases) == PAPER_IDS | {"circle-tnc"}
    circle = cases["circle-tnc"].parameters.trajectory
    assert (circle.kind, circle.radius, circle.angular_rate) == ("circle", 2.0, 0.1)


def test_grid_layout_must_fit_its_input_dimension() -> None:
    """25 neurons make a 5 x 5 grid in 2-D, and no grid in 3-D (docs/model.md)."""
    two_d = edited(
        "      range: [-1.0, 1.0]\n      layout: diagonal\n    on_singular",
        "      range: [-1.0, 1.0]\n      layout: grid\n    on_singular",
    )
    assert parse_experiment(two_d).cases[0].parameters.controllers.knc.network.layout == "grid"
    three_d = edited("      layout: diagonal\n    Gamma_H", "      layout: grid\n    Gamma_H")
    message = refusal(three_d)
    assert "inertia_network" in message and "27" in message
