"""The results file against docs/results.md: round trip, attributes, layout, xarray."""

from __future__ import annotations

import datetime as dt
import hashlib
import json
import re
import shutil
import tempfile
from pathlib import Path

import h5py
import numpy as np
import pytest
import xarray as xr
from conftest import short_text
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from panc_cli.config import Experiment, parse_experiment
from panc_cli.engine.simulate import CaseResult, run_batch
from panc_cli.metrics import compute_metrics
from panc_cli.runner import record
from panc_cli.store import ResultsError, ResultsFile, RunWriter, utc_now

# docs/results.md, written out here rather than taken from panc_cli.signals: the contract.
COMPONENTS = {
    "q": ("x", "y", "theta"),
    "q_measured": ("x", "y", "theta"),
    "q_r": ("x", "y", "theta"),
    "e": ("x", "y", "theta"),
    "z_tilde": ("x", "y", "theta"),
    "v_ref": ("v", "omega"),
    "sigma": ("1", "2"),
    "sigma_dot": ("1", "2"),
    "sigma_star": ("1", "2"),
    "sigma_star_dot": ("1", "2"),
    "v_c": ("v", "omega"),
    "v": ("v", "omega"),
    "e_c": ("v", "omega"),
    "tau": ("1", "2"),
    "tau_applied": ("1", "2"),
    "H_hat": ("11", "22"),
    "P_hat_v": ("1", "2"),
    "d_v": ("v", "omega"),
    "tau_p": ("1", "2"),
    "s": ("1", "2"),
    "P_hat_s": ("1", "2"),
}
TNC_ONLY = {"s", "P_hat_s"}
ROOT_ATTRIBUTES = (
    "schema",
    "run_id",
    "experiment_name",
    "created_utc",
    "status",
    "experiment_yaml",
    "experiment_sha256",
    "panc_version",
    "python_version",
    "numpy_version",
    "h5py_version",
    "numba_version",
    "platform",
    "git_commit",
    "compression",
    "set",
    "run_name",
    "selection",
)
CASE_TEXT_ATTRIBUTES = (
    "case_id",
    "scenario",
    "torque",
    "label",
    "config_json",
    "config_sha256",
    "status",
    "message",
)
METRICS = (
    "rms_e_pos",
    "rms_e_pos_tail",
    "max_e_pos",
    "final_e_pos",
    "rms_e_theta",
    "rms_e_theta_tail",
    "iae_e_pos",
    "ise_e_pos",
    "itae_e_pos",
    "mean_e_c_tail_1",
    "mean_e_c_tail_2",
    "max_abs_tau_1",
    "max_abs_tau_2",
    "effort",
    "tv_tau_1",
    "tv_tau_2",
    "settling_time_e_pos",
    "H_hat_final_1",
    "H_hat_final_2",
)


def write(experiment: Experiment, results: list[CaseResult], folder: Path) -> Path:
    """The results written as the runner writes a batch: its cases announced, then one
    change."""
    writer = RunWriter.create(folder, experiment, utc_now())
    writer.expect([result.case.case_id for result in results])
    writer.write_batch([record(result) for result in results])
    return writer.close("complete")


def text_column(table: h5py.Group, name: str) -> list[str]:
    """A text column of a format-2 table: fixed-width UTF-8 bytes, decoded."""
    data = table[name]
    assert data.dtype.kind == "S" and data.attrs["_Encoding"] == "utf-8", name
    return [value.decode() for value in data[()]]


def configurations(file: h5py.File) -> list[str]:
    """Every configuration of /configs, its canonical JSON, in row order."""
    blob, ends = file["configs/json"][()].tobytes(), file["configs/end"][()]
    return [blob[start:end].decode() for start, end in zip([0, *ends[:-1]], ends)]


@pytest.fixture(scope="module")
def one_second() -> tuple[Experiment, list[CaseResult]]:
    experiment = parse_experiment(short_text(1.0), "short.yaml")
    return experiment, run_batch(experiment.cases)


def test_written_then_read_back_equal(
    one_second: tuple[Experiment, list[CaseResult]], tmp_path: Path
) -> None:
    experiment, results = one_second
    path = write(experiment, results, tmp_path)
    assert path.suffix == ".h5" and not list(tmp_path.glob("*.partial"))
    with ResultsFile(path) as run:
        assert run.attrs["status"] == "complete"
        assert run.attrs["experiment_yaml"] == experiment.text
        assert (
            run.attrs["experiment_sha256"] == hashlib.sha256(experiment.text.encode()).hexdigest()
        )
        assert run.case_ids() == [r.case.case_id for r in results]  # in the order written
        for result in results:
            case = result.case
            data = run.case_data(case.case_id)
            assert data.status == result.status
            assert np.array_equal(data.time, result.time)
            assert sorted(data.signals) == sorted(result.signals)
            for name, values in result.signals.items():
                assert np.array_equal(data.signals[name], values), (case.case_id, name)
                assert data.signals[name].dtype == np.float64
            attrs = run.case_attrs(case.case_id)
            assert attrs["config_json"] == case.config_json()
            assert json.loads(attrs["config_json"]) == case.model_dump(mode="json")
            assert attrs["config_sha256"] == case.config_sha256()
            expected = {
                "case_id": case.case_id,
                "scenario": case.scenario,
                "knc_neural": case.knc_neural,
                "torque": case.torque,
                "label": case.label,
                "message": result.message,
                "steps": case.parameters.simulation.steps,
                "steps_completed": result.steps_completed,
                "dt": case.parameters.simulation.dt,
                "record_every": case.parameters.simulation.record_every,
                "wall_time_s": result.wall_time_s,
            }
            assert {key: attrs[key] for key in expected} == expected
            assert run.metrics(case.case_id) == pytest.approx(
                compute_metrics(result.time, result.signals), rel=0, abs=0, nan_ok=True
            )


def test_root_attributes(short_run: Path) -> None:
    with h5py.File(short_run, "r", locking=False) as file:
        attrs = dict(file.attrs)
    missing = set(ROOT_ATTRIBUTES) - set(attrs)
    assert not missing
    for key in ROOT_ATTRIBUTES:
        assert isinstance(attrs[key], str), key
    assert attrs["schema"] == "panc-results/2"
    assert attrs["status"] == "complete"
    assert attrs["experiment_name"] == "short"
    assert attrs["run_id"] == short_run.name.removesuffix(".h5")
    assert re.fullmatch(r"\d{8}T\d{6}Z-short(-\d+)?", attrs["run_id"])
    assert dt.datetime.fromisoformat(attrs["created_utc"].replace("Z", "+00:00")).tzinfo
    assert attrs["experiment_yaml"] == short_text()
    assert attrs["experiment_sha256"] == hashlib.sha256(short_text().encode()).hexdigest()
    assert attrs["numpy_version"] == np.__version__
    assert attrs["h5py_version"] == h5py.__version__
    assert re.fullmatch(r"([0-9a-f]{40})?", attrs["git_commit"])


def test_case_attributes(short_run: Path) -> None:
    """Each case's attributes as its row of the case table, its configuration once in
    /configs."""
    with h5py.File(short_run, "r", locking=False) as file:
        table = file["cases"]
        columns = json.loads(table.attrs["columns"])
        # config_json and config_sha256 are /configs' (below), the others columns
        in_table = [key for key in CASE_TEXT_ATTRIBUTES if not key.startswith("config_")]
        assert {*in_table, "knc_neural", "steps", "steps_completed"} <= set(columns)
        assert {len(table[name]) for name in columns} == {12}
        text = {key: text_column(table, key) for key in in_table}
        assert len(set(text["case_id"])) == 12
        configs = configurations(file)
        shas = [value.decode() for value in file["configs/sha256"][()]]
        assert len(configs) == len(shas) == 12  # twelve distinct configurations
        for key, kind in {
            "knc_neural": "b",
            "steps": "i",
            "steps_completed": "i",
            "record_every": "i",
            "config": "i",
            "dt": "f",
            "wall_time_s": "f",
        }.items():
            assert table[key].dtype.kind == kind, key
        for row, case_id in enumerate(text["case_id"]):
            attrs = {key: values[row] for key, values in text.items()}
            attrs.update({key: table[key][row] for key in ("knc_neural", "config")})
            assert re.fullmatch(r"[a-z0-9_-]+", case_id)
            scenario, knc, torque = case_id.split("-")
            assert (attrs["scenario"], attrs["torque"]) == (scenario, torque)
            assert bool(attrs["knc_neural"]) == (knc == "neural")
            control = {"ctc": "Control 1", "nnc": "Control 2", "tnc": "Control 3"}[torque]
            assert attrs["label"].startswith(control)
            config_json = configs[attrs["config"]]
            config = json.loads(config_json)
            assert config["case_id"] == case_id
            assert config["parameters"]["simulation"]["duration"] == 3.0
            digest = hashlib.sha256(config_json.encode()).hexdigest()
            assert shas[attrs["config"]] == digest
            assert (attrs["status"], attrs["message"]) == ("ok", "")
            assert (table["steps"][row], table["steps_completed"][row]) == (3000, 3000)
            assert table["record_every"][row] == 10
            assert table["dt"][row] == 0.001 and table["wall_time_s"][row] >= 0


def test_signals_are_described_and_chunked_along_time(short_run: Path) -> None:
    """Every signal's attributes and layout, a grid per torque law; uncompressed, the
    default (see below)."""
    with h5py.File(short_run, "r", locking=False) as file:
        assert file.attrs["compression"] == "none"
        table = file["cases"]
        ids = text_column(table, "case_id")
        grids = file["grids"]
        assert sorted(grids) == ["0", "1", "2"]
        assert sorted(grids[n].attrs["torque"] for n in grids) == ["ctc", "nnc", "tnc"]
        for number, group in grids.items():
            torque = group.attrs["torque"]
            held = [i for i, case_id in enumerate(ids) if table["grid"][i] == int(number)]
            assert [ids[i] for i in held] == [i for i in ids if i.endswith(f"-{torque}")]
            cases = [value.decode() for value in group["case"][()]]
            assert [cases[table["grid_row"][i]] for i in held] == [ids[i] for i in held]
            time = group["time"]
            assert time.shape == (301,) and time.dtype == np.float64
            assert time.compression is None and not time.shuffle and time.fletcher32
            assert [table["rows"][i] for i in held] == [301] * len(held)
            expected = {n for n in COMPONENTS if n not in TNC_ONLY or torque == "tnc"}
            present = {n for n in COMPONENTS if n in group}
            assert present == expected, number
            for name in expected:
                data = group[name]
                components = COMPONENTS[name]
                assert data.dtype == np.float64
                assert data.shape == (len(cases), 301, len(components)), name
                assert isinstance(data.attrs["long_name"], str) and data.attrs["long_name"]
                assert tuple(data.attrs["components"]) == components, name
                assert len(data.attrs["units"]) == len(components), name
                assert all(isinstance(u, str) and u for u in data.attrs["units"]), name
                assert isinstance(data.attrs["equation"], str), name
                assert data.compression is None and not data.shuffle, name
                assert data.fletcher32, name
                # Chunks hold every component and split cases and time: one case's
                # signal and one time of every case each read a few chunks.
                assert data.chunks is not None and data.chunks[2] == len(components), name
                assert data.chunks[0] <= len(cases) and data.chunks[1] <= 256, name
                # One dimension scale on each axis: case, time, then the component axis.
                assert [len(axis) for axis in data.dims] == [1, 1, 1], name
                assert data.dims[0][0].name == f"{group.name}/case", name
                assert data.dims[1][0].name == f"{group.name}/time", name
                axis = data.dims[2][0]
                assert tuple(value.decode() for value in axis[()]) == components, name
    units = {"q": ("m", "m", "rad"), "v": ("m/s", "rad/s"), "tau": ("N", "N m")}
    with h5py.File(short_run, "r", locking=False) as file:
        (group,) = [g for g in file["grids"].values() if g.attrs["torque"] == "tnc"]
        for name, expected_units in units.items():
            assert tuple(group[name].attrs["units"]) == expected_units
        assert group["sigma"].attrs["equation"] == "(26)"
        assert group["sigma_star"].attrs["equation"] == "(46)"
        assert group["tau"].attrs["equation"] == "(62)"


def test_long_signals_are_split_into_chunks_along_time_and_compressed_if_asked(
    tmp_path: Path,
) -> None:
    """A case of 10 001 rows (record_every 1 over 10 s) is stored in several time chunks of
    one size (at most 256 rows, as equal parts of the rows); `results: {compression:
    gzip}` compresses them, with shuffle, and the configurations."""
    text = short_text(10.0).replace("record_every: 10 ", "record_every: 1 ")
    experiment = parse_experiment(text + "results: {compression: gzip}\n", "long.yaml")
    (case,) = [c for c in experiment.cases if c.case_id == "nominal-plain-ctc"]
    (result,) = run_batch([case])
    path = write(experiment, [result], tmp_path)
    with h5py.File(path, "r", locking=False) as file:
        (grid,) = file["grids"].values()
        data = grid["q"]
        assert data.shape == (1, 10001, 3)
        assert data.chunks[0] == 1 and 1 < data.chunks[1] <= 256 and data.chunks[2] == 3
        parts = -(-10001 // data.chunks[1])
        assert -10001 % data.chunks[1] < parts  # equal parts: the last padded by under one a part
        assert data.compression == "gzip" and data.shuffle
        assert file["configs/json"].compression == "gzip"
        assert file.attrs["compression"] == "gzip"
        with ResultsFile(path) as run:
            np.testing.assert_array_equal(run.signal(case.case_id, "q")[1], result.signals["q"])


def test_xarray_opens_every_case_with_named_dimensions(short_run: Path) -> None:
    with ResultsFile(short_run) as run:
        stored = {
            case_id: {name: run.signal(case_id, name)[1] for name in run.signal_names(case_id)}
            for case_id in run.case_ids()
        }
    assert len(stored) == 12
    with h5py.File(short_run, "r", locking=False) as file:
        grid_of = dict(zip(text_column(file["cases"], "case_id"), file["cases/grid"][()]))
    for case_id, signals in stored.items():
        group = f"grids/{grid_of[case_id]}"
        with xr.open_dataset(short_run, group=group, engine="h5netcdf") as ds:
            assert not [d for d in ds.sizes if "phony" in str(d)], (case_id, dict(ds.sizes))
            assert ds.sizes["time"] == 301 and ds.sizes["case"] == 4
            np.testing.assert_array_equal(ds["time"].values[:3], [0.0, 0.01, 0.02])
            assert set(signals) <= set(ds.data_vars)
            for name, values in signals.items():
                variable = ds[name]
                assert variable.dims[:2] == ("case", "time"), (case_id, name)
                assert len(variable.dims) == 3 and "phony" not in variable.dims[2]
                labels = tuple(str(c) for c in ds[variable.dims[2]].values)
                assert labels == COMPONENTS[name], (case_id, name)
                of_case = variable.sel(case=case_id).values
                assert np.array_equal(of_case, values), (case_id, name)


def test_case_table_has_every_metric(short_run: Path) -> None:
    with h5py.File(short_run, "r", locking=False) as file:
        table = file["cases"]
        assert set(METRICS) <= set(json.loads(table.attrs["metrics"]))
        for name in METRICS:
            assert table[name].dtype == np.float64 and table[name].fletcher32, name
        stored = {
            case_id: {name: table[name][row] for name in json.loads(table.attrs["metrics"])}
            for row, case_id in enumerate(text_column(table, "case_id"))
        }
    assert len(stored) == 12
    with ResultsFile(short_run) as run:
        for case_id, metrics in stored.items():
            assert set(METRICS) <= set(metrics), set(METRICS) - set(metrics)
            data = run.case_data(case_id)
            recomputed = compute_metrics(data.time, data.signals)
            assert {k: float(metrics[k]) for k in recomputed} == pytest.approx(
                recomputed, rel=1e-15, nan_ok=True
            )
            assert metrics["H_hat_final_1"] == data.signals["H_hat"][-1, 0]


def test_foreign_schema_is_refused(short_run: Path, tmp_path: Path) -> None:
    copy = tmp_path / "other.h5"
    shutil.copy(short_run, copy)
    with h5py.File(copy, "a") as file:
        file.attrs["schema"] = "panc-results/99"
    with pytest.raises(ResultsError, match="schema"):
        ResultsFile(copy)


_EXPERIMENT = parse_experiment(short_text(1.0), "short.yaml")
_TNC_CASE = next(c for c in _EXPERIMENT.cases if c.torque == "tnc")
_finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
_text = st.text(st.characters(blacklist_categories=("Cs", "Cc")), max_size=40)


@st.composite
def _results(draw: st.DrawFn) -> CaseResult:
    rows = draw(st.integers(1, 40))
    signals = {
        name: draw(arrays(np.float64, (rows, len(components)), elements=_finite))
        for name, components in COMPONENTS.items()
    }
    # Format 2 records a case on its grid's times, k dt for every record_every-th step k,
    # but its last row, the step it stopped at (any step after the row before).
    simulation = _TNC_CASE.parameters.simulation
    every = simulation.record_every
    last = draw(st.integers((rows - 2) * every + 1, (rows - 1) * every)) if rows > 1 else 0
    steps = np.append(np.arange(rows - 1) * every, last)
    time = steps.astype(np.float64) * simulation.dt
    return CaseResult(
        case=_TNC_CASE,
        status=draw(st.sampled_from(["ok", "diverged", "singular", "failed"])),
        message=draw(_text),
        steps_completed=draw(st.integers(0, 2**40)),
        time=time,
        signals=signals,
        wall_time_s=draw(st.floats(0, 1e6)),
    )


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(result=_results())
def test_round_trip_of_random_arrays(result: CaseResult) -> None:
    with tempfile.TemporaryDirectory() as folder, np.errstate(all="ignore"):
        path = write(_EXPERIMENT, [result], Path(folder))
        with ResultsFile(path) as run:
            data = run.case_data(_TNC_CASE.case_id)
            attrs = run.case_attrs(_TNC_CASE.case_id)
        assert np.array_equal(data.time, result.time)
        for name, values in result.signals.items():
            assert np.array_equal(data.signals[name], values), name
        assert (data.status, attrs["message"]) == (result.status, result.message)
        assert attrs["steps_completed"] == result.steps_completed
        assert attrs["wall_time_s"] == result.wall_time_s
