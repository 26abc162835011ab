"""A results file of format 1 (`panc-results/1`) stays readable: tests/data/format1 holds
two, made by an earlier panc (its README.md says which and how), and expected.json what
that panc read from them through the API (`read_runs`). The API and the commands must
read the same numbers from copies of them today, bit for bit."""

from __future__ import annotations

import csv
import io
import json
import math
import shutil
from pathlib import Path
from typing import Any

import h5py
import pytest
from conftest import panc_here

import panc_cli as panc
from panc_cli.claims import ClaimResult, ClaimSummary

DATA = Path(__file__).resolve().parent / "data" / "format1"
PLAIN = "20261217T192530Z-format1-plain.h5"  # four grid cases and one diverged, no gzip
STUDY = "20261217T192532Z-format1-study.h5"  # two cases in two worlds, gzip
METRICS = ("rms_e_pos_tail", "mean_e_c_tail_2", "effort", "settling_time_e_pos")
SIGNALS = ("e", "tau")  # the first and last recorded row of each


def read_case(case: panc.Case) -> dict[str, Any]:
    """What expected.json records of one case, read through the API."""
    values: dict[str, Any] = {
        "status": case.attrs["status"],
        "message": case.attrs["message"],
        "steps_completed": int(case.attrs["steps_completed"]),
        "metrics": {name: case.metrics[name] for name in METRICS},
        "rows": len(case.signal("e").time),
    }
    for name in SIGNALS:
        rows = case.signal(name).values
        values[name] = [rows[0].tolist(), rows[-1].tolist()]
    return values


def read_summary(summary: ClaimSummary) -> dict[str, Any]:
    """What expected.json records of a study's claim at one sweep point."""
    check = summary.worst_check
    return {
        "point": summary.point,
        "id": summary.id,
        "reproduced": summary.reproduced,
        "worlds": summary.worlds,
        "not_applicable": summary.not_applicable,
        "worst_world": summary.worst_world,
        "worst_measured": None if check is None else check.measured,
    }


def read_result(result: ClaimResult) -> dict[str, Any]:
    """What expected.json records of a plain run's claim: its outcome and numbers."""
    measured = [check.measured for check in result.checks]
    return {"id": result.id, "outcome": result.outcome, "measured": measured}


def read_run(run: panc.Run) -> dict[str, Any]:
    """What expected.json records of one run: its cases, its claims, and a study's table
    (its case ids, worlds, drawn masses and one metric)."""
    values: dict[str, Any] = {"cases": {case.id: read_case(case) for case in run.cases()}}
    if run.is_study:
        table = run.study_table()
        columns = ("case_id", "world", "robot.mass", "rms_e_pos_tail")
        values["study"] = {name: table[name].tolist() for name in columns}
        values["claims"] = [read_summary(summary) for summary in run.claims()]
    else:
        values["claims"] = [read_result(result) for result in run.claims()]
    return values


def read_runs(folder: Path) -> dict[str, dict[str, Any]]:
    """`read_run` of both files in `folder`, by file name: what expected.json holds."""
    store = panc.open_store(folder)
    return {name: read_run(store.run(folder / name)) for name in (PLAIN, STUDY)}


def exact(value: Any) -> Any:
    """`value` with every float as its repr, which tells any two floats apart (0.0 from
    -0.0) but for NaN, which is `nan` whatever its bits: `==` on the result is bitwise
    equality of the numbers, any NaN equal to any NaN."""
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, dict):
        return {key: exact(item) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return [exact(item) for item in value]
    return value


def number(text: str | None) -> float:
    """A float as csv writes it, or as json does (None for NaN)."""
    return math.nan if text is None else float(text)


def csv_rows(text: str) -> list[dict[str, str]]:
    return list(csv.DictReader(io.StringIO(text)))


@pytest.fixture(scope="module")
def expected() -> dict[str, dict[str, Any]]:
    return json.loads((DATA / "expected.json").read_text())


@pytest.fixture(scope="module")
def results(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A copy of the two files: reading takes locks on a file, and tests/data stays as it
    was committed."""
    folder = tmp_path_factory.mktemp("format1")
    for name in (PLAIN, STUDY):
        shutil.copyfile(DATA / name, folder / name)
    return folder


def test_the_files_are_of_format_1(results: Path) -> None:
    for name, compression in ((PLAIN, "none"), (STUDY, "gzip")):
        with h5py.File(results / name, "r") as f:
            assert f.attrs["schema"] == "panc-results/1"
            assert f.attrs["compression"] == compression


def test_expected_holds_the_numbers_stored_in_the_files(
    results: Path, expected: dict[str, dict[str, Any]]
) -> None:
    """expected.json against the files' datasets and attributes as format 1 lays them out
    (docs/results.md of the panc that wrote them), read with h5py: what the API read then
    was what is stored."""
    for name in (PLAIN, STUDY):
        with h5py.File(results / name, "r") as f:
            stored = {}
            for case_id, group in f["cases"].items():
                stored[case_id] = {
                    "status": group.attrs["status"],
                    "message": group.attrs["message"],
                    "steps_completed": int(group.attrs["steps_completed"]),
                    "metrics": {m: float(group["metrics"].attrs[m]) for m in METRICS},
                    "rows": len(group["time"]),
                    **{s: [group[s][0].tolist(), group[s][-1].tolist()] for s in SIGNALS},
                }
            assert exact(stored) == exact(expected[name]["cases"])
            if name == STUDY:
                table = expected[name]["study"]
                for column in ("robot.mass", "rms_e_pos_tail"):
                    assert exact(f["study"][column][()].tolist()) == exact(table[column])
                ids = [text.decode() for text in f["study"]["case_id"][()]]
                assert ids == table["case_id"]
    plain = expected[PLAIN]["cases"]
    assert plain["diverges-ctc"]["status"] == "diverged"
    assert {case["status"] for id_, case in plain.items() if id_ != "diverges-ctc"} == {"ok"}
    torques = {case_id.split("-")[-1] for case_id in plain}
    assert {"ctc", "nnc", "tnc"} <= torques


def test_the_api_reads_what_the_panc_that_wrote_them_read(
    results: Path, expected: dict[str, dict[str, Any]]
) -> None:
    assert exact(read_runs(results)) == exact(expected)


def test_query_cases_and_metrics_read_each_case(
    results: Path, expected: dict[str, dict[str, Any]]
) -> None:
    for name in (PLAIN, STUDY):
        cases = expected[name]["cases"]
        listed = panc_here("query", "cases", results / name, "--format", "csv")
        assert listed.returncode == 0, listed.stderr
        found = {
            row["case_id"]: [row["status"], row["message"], int(row["steps_completed"])]
            for row in csv_rows(listed.stdout)
        }
        assert found == {
            case_id: [case["status"], case["message"], case["steps_completed"]]
            for case_id, case in cases.items()
        }
        picked = [item for metric in METRICS for item in ("-m", metric)]
        table = panc_here("query", "metrics", results / name, *picked, "--format", "csv")
        assert table.returncode == 0, table.stderr
        rows = {row["case_id"]: row for row in csv_rows(table.stdout)}
        assert list(rows) == list(cases)
        for case_id, case in cases.items():
            read = {metric: number(rows[case_id][metric]) for metric in METRICS}
            assert exact(read) == exact(case["metrics"]), case_id


def test_query_signal_reads_each_case(results: Path, expected: dict[str, dict[str, Any]]) -> None:
    for name in (PLAIN, STUDY):
        for case_id, case in expected[name]["cases"].items():
            for signal in SIGNALS:
                args = ("--case", case_id, "--signal", signal, "--format", "csv")
                done = panc_here("query", "signal", results / name, *args)
                assert done.returncode == 0, done.stderr
                rows = list(csv.reader(io.StringIO(done.stdout)))[1:]
                assert len(rows) == case["rows"], (case_id, signal)
                ends = [[float(text) for text in rows[at][1:]] for at in (0, -1)]
                assert exact(ends) == exact(case[signal]), (case_id, signal)


@pytest.mark.parametrize(
    ("name", "case_id"), [(PLAIN, "disturbed-plain-tnc"), (STUDY, "disturbed-neural-tnc.p0.s1")]
)
def test_export_writes_a_case_as_it_was_read(
    name: str, case_id: str, results: Path, expected: dict[str, dict[str, Any]], tmp_path: Path
) -> None:
    out = tmp_path / "case.csv"
    done = panc_here("export", results / name, "--case", case_id, "--out", out)
    assert done.returncode == 0, done.stderr
    rows = csv_rows(out.read_text())
    case = expected[name]["cases"][case_id]
    assert len(rows) == case["rows"]
    columns = {
        "e": ("e_x_m", "e_y_m", "e_theta_rad"),
        "tau": ("tau_1_N", "tau_2_N_m"),
    }
    for signal, names in columns.items():
        ends = [[float(rows[at][column]) for column in names] for at in (0, -1)]
        assert exact(ends) == exact(case[signal]), signal


def test_claims_of_the_plain_run(results: Path, expected: dict[str, dict[str, Any]]) -> None:
    done = panc_here("claims", results / PLAIN, "--format", "json")
    assert done.returncode == 0, done.stderr
    read = [
        {
            "id": claim["id"],
            "outcome": claim["outcome"],
            "measured": [number(check["measured"]) for check in claim["checks"]],
        }
        for claim in json.loads(done.stdout)
    ]
    assert exact(read) == exact(expected[PLAIN]["claims"])
    outcomes = {claim["outcome"] for claim in expected[PLAIN]["claims"]}
    assert {"not reproduced", "not applicable"} <= outcomes


def test_claims_of_the_study(results: Path, expected: dict[str, dict[str, Any]]) -> None:
    done = panc_here("claims", results / STUDY, "--format", "csv")
    assert done.returncode == 0, done.stderr
    read = [
        {
            "point": int(row["point"]),
            "id": row["id"],
            "reproduced": int(row["reproduced"]),
            "worlds": int(row["worlds"]),
            "not_applicable": int(row["not_applicable"]),
            "worst_world": row["worst_world"] or None,
            "worst_measured": float(row["measured"]) if row["measured"] else None,
        }
        for row in csv_rows(done.stdout)
    ]
    assert exact(read) == exact(expected[STUDY]["claims"])
    assert any(claim["worlds"] == 2 for claim in expected[STUDY]["claims"])


def test_query_study_reads_the_table(results: Path, expected: dict[str, dict[str, Any]]) -> None:
    done = panc_here("query", "study", results / STUDY, "-m", "rms_e_pos_tail", "--format", "csv")
    assert done.returncode == 0, done.stderr
    table = expected[STUDY]["study"]
    by_case: dict[str, list[tuple[float, str]]] = {}
    for case_id, world, value in zip(table["case_id"], table["world"], table["rms_e_pos_tail"]):
        by_case.setdefault(case_id.split(".")[0], []).append((value, world))
    read = {
        row["case"]: [int(row["worlds"]), number(row["worst"]), row["worst_world"]]
        for row in csv_rows(done.stdout)
    }
    assert exact(read) == exact(
        {case: [len(found), *max(found)] for case, found in by_case.items()}
    )
    metrics = panc_here("query", "metrics", results / STUDY, "--format", "csv")
    assert metrics.returncode == 0, metrics.stderr
    rows = csv_rows(metrics.stdout)
    assert [row["case_id"] for row in rows] == table["case_id"]
    read_column = [number(row["rms_e_pos_tail"]) for row in rows]
    assert exact(read_column) == exact(table["rms_e_pos_tail"])


def test_the_plain_run_is_reported(results: Path, tmp_path: Path) -> None:
    out = tmp_path / "report"
    args = ("--out", out, "--format", "html", "--jobs", "1")
    done = panc_here("report", results / PLAIN, *args)
    assert done.returncode == 0, done.stderr
    assert (out / "report.html").stat().st_size > 0
