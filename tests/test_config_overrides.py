"""Problems inside overrides are reported where the override says them."""

from __future__ import annotations

import pytest

from panc_cli.config import ConfigError, parse_experiment


def test_a_short_list_in_an_override_is_reported_at_that_list() -> None:
    text = (
        "name: x\ngrid: {}\noverrides:\n"
        "  nominal-plain-ctc:\n    controllers: {ctc: {Kr: [1.0]}}\n"
    )
    with pytest.raises(ConfigError) as refused:
        parse_experiment(text, "x.yaml")
    (problem,) = refused.value.problems
    assert problem.startswith("x.yaml:5:25: overrides.nominal-plain-ctc.controllers.ctc.Kr: ")
    assert "too few values" in problem


def test_a_problem_of_the_shared_parameters_is_not_blamed_on_an_override() -> None:
    text = (
        "name: x\ngrid: {}\ncontrollers: {ctc: {Kr: [1.0]}}\n"
        "overrides:\n  nominal-plain-ctc:\n    controllers: {ctc: {Kr: [2.0, 2.0]}}\n"
    )
    with pytest.raises(ConfigError) as refused:
        parse_experiment(text, "x.yaml")
    assert refused.value.problems[0].startswith("x.yaml:3:21: controllers.ctc.Kr: ")
