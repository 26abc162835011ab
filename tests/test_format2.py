"""Results format 2 (docs/results.md): the grids, the case table and the configurations
as written; a study's arrays equal to its cases simulated alone; and a flipped byte in
any kind of dataset refused as damage, naming the dataset."""

from __future__ import annotations

import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest
from conftest import panc_here, write_run

from panc_cli import open_store
from panc_cli.config import parse_experiment
from panc_cli.engine.simulate import run_batch
from panc_cli.metrics import METRIC_NAMES
from panc_cli.signals import SIGNALS
from panc_cli.store import SCHEMA, ResultsFile

# Two cases of two torque laws in three worlds, every signal kept, and a case that
# diverges within its first steps (a CTC gain that makes Euler's step unstable).
STUDY = f"""\
name: arrays
simulation: {{duration: 0.5, record_every: 7}}
grid: {{scenario: [disturbed], knc: [neural], torque: [ctc, tnc]}}
cases:
  diverges:
    scenario: nominal
    knc: plain
    torque: ctc
    controllers: {{ctc: {{Kr: [5000.0, 5000.0]}}}}
study:
  samples: 3
  seed: 11
  vary:
    robot.mass: {{uniform: {{low: 20.0, high: 25.0}}}}
  store: [{", ".join(signal.name for signal in SIGNALS)}]
"""


@pytest.fixture(scope="module")
def study_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("format2")
    return write_run(parse_experiment(STUDY, "arrays.yaml"), folder)


def test_every_dataset_is_chunked_and_checksummed_and_no_number_is_an_attribute(
    study_run: Path,
) -> None:
    with h5py.File(study_run, "r") as file:
        assert file.attrs["schema"] == SCHEMA
        datasets: list[h5py.Dataset] = []
        attributes: list[object] = list(file.attrs.values())
        file.visititems(
            lambda _, node: datasets.append(node) if isinstance(node, h5py.Dataset) else None
        )
        file.visititems(lambda _, node: attributes.extend(node.attrs.values()))
        assert {"cases/case_id", "configs/json", "grids/0/e", "study/rms_e_pos"} <= {
            d.name.lstrip("/") for d in datasets
        }
        for dataset in datasets:
            assert dataset.chunks is not None and dataset.fletcher32, dataset.name
            assert h5py.check_string_dtype(dataset.dtype) is None or dataset.dtype.kind == "S"
            assert dataset.dtype.kind != "O", dataset.name
        numbers = [
            a
            for a in attributes
            if isinstance(a, (int, float, np.number)) and not isinstance(a, bool)
        ]
        assert numbers == []


def test_a_studys_arrays_equal_its_cases_simulated_alone_bit_for_bit(study_run: Path) -> None:
    """Each world's case run by itself (a batch of one, as a plain run would) gives the
    signals the study stored in its grids, read whole (`study_signal`) or by case."""
    experiment = parse_experiment(STUDY, "arrays.yaml")
    run = open_store(study_run.parent).run(study_run)
    arrays = {signal.name: run.study_signal(signal.name) for signal in SIGNALS[:4]}
    statuses = set()
    for case in experiment.cases:
        (alone,) = run_batch([case])
        statuses.add(alone.status)
        stored = run.case(case.case_id)
        for name in stored.signal_names():
            signal = stored.signal(name)
            assert np.array_equal(signal.time, alone.time)
            assert np.array_equal(signal.values, alone.signals[name], equal_nan=True), name
        for name, array in arrays.items():
            world = array.sel(
                case=case.world.case, point=case.world.point, sample=case.world.sample
            )
            rows = len(alone.time)
            assert np.array_equal(world.values[:rows], alone.signals[name])
            assert np.isnan(world.values[rows:]).all()  # NaN after a stopped case's last row
    assert statuses == {"ok", "diverged"}


def test_the_case_table_the_grids_and_the_configurations(study_run: Path) -> None:
    with h5py.File(study_run, "r") as file:
        table = file["cases"]
        ids = [value.decode() for value in table["case_id"][()]]
        assert len(ids) == 9
        # one grid per torque law: the CTC cases (the diverging one too) and the TNC ones
        assert sorted(file["grids"]) == ["0", "1"]
        assert {file["grids"][g].attrs["torque"] for g in file["grids"]} == {"ctc", "tnc"}
        for row, case_id in enumerate(ids):
            grid = file["grids"][str(table["grid"][row])]
            assert grid["case"][table["grid_row"][row]].decode() == case_id
            rows = table["rows"][row]
            tail = grid["e"][table["grid_row"][row], rows:]
            assert np.isnan(tail).all()
            assert (
                grid["time"][rows - 1] == table["last_time"][row] or table["status"][row] != b"ok"
            )
        assert len(file["configs/end"]) == len(set(table["config"][()])) == 9
        assert all(table[name].dtype == np.float64 for name in METRIC_NAMES)


def test_xarray_opens_a_grid_with_named_dimensions(study_run: Path) -> None:
    xr = pytest.importorskip("xarray")
    pytest.importorskip("h5netcdf")
    grid = xr.open_dataset(study_run, group="grids/1", engine="h5netcdf")
    assert grid["e_c"].dims == ("case", "time", "velocity")
    assert not any(name.startswith("phony_dim") for name in grid.dims)
    assert all(
        case_id.startswith("disturbed-neural-tnc.") for case_id in grid["case"].values.tolist()
    )
    assert grid["time"].attrs["units"] == "s"
    grid.close()


def _flip(path: Path, dataset: str, at: int = 0) -> None:
    """Flip one bit of the first chunk of `dataset`, at byte `at` of the chunk, in place."""
    with h5py.File(path, "r") as file:
        info = file[dataset].id.get_chunk_info(0)
        offset = info.byte_offset + min(at, info.size - 5)
    with open(path, "r+b") as raw:
        raw.seek(offset)
        byte = raw.read(1)
        raw.seek(offset)
        raw.write(bytes([byte[0] ^ 0x10]))


CASE = "disturbed-neural-tnc.p0.s1"
FIRST = "disturbed-neural-ctc.p0.s0"  # written first: its configuration begins /configs/json
# A kind of dataset, and a command that reads it (RUN: the file).
DAMAGE = [
    ("cases/rms_e_pos_tail", ("query", "metrics", "RUN", "--format", "csv")),
    ("cases/status", ("query", "cases", "RUN")),
    ("cases/case_id", ("query", "metrics", "RUN")),
    ("configs/json", ("export", "RUN", "--case", FIRST, "--out", "case.csv")),
    ("configs/end", ("export", "RUN", "--case", CASE, "--out", "case.csv")),
    ("configs/sha256", ("export", "RUN", "--case", CASE, "--out", "case.csv")),
    ("grids/1/e", ("query", "signal", "RUN", "--case", CASE, "--signal", "e")),
    ("grids/1/time", ("query", "signal", "RUN", "--case", CASE, "--signal", "tau")),
    ("grids/1/case", ("query", "signal", "RUN", "--case", CASE, "--signal", "tau")),
    ("grids/1/pose", ("query", "signal", "RUN", "--case", CASE, "--signal", "tau")),
    ("study/rms_e_pos_tail", ("query", "study", "RUN")),
    ("study/case_id", ("claims", "RUN")),
]


@pytest.mark.parametrize(("dataset", "command"), DAMAGE, ids=[d for d, _ in DAMAGE])
def test_a_flipped_bit_in_any_kind_of_dataset_is_refused_naming_it(
    study_run: Path, tmp_path: Path, dataset: str, command: tuple[str, ...]
) -> None:
    path = tmp_path / study_run.name
    shutil.copy(study_run, path)
    command = tuple(str(path) if word == "RUN" else word for word in command)
    assert panc_here(*command, cwd=tmp_path).returncode == 0
    _flip(path, dataset)
    done = panc_here(*command, cwd=tmp_path)
    assert done.returncode == 2, done.stdout + done.stderr
    assert "damaged" in done.stderr and f"/{dataset}" in done.stderr, done.stderr
    assert "Traceback" not in done.stderr


@pytest.mark.parametrize(
    ("owner", "key"),
    [("/", "experiment_resolved"), ("/", "experiment_yaml"), ("study", "definition")],
)
def test_a_changed_text_holding_numbers_is_refused(
    study_run: Path, tmp_path: Path, owner: str, key: str
) -> None:
    path = tmp_path / study_run.name
    shutil.copy(study_run, path)
    with h5py.File(path, "r+") as file:
        text = file[owner].attrs[key]
        file[owner].attrs[key] = text.replace("1", "2", 1)
    done = panc_here("query", "study", str(path), cwd=tmp_path)
    assert done.returncode == 2 and "damaged" in done.stderr and key in done.stderr, done.stderr


def test_a_read_of_every_case_reads_each_grid_once(study_run: Path) -> None:
    with ResultsFile(study_run) as results:
        parts = results.across("e")
    assert [len(ids) for ids, _, _ in parts] == [6, 3]  # CTC with the diverging case, TNC


def test_a_study_that_keeps_no_signal_keeps_its_metrics(tmp_path: Path) -> None:
    text = STUDY.replace(f"store: [{', '.join(s.name for s in SIGNALS)}]", "store: []")
    assert "store: []" in text
    path = write_run(parse_experiment(text, "none.yaml"), tmp_path)
    run = open_store(tmp_path).run(path)
    case = run.case(CASE)
    assert case.signal_names() == [] and case.metrics["rms_e_pos_tail"] > 0
    with h5py.File(path, "r") as file:
        assert "grids" not in file and set(file["cases/grid"][()]) == {-1}
        assert file["cases/rows"][()].min() > 0
