"""A case's attributes are read one way (`Case.attrs`): equal to what h5py reads from the
file (its row of the case table, its configuration in /configs), for a plain run and a
study run made by the real command; a study's `--where`, filters and worlds read its
tables, never its configurations or signals."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path
from typing import Any

import h5py
import numpy as np
import pytest
from conftest import panc_here, run_main, short_text

import panc_cli as panc

STUDY = """\
name: attrs
simulation: {duration: 0.5}
grid: {scenario: [disturbed], knc: [neural], torque: [ctc, tnc]}
study:
  sweep:
    controllers.tnc.Ks: [[20.0, 12.0], [30.0, 12.0]]
  samples: 2
  seed: 11
  vary:
    robot.mass: {normal: {mean: 22.9644, std: 2.3, truncated: [20.0, 26.0]}}
  store: [e]
"""


def _run(text: str, folder: Path) -> Path:
    """`panc run` of the experiment `text` into `folder`; the results file's path."""
    folder.mkdir()
    experiment = folder / "experiment.yaml"
    experiment.write_text(text)
    done = panc_here("run", str(experiment), "--results-dir", str(folder))
    assert done.returncode == 0, done.stderr
    (path,) = folder.glob("*.h5")
    return path


@pytest.fixture(scope="module")
def plain_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _run(short_text(0.5), tmp_path_factory.mktemp("plain") / "results")


@pytest.fixture(scope="module")
def study_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _run(STUDY, tmp_path_factory.mktemp("study") / "results")


def _same(got: Any, want: Any) -> bool:
    """Whether an attribute as the API gives it equals h5py's value (NaN equals NaN)."""
    if isinstance(got, np.generic | np.ndarray):
        return False  # the API gives Python values
    if isinstance(want, np.ndarray):
        return list(got) == want.tolist()
    if isinstance(want, float | np.floating) and math.isnan(want):
        return math.isnan(got)
    return bool(got == want)


# docs/results.md: the case table's columns that say where a case's configuration and
# signals are, not attributes of the case.
STORAGE = {"config", "rows", "last_time", "grid", "grid_row"}


def _as_read(values: np.ndarray) -> np.ndarray:
    """A column as h5py reads it, fixed-width UTF-8 text decoded."""
    if values.dtype.kind == "S":
        return np.array([value.decode() for value in values.tolist()], dtype=object)
    return values


def _case_attributes(file: h5py.File) -> dict[str, dict[str, Any]]:
    """Each case's attributes as h5py reads them: its row's columns of the case table but
    the metrics and the storage columns, and `config_json` and `config_sha256` from its row
    of /configs; by case id."""
    table = file["cases"]
    names = set(json.loads(table.attrs["columns"])) - set(json.loads(table.attrs["metrics"]))
    columns = {name: _as_read(table[name][()]) for name in names - STORAGE}
    blob, ends = file["configs/json"][()].tobytes(), file["configs/end"][()].tolist()
    shas = _as_read(file["configs/sha256"][()])
    found = {}
    for row, config in enumerate(table["config"][()].tolist()):
        attrs = {name: values[row] for name, values in columns.items()}
        attrs["config_json"] = blob[ends[config - 1] if config else 0 : ends[config]].decode()
        attrs["config_sha256"] = shas[config]
        found[attrs["case_id"]] = attrs
    return found


def _check_against_the_file(path: Path) -> int:
    """Every case's `attrs` equals its attributes as h5py reads them, and each key its row
    has not (a study's world columns) equals its `/study` column; the number of cases
    checked."""
    run = panc.open_store(path.parent).run(str(path))
    with h5py.File(path, "r") as file:
        table = file.get("study")
        row_of = {} if table is None else {c: i for i, c in enumerate(table["case_id"][()])}
        attributes = _case_attributes(file)
        assert list(attributes) == [case.id for case in run.cases()]
        for case in run.cases():
            group = attributes[case.id]
            for key, value in group.items():
                assert _same(case.attrs[key], value), (case.id, key, case.attrs[key], value)
            extra = [key for key in case.attrs if key not in group]
            if table is None:
                assert extra == [], case.id
                continue
            assert {"case", "world", "point", "sample", "robot.mass"} <= set(extra)
            for key in extra:
                if key == "world":  # the file keeps its index; readers give the world id
                    assert case.attrs[key] == case.id.split(".", 1)[1]
                    continue
                want = _as_read(table[key][()])[row_of[case.id.encode()]]
                assert _same(case.attrs[key], want), (case.id, key)
    return len(run.cases())


def test_a_plain_runs_case_attributes_are_its_groups(plain_run: Path) -> None:
    """Format 2's row of the case table and configuration, as format 1's group was."""
    assert _check_against_the_file(plain_run) == 12


def test_a_study_runs_case_attributes_are_its_groups_and_its_row(study_run: Path) -> None:
    assert _check_against_the_file(study_run) == 8
    run = panc.open_store(study_run.parent).run(str(study_run))
    case = run.cases()[0]
    with h5py.File(study_run, "r") as file:
        group = _case_attributes(file)[case.id]
        assert case.attrs["config_json"] == group["config_json"]
        # an exported case carries its group's attributes alone, beside CF's own
        cf = {"Conventions", "title", "source", "history"}
        assert set(case.to_xarray().attrs) == {*cf, "run_id", *group}


@pytest.fixture(scope="module")
def without_groups(study_run: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The study's file with what a case holds outside the tables gone, its configurations
    (/configs) and signals (/grids), as format 1's case groups were: its `/study` table
    and case table intact."""
    copy = tmp_path_factory.mktemp("no-groups") / study_run.name
    shutil.copy(study_run, copy)
    with h5py.File(copy, "r+") as file:
        assert {"configs", "grids", "cases", "study"} <= set(file)
        del file["configs"], file["grids"]
    return copy


def test_where_of_a_study_reads_no_case_group(
    study_run: Path,
    without_groups: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    def _query(*args: str) -> list[dict[str, Any]]:
        assert run_main(["query", *args, "--format", "json"], monkeypatch) == 0
        return json.loads(capsys.readouterr().out)

    wheres = (["--where", "robot.mass>22.9"], ["--where", "torque=tnc", "--where", "point==1"])
    for where in wheres:
        for command in ("metrics", "cases"):
            whole = _query(command, str(study_run), *where)
            assert 0 < len(whole) < 8, where
            assert _query(command, str(without_groups), *where) == whole, (command, where)


def test_filters_and_worlds_of_a_study_read_no_case_group(
    study_run: Path, without_groups: Path
) -> None:
    whole = panc.open_store(study_run.parent).run(str(study_run))
    bare = panc.open_store(without_groups.parent).run(str(without_groups))
    assert bare.worlds() == whole.worlds() == ["p0.s0", "p0.s1", "p1.s0", "p1.s1"]
    assert bare.filter_keys() == whole.filter_keys()
    tnc = [case.id for case in bare.cases(torque="tnc", world="p1.*")]
    assert tnc == [case.id for case in whole.cases(torque="tnc", world="p1.*")]
    assert len(tnc) == 2
    for a, b in zip(bare.cases(), whole.cases()):
        assert a.value("robot.mass") == b.value("robot.mass") == b.attrs["robot.mass"]
        assert a.attrs["status"] == b.attrs["status"] and a.knc == b.knc == "neural"
    # what the tables do not hold is read from /configs, which this file has not
    with pytest.raises(panc.ResultsError, match="configs"):
        bare.cases()[0].attrs["config_json"]
