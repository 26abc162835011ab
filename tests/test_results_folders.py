"""Results folders: a reading command given a folder that does not exist is refused, and
the advice for a folder without runs writes a run where it looked (docs/cli.md)."""

from __future__ import annotations

from pathlib import Path

import pytest
from conftest import panc_here, run_main

# Every command that reads runs, with the arguments it needs besides --results-dir.
READERS = (
    ("query", "runs"),
    ("query", "cases"),
    ("query", "metrics"),
    ("query", "study"),
    ("query", "signal", "--case", "nominal-plain-ctc", "--signal", "e"),
    ("query", "diff", "latest", "latest"),
    ("claims",),
    ("report", "--out", "reports/x"),
    ("plot", "--case", "nominal-plain-ctc", "--signal", "e", "--out", "reports/e.png"),
    ("export", "--case", "nominal-plain-ctc", "--out", "reports/e.csv"),
)


def test_every_reading_command_refuses_a_folder_that_does_not_exist(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "results").mkdir()
    monkeypatch.chdir(tmp_path)
    for command in READERS:
        assert run_main([*command, "--results-dir", "resluts"], monkeypatch) == 2, command
        said = capsys.readouterr()
        assert said.out == "", command
        message = " ".join(said.err.split())
        assert message.startswith("resluts: no such folder, so no runs yet;"), (command, message)
        assert "did you mean results?" in message, command
        assert "`panc run experiments.yaml --results-dir resluts`" in message, command
    assert sorted(path.name for path in tmp_path.iterdir()) == ["results"]  # nothing written


def test_the_advice_for_no_runs_writes_a_run_where_it_looked(tmp_path: Path) -> None:
    (tmp_path / "empty").mkdir()
    for folder, first in (
        (tmp_path / "empty", f"{tmp_path / 'empty'}: no runs yet;"),
        (Path("/no/such/dir"), "/no/such/dir: no such folder, so no runs yet;"),
    ):
        done = panc_here("claims", "--results-dir", str(folder), cwd=tmp_path)
        message = " ".join(done.stderr.split())
        assert done.returncode == 2, done.stderr
        assert message.startswith(first), message
        assert message.endswith(
            f"write one there with `panc run experiments.yaml --results-dir {folder}`"
        ), message
        assert "did you mean" not in message  # nothing beside either is close
    done = panc_here("query", "runs", "--results-dir", "resluts", cwd=tmp_path)
    assert done.returncode == 2 and done.stdout == ""
    assert "resluts: no such folder" in done.stderr and "Traceback" not in done.stderr


def test_a_file_given_as_the_folder_is_refused_and_a_path_needs_no_folder(
    short_run: Path, tmp_path: Path
) -> None:
    done = panc_here("query", "runs", "--results-dir", str(short_run))
    assert done.returncode == 2
    assert f"{short_run}: not a folder" in " ".join(done.stderr.split())
    # a run named by its path is read whatever --results-dir says, as before
    done = panc_here("query", "cases", str(short_run), "--results-dir", str(tmp_path / "no"))
    assert done.returncode == 0, done.stderr
    assert "nominal-plain-ctc" in done.stdout
