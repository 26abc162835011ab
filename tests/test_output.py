"""One output function for the reading commands (docs/cli.md, "Formats"): each command
gives the same rows as csv, as json and drawn for the terminal, and refuses an unknown
format before it reads anything."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import pytest
from conftest import run_main

from panc_cli.number import number

COMMANDS = {
    "cases": ("query", "cases"),
    "metrics": ("query", "metrics"),
    "claims": ("claims",),
}


def panc(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], *args: str) -> str:
    """`panc ARGS` through the console entry point at 200 columns; its stdout."""
    monkeypatch.setenv("COLUMNS", "200")
    code = run_main(list(args), monkeypatch)
    out, err = capsys.readouterr()
    assert code == 0, err
    return out


@pytest.mark.parametrize("command", list(COMMANDS))
def test_csv_json_and_table_give_the_same_rows(
    command: str,
    short_run: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    args = (*COMMANDS[command], str(short_run))
    rows = list(csv.DictReader(io.StringIO(panc(monkeypatch, capsys, *args, "--format", "csv"))))
    records = json.loads(panc(monkeypatch, capsys, *args, "--format", "json"))
    table = panc(monkeypatch, capsys, *args, "--format", "table")
    assert rows and records
    if command == "claims":  # json nests a claim's checks; csv has a row per check
        checks = [(r["id"], c["check"], c["measured"]) for r in records for c in r["checks"]]
        assert [(r["id"], r["check"]) for r in rows] == [c[:2] for c in checks]
        shown = [c for c in checks if c[2] is not None]
        assert all(number(m) in table for _, _, m in shown)
        assert all(f"{i} " in table for i in {r["id"] for r in records})
        return
    assert [r["case_id"] for r in rows] == [r["case_id"] for r in records]
    for row, record in zip(rows, records):
        assert row.keys() == record.keys()
        assert row["case_id"] in table
        for key, value in record.items():
            if isinstance(value, float):
                assert float(row[key]) == value  # csv carries every digit
            elif key in ("rms_e_pos_tail",) and value is not None:
                assert number(value) in table


def test_diff_in_each_format(
    short_run: Path,
    ks_run: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    args = ("query", "diff", str(short_run), str(ks_run))
    rows = list(csv.DictReader(io.StringIO(panc(monkeypatch, capsys, *args, "--format", "csv"))))
    record = json.loads(panc(monkeypatch, capsys, *args, "--format", "json"))
    table = panc(monkeypatch, capsys, *args, "--format", "table")
    assert [r["name"] for r in rows if r["kind"] == "parameter"] == [
        p["parameter"] for p in record["parameters"]
    ]
    assert record["parameters"] and record["metrics"]
    assert table.startswith(f"a = {record['run_a']}\nb = {record['run_b']}\n")
    assert all(p["parameter"] in table for p in record["parameters"])


@pytest.mark.parametrize("command", [*COMMANDS.values(), ("query", "runs"), ("query", "study")])
def test_an_unknown_format_is_refused_before_anything_is_read(
    command: tuple[str, ...],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    missing = tmp_path / "no-such-folder"
    code = run_main([*command, "--results-dir", str(missing), "--format", "xml"], monkeypatch)
    err = capsys.readouterr().err
    assert code == 2
    assert "no format 'xml'; the formats are (closest first)" in err
    assert str(missing.name) not in err  # refused for its format, not for the folder


def test_signal_has_no_table_format(
    short_run: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    args = ["query", "signal", str(short_run), "--case", "nominal-plain-ctc", "--signal", "e_c"]
    code = run_main([*args, "--format", "table"], monkeypatch)
    assert code == 2
    assert "no format 'table'; the formats are (closest first): csv, json" in (
        capsys.readouterr().err
    )
    rows = list(csv.reader(io.StringIO(panc(monkeypatch, capsys, *args))))
    records = json.loads(panc(monkeypatch, capsys, *args, "--format", "json"))
    assert rows[0] == list(records[0]) and len(rows) == len(records) + 1
