"""`panc run FILE --sweep PATH=V1,V2,...`: a study's sweep from the command line, the same
as `study.sweep` written in the file, recorded as the `--set` that writes it."""

from __future__ import annotations

import json
import re
import resource
import shlex
import subprocess
from pathlib import Path

import h5py
import numpy as np
import pytest
from conftest import PANC, panc_here, short_text
from hypothesis import given, settings
from hypothesis import strategies as st

from panc_cli import Run
from panc_cli.config import ConfigError, parse_experiment
from panc_cli.report.worlds import rerun_command

KS = "controllers.tnc.Ks=[20,12],[30,12]"
# The same sweep written in the file, and the --set that the run records for it.
KS_STUDY = "\nstudy:\n  sweep:\n    controllers.tnc.Ks: [[20, 12], [30, 12]]\n"
KS_SET = "study.sweep.controllers.tnc.Ks=[[20,12],[30,12]]"


def run(folder: Path, *args: str) -> Path:
    """`panc run ARGS` in `folder` into its results/; the results file written."""
    done = panc_here("run", *args, "--results-dir", "results", cwd=folder)
    assert done.returncode == 0, done.stderr
    return folder / done.stdout.strip().splitlines()[-1]


def assert_same_study(one: Path, other: Path) -> None:
    """The two runs' studies are the same: definition and points, case and world ids, the
    values and every metric of each case (all but the time it took)."""
    a, b = Run(one), Run(other)
    assert a.study_definition() == b.study_definition()
    table_a, table_b = a.study_table(), b.study_table()
    assert sorted(table_a) == sorted(table_b)
    for column in set(table_a) - {"wall_time_s"}:
        np.testing.assert_array_equal(table_a[column], table_b[column], err_msg=column)


def root_attrs(path: Path) -> dict:
    with h5py.File(path, "r", locking=False) as file:
        return dict(file.attrs)


def test_a_sweep_option_stores_the_study_of_the_sweep_written_in_the_file(
    tmp_path: Path,
) -> None:
    (tmp_path / "e.yaml").write_text(short_text())
    (tmp_path / "swept.yaml").write_text(short_text() + KS_STUDY)
    by_option = run(tmp_path, "e.yaml", "--sweep", KS)
    by_file = run(tmp_path, "swept.yaml")
    assert_same_study(by_option, by_file)
    points = Run(by_option).study_definition()["points"]
    assert points == [{"controllers.tnc.Ks": [20, 12]}, {"controllers.tnc.Ks": [30, 12]}]
    assert len(Run(by_option).study_table()["case_id"]) == 24
    attrs, file_attrs = root_attrs(by_option), root_attrs(by_file)
    assert attrs["experiment_resolved"] == file_attrs["experiment_resolved"]
    assert json.loads(attrs["set"]) == [KS_SET]
    assert attrs["experiment_yaml"] == short_text()  # the file as it is; the sweep in `set`
    # The command that repeats a world repeats the sweep, and gives its numbers again.
    command = rerun_command(attrs, "p1.s0", [])
    assert f"--set {shlex.quote(KS_SET)}" in command
    again = run(tmp_path, *shlex.split(command)[2:])
    table, first = Run(again).study_table(), Run(by_option).study_table()
    rows = [list(first["case_id"]).index(case_id) for case_id in table["case_id"]]
    assert len(rows) == 12 and all(case.endswith(".p1.s0") for case in table["case_id"])
    metrics = Run(again).metric_names()
    assert "rms_e_pos_tail" in metrics
    for metric in metrics:
        np.testing.assert_array_equal(table[metric], first[metric][rows], err_msg=metric)


def test_two_sweeps_make_the_full_factorial_of_the_file_first_slowest(tmp_path: Path) -> None:
    (tmp_path / "e.yaml").write_text(short_text(1.0))
    (tmp_path / "swept.yaml").write_text(
        short_text(1.0) + KS_STUDY + "    robot.mass: [20.0, 25.5]\n"
    )
    only = ("--only", "disturbed-neural-tnc.*")
    by_option = run(tmp_path, "e.yaml", *only, "--sweep", KS, "--sweep", "robot.mass=20.0, 25.5")
    assert_same_study(by_option, run(tmp_path, "swept.yaml", *only))
    assert Run(by_option).study_definition()["points"] == [
        {"controllers.tnc.Ks": ks, "robot.mass": mass}
        for ks in ([20, 12], [30, 12])
        for mass in (20.0, 25.5)
    ]
    assert json.loads(root_attrs(by_option)["set"]) == [
        KS_SET,
        "study.sweep.robot.mass=[20.0,25.5]",
    ]
    shown = panc_here(
        "validate", "e.yaml", "--sweep", KS, "--sweep", "robot.mass=20,25.5", cwd=tmp_path
    )
    assert shown.returncode == 0, shown.stderr
    assert "a study of 4 worlds (4 sweep points x 1 sample)" in shown.stdout
    assert "  swept: controllers.tnc.Ks: 2 values\n  swept: robot.mass: 2 values\n" in shown.stdout


def test_a_sweep_run_cut_short_by_a_write_resumes_with_its_sweep(tmp_path: Path) -> None:
    """A run that a file-size limit stops (a real RLIMIT_FSIZE on a real process) prints
    the resume command with the sweep's --set, and that command finishes it into the run
    it would have been."""
    (tmp_path / "e.yaml").write_text(short_text(1.0))
    args = ("e.yaml", "--only", "disturbed-neural-*", "--sweep", KS)
    reference = run(tmp_path, *args)
    limit = reference.stat().st_size // 2
    done = subprocess.run(
        [*PANC, "run", *args, "--results-dir", "cut"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
        preexec_fn=lambda: resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit)),
    )
    assert done.returncode == 1, done.stderr
    (command,) = re.findall(
        r"resume with: (panc run .*? --resume \S+)", " ".join(done.stderr.split())
    )
    assert f"--set {shlex.quote(KS_SET)}" in command and "--sweep" not in command
    resumed = panc_here(*shlex.split(command)[1:], cwd=tmp_path)
    assert resumed.returncode == 0, resumed.stderr
    assert_same_study(tmp_path / resumed.stdout.strip().splitlines()[-1], reference)


# A file whose study sweeps robot.mass and draws the start pose.
STUDY_FILE = short_text(1.0) + (
    "\nstudy:\n  sweep:\n    robot.mass: [20.0, 25.0]\n"
    "  vary:\n    robot.q0: {uniform: {low: [0.0, -0.5, 0.5], high: [0.4, -0.1, 1.5]}}\n"
)
# Where its sweep of robot.mass stands.
MASS_AT = f"f.yaml:{STUDY_FILE.splitlines().index('    robot.mass: [20.0, 25.0]') + 1}:5"


@pytest.mark.parametrize("command", ["run", "validate"])
@pytest.mark.parametrize(
    ("file", "args", "message"),
    [
        (
            STUDY_FILE,
            ["--sweep", "robot.mass=21,22"],
            f"--sweep robot.mass=21,22: the study sweeps robot.mass already ({MASS_AT}); "
            "to replace its values, --set 'study.sweep.robot.mass=[21,22]'",
        ),
        (
            short_text(1.0),
            ["--set", "study.sweep.robot.mass=[20]", "--sweep", "robot.mass=21,22"],
            "--sweep robot.mass=21,22: the study sweeps robot.mass already (--set "
            "study.sweep.robot.mass=[20]); to replace its values, --set",
        ),
        (
            short_text(1.0),
            ["--sweep", "robot.mass=20", "--sweep", "robot.mass=21"],
            "--sweep robot.mass=21: the study sweeps robot.mass already (--sweep "
            "robot.mass=20); give all its values in one --sweep",
        ),
        (
            STUDY_FILE,
            ["--sweep", "robot.q0=[0, 0, 0],[0, 1, 0]"],
            '--sweep robot.q0=[0, 0, 0],[0, 1, 0]: study.sweep."robot.q0": overlaps '
            "study.vary robot.q0: sweep or draw each parameter once",
        ),
        (
            short_text(1.0),
            ["--sweep", "robot.mas=20,25"],
            '--sweep robot.mas=20,25: study.sweep."robot.mas": no parameter mas under robot '
            'in case nominal-plain-ctc: unknown key; did you mean "mass"?',
        ),
        (
            short_text(1.0),
            ["--sweep", "study.seed=1,2"],
            '--sweep study.seed=1,2: study.sweep."study.seed": not a parameter: unknown key',
        ),
        (
            short_text(1.0),
            ["--sweep", "robot.mass=20,-1"],
            '--sweep robot.mass=20,-1: study.sweep."robot.mass": point 1 gives robot.mass = '
            "-1: must be greater than 0; give values the parameter takes",
        ),
        (
            short_text(1.0),
            ["--sweep", "controllers.tnc.Ks=[20,12],[30]"],
            '--sweep controllers.tnc.Ks=[20,12],[30]: study.sweep."controllers.tnc.Ks": '
            "point 1 gives controllers.tnc.Ks = [30]",
        ),
        (
            short_text(1.0),
            ["--sweep", "robot.mass=20,[25"],
            "--sweep robot.mass=20,[25: value 2 ([25) is not YAML (",
        ),
        (
            short_text(1.0),
            ["--sweep", "robot.mass=&a 20,25"],
            "--sweep robot.mass=&a 20,25: value 1 (&a 20) has a YAML anchor or alias",
        ),
        (
            short_text(1.0),
            ["--sweep", "robot.mass=20,2026-01-01"],
            "--sweep robot.mass=20,2026-01-01: value 2 (2026-01-01) cannot be recorded as "
            "JSON (a date? an infinity?); quote a text",
        ),
        (
            short_text(1.0),
            ["--sweep", "robot.mass=20,,25"],
            "--sweep robot.mass=20,,25: value 2 is empty; drop the extra comma",
        ),
        (
            short_text(1.0),
            ["--sweep", "robot.mass="],
            "--sweep robot.mass=: no values after =; give them separated by commas, e.g. "
            "--sweep controllers.tnc.Ks=[20,12],[30,12]",
        ),
        (
            short_text(1.0),
            ["--sweep", "robot.mass"],
            "--sweep robot.mass: write PATH=V1,V2,..., e.g. --sweep",
        ),
        (
            short_text(1.0),
            ["--sweep", "robot..mass=20"],
            "--sweep robot..mass=20: write PATH=V1,V2,...",
        ),
        (
            short_text(1.0),
            ["--sweep", "robot.mass=20,25", "--set", "robot.mass=27"],
            "--set robot.mass=27: robot.mass: the study sweeps robot.mass in every world, "
            "which replaces this value; change the sweep instead: --sweep robot.mass=27",
        ),
        (
            short_text(1.0),
            ["--set", "study=3", "--sweep", "robot.mass=20,25"],
            "--sweep robot.mass=20,25: study is not a mapping of keys",
        ),
    ],
)
def test_a_refused_sweep_is_named_with_a_fix_and_nothing_is_written(
    tmp_path: Path, command: str, file: str, args: list[str], message: str
) -> None:
    (tmp_path / "f.yaml").write_text(file)
    (tmp_path / "results").mkdir()
    where = ["--results-dir", "results"] if command == "run" else []
    done = panc_here(command, "f.yaml", *where, *args, cwd=tmp_path)
    assert done.returncode == 2, (done.stdout, done.stderr)
    assert message in done.stderr
    assert "Traceback" not in done.stderr and done.stdout == ""
    assert list((tmp_path / "results").iterdir()) == []


def test_a_path_is_refused_as_the_files_sweep_of_it_is_but_at_the_sweep() -> None:
    """The same validation as `study.sweep` in the file: the message past where it stands
    is the same word for word."""
    for path, values in [("robot.mas", "[20, 25]"), ("robot.mass", "[20, -1]"), ("x.y", "[1]")]:
        with pytest.raises(ConfigError) as in_file:
            parse_experiment(
                short_text(1.0) + f"\nstudy:\n  sweep:\n    {path}: {values}\n", "f.yaml"
            )
        with pytest.raises(ConfigError) as by_option:
            parse_experiment(short_text(1.0), "f.yaml", sweeps=[f"{path}={values[1:-1]}"])
        ((file_line,), (option_line,)) = in_file.value.problems, by_option.value.problems
        assert file_line.startswith("f.yaml:")
        assert option_line.startswith(f"--sweep {path}={values[1:-1]}: ")
        assert file_line.partition(": ")[2] == option_line.partition(f"{values[1:-1]}: ")[2]


def test_values_split_at_the_commas_outside_brackets_and_quotes() -> None:
    """A quoted text keeps its commas; a list or a mapping is one value."""
    with pytest.raises(ConfigError) as refused:
        parse_experiment(
            short_text(1.0),
            "f.yaml",
            sweeps=['trajectory.theta_r=formula, \'a,b\', "c,\\"d", integrated'],
        )
    (problem,) = refused.value.problems
    assert 'point 1 gives trajectory.theta_r = "a,b"' in problem
    assert 'point 2 gives trajectory.theta_r = "c,\\"d"' in problem
    assert "point 0" not in problem and "point 3" not in problem
    experiment = parse_experiment(
        short_text(1.0),
        "f.yaml",
        sweeps=[
            "trajectory.theta_r=formula,integrated",
            "controllers.knc=  {Gamma: 0.5, law: as_printed}, {}",
        ],
    )
    assert experiment.study is not None
    assert experiment.study.sweep == {
        "trajectory.theta_r": ["formula", "integrated"],
        "controllers.knc": [{"Gamma": 0.5, "law": "as_printed"}, {}],
    }


masses = st.lists(st.floats(min_value=1e-300, max_value=1e300), min_size=1, max_size=5)
pairs = st.lists(st.tuples(st.floats(0.1, 100.0), st.floats(0.1, 100.0)), min_size=1, max_size=4)
spaces = st.sampled_from(["", " ", "  "])


@settings(max_examples=40, deadline=None)
@given(masses, pairs, spaces)
def test_the_recorded_set_gives_the_same_document_as_the_sweeps(
    mass: list[float], ks: list[tuple[float, float]], space: str
) -> None:
    """Whatever the numbers and the spaces, the values are the ones given, and the run's
    recorded `--set`s (its `set` attribute) make the same document again."""
    sweeps = [
        "robot.mass=" + f",{space}".join(repr(m) for m in mass),
        "controllers.tnc.Ks=" + ",".join(f"[{a!r},{space}{b!r}]" for a, b in ks),
    ]
    experiment = parse_experiment(short_text(1.0), "f.yaml", ["simulation.duration=0.5"], sweeps)
    assert experiment.study is not None
    assert experiment.study.sweep == {
        "robot.mass": mass,
        "controllers.tnc.Ks": [list(pair) for pair in ks],
    }
    again = parse_experiment(short_text(1.0), "f.yaml", list(experiment.sets))
    assert again.resolved_json == experiment.resolved_json
    assert again.sets == experiment.sets
    assert len(experiment.cases) == 12 * len(mass) * len(ks)
