"""`panc ARGS` through the console entry point in the test's own process (conftest's
`run_main`): the command's parsing, output and error handling, without the start of a
second interpreter. Its result is named as a process's is (`returncode`, `stdout`,
`stderr`), so a test reads the same either way. A module takes the fixture `panc` with
`from entry import panc_fixture`."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import NamedTuple

import pytest
from conftest import run_main


class Done(NamedTuple):
    """What a command gave: its exit code and its output."""

    returncode: int
    stdout: str
    stderr: str


Panc = Callable[..., Done]  # panc(*ARGS, cwd=None): `panc ARGS`, run in folder `cwd`


@pytest.fixture(name="panc")
def panc_fixture(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> Panc:
    """`panc(*ARGS, cwd=FOLDER)`: `panc ARGS` in this process, in FOLDER if given."""

    def command(*args: str | Path, cwd: Path | None = None) -> Done:
        capsys.readouterr()  # only this command's output
        with monkeypatch.context() as local:
            if cwd is not None:
                local.chdir(cwd)
            code = run_main([str(arg) for arg in args], local)
        out, err = capsys.readouterr()
        return Done(code, out, err)

    return command
