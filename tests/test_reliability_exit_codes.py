"""Exit codes of docs/cli.md (issue: reliability 9), three ways: typer's CliRunner on the app,
`main()` in this process (where library errors become codes), and a real subprocess.

Under CliRunner a refusal surfaces as the library's exception, since `main()` maps it
to exit 2; the other two ways see the code itself.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
from conftest import PAPER, panc_process, run_main, short_text
from typer.testing import CliRunner

from panc_cli.cli import main
from panc_cli.cli.app import Refused, app
from panc_cli.config import ConfigError
from panc_cli.store import ResultsError

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"


@pytest.fixture(scope="module")
def folder(tmp_path_factory: pytest.TempPathFactory, short_run: Path) -> Path:
    """A working folder: experiment files, and a results directory with one finished run."""
    here = tmp_path_factory.mktemp("exit")
    (here / "short.yaml").write_text(short_text(0.2))
    (here / "bad.yaml").write_text(PAPER.read_text().replace("k1: 1.0", "k1: -1.0"))
    (here / "results").mkdir()
    (here / "results" / short_run.name).write_bytes(short_run.read_bytes())
    (here / "foreign.h5").write_bytes(b"\x89HDF\r\n\x1a\n" + b"\0" * 100)
    return here


# name: (arguments, exit code, the exception CliRunner sees when main() maps it)
CASES: dict[str, tuple[list[str], int, type[Exception] | None]] = {
    "run ok": (["run", "short.yaml", "--results-dir", "out"], 0, None),
    "validate ok": (["validate", "short.yaml"], 0, None),
    "help": (["run", "--help"], 0, None),
    "query ok": (["query", "runs", "--results-dir", "results"], 0, None),
    "a case diverged": (
        ["run", str(EXAMPLES / "diverged-bound.yaml"), "--results-dir", "out"],
        1,
        None,
    ),
    "a case singular": (
        ["run", str(EXAMPLES / "singular-stop.yaml"), "--results-dir", "out"],
        1,
        None,
    ),
    "missing file": (["run", "missing.yaml"], 2, ConfigError),
    "validation failed": (["run", "bad.yaml"], 2, ConfigError),
    "validate refuses": (["validate", "bad.yaml"], 2, ConfigError),
    "no case matches --only": (["run", "short.yaml", "--only", "circle-*"], 2, Refused),
    "unknown run": (["query", "cases", "nosuchrun", "--results-dir", "results"], 2, ResultsError),
    "foreign results file": (["query", "cases", "foreign.h5"], 2, ResultsError),
    "resume of a finished run": (
        ["run", "short.yaml", "--results-dir", "results", "--resume", "latest"],
        2,
        ResultsError,
    ),
    "unknown option": (["run", "short.yaml", "--bogus"], 2, None),
    "missing argument": (["run"], 2, None),
    "unknown command": (["rn", "short.yaml"], 2, None),
}


@pytest.mark.parametrize("name", list(CASES))
def test_exit_code_through_cli_runner(
    name: str, folder: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    args, code, mapped = CASES[name]
    monkeypatch.chdir(folder)
    before = sorted(folder.rglob("*"))
    result = CliRunner().invoke(app, args)
    if mapped is None:
        assert result.exit_code == code, (result.output, result.exception)
    else:
        assert isinstance(result.exception, mapped), result.exception
    if code == 2:
        assert sorted(folder.rglob("*")) == before  # a refusal writes nothing


@pytest.mark.parametrize("name", list(CASES))
def test_exit_code_through_main(
    name: str, folder: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    args, code, _ = CASES[name]
    monkeypatch.chdir(folder)
    monkeypatch.setattr(sys, "argv", ["panc", *args])
    with pytest.raises(SystemExit) as exit_:
        main()
    assert exit_.value.code == code
    assert "Traceback" not in capsys.readouterr().err


SUBPROCESS = ["run ok", "a case diverged", "validation failed", "unknown run", "unknown option"]


@pytest.mark.parametrize("name", SUBPROCESS)
def test_exit_code_of_the_real_command(name: str, folder: Path) -> None:
    args, code, _ = CASES[name]
    done = panc_process(*args, cwd=folder)
    assert done.returncode == code, done.stderr
    assert "Traceback" not in done.stderr
    if code in (0, 1) and args[0] == "run":  # the path written is the last line of stdout
        assert Path(folder, done.stdout.strip().splitlines()[-1]).is_file()
    if code == 2:
        assert done.stdout == ""


@pytest.mark.parametrize("debug", [False, True])
def test_an_internal_error_is_exit_3_with_one_line(
    folder: Path,
    debug: bool,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    import panc_cli.cli.experiments as experiments

    def broken(*args: object, **kwargs: object) -> None:
        raise ZeroDivisionError("a bug")

    monkeypatch.setattr(experiments, "load_experiment", broken)
    monkeypatch.chdir(folder)
    args = ["--debug", "validate", "short.yaml"] if debug else ["validate", "short.yaml"]
    assert run_main(args, monkeypatch) == 3
    err = capsys.readouterr().err
    assert "panc: internal error: ZeroDivisionError: a bug" in " ".join(err.split())
    assert ("Traceback" in err) == debug


def test_interrupted_is_exit_130_through_every_way(
    folder: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import panc_cli.runner as runner
    from panc_cli.runner import RunInterrupted

    def interrupted(*args: object, **kwargs: object) -> None:
        raise RunInterrupted(folder / "x.h5.partial")

    monkeypatch.chdir(folder)
    monkeypatch.setattr(runner, "run_experiment", interrupted)
    result = CliRunner().invoke(app, ["run", "short.yaml"])
    assert result.exit_code == 130
    monkeypatch.setattr(sys, "argv", ["panc", "run", "short.yaml"])
    with pytest.raises(SystemExit) as exit_:
        main()
    assert exit_.value.code == 130
