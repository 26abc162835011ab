"""`panc export` as a user reads its files: NetCDF that a CF checker accepts, with the
case's metrics, and csv columns pandas can type (docs/cli.md, "panc export";
docs/results.md, "One case as a dataset")."""

from __future__ import annotations

import json
import math
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import h5netcdf
import h5py
import numpy as np
import pandas as pd
import pytest
import xarray as xr
from cf_units import Unit
from conftest import ROOT, panc_here

import panc_cli as panc
from panc_cli.api import CF_CONVENTIONS
from panc_cli.metrics import METRICS
from panc_cli.signals import SIGNALS, recorded, unit_in_name

CASE = "disturbed-neural-tnc"
# A name CF, xarray and pandas all read as one (CF 1.10 §2.3: letters, digits, `_`).
NAME = re.compile(r"[A-Za-z][A-Za-z0-9_]*")


@pytest.fixture(scope="module")
def exported(short_run: Path, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """CASE of the short run exported by the command, as `.nc` and as `.csv`."""
    folder = tmp_path_factory.mktemp("exported")
    files = {}
    for suffix in ("nc", "csv"):
        out = folder / f"{CASE}.{suffix}"
        done = panc_here("export", short_run, "--case", CASE, "--out", out)
        assert done.returncode == 0, done.stderr
        assert done.stdout.strip() == str(out)
        files[suffix] = out
    return files


def test_netcdf_has_a_variable_per_component_with_one_units_string(
    short_run: Path, exported: dict[str, Path]
) -> None:
    case = panc.open_store(short_run.parent).run(short_run).case(CASE)
    with xr.open_dataset(exported["nc"], engine="h5netcdf") as dataset:
        assert dataset.attrs["Conventions"] == CF_CONVENTIONS == "CF-1.10"
        assert dataset.attrs["case_id"] == CASE and dataset.attrs["run_id"] == case.run.id
        assert dataset["t"].dtype == np.float64  # seconds, not decoded into dates
        assert dataset["t"].attrs == {
            "long_name": "time from the start of the simulation",
            "units": "s",
        }
        signals = [v for v in dataset.data_vars if dataset[v].dims == ("t",)]
        expected = []
        for signal in recorded("tnc"):
            read = case.signal(signal.name)
            np.testing.assert_array_equal(dataset["t"].values, read.time)
            for k, (component, units) in enumerate(zip(signal.components, signal.units)):
                name = f"{signal.name}_{component}"
                expected.append(name)
                variable = dataset[name]
                assert variable.attrs["units"] == units and isinstance(units, str), name
                assert variable.attrs["signal"] == signal.name, name
                assert variable.attrs["component"] == component, name
                assert variable.attrs["long_name"] == f"{signal.long_name}, {component}"
                np.testing.assert_array_equal(variable.values, read.values[:, k])
        assert signals == expected
        assert len(expected) == 5 * 3 + 16 * 2  # a TNC case: 21 signals, 5 of them postures
        assert dataset["e_c_v"].attrs["units"] == "m/s"
        assert dataset["H_hat_22"].attrs["units"] == "kg m^2"
        assert dataset["tau_2"].attrs["equation"] == "(62)"


def test_netcdf_holds_the_metrics_that_query_metrics_prints(
    short_run: Path, exported: dict[str, Path]
) -> None:
    done = panc_here(
        "query", "metrics", short_run, "--where", f"case_id={CASE}", "--format", "json"
    )
    assert done.returncode == 0, done.stderr
    (row,) = json.loads(done.stdout)
    with xr.open_dataset(exported["nc"], engine="h5netcdf") as dataset:
        scalars = [v for v in dataset.data_vars if dataset[v].dims == ()]
        assert scalars == [metric.name for metric in METRICS]
        for metric in METRICS:
            variable = dataset[metric.name]
            assert variable.attrs["units"] == metric.units, metric.name
            assert variable.attrs["long_name"] == metric.long_name, metric.name
            printed = row[metric.name]
            value = float(variable.values)
            assert value == printed or (printed is None and math.isnan(value)), metric.name
        assert float(dataset["rms_e_pos_tail"]) == row["rms_e_pos_tail"] > 0


def test_csv_columns_are_names_pandas_can_type(short_run: Path, exported: dict[str, Path]) -> None:
    frame = pd.read_csv(exported["csv"])
    assert all(NAME.fullmatch(column) for column in frame.columns), list(frame.columns)
    assert frame.columns[0] == "time_s"
    for column in ("e_c_v_m_per_s", "e_c_omega_rad_per_s", "q_theta_rad", "tau_2_N_m"):
        assert column in frame.columns, column
    for column in ("H_hat_22_kg_m2", "sigma_star_2_m2", "sigma_star_dot_2_m2_per_s"):
        assert column in frame.columns, column
    with xr.open_dataset(exported["nc"], engine="h5netcdf") as dataset:
        # the csv and the NetCDF hold the same numbers, under the rule's two names
        for name in dataset.data_vars:
            if dataset[name].dims == ("t",):
                column = f"{name}_{unit_in_name(dataset[name].attrs['units'])}"
                np.testing.assert_array_equal(frame[column].values, dataset[name].values)
        assert len(frame.columns) == 1 + sum(
            dataset[name].dims == ("t",) for name in dataset.data_vars
        )
    assert frame.e_c_v_m_per_s.abs().max() > 0


def test_the_unit_rule_is_documented_once_for_every_unit() -> None:
    """docs/results.md's table of a unit in a name lists every unit a signal has, as
    `unit_in_name` writes it."""
    text = (ROOT / "docs" / "results.md").read_text()
    start = text.index("| unit | in a column name |")
    rows = re.findall(r"^\| `([^`]+)` \| `([^`]+)` \|", text[start:].split("\n\n")[0], re.M)
    units = {unit for signal in SIGNALS for unit in signal.units}
    assert {unit for unit, _ in rows} == units
    for unit, written in rows:
        assert unit_in_name(unit) == written and NAME.fullmatch(written), unit


def test_the_ioos_cf_checker_accepts_the_file(exported: dict[str, Path], tmp_path: Path) -> None:
    """The IOOS compliance checker's CF 1.10 suite, strict, passes every check. (With the
    time dimension named `time` it failed one: it takes a dimension so named for calendar
    time, `s since <date>`, which a simulation's time is not; the dimension is `t`.)"""
    checker = Path(sys.executable).parent / "compliance-checker"
    report = tmp_path / "report.json"
    options = ["--test", "cf:1.10", "--criteria", "strict", "--format", "json_new"]
    subprocess.run(
        [checker, *options, "--output", report, exported["nc"]],
        capture_output=True,
        check=False,
        timeout=120,
    )
    (found,) = json.loads(report.read_text()).values()
    suite = found["cf:1.10"]
    checks = suite["all_priorities"]
    assert len(checks) >= 10 and suite["possible_points"] > 500  # the suite ran whole
    failed = {
        check["name"]: check["msgs"] for check in checks if check["value"][0] < check["value"][1]
    }
    assert failed == {}
    assert suite["scored_points"] == suite["possible_points"]


def test_the_cf_rules_the_file_relies_on(exported: dict[str, Path]) -> None:
    """The convention test: the file as any netCDF reader sees it (no xarray decoding)
    follows the CF 1.10 rules the export relies on."""
    with h5netcdf.File(exported["nc"], "r") as file:
        assert file.attrs["Conventions"] == "CF-1.10"
        for key in ("title", "source", "history"):  # §2.6.2
            assert isinstance(file.attrs[key], str) and file.attrs[key], key
        assert file.dimensions.keys() == {"t"}
        time = file.variables["t"]
        assert "_FillValue" not in time.attrs  # §2.5.1: no missing values in a coordinate
        assert np.all(np.diff(time[...]) > 0)  # §1.2: strictly monotonic
        for name, variable in file.variables.items():
            assert NAME.fullmatch(name), name  # §2.3
            # its one dimension, if any, is `t`, whose coordinate variable is there
            assert variable.dimensions in ((), ("t",)), name
            assert isinstance(variable.attrs["long_name"], str), name
            units = variable.attrs["units"]
            assert isinstance(units, str), name  # one string, never a list
            assert not Unit(units).is_unknown(), name  # §3.1: as UDUNITS-2 parses it
        for owner in (file, *file.variables.values()):
            for key, value in owner.attrs.items():
                # §2.6: an attribute is a string or one number, never a list
                assert isinstance(value, (str, np.number, int, float)), key


def test_the_export_sections_example_runs(short_run: Path, tmp_path: Path) -> None:
    """docs/cli.md's `panc export` example, run as a reader would, in a folder whose
    results/ holds the short run."""
    text = (ROOT / "docs" / "cli.md").read_text()
    section = text[text.index("\n## panc export\n") :]
    section = section[: section.index("\n## ", 1)]
    (code,) = re.findall(r"^```sh\n(.*?)^```", section, re.M | re.S)
    (tmp_path / "results").mkdir()
    shutil.copy(short_run, tmp_path / "results" / short_run.name)
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}
    done = subprocess.run(
        ["bash", "-c", "set -euo pipefail\n" + code],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        check=False,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert lines[0] == "dnt.csv" and float(lines[1]) > 0
    assert lines[2] == "dnt.nc" and lines[3].split()[0] == "m/s"
    with xr.open_dataset(tmp_path / "dnt.nc", engine="h5netcdf") as dataset:
        assert float(lines[3].split()[1]) == dataset["rms_e_pos_tail"].item()


def test_a_format_1_case_that_diverged_exports_as_cf_and_keeps_cfs_attributes(
    tmp_path: Path,
) -> None:
    """A diverged case of a file of format 1 (tests/data/format1), into which this test
    writes case attributes of CF's names: the export is the same CF dataset, and its
    `Conventions` and `title` are CF's, never the file's."""
    path = tmp_path / "results" / "20261217T192530Z-format1-plain.h5"
    path.parent.mkdir()
    shutil.copyfile(ROOT / "tests" / "data" / "format1" / path.name, path)
    with h5py.File(path, "r+") as file:
        file["cases/diverges-ctc"].attrs["Conventions"] = "CF-0.1"
        file["cases/diverges-ctc"].attrs["title"] = "crafted"
    out = tmp_path / "diverged.nc"
    done = panc_here("export", path, "--case", "diverges-ctc", "--out", out)
    assert done.returncode == 0, done.stderr
    with xr.open_dataset(out, engine="h5netcdf") as dataset:
        assert dataset.attrs["Conventions"] == "CF-1.10"
        assert (
            dataset.attrs["title"]
            == "panc case diverges-ctc of run 20261217T192530Z-format1-plain"
        )
        assert dataset.attrs["status"] == "diverged"
        assert dataset["effort"].item() > 1e12 and dataset["effort"].attrs["units"] == "N^2 s"
        assert dataset["q_x"].dims == ("t",) and len(dataset["t"]) > 1


def test_the_same_case_exports_to_the_same_bytes(
    short_run: Path, exported: dict[str, Path], tmp_path: Path
) -> None:
    for suffix, first in exported.items():
        again = tmp_path / f"again.{suffix}"
        done = panc_here("export", short_run, "--case", CASE, "--out", again)
        assert done.returncode == 0, done.stderr
        assert again.read_bytes() == first.read_bytes(), suffix
