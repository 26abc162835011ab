"""`--set PATH=VALUE`: any key of the experiment file from the command line."""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import pytest
from conftest import panc_here, panc_process, short_text

from panc_cli.config import ConfigError, parse_experiment


def stored_config(file: h5py.File, case_id: str) -> dict:
    """A case's configuration as the file holds it: its row's `config` of `/configs`."""
    ids = file["cases/case_id"].asstr()[()].tolist()
    index = int(file["cases/config"][ids.index(case_id)])
    end = file["configs/end"][()]
    start = int(end[index - 1]) if index else 0
    return json.loads(file["configs/json"][start : int(end[index])].tobytes())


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
    done = panc_here(
        "run", str(tmp_path / "e.yaml"), "--results-dir", str(results), "--only",
        "nominal-plain-ctc", "--set", "controllers.ctc.Kr=[6, 5]",
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    with h5py.File(done.stdout.strip().splitlines()[-1], "r", locking=False) as file:
        assert json.loads(file.attrs["set"]) == ["controllers.ctc.Kr=[6, 5]"]
        config = stored_config(file, "nominal-plain-ctc")
        assert config["parameters"]["controllers"]["ctc"]["Kr"] == [6.0, 5.0]
    before = sorted(results.iterdir())
    refused = panc_here(
        "run", str(tmp_path / "e.yaml"), "--results-dir", str(results), "--set", "robot.mass=0"
    )
    assert refused.returncode == 2 and "--set robot.mass=0: robot.mass" in refused.stderr
    assert "Traceback" not in refused.stderr and sorted(results.iterdir()) == before
    shown = panc_here("validate", str(tmp_path / "e.yaml"), "--set", "robot.mass=25.0",
                         "--changes")  # fmt: skip
    assert shown.returncode == 0 and "  robot.mass: 25.0 (paper: 22.9644)" in shown.stdout


def test_a_resume_records_the_sets_it_finished_the_run_with(tmp_path: Path) -> None:
    from panc_cli.runner import record, run_batch
    from panc_cli.store import RunWriter, utc_now

    (tmp_path / "e.yaml").write_text(short_text(0.2))
    sets = ["controllers.tnc.k_P=0.02"]
    experiment = parse_experiment(short_text(0.2), "e.yaml", sets)
    writer = RunWriter.create(tmp_path, experiment.model_copy(update={"sets": ()}), utc_now())
    writer.expect([case.case_id for case in experiment.cases])
    (first,) = run_batch([experiment.cases[0]])  # nominal-plain-ctc: k_P does not touch it
    writer.write_batch([record(first)])
    writer.close("incomplete")
    done = panc_here(
        "run", str(tmp_path / "e.yaml"), "--results-dir", str(tmp_path), "--set", sets[0],
        "--resume", str(writer.path),
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    with h5py.File(done.stdout.strip().splitlines()[-1], "r", locking=False) as file:
        assert json.loads(file.attrs["set"]) == sets
        config = stored_config(file, "nominal-plain-tnc")
        assert config["parameters"]["controllers"]["tnc"]["k_P"] == 0.02


STUDY = (
    "study:\n  sweep:\n    controllers.tnc.Ks: [[20.0, 12.0], [30.0, 12.0]]\n"
    "  vary:\n    robot.mass: {uniform: {low: 20.0, high: 26.0}}\n"
)

# --set -> the problem's line on stderr, whole (issue 28, item 7).
REFUSED_SETS = {
    "simulation.dt=&a [*a]": "--set simulation.dt=&a [*a]: the value has a YAML anchor or "
    "alias (&name, *name); write it out",
    "simulation.dt=&a 0.0005": "--set simulation.dt=&a 0.0005: the value has a YAML anchor "
    "or alias (&name, *name); write it out",
    "simulation=": "--set simulation=: no value after =; give one (null removes the key, '' "
    "is an empty text)",
    "controller.tnc.Ks=[25,12]": "--set controller.tnc.Ks=[25,12]: controller: unknown key; "
    'did you mean "controllers"? allowed here:',
    "controllers.tnc.Kz=[25,12]": "--set controllers.tnc.Kz=[25,12]: controllers.tnc.Kz: "
    'unknown key; did you mean "Ks"? allowed here:',
    "controllers.tnc.Ks=[25,12]": "--set controllers.tnc.Ks=[25,12]: controllers.tnc.Ks: the "
    "study sweeps controllers.tnc.Ks in every world, which replaces this value; change the "
    "sweep instead: --set 'study.sweep.controllers.tnc.Ks=[[25,12]]'",
    "robot.mass=30": "--set robot.mass=30: robot.mass: the study draws robot.mass in every "
    "world, which replaces this value; change the draw instead: --set "
    "'study.vary.robot.mass={uniform: {low: ..., high: ...}}'",
    "overrides.nominal-plain-tnc.robot={mass: 30}": "--set "
    "overrides.nominal-plain-tnc.robot={mass: 30}: overrides.nominal-plain-tnc.robot: the "
    "study draws robot.mass in every world",
    "simulation.integrator=rk5": "--set simulation.integrator=rk5: simulation.integrator: "
    "must be 'euler' or 'rk4' (got \"rk5\")",
    "simulation.duration=0.0001": "--set simulation.duration=0.0001: simulation: dt (0.001 s) "
    "is longer than duration (0.0001 s)",
}


@pytest.mark.parametrize("command", ["validate", "run"])
@pytest.mark.parametrize("given", list(REFUSED_SETS))
def test_a_refused_set_is_named_in_panc_words_and_nothing_is_written(
    given: str,
    command: str,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture,
) -> None:
    from conftest import run_main

    experiments = tmp_path / "e.yaml"
    experiments.write_text(short_text(0.2) + STUDY)
    results = tmp_path / "results"
    args = [command, str(experiments), "--set", given]
    args += ["--results-dir", str(results)] if command == "run" else []
    assert run_main(args, monkeypatch) == 2
    out, err = capsys.readouterr()
    assert out == "" and "Traceback" not in err and not results.exists()
    problems = err.splitlines()[1:]
    assert len(problems) == 1 and problems[0].startswith(f"  {REFUSED_SETS[given]}"), err
    assert "e.yaml:" not in problems[0] and "Input should" not in err  # no line of the file


def test_a_set_that_empties_a_section_is_refused_in_a_real_process(tmp_path: Path) -> None:
    """`--set simulation=` dropped the whole section, and ran the paper's 40 pi s."""
    (tmp_path / "e.yaml").write_text(short_text(0.2))
    results = tmp_path / "results"
    done = panc_process(
        "run", str(tmp_path / "e.yaml"), "--set", "simulation=", "--results-dir", str(results)
    )
    assert done.returncode == 2 and "--set simulation=: no value after =" in done.stderr
    assert done.stdout == "" and "Traceback" not in done.stderr and not results.exists()


def test_an_unswept_key_of_a_study_can_still_be_set() -> None:
    experiment = parse_experiment(short_text(0.2) + STUDY, "e.yaml", ["robot.inertia=0.5"])
    assert {case.parameters.robot.inertia for case in experiment.cases} == {0.5}
    swept = parse_experiment(
        short_text(0.2) + STUDY, "e.yaml", ["study.sweep.controllers.tnc.Ks=[[25, 12]]"]
    )
    assert {case.parameters.controllers.tnc.Ks for case in swept.cases} == {(25.0, 12.0)}


def test_a_swept_mapping_refuses_only_the_keys_it_replaces() -> None:
    sweep = "study.sweep={robot: [{mass: 30.0}, {mass: 31.0}]}"
    kept = parse_experiment(short_text(0.2), "e.yaml", [sweep, "robot.inertia=0.5"])
    assert {case.parameters.robot.inertia for case in kept.cases} == {0.5}
    with pytest.raises(ConfigError) as refused:
        parse_experiment(short_text(0.2), "e.yaml", [sweep, "robot.mass=29"])
    assert "--set robot.mass=29: robot.mass: the study sweeps robot in" in str(refused.value)
