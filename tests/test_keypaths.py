"""Key paths (panc_cli/keypaths.py): one flattener for the changes from the paper, the
diff of two runs, the claims' options and the study table's columns; and the claims'
option defaults, read from the schema."""

from __future__ import annotations

import json
from pathlib import Path

from conftest import panc_here, short_text

from panc_cli.claims import OPTION_PATHS, claim_options, option_defaults
from panc_cli.config import Parameters, parse_experiment
from panc_cli.keypaths import flat

NESTED = {"robot": {"mass": 21.0, "q0": {"relative": [0.1, 0.2, 0.3]}}, "k": [1.0, 2.0]}


def test_values_stay_whole_and_columns_are_scalars() -> None:
    assert flat(NESTED) == {
        "robot.mass": 21.0,
        "robot.q0": {"relative": [0.1, 0.2, 0.3]},
        "k": [1.0, 2.0],
    }
    assert flat(NESTED, components=True) == {
        "robot.mass": 21.0,
        "robot.q0.relative[0]": 0.1,
        "robot.q0.relative[1]": 0.2,
        "robot.q0.relative[2]": 0.3,
        "k[0]": 1.0,
        "k[1]": 2.0,
    }
    # the study's values are already by key path: their columns
    assert flat({"robot.q0": [0.0, -0.5, 1.0], "robot.v0": "reference"}, components=True) == {
        "robot.q0[0]": 0.0,
        "robot.q0[1]": -0.5,
        "robot.q0[2]": 1.0,
        "robot.v0": "reference",
    }


def test_the_claims_option_defaults_are_the_schemas() -> None:
    paper = Parameters().model_dump(mode="json")
    for path in OPTION_PATHS:
        value = paper
        for part in path.split("."):
            value = value[part]
        assert option_defaults()[path] == value, path
    assert claim_options(paper) == []
    # a case that sets one otherwise, through the file's own validation
    sets = ("controllers.knc.network.layout=grid", "robot.v0=[0.1, 0.0]")
    case = parse_experiment(short_text(1.0), "x.yaml", sets).cases[0]
    assert claim_options(case.parameters.model_dump(mode="json")) == [
        "controllers.knc.network.layout = grid",
        "robot.v0 = [0.1, 0.0]",
    ]


def test_diff_compares_a_start_given_in_two_forms_whole(tmp_path: Path) -> None:
    """`robot.q0` absolute in one run and relative in the other is one changed parameter,
    as `panc validate --changes` names it, not two half-empty ones."""
    (tmp_path / "a.yaml").write_text(short_text(0.01))
    relative = short_text(0.01).replace(
        "q0: [0.2, -0.3, 1.0471975511965976]", "q0: {relative: [0.2, -0.3, 0.5]}"
    )
    assert relative != short_text(0.01)
    (tmp_path / "b.yaml").write_text(relative)
    for name in ("a", "b"):
        done = panc_here(
            "run", f"{name}.yaml", "--only", "nominal-plain-ctc", "--name", name, cwd=tmp_path
        )
        assert done.returncode == 0, done.stderr
    done = panc_here("query", "diff", "latest:a", "latest:b", "--format", "json", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["parameters"] == [
        {
            "parameter": "robot.q0",
            "a": [0.2, -0.3, 1.0471975511965976],
            "b": {"relative": [0.2, -0.3, 0.5]},
            "cases": ["nominal-plain-ctc"],
        }
    ]
