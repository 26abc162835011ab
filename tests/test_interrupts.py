"""Signals to the commands that do not poll (issue 28, 9b): Ctrl-C and SIGTERM end them
with exit 130 and `aborted`, wherever the signal's handler runs.

Each test runs the real command in a process of its own that sends itself a real signal
at a chosen moment of its work (`SIGNAL_AT`): while its table is made (`formats.to_csv`),
there or inside a weakref callback, where Python ignores a KeyboardInterrupt. `panc run`
is tested by test_reliability_crash.py (local) and test_dask.py.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from panc_cli import interrupts

SIGNAL_AT = """
import signal, sys, weakref
import panc_cli.query.formats as formats
from panc_cli.cli import main

where, signum = sys.argv[1], signal.Signals[sys.argv[2]]
to_csv = formats.to_csv
class Dropped:
    pass
def signalled(*args, **kwargs):
    if where == "callback":
        dropped = Dropped()
        ref = weakref.ref(dropped, lambda _: signal.raise_signal(signum))
        del dropped  # the callback runs here, and the handler inside it
    else:
        signal.raise_signal(signum)
    return to_csv(*args, **kwargs)
formats.to_csv = signalled
sys.argv = ["panc", *sys.argv[3:]]
main()
"""


def commands(results: Path, out: Path) -> dict[str, list[str]]:
    return {
        "query": ["query", "metrics", str(results), "--format", "csv"],
        "export": ["export", str(results), "--case", "disturbed-neural-tnc", "--out", str(out)],
    }


@pytest.mark.parametrize("signum", ["SIGTERM", "SIGINT"])
@pytest.mark.parametrize("where", ["work", "callback"])
@pytest.mark.parametrize("command", ["query", "export"])
def test_a_signal_aborts_a_command_with_exit_130(
    short_run: Path, tmp_path: Path, command: str, where: str, signum: str
) -> None:
    out = tmp_path / "dnt.csv"
    done = subprocess.run(
        [sys.executable, "-c", SIGNAL_AT, where, signum, *commands(short_run, out)[command]],
        capture_output=True, text=True, timeout=120, check=False,
    )  # fmt: skip
    assert done.returncode == 130, done.stderr
    assert done.stderr.strip().splitlines()[-1] == "aborted"
    assert "Traceback" not in done.stderr and "Exception ignored" not in done.stderr
    if where == "work":  # stopped before its output
        assert done.stdout == "" and not out.exists()


def test_after_a_run_stopped_a_signal_is_counted_and_raises_only_where_cuttable() -> None:
    """A second Ctrl-C that comes once the run's stop is handled (its file closed, the
    Dask cluster already let go) must not cut the message saying how to resume."""
    with interrupts.handled():
        with pytest.raises(interrupts.Interrupted), interrupts.polled():
            os.kill(os.getpid(), signal.SIGINT)
            interrupts.check()
        assert interrupts.stopped()
        os.kill(os.getpid(), signal.SIGINT)  # counted, not raised
        assert interrupts.received() == 2
        with pytest.raises(KeyboardInterrupt), interrupts.cuttable():
            os.kill(os.getpid(), signal.SIGINT)
            for _ in range(1000):  # the handler runs between two bytecodes
                pass
        assert interrupts.received() == 3
    # outside `handled()` the block's signals are gone with it: a run in the same process
    # after it (a library call) would otherwise stop at its first check
    assert interrupts.received() == 0 and not interrupts.stopped()
    interrupts.check()
