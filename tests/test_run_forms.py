"""One way to resolve RUN (docs/cli.md, "Choosing a run"): every command, and the report
given a path, resolve it by `store.resolve_run`, and name the form that chose it."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from conftest import run_main

from panc_cli.report.tables import load_report
from panc_cli.store import run_form


@pytest.mark.parametrize(
    ("run", "form"),
    [
        (None, "latest"),
        ("latest", "latest"),
        ("latest:paper", "latest:NAME"),
        ("20260101T000000Z-paper", "id"),
        ("somewhere/20260101T000000Z-paper.h5", "path"),
        ("20260101T000000Z-paper.h5.partial", "path"),
    ],
)
def test_the_forms_of_run(run: str | None, form: str) -> None:
    assert run_form(run) == form


def test_each_form_names_itself_on_stderr(
    short_run: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    run_id = short_run.name.removesuffix(".h5")
    folder = str(short_run.parent)
    for run, said in (
        ("latest", "latest"),
        ("latest:short", "latest:short"),
        (run_id, "its id"),
        (str(short_run), "the file given"),
    ):
        code = run_main(
            ["query", "cases", run, "--results-dir", folder, "--format", "csv"], monkeypatch
        )
        assert code == 0
        assert capsys.readouterr().err == f"run {run_id} ({said})\n"


def test_the_report_finds_a_partial_finished_since(short_run: Path, tmp_path: Path) -> None:
    """A `.partial` path whose run has finished since reads its `.h5`, in the report as in
    every command."""
    finished = tmp_path / short_run.name
    shutil.copy(short_run, finished)
    report = load_report(tmp_path / f"{short_run.name}.partial")
    assert report.path == finished and len(report.cases) == 12
