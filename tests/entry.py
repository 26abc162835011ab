"""`panc ARGS` through the console entry point in the test's own process (conftest's
`run_main`): the command's parsing, output and error handling, without the start of a
second interpreter. Its result is named as a process's is (`returncode`, `stdout`,
`stderr`), so a test reads the same either way; as in a process whose output is piped,
stdout and stderr are not terminals."""

from __future__ import annotations

import contextlib
import io
from pathlib import Path
from typing import NamedTuple

import pytest
from conftest import run_main


class Done(NamedTuple):
    """What a command gave: its exit code and its output."""

    returncode: int
    stdout: str
    stderr: str


def panc_here(*args: str | Path, cwd: Path | None = None) -> Done:
    """`panc ARGS` in this process, in folder `cwd` if given."""
    out, err = io.StringIO(), io.StringIO()
    with pytest.MonkeyPatch.context() as local:
        if cwd is not None:
            local.chdir(cwd)
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = run_main([str(arg) for arg in args], local)
    return Done(code, out.getvalue(), err.getvalue())
