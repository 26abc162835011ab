"""The command line as a new user meets it: `panc --version` in its own process, the rest
through the console entry point in this process (tests/entry.py)."""

from __future__ import annotations

import csv
import io
import re
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
import yaml
from conftest import panc_here, panc_process, run_main, short_text

import panc_cli


def row_of(file: h5py.File, case_id: str) -> int:
    """A case's row of the case table (docs/results.md), found by its case id."""
    return [value.decode() for value in file["cases/case_id"][()]].index(case_id)


def test_version() -> None:
    done = panc_process("--version")
    assert done.returncode == 0
    assert done.stdout.strip() == f"panc {panc_cli.__version__}"


def test_shell_completion_is_offered() -> None:
    done = panc_here("--help")
    assert done.returncode == 0
    assert "--install-completion" in done.stdout and "--show-completion" in done.stdout


def test_a_signal_between_two_times_with_units_in_the_header(short_run: Path) -> None:
    done = panc_here(
        "query", "signal", str(short_run), "--case", "disturbed-neural-tnc", "--signal",
        "H_hat", "--from", "1.0", "--to", "1.05", "--format", "csv",
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    rows = list(csv.reader(io.StringIO(done.stdout)))
    assert rows[0] == ["time_s", "H_hat_11_kg", "H_hat_22_kg_m2"]
    times = [float(row[0]) for row in rows[1:]]
    assert times == pytest.approx([1.0, 1.01, 1.02, 1.03, 1.04, 1.05])


def test_export_a_whole_case_to_csv_and_netcdf(short_run: Path, tmp_path: Path) -> None:
    out = tmp_path / "new-folder" / "case.csv"
    done = panc_here("export", str(short_run), "--case", "disturbed-neural-tnc", "--out", str(out))
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == str(out)
    header, *rows = list(csv.reader(out.open()))
    assert header[:4] == ["time_s", "q_x_m", "q_y_m", "q_theta_rad"]
    assert "P_hat_s_2_N_m" in header and "e_c_omega_rad_per_s" in header
    with h5py.File(short_run, "r", locking=False) as file:
        at = row_of(file, "disturbed-neural-tnc")
        table = file["cases"]
        grid = file["grids"][str(table["grid"][at])]
        assert len(rows) == table["rows"][at] == len(grid["time"])
        column = header.index("e_c_omega_rad_per_s")
        recorded = grid["e_c"][table["grid_row"][at], :, 1]
    np.testing.assert_array_equal([float(row[column]) for row in rows], recorded)

    import xarray as xr

    nc = tmp_path / "case.nc"
    done = panc_here("export", str(short_run), "--case", "nominal-plain-ctc", "--out", str(nc))
    assert done.returncode == 0, done.stderr
    with xr.open_dataset(nc, engine="h5netcdf") as dataset:
        assert [dataset[f"q_{c}"].dims for c in ("x", "y", "theta")] == [("t",)] * 3
        assert dataset.attrs["case_id"] == "nominal-plain-ctc"

    refused = panc_here("export", str(short_run), "--case", "x", "--out", str(nc))
    assert refused.returncode == 2 and "no case 'x'" in refused.stderr
    refused = panc_here(
        "export", str(short_run), "--case", "nominal-plain-ctc", "--out", str(tmp_path / "a.txt")
    )
    assert refused.returncode == 2 and "name a .csv or a .nc file" in refused.stderr
    assert "Traceback" not in refused.stderr


def test_report_of_a_subset_of_cases(short_run: Path, tmp_path: Path) -> None:
    done = panc_here(
        "report", str(short_run), "--case", "nominal-*-ctc", "--format", "html",
        "--out", str(tmp_path),
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    page = (tmp_path / "report.html").read_text()
    figures = set(re.findall(r'<figure id="(fig-[a-z-]+)"', page))
    assert figures and all("-nominal-" in figure for figure in figures), figures
    assert "fig-ec-nominal-plain-ctc" in figures and "fig-ec-nominal-neural-ctc" in figures
    assert not any(figure.endswith(("-nnc", "-tnc")) for figure in figures)
    refused = panc_here("report", str(short_run), "--case", "nope-*", "--out", str(tmp_path))
    assert refused.returncode == 2
    assert "no case of" in refused.stderr and "nominal-plain-ctc" in refused.stderr


def test_progress_says_where_an_early_stop_left_a_case(tmp_path: Path) -> None:
    """A case that stops singular shows its status and time, not the run's full length."""
    example = Path(__file__).resolve().parent.parent / "examples" / "singular-stop.yaml"
    text = example.read_text().replace("knc: [plain, neural]", "knc: [plain]")
    (tmp_path / "one.yaml").write_text(text)
    done = panc_here("run", str(tmp_path / "one.yaml"), "--results-dir", str(tmp_path))
    assert done.returncode == 1
    err = " ".join(done.stderr.split())
    assert "singular at t = 0.166 s" in err
    assert ": 1 case" in err and "1 cases" not in err


def test_a_run_shorter_than_its_tail_window_says_so(tmp_path: Path) -> None:
    (tmp_path / "short.yaml").write_text(short_text(2.0))
    done = panc_here("run", str(tmp_path / "short.yaml"), "--results-dir", str(tmp_path))
    assert done.returncode == 0, done.stderr
    err = " ".join(done.stderr.split())
    assert "12 cases ran for less than the tail window (25 s)" in err
    path = Path(done.stdout.strip().splitlines()[-1])
    with h5py.File(path, "r", locking=False) as file:
        at = row_of(file, "nominal-plain-ctc")
        assert file["cases/tail_duration"][at] == 2.0


def test_a_run_of_some_cases_says_so_and_latest_stays_the_whole_run(
    short_run: Path, tmp_path: Path
) -> None:
    """--only names its selection in the run id and the file; `latest` is then still the
    newest run of every case, `latest:NAME` picks by name, and --name sets the name."""
    results = tmp_path / "results"
    results.mkdir()
    whole = results / short_run.name
    whole.write_bytes(short_run.read_bytes())
    (tmp_path / "e.yaml").write_text(short_text(0.5))
    done = panc_here(
        "run", str(tmp_path / "e.yaml"), "--results-dir", str(results), "--only", "*-tnc"
    )
    assert done.returncode == 0, done.stderr
    subset = Path(done.stdout.strip().splitlines()[-1])
    assert subset.name.endswith("-short-only-tnc.h5")
    with h5py.File(subset, "r", locking=False) as file:
        assert file.attrs["selection"] == "*-tnc" and file.attrs["run_name"] == "short-only-tnc"
    cases = panc_here("query", "cases", "--results-dir", str(results), "--format", "csv")
    assert cases.returncode == 0 and len(cases.stdout.strip().splitlines()) == 13
    claims = panc_here("claims", "--results-dir", str(results), "--format", "json")
    assert '"not applicable"' not in claims.stdout.split('"P1"')[1].split("}")[0]
    named = panc_here(
        "query", "cases", "latest:short-only-tnc", "--results-dir", str(results), "--format",
        "csv",
    )  # fmt: skip
    assert named.returncode == 0 and len(named.stdout.strip().splitlines()) == 5
    done = panc_here(
        "run", str(tmp_path / "e.yaml"), "--results-dir", str(results), "--only",
        "nominal-plain-ctc", "--name", "ks-25",
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip().endswith("-ks-25.h5")
    refused = panc_here("query", "cases", "latest:nope", "--results-dir", str(results))
    assert refused.returncode == 2 and "names: " in refused.stderr
    refused = panc_here("run", str(tmp_path / "e.yaml"), "--name", "a b")
    assert refused.returncode == 2 and "--name a b" in refused.stderr


def test_validate_shows_a_case_and_what_an_edit_changed(tmp_path: Path) -> None:
    edited = short_text(5.0).replace(
        "overrides: {}",
        "overrides: {disturbed-neural-tnc: {controllers: {tnc: {Ks: [25.0, 12.0]}}}}",
    )
    (tmp_path / "ks.yaml").write_text(edited)
    done = panc_here("validate", str(tmp_path / "ks.yaml"), "--changes")
    assert done.returncode == 0, done.stderr
    blocks = done.stdout.split("\n")
    assert "disturbed-neural-tnc: 2 changes from the paper" in blocks
    assert "  controllers.tnc.Ks: [25.0, 12.0] (paper: [20.0, 12.0])" in blocks
    assert "nominal-plain-ctc: 1 change from the paper" in blocks
    assert "  simulation.duration: 5.0 (paper: 125.66370614359172)" in blocks
    shown = panc_here("validate", str(tmp_path / "ks.yaml"), "--show", "disturbed-neural-tnc")
    assert shown.returncode == 0, shown.stderr
    resolved = yaml.safe_load(shown.stdout)
    assert resolved["controllers"]["tnc"]["Ks"] == [25.0, 12.0]
    assert resolved["simulation"]["duration"] == 5.0 and resolved["robot"]["mass"] == 22.9644
    refused = panc_here("validate", str(tmp_path / "ks.yaml"), "--show", "disturbed-neural-tnk")
    assert refused.returncode == 2
    assert 'did you mean "disturbed-neural-tnc"?' in " ".join(refused.stderr.split())


def test_export_refuses_what_it_cannot_write_and_writes_nothing(
    short_run: Path, tmp_path: Path
) -> None:
    (tmp_path / "taken.csv").mkdir()
    (tmp_path / "a-file").write_text("")
    for out in (tmp_path / "taken.csv", tmp_path / "a-file" / "x.csv"):
        refused = panc_here(
            "export", str(short_run), "--case", "nominal-plain-ctc", "--out", str(out)
        )
        assert refused.returncode == 2, refused.stderr
        assert str(out.parent) in refused.stderr and "Traceback" not in refused.stderr
    window = panc_here(
        "query", "signal", str(short_run), "--case", "nominal-plain-ctc", "--signal", "q",
        "--from", "2", "--to", "1",
    )  # fmt: skip
    assert window.returncode == 2 and "the window ends before it starts" in window.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a-file", "taken.csv"]


def test_validate_changes_shows_a_relative_start_whole(tmp_path: Path) -> None:
    (tmp_path / "e.yaml").write_text(short_text(1.0))
    done = panc_here(
        "validate", str(tmp_path / "e.yaml"), "--changes", "--set",
        "robot.q0={relative: [0.2, -0.3, 0.5836]}",
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert (
        '  robot.q0: {"relative": [0.2, -0.3, 0.5836]} (paper: [0.2, -0.3, 1.0471975511965976])'
        in done.stdout.splitlines()
    )


def test_export_to_netcdf_without_the_analysis_extra_says_how_to_install_it(
    short_run: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture
) -> None:
    monkeypatch.setitem(sys.modules, "h5netcdf", None)
    out = tmp_path / "case.nc"
    args = ["export", str(short_run), "--case", "nominal-plain-ctc", "--out", str(out)]
    assert run_main(args, monkeypatch) == 2
    message = " ".join(capsys.readouterr().err.split())
    assert "h5netcdf" in message and "pip install 'panc[analysis]'" in message
    assert "Traceback" not in message and list(tmp_path.iterdir()) == []
