"""panc query and panc claims on a short run: outputs equal the file's data exactly."""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

import h5py
import numpy as np
import pytest
from conftest import panc_here, panc_process, short_text, write_run
from typer.testing import CliRunner

from panc_cli.claims import evaluate_claims
from panc_cli.cli.app import app
from panc_cli.config import parse_experiment
from panc_cli.metrics import METRIC_NAMES
from panc_cli.store import ResultsError, ResultsFile

runner = CliRunner()


def panc(*args: str | Path, columns: int = 80) -> str:
    """Run a panc command in-process; its stdout (the command must succeed).

    `columns` is the terminal width rich lays tables out for.
    """
    result = runner.invoke(app, [str(a) for a in args], env={"COLUMNS": str(columns)})
    assert result.exit_code == 0, (result.stdout, result.stderr, result.exception)
    return result.stdout


def refused(*args: str | Path) -> str:
    """Run a panc command in-process that must be refused; the error's message.

    In-process the app raises the library's error, which `main()` turns into exit 2
    (the real-process tests below check that mapping).
    """
    result = runner.invoke(app, [str(a) for a in args])
    assert isinstance(result.exception, ResultsError), (result.exit_code, result.exception)
    assert result.stdout == ""
    return str(result.exception)


def read_csv(text: str) -> list[dict[str, str]]:
    return list(csv.DictReader(io.StringIO(text)))


def same_float(text_or_value: str | float | None, value: float) -> bool:
    """Exactly equal, NaN equal to NaN (csv writes `nan`, json `null`)."""
    if text_or_value in ("", None):
        return math.isnan(value)
    got = float(text_or_value)
    return (math.isnan(got) and math.isnan(value)) or got == value


def test_runs_lists_the_run_with_its_attributes(short_run: Path) -> None:
    rows = json.loads(panc("query", "runs", "--results-dir", short_run.parent, "--format", "json"))
    with ResultsFile(short_run) as results:
        attrs, count = results.attrs, len(results.case_ids())
    assert rows == [
        {
            "run_id": attrs["run_id"],
            "name": "short",
            "status": "complete",
            "cases": count,
            "ok": count,
            "selection": "",
            "set": "",
            "latest": "latest latest:short",
            "created_utc": attrs["created_utc"],
            "path": str(short_run),
        }
    ]
    assert count == 12
    assert read_csv(panc("query", "runs", "--results-dir", short_run.parent, "--format", "csv"))[
        0
    ]["run_id"] == str(attrs["run_id"])


def test_cases_csv_equals_the_case_attributes(short_run: Path) -> None:
    rows = read_csv(panc("query", "cases", short_run, "--format", "csv"))
    with ResultsFile(short_run) as results:
        assert [r["case_id"] for r in rows] == results.case_ids()
        for row in rows:
            attrs = results.case_attrs(row["case_id"])
            for key in ("label", "scenario", "torque", "status", "message"):
                assert row[key] == attrs[key]
            assert row["knc"] == ("neural" if attrs["knc_neural"] else "plain")
            assert int(row["steps_completed"]) == attrs["steps_completed"] == 3000
            assert float(row["wall_time_s"]) == attrs["wall_time_s"]


def test_metrics_csv_and_json_equal_the_file_exactly(short_run: Path) -> None:
    rows = read_csv(panc("query", "metrics", short_run, "--format", "csv"))
    records = json.loads(panc("query", "metrics", short_run, "--format", "json"))
    assert list(rows[0]) == ["case_id", "scenario", "knc", "torque", "status", *METRIC_NAMES]
    assert [r["case_id"] for r in rows] == [r["case_id"] for r in records]
    nan_seen = 0
    with h5py.File(short_run, "r") as file:
        table = file["cases"]  # a row per case, a column per metric
        assert json.loads(table.attrs["metrics"]) == list(METRIC_NAMES)
        at = {case_id.decode(): i for i, case_id in enumerate(table["case_id"][()])}
        for row, record in zip(rows, records):
            for name in METRIC_NAMES:
                value = float(table[name][at[row["case_id"]]])
                nan_seen += math.isnan(value)
                assert same_float(row[name], value), (row["case_id"], name)
                assert same_float(record[name], value), (row["case_id"], name)
    # 3 s never settle into the 0.02 m band: NaN goes out as csv `nan` and json null.
    assert nan_seen >= 1


def test_where_matches_globs_and_ands_several_keys(short_run: Path) -> None:
    def ids(*where: str) -> list[str]:
        args = [a for w in where for a in ("--where", w)]
        return [
            r["case_id"]
            for r in read_csv(panc("query", "metrics", short_run, *args, "--format", "csv"))
        ]

    all_ids = ids()
    assert ids("torque=tnc") == [i for i in all_ids if i.endswith("-tnc")]
    assert len(ids("torque=tnc")) == 4
    assert ids("scenario=dist*", "knc=neural") == [
        "disturbed-neural-ctc",
        "disturbed-neural-nnc",
        "disturbed-neural-tnc",
    ]
    assert ids("case_id=*-plain-[cn]*", "knc_neural=false") == [
        i for i in all_ids if "-plain-" in i and not i.endswith("-tnc")
    ]
    assert ids("torque=xyz") == []


def test_sort_ascending_and_descending_with_nan_last(short_run: Path) -> None:
    with ResultsFile(short_run) as results:
        rms = {i: results.metrics(i)["rms_e_pos_tail"] for i in results.case_ids()}
    up = [
        r["case_id"]
        for r in read_csv(
            panc("query", "metrics", short_run, "--format", "csv", "--sort", "rms_e_pos_tail")
        )
    ]
    down = [
        r["case_id"]
        for r in read_csv(
            panc("query", "metrics", short_run, "--format", "csv", "--sort", "-rms_e_pos_tail")
        )
    ]
    assert up == sorted(rms, key=rms.get)
    assert down == sorted(rms, key=rms.get, reverse=True)
    assert up != down
    settle = read_csv(
        panc("query", "metrics", short_run, "--format=csv", "--sort=-settling_time_e_pos")
    )
    values = [float(r["settling_time_e_pos"]) for r in settle]
    finite = [v for v in values if not math.isnan(v)]
    assert values[: len(finite)] == sorted(finite, reverse=True)
    assert all(math.isnan(v) for v in values[len(finite) :])


def test_metric_selection_by_glob(short_run: Path) -> None:
    rows = read_csv(
        panc("query", "metrics", short_run, "-m", "rms_*", "-m", "effort", "--format", "csv")
    )
    assert list(rows[0])[5:] == [m for m in METRIC_NAMES if m.startswith("rms_")] + ["effort"]


def test_signal_csv_and_json_equal_the_dataset_exactly(short_run: Path) -> None:
    case = "disturbed-neural-tnc"
    with h5py.File(short_run, "r") as file:
        table = file["cases"]
        at = [case_id.decode() for case_id in table["case_id"][()]].index(case)
        grid, rows = file["grids"][str(table["grid"][at])], table["rows"][at]
        time = grid["time"][:rows]
        values = grid["P_hat_s"][table["grid_row"][at], :rows]
        assert time[-1] == table["last_time"][at] and rows == 301
    args = ("query", "signal", short_run, "--case", case, "--signal", "P_hat_s")
    rows = list(csv.reader(io.StringIO(panc(*args))))
    assert rows[0] == ["time_s", "P_hat_s_1_N", "P_hat_s_2_N_m"]  # units in the names
    np.testing.assert_array_equal(np.array(rows[1:], dtype=float), np.column_stack([time, values]))
    records = json.loads(panc(*args, "--format", "json"))
    assert [r["time_s"] for r in records] == time.tolist()
    assert [[r["P_hat_s_1_N"], r["P_hat_s_2_N_m"]] for r in records] == values.tolist()
    thinned = list(csv.reader(io.StringIO(panc(*args, "--every", "7"))))[1:]
    np.testing.assert_array_equal(
        np.array(thinned, dtype=float), np.column_stack([time, values])[::7]
    )
    assert len(thinned) == math.ceil(len(time) / 7)


def test_claims_json_equals_evaluate_claims(short_run: Path) -> None:
    records = json.loads(panc("claims", short_run, "--format", "json"))
    with ResultsFile(short_run) as results:
        expected = evaluate_claims({c.case_id: c for c in results.cases()})
    assert [r["id"] for r in records] == [c.id for c in expected]
    assert [r["id"] for r in records][:3] == ["P1", "P2", "P3"]
    for record, claim in zip(records, expected):
        assert record["outcome"] == claim.outcome
        assert len(record["checks"]) == len(claim.checks) > 0
        for got, check in zip(record["checks"], claim.checks):
            assert same_float(got["measured"], check.measured)
            assert (got["op"], got["threshold"], got["holds"]) == (
                check.op,
                check.threshold,
                check.holds,
            )
    rows = read_csv(panc("claims", short_run, "--format", "csv"))
    assert len(rows) == sum(len(c.checks) for c in expected)
    assert "P8" in panc("claims", short_run)


def test_diff_shows_the_changed_gain_and_the_changed_metrics(
    short_run: Path, ks_run: Path
) -> None:
    diff = json.loads(panc("query", "diff", short_run, ks_run, "--format", "json"))
    assert diff["parameters"] == [
        {
            "parameter": "controllers.tnc.Ks",
            "a": [20.0, 12.0],
            "b": [25.0, 12.0],
            "cases": ["disturbed-neural-tnc"],
        }
    ]
    assert diff["only_in_a"] == diff["only_in_b"] == []
    # The other eleven cases are the same simulation: none of their metrics changes.
    assert {row["case_id"] for row in diff["metrics"]} == {"disturbed-neural-tnc"}
    with ResultsFile(short_run) as a, ResultsFile(ks_run) as b:
        before = a.metrics("disturbed-neural-tnc")
        after = b.metrics("disturbed-neural-tnc")
    changed = [m for m in METRIC_NAMES if not same_float(after[m], before[m])]
    assert "effort" in changed and "H_hat_final_1" in changed
    assert [row["metric"] for row in diff["metrics"]] == changed
    for row in diff["metrics"]:
        name = row["metric"]
        assert (row["a"], row["b"]) == (before[name], after[name])
        assert row["change"] == after[name] - before[name]
        if before[name] != 0:
            want = 100 * (after[name] - before[name]) / abs(before[name])
            assert row["change_percent"] == pytest.approx(want, rel=1e-12)
    assert diff["unchanged_metrics"] == 12 * len(METRIC_NAMES) - len(changed)

    everything = read_csv(panc("query", "diff", short_run, ks_run, "--all", "--format", "csv"))
    assert sum(r["kind"] == "metric" for r in everything) == 12 * len(METRIC_NAMES)
    assert [r for r in everything if r["kind"] == "parameter"] == [
        {
            "kind": "parameter",
            "case_id": "disturbed-neural-tnc",
            "name": "controllers.tnc.Ks",
            "a": "[20.0, 12.0]",
            "b": "[25.0, 12.0]",
            "change": "",
            "change_percent": "",
        }
    ]
    only_rms = json.loads(
        panc("query", "diff", short_run, ks_run, "-m", "rms_e_pos*", "--format", "json")
    )
    assert [row["metric"] for row in only_rms["metrics"]] == ["rms_e_pos", "rms_e_pos_tail"]
    table = panc("query", "diff", short_run, ks_run)
    assert "controllers.tnc.Ks" in table and "[25.0, 12.0]" in table
    narrowed = json.loads(
        panc("query", "diff", short_run, ks_run, "--where", "torque=ctc", "--format", "json")
    )
    assert narrowed["parameters"] == narrowed["metrics"] == []


def test_table_format_shows_every_case(short_run: Path) -> None:
    with ResultsFile(short_run) as results:
        ids = results.case_ids()
    for command in ("cases", "metrics"):
        text = panc("query", command, short_run, columns=400)
        assert all(f" {i} " in text for i in ids), command
        assert "…" not in panc("query", command, short_run, columns=60), command


@pytest.mark.parametrize(
    ("args", "says"),
    [
        (["query", "cases", "no-such-run"], "no such run"),
        (["query", "signal", "{run}", "--case", "disturbed-nueral-tnc", "--signal", "e_c"],
         "the cases are (closest first): disturbed-neural-tnc,"),
        (["query", "signal", "{run}", "--case", "nominal-plain-tnc", "--signal", "sigma_str"],
         "the signals are (closest first): sigma_star, sigma_star_dot"),
        (["query", "signal", "{run}", "--case", "nominal-plain-ctc", "--signal", "P_hat_s"],
         "recorded in TNC cases only"),
        (["query", "metrics", "{run}", "--sort", "-rms_e_pos_tial"],
         "the metrics are (closest first): rms_e_pos_tail"),
        (["query", "metrics", "{run}", "-m", "efort"], "the metrics are (closest first): effort"),
        (["query", "metrics", "{run}", "--where", "torq=tnc"],
         "the case attributes are (closest first): torque"),
        (["query", "metrics", "{run}", "--where", "torque"], "expected KEY=GLOB"),
        (["query", "metrics", "{run}", "--format", "jsn"],
         "the formats are (closest first): json"),
        (["query", "signal", "{run}", "--case", "nominal-plain-ctc", "--signal", "e",
          "--format", "table"], "the formats are (closest first): csv, json"),
        (["claims", "{run}", "--format", "xml"], "no format 'xml'"),
    ],
)  # fmt: skip
def test_bad_queries_are_refused_with_the_valid_names(
    short_run: Path, args: list[str], says: str
) -> None:
    argv = [a.replace("{run}", str(short_run)) for a in args]
    message = refused(*argv, "--results-dir", short_run.parent)
    assert says in message


def test_bad_query_exits_2_without_traceback_in_a_real_process(short_run: Path) -> None:
    done = panc_process("query", "metrics", str(short_run), "--where", "torq=tnc", timeout=120)
    assert done.returncode == 2
    # rich wraps stderr at the terminal's width (80 on a pipe)
    message = " ".join(done.stderr.split())
    assert "the case attributes are (closest first): torque," in message
    assert "Traceback" not in done.stderr and done.stdout == ""


def test_foreign_results_files_exit_2(tmp_path: Path) -> None:
    with h5py.File(tmp_path / "foreign.h5", "w") as file:
        file["x"] = np.zeros(3)
    with h5py.File(tmp_path / "future.h5", "w") as file:
        file.attrs["schema"] = "panc-results/99"
        file.create_group("cases")
    (tmp_path / "text.h5").write_text("not hdf5")
    expected = {
        "foreign.h5": "not a panc results file",
        "future.h5": "results schema 'panc-results/99' is not one this panc reads",
        "text.h5": "not a panc results file",
    }
    for name, says in expected.items():
        message = refused("query", "cases", tmp_path / name)
        assert says in message, name
    done = panc_here("claims", str(tmp_path / "future.h5"))
    assert done.returncode == 2
    assert expected["future.h5"] in " ".join(done.stderr.split())
    assert "Traceback" not in done.stderr
    # `query runs` lists what it can read and says which files it skipped.
    listing = runner.invoke(app, ["query", "runs", "--results-dir", str(tmp_path)])
    assert listing.exit_code == 0
    assert listing.stderr.count("skipped:") == 3


def test_csv_on_a_pipe_has_no_colour(short_run: Path) -> None:
    done = panc_process(
        "query", "metrics", str(short_run), "--format", "csv", "-m", "rms_e_pos", timeout=120
    )
    assert done.returncode == 0
    run_id = short_run.name.removesuffix(".h5")
    assert "\x1b" not in done.stdout and done.stderr == f"run {run_id} (the file given)\n"
    assert done.stdout.splitlines()[0] == "case_id,scenario,knc,torque,status,rms_e_pos"
    table = panc_process("query", "cases", str(short_run), timeout=120)
    assert table.returncode == 0 and "\x1b" not in table.stdout


def test_diff_of_a_run_with_itself_says_there_is_no_difference(short_run: Path) -> None:
    shown = panc("query", "diff", short_run, short_run)
    assert "no differences: the 12 cases of both runs have the same parameters and metrics" in (
        " ".join(shown.split())
    )
    assert "parameters that differ" not in shown and "metrics (b - a)" not in shown
    assert (
        json.loads(panc("query", "diff", short_run, short_run, "--format", "json"))["parameters"]
        == []
    )


def test_diff_lists_a_parameter_once_exactly_and_sorts_the_changes(
    short_run: Path, tmp_path: Path
) -> None:
    """A mass changed in every case by a little: one row, `all 12`, every digit of both
    values; the metrics sorted by their change in percent, largest first."""
    text = short_text().replace("mass: 22.9644 ", "mass: 22.964401234 ")
    assert "22.964401234" in text
    heavier = write_run(parse_experiment(text, "heavier.yaml"), tmp_path)
    shown = panc("query", "diff", short_run, heavier, "--sort", "change_percent", columns=100)
    lines = [line for line in shown.splitlines() if "robot.mass" in line]
    assert len(lines) == 1
    assert lines[0].split() == ["robot.mass", "22.9644", "22.964401234", "all", "12"]
    record = json.loads(
        panc("query", "diff", short_run, heavier, "--sort", "change_percent", "--format", "json")
    )
    [mass] = [p for p in record["parameters"] if p["parameter"] == "robot.mass"]
    assert len(mass["cases"]) == 12
    sizes = [
        abs(r["change_percent"]) for r in record["metrics"] if r["change_percent"] is not None
    ]
    assert sizes == sorted(sizes, reverse=True) and sizes[0] > 0
    done = panc_here("query", "diff", str(short_run), str(heavier), "--sort", "change_pct")
    message = " ".join(done.stderr.split())
    assert done.returncode == 2 and done.stdout == "" and "Traceback" not in message
    assert "--sort change_pct: not a column of the metrics; the columns are change_percent" in (
        message
    )
