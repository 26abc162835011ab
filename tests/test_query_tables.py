"""The `table` format in a terminal (docs/cli.md): every table of `panc query` and
`panc claims` fits 80 and 120 columns without breaking a number or an id across lines,
and `query metrics` shows a default set of metrics with a note on the others."""

from __future__ import annotations

import csv
import io
import json
import math
import os
import re
import subprocess
from pathlib import Path

import pytest
from conftest import PANC
from rich.console import Console
from typer.testing import CliRunner

from panc_cli.api import open_store
from panc_cli.cli.app import app
from panc_cli.metrics import METRIC_NAMES, METRIC_UNITS
from panc_cli.query.formats import Table
from panc_cli.query.layout import to_rich
from panc_cli.query.select import select_cases, select_metrics, sort_cases
from panc_cli.query.tables import metrics_table
from panc_cli.store import ResultsFile

runner = CliRunner()
WIDTHS = (80, 120)
DEFAULT = [
    "rms_e_pos_tail",
    "mean_e_c_tail_1",
    "mean_e_c_tail_2",
    "effort",
    "tv_tau_1",
    "tv_tau_2",
]
TITLE = re.compile(r"(metrics|cases|study) of |runs$|parameters that differ$|metrics \(b - a\)$")
NUMBER = re.compile(r"-?(\d+(\.\d+)?(e-?\d+)?|inf)|nan")
CHECK_END = re.compile(r" (\S+) (<=|>=|<|>) +(\S+)$")


@pytest.fixture(scope="module")
def case_ids(short_run: Path) -> list[str]:
    with ResultsFile(short_run) as results:
        return results.case_ids()


def panc(*args: str | Path, columns: int) -> list[str]:
    """`panc ARGS` in-process at `columns` columns (as `_output` lays tables out for the
    terminal's width); its stdout lines (the command must succeed)."""
    result = runner.invoke(app, [str(a) for a in args], env={"COLUMNS": str(columns)})
    assert result.exit_code == 0, (result.stdout, result.stderr, result.exception)
    return result.stdout.splitlines()


def panc_at(columns: int, *args: str | Path) -> list[str]:
    """`python -m panc_cli ARGS` in a process of its own with COLUMNS set; stdout lines."""
    env = {**os.environ, "COLUMNS": str(columns)}
    done = subprocess.run(
        [*PANC, *map(str, args)], capture_output=True, text=True, env=env, timeout=120
    )
    assert done.returncode == 0, done.stderr
    return done.stdout.splitlines()


def drawn(renderable: object, width: int) -> list[str]:
    """`renderable` printed on a console `width` columns wide; its lines."""
    console = Console(width=width, record=True, file=io.StringIO(), color_system=None)
    console.print(renderable)
    return console.export_text().splitlines()


def header(lines: list[str], i: int) -> tuple[list[str], list[str]]:
    """The column names and units of the table whose rule is `lines[i]`: the names whole
    on the line above it, or above the line of units when the table has one."""
    spans = [m.span() for m in re.finditer("─+", lines[i])]
    above = [
        lines[j]
        for j in range(max(0, i - 2), i)
        if lines[j].strip() and not TITLE.match(lines[j].strip())
    ]
    names = [above[0][a:b].strip() for a, b in spans]
    units = [above[1][a:b].strip() for a, b in spans] if len(above) == 2 else [""] * len(spans)
    return names, units


def rules(lines: list[str]) -> list[int]:
    """The lines that are the rule under a table's header."""
    return [i for i, line in enumerate(lines) if line.strip() and not set(line) - {"─", " "}]


def tables(lines: list[str], rows: int) -> list[tuple[list[str], list[list[str]]]]:
    """Each table drawn in `lines`, found by the rule under its header: its column names
    (each whole on one line) and the cells of its first `rows` rows."""
    found = []
    for i in rules(lines):
        spans = [m.span() for m in re.finditer("─+", lines[i])]
        cells = [[row[a:b].strip() for a, b in spans] for row in lines[i + 1 : i + 1 + rows]]
        found.append((header(lines, i)[0], cells))
    return found


def first_row(lines: list[str]) -> dict[str, str]:
    """Column name -> cell of the first row, over all the tables drawn in `lines`."""
    return {n: c for names, rows in tables(lines, rows=1) for n, c in zip(names, rows[0])}


def assert_fits(lines: list[str], width: int) -> None:
    assert lines, "nothing printed"
    too_long = [line for line in lines if len(line) > width]
    assert not too_long, too_long


def assert_whole_number(cell: str, value: float | None = None) -> None:
    """`cell` is a whole number (to 4 significant digits: `value` if given) or shows
    with an ellipsis that it was shortened."""
    if cell.endswith("…"):
        return
    assert NUMBER.fullmatch(cell), cell
    if value is not None:
        shown = float(cell)
        assert (math.isnan(shown) and math.isnan(value)) or math.isclose(
            shown, value, rel_tol=5e-4, abs_tol=1e-300
        ), (cell, value)


def metric_values(run: Path) -> dict[str, dict[str, float]]:
    with ResultsFile(run) as results:
        return {i: results.metrics(i) for i in results.case_ids()}


@pytest.mark.parametrize("width", WIDTHS)
def test_metrics_shows_the_default_metrics_whole_with_a_note(
    short_run: Path, case_ids: list[str], width: int
) -> None:
    lines = panc("query", "metrics", short_run, columns=width)
    assert_fits(lines, width)
    found = tables(lines, rows=len(case_ids))
    # every name whole over its unit: at 120 columns one table, at 80 the last metrics go
    # on in a second table, after the case ids again
    assert len(found) == (1 if width == 120 else 2)
    assert found[0][0][:2] == ["case_id", "status"]
    assert [n for names, _ in found for n in names if n not in ("case_id", "status")] == DEFAULT
    values = metric_values(short_run)
    for names, rows in found:
        assert names[0] == "case_id"
        assert [row[0] for row in rows] == case_ids  # every id whole, in one cell
        for row in rows:
            assert "status" not in names or row[1] == "ok"
            for name, cell in zip(names, row):
                if name in DEFAULT:
                    assert_whole_number(cell, values[row[0]][name])
                    assert not cell.endswith("…"), (row[0], name, cell)
    note = " ".join(lines[lines.index(next(ln for ln in lines if "more metrics" in ln)) :])
    hidden = [m for m in METRIC_NAMES if m not in DEFAULT]
    assert f"{len(hidden)} more metrics" in note
    assert "-m GLOB" in note and "--format csv or json" in note
    assert all(m in note.replace(",", " ").split() for m in hidden)


def test_metrics_in_a_real_80_column_terminal(short_run: Path) -> None:
    lines = panc_at(80, "query", "metrics", short_run)
    assert_fits(lines, 80)
    assert any("more metrics" in line for line in lines)
    found = tables(lines, rows=12)
    names = [n for names, _ in found for n in names if n not in ("case_id", "status")]
    assert names == DEFAULT
    cells = [c for names, rows in found for row in rows for n, c in zip(names, row)]
    numbers = [
        c for names, rows in found for row in rows for n, c in zip(names, row) if n in DEFAULT
    ]
    assert len(numbers) == 12 * len(DEFAULT) < len(cells)
    assert all(NUMBER.fullmatch(c) for c in numbers)
    # each metric's unit under its name, as the report gives it (metrics.METRIC_UNITS)
    units = {n: u for i in rules(lines) for n, u in zip(*header(lines, i))}
    assert units == {n: METRIC_UNITS[n] for n in DEFAULT} | {"case_id": "", "status": ""}


@pytest.mark.parametrize("width", WIDTHS)
def test_metrics_with_m_shows_exactly_the_selected_metrics(
    short_run: Path, case_ids: list[str], width: int
) -> None:
    lines = panc("query", "metrics", short_run, "-m", "rms_*", "-m", "effort", columns=width)
    assert_fits(lines, width)
    chosen = [m for m in METRIC_NAMES if m.startswith("rms_")] + ["effort"]
    found = tables(lines, rows=len(case_ids))
    assert [n for names, _ in found for n in names[1:] if n != "status"] == chosen
    assert not any("more metrics" in line for line in lines)


@pytest.mark.parametrize("width", WIDTHS)
def test_every_metric_goes_on_in_further_tables_never_cut(
    short_run: Path, case_ids: list[str], width: int
) -> None:
    lines = panc("query", "metrics", short_run, "-m", "*", columns=width)
    assert_fits(lines, width)
    assert "…" not in "".join(lines)
    found = tables(lines, rows=len(case_ids))
    assert len(found) > 1  # 20 metrics do not fit beside each other
    values = metric_values(short_run)
    shown = []
    for names, rows in found:
        assert names[0] == "case_id" and [row[0] for row in rows] == case_ids
        for i, name in enumerate(names[1:], 1):
            if name == "status":
                continue
            shown.append(name)
            for row in rows:
                assert_whole_number(row[i], values[row[0]][name])
    assert shown == list(METRIC_NAMES)


def test_csv_and_json_keep_every_metric(short_run: Path) -> None:
    text = runner.invoke(app, ["query", "metrics", str(short_run), "--format", "csv"]).stdout
    rows = list(csv.DictReader(io.StringIO(text)))
    assert list(rows[0]) == ["case_id", "scenario", "knc", "torque", "status", *METRIC_NAMES]
    assert "more metrics" not in text and len(rows) == 12
    records = json.loads(
        runner.invoke(app, ["query", "metrics", str(short_run), "--format", "json"]).stdout
    )
    assert list(records[0]) == list(rows[0])


@pytest.mark.parametrize("width", WIDTHS)
def test_cases_and_runs_keep_ids_and_numbers_whole(
    short_run: Path, case_ids: list[str], width: int
) -> None:
    lines = panc("query", "cases", short_run, columns=width)
    assert_fits(lines, width)
    for case_id in case_ids:
        assert sum(re.search(rf"(^| ){case_id}( |$)", line) is not None for line in lines) == 1
    row = first_row(lines)
    assert (row["case_id"], row["status"], row["steps_completed"]) == (case_ids[0], "ok", "3000")

    lines = panc("query", "runs", "--results-dir", short_run.parent, columns=width)
    assert_fits(lines, width)
    with ResultsFile(short_run) as results:
        run_id = str(results.attrs["run_id"])
    cells = first_row(lines)
    assert cells["run_id"] == run_id and cells["cases"] == cells["ok"] == "12"
    # a path too long for the terminal keeps its end, the ellipsis showing the cut
    path = cells["path"]
    assert path == str(short_run) or (path.startswith("…") and str(short_run).endswith(path[1:]))


@pytest.mark.parametrize("width", WIDTHS)
def test_diff_keeps_ids_and_numbers_whole(short_run: Path, ks_run: Path, width: int) -> None:
    diff = json.loads(
        runner.invoke(
            app, ["query", "diff", str(short_run), str(ks_run), "--format", "json"]
        ).stdout
    )
    lines = panc("query", "diff", short_run, ks_run, columns=width)
    assert_fits(lines, width)
    (params, [param]), *metric_tables = tables(lines, rows=1)
    assert params == ["parameter", "a", "b", "cases"]
    assert param == ["controllers.tnc.Ks", "[20.0, 12.0]", "[25.0, 12.0]", "disturbed-neural-tnc"]
    metric_tables = tables(lines, rows=len(diff["metrics"]))[1:]
    seen = 0
    for names, rows in metric_tables:
        assert names[:2] == ["case_id", "metric"]
        for row, record in zip(rows, diff["metrics"]):
            assert row[:2] == [record["case_id"], record["metric"]]
            for name, cell in zip(names[2:], row[2:]):
                assert_whole_number(cell, record[name] if cell != "-" else None)
                seen += 1
    assert seen == 4 * len(diff["metrics"]) > 0


@pytest.mark.parametrize("width", WIDTHS)
def test_claims_one_block_per_claim_with_whole_numbers(short_run: Path, width: int) -> None:
    claims = json.loads(runner.invoke(app, ["claims", str(short_run), "--format", "json"]).stdout)
    lines = panc("claims", short_run, columns=width)
    assert_fits(lines, width)
    starts = [line.split()[0] for line in lines if line and not line.startswith(" ")]
    assert starts == ["paper", *(claim["id"] for claim in claims), str(len(claims))]
    assert lines[-1].startswith(f"{len(claims)} claims:")
    # each check's line ends `measured op threshold`, the numbers whole
    ends = [m.groups() for m in map(CHECK_END.search, lines) if m]
    checks = [check for claim in claims for check in claim["checks"]]
    assert len(ends) == len(checks)
    for (measured, op, threshold), check in zip(ends, checks):
        assert op == check["op"]
        measured_value = math.nan if check["measured"] is None else check["measured"]
        assert_whole_number(measured, measured_value)
        assert_whole_number(threshold, check["threshold"])
        assert not measured.endswith("…") and not threshold.endswith("…")
        for case_id in re.findall(r"C\([^)]*\)", check["check"]):  # whole on one line
            assert any(case_id in line for line in lines), case_id
    assert "…" not in "".join(lines)


def test_claims_in_a_real_80_column_terminal(short_run: Path) -> None:
    lines = panc_at(80, "claims", short_run)
    assert_fits(lines, 80)
    assert lines[0] == "paper claims (docs/claims.md)"
    assert any(line.startswith("P8 ") for line in lines)


def test_a_cell_too_wide_for_the_terminal_ends_in_an_ellipsis() -> None:
    table = Table(["id", "value"], [["a-rather-long-identifier", 0.000123456789]])
    for width in (12, 20):
        lines = drawn(to_rich(table), width)
        assert_fits(lines, width)
        (_, [[ident, value]]), *_ = tables(lines, rows=1)
        assert ident.endswith("…") and "a-rather-long-identifier".startswith(ident[:-1])
        assert_whole_number(value, 0.000123456789)
        assert (value == "1.235e-4") == (width == 20)  # the widest column gave way first
    lines = drawn(to_rich(table), 40)
    assert tables(lines, rows=1)[0][1] == [["a-rather-long-identifier", "1.235e-4"]]


@pytest.mark.parametrize(
    ("value", "shown"),
    [
        (0.2249, "0.2249"),
        (-0.0638765, "-0.06388"),
        (2507.097, "2507"),
        (12345.6, "12350"),
        (0.005, "0.005"),
        (0.00026041, "2.604e-4"),
        (-1.0620431e-05, "-1.062e-5"),
        (3.2e7, "3.2e7"),
        (0.0, "0"),
        (3, "3"),
        (math.nan, "nan"),
        (-math.inf, "-inf"),
    ],
)
def test_numbers_for_people_have_4_significant_digits(value: float, shown: str) -> None:
    lines = drawn(to_rich(Table(["x"], [[value]])), 80)
    assert tables(lines, rows=1)[0][1] == [[shown]]


def test_a_metric_sorted_by_joins_the_default_metrics(short_run: Path) -> None:
    run = open_store(short_run.parent).run(str(short_run))
    every = select_metrics(run)
    assert list(every) == list(METRIC_NAMES)
    cases = sort_cases(select_cases(run), "-effort", every)
    assert metrics_table(run, cases, every, brief=True, sort="-effort").columns == [
        "case_id",
        "status",
        *DEFAULT,
    ]
    table = metrics_table(run, cases, every, brief=True, sort="-settling_time_e_pos")
    assert table.columns == ["case_id", "status", *DEFAULT, "settling_time_e_pos"]
    assert table.note.startswith("15 more metrics") and "settling_time_e_pos" not in table.note
    # a glob that matches every metric is a choice: the table shows them all
    chosen = select_metrics(run, ["*"])
    assert metrics_table(run, cases, chosen, brief=True).columns[2:] == list(METRIC_NAMES)
