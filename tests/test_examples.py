"""The studies shipped in examples/ validate, and say what the README says of them: the
readings study's first point is panc's default reading and its rows of the README's
matrix each change the one reading they name; the inertia study runs the cases that
R1-R4 read. (Running them takes minutes; their findings were measured by hand.)"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from conftest import ROOT

from panc_cli.claims import CLAIMS
from panc_cli.config import Parameters, load_experiment

EXAMPLES = sorted((ROOT / "examples").glob("*.yaml"))


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_every_example_validates(path: Path) -> None:
    assert load_experiment(path).cases


def default_at(path: str) -> object:
    """The default value of a case's parameter at a dotted key path, as JSON."""
    value = Parameters().model_dump(mode="json")
    for part in path.split("."):
        value = value[part]
    return value


def test_the_readings_matrix_of_the_readme_names_its_points() -> None:
    experiment = load_experiment(ROOT / "examples" / "readings.yaml")
    points = experiment.points
    assert len(points) == 64 and len(experiment.cases) == 64 * 12
    defaults = {path: default_at(path) for path in points[0]}
    assert points[0] == defaults  # point 0: panc's reading, the paper run
    readme = (ROOT / "README.md").read_text()
    rows = re.findall(r"^\| ([^|]+) \((\d+)\) \|", readme, re.MULTILINE)
    assert len(rows) == 7
    for label, number in rows:
        changed = {k for k, v in points[int(number)].items() if v != defaults[k]}
        if number == "0":
            assert changed == set()
            continue
        (path,) = changed
        named = {
            "sensors_see_disturbance": "disturbance.sensors_see_disturbance",
            "grid": "controllers.knc.network.layout",
            "range": "controllers.knc.network.range",
            "v0": "robot.v0",
            "theta_r": "trajectory.theta_r",
            "knc.law": "controllers.knc.law",
        }
        assert [p for word, p in named.items() if word in label] == [path], label


def test_the_inertia_study_runs_the_cases_r1_to_r4_read() -> None:
    experiment = load_experiment(ROOT / "examples" / "inertia-study.yaml")
    assert len(experiment.points) == 128
    needed = {
        case for claim in CLAIMS if claim.id in ("R1", "R2", "R3", "R4") for case in claim.needs
    }
    assert {case.world.case for case in experiment.cases} == needed
