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
    start = readme.index("### Which claims hang on which reading of the paper")
    section = readme[start : readme.index("\n### ", start + 1)]
    rows = re.findall(r"^\| ([^|]+) \((\d+)\) \|", section, re.MULTILINE)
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


# What each row label of the README's realism table sets, away from the paper's loop.
REALISM_LABELS = {
    "velocity noise [0.005, 0.01]": {"sensors.noise.velocity": [0.005, 0.01]},
    "velocity noise [0.05, 0.1]": {"sensors.noise.velocity": [0.05, 0.1]},
    "torque limit [50, 5]": {"robot.torque_limit": [50.0, 5.0]},
    "torque limit [30, 3]": {"robot.torque_limit": [30.0, 3.0]},
    "control at 100 Hz": {"controllers.sample_time": 0.01},
    "control at 20 Hz": {"controllers.sample_time": 0.05},
    "RK4": {"simulation.integrator": "rk4"},
}


def test_the_realism_table_of_the_readme_names_its_points() -> None:
    """Each row of the table is the point its number says: the paper's loop, one
    departure alone, three together, and those three under RK4."""
    points = load_experiment(ROOT / "examples" / "realism.yaml").points
    assert len(points) == 54
    readme = (ROOT / "README.md").read_text()
    start = readme.index("### How the results hold on a less ideal robot")
    section = readme[start : readme.index("\n## ", start)]
    rows = re.findall(r"^\| ([^|]+) \((\d+)\) \|", section, re.MULTILINE)
    together = {
        **REALISM_LABELS["control at 100 Hz"],
        **REALISM_LABELS["torque limit [50, 5]"],
        **REALISM_LABELS["velocity noise [0.005, 0.01]"],
    }
    expected = {
        "the paper's": {},
        **REALISM_LABELS,
        "100 Hz, [50, 5] and noise [0.005, 0.01]": together,
        "the same under RK4": {**together, **REALISM_LABELS["RK4"]},
    }
    assert [label for label, _ in rows] == list(expected)
    for label, number in rows:
        point = points[int(number)]
        changed = {path: value for path, value in point.items() if value != points[0][path]}
        assert changed == expected[label], label
