"""`--set PATH=VALUE`: any key of the experiment file from the command line."""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import pytest
from conftest import panc_process, short_text

from panc_cli.config import ConfigError, parse_experiment


def test_a_set_value_is_the_file_with_that_key_changed() -> None:
    text = short_text(1.0)
    changed = text.replace(
        "overrides: {}",
        "overrides: {disturbed-neural-tnc: {controllers: {tnc: {Ks: [25.0, 12.0]}}}}",
    ).replace("k_H: 0.01", "k_H: 0.02")
    by_file = parse_experiment(changed, "f.yaml")
    by_set = parse_experiment(
        text,
        "f.yaml",
        ["overrides.disturbed-neural-tnc.controllers.tnc.Ks=[25, 12]", "controllers.tnc.k_H=2e-2"],
    )
    assert [c.config_sha256() for c in by_set.cases] == [c.config_sha256() for c in by_file.cases]
    assert by_set.sets == (
        "overrides.disturbed-neural-tnc.controllers.tnc.Ks=[25, 12]",
        "controllers.tnc.k_H=2e-2",
    )


@pytest.mark.parametrize(
    ("given", "message"),
    [
        ("controllers.tnc.Ks=[25]", "--set controllers.tnc.Ks=[25]: controllers.tnc.Ks: too few"),
        ("controllers.tnc.Kss=[25, 12]", 'controllers.tnc.Kss: unknown key; did you mean "Ks"?'),
        ("simulation.dt=-1", "--set simulation.dt=-1: simulation.dt: must be greater than 0"),
        ("simulation.dt", "--set simulation.dt: write PATH=VALUE"),
        ("simulation.dt=[1,", "--set simulation.dt=[1,: the value is not YAML"),
        ("name.first=x", "--set name.first=x: name is not a mapping of keys"),
    ],
)
def test_a_bad_set_is_refused_naming_it(given: str, message: str) -> None:
    with pytest.raises(ConfigError) as refused:
        parse_experiment(short_text(1.0), "f.yaml", [given])
    assert message in str(refused.value)


def test_a_run_records_its_sets_and_a_refused_one_writes_nothing(tmp_path: Path) -> None:
    (tmp_path / "e.yaml").write_text(short_text(0.2))
    results = tmp_path / "results"
    done = panc_process(
        "run", str(tmp_path / "e.yaml"), "--results-dir", str(results), "--only",
        "nominal-plain-ctc", "--set", "controllers.ctc.Kr=[6, 5]",
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    with h5py.File(done.stdout.strip().splitlines()[-1], "r", locking=False) as file:
        assert json.loads(file.attrs["set"]) == ["controllers.ctc.Kr=[6, 5]"]
        config = json.loads(file["cases/nominal-plain-ctc"].attrs["config_json"])
        assert config["parameters"]["controllers"]["ctc"]["Kr"] == [6.0, 5.0]
    before = sorted(results.iterdir())
    refused = panc_process(
        "run", str(tmp_path / "e.yaml"), "--results-dir", str(results), "--set", "robot.mass=0"
    )
    assert refused.returncode == 2 and "--set robot.mass=0: robot.mass" in refused.stderr
    assert "Traceback" not in refused.stderr and sorted(results.iterdir()) == before
    shown = panc_process("validate", str(tmp_path / "e.yaml"), "--set", "robot.mass=25.0",
                         "--changes")  # fmt: skip
    assert shown.returncode == 0 and "  robot.mass: 25.0 (paper: 22.9644)" in shown.stdout


def test_a_resume_records_the_sets_it_finished_the_run_with(tmp_path: Path) -> None:
    from panc_cli.runner import record, run_batch
    from panc_cli.store import RunWriter, utc_now

    (tmp_path / "e.yaml").write_text(short_text(0.2))
    sets = ["controllers.tnc.k_P=0.02"]
    experiment = parse_experiment(short_text(0.2), "e.yaml", sets)
    writer = RunWriter.create(tmp_path, experiment.model_copy(update={"sets": ()}), utc_now())
    (first,) = run_batch([experiment.cases[0]])  # nominal-plain-ctc: k_P does not touch it
    writer.write_case(*record(first))
    writer.close("incomplete")
    done = panc_process(
        "run", str(tmp_path / "e.yaml"), "--results-dir", str(tmp_path), "--set", sets[0],
        "--resume", str(writer.path),
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    with h5py.File(done.stdout.strip().splitlines()[-1], "r", locking=False) as file:
        assert json.loads(file.attrs["set"]) == sets
        config = json.loads(file["cases/nominal-plain-tnc"].attrs["config_json"])
        assert config["parameters"]["controllers"]["tnc"]["k_P"] == 0.02
