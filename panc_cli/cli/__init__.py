"""The command line: a thin typer layer over the library (docs/cli.md).

Progress and messages go to stderr; data and written paths to stdout, the path last.
Exit codes: 0 done, 1 a case did not end ok, 2 input refused, 3 internal error,
130 interrupted.

`app` (cli/app.py) is the typer app; the commands are in `experiments` (run, validate)
and `reading` (query, claims, export, report, plot), which print their tables through
`output`. `main` runs the app and turns library errors into exit codes in one place.
"""

from __future__ import annotations

import atexit
import gc
import sys
import traceback

import typer

from panc_cli import interrupts
from panc_cli.cli import experiments, reading  # noqa: F401 - they add their commands to `app`
from panc_cli.cli.app import (
    EXIT_INTERNAL,
    EXIT_NOT_OK,
    EXIT_OK,
    EXIT_REFUSED,
    Refused,
    debugging,
    stderr,
)
from panc_cli.cli.app import app as typer_app  # `panc_cli.cli.app` stays the module
from panc_cli.errors import ClusterRefused, ConfigError, ResultsError, WorkerError
from panc_cli.interrupts import EXIT_INTERRUPTED
from panc_cli.outputs import OutputError


def main() -> None:
    """Entry point: run the app, mapping library errors to exit codes in one place."""
    # Python's last collection at exit walks numba's compiled objects for seconds (a run,
    # or its stop on Ctrl-C, would end that much later); an atexit hook runs before it,
    # and the operating system frees what it leaves at once.
    atexit.register(gc.freeze)
    with interrupts.handled():
        _main()


def _main() -> None:
    try:
        # Without standalone mode, typer returns the code of a `typer.Exit` instead of raising.
        code = typer_app(standalone_mode=False)
        # typer ends a KeyboardInterrupt with exit 130 and no word; and a signal's can land
        # where Python ignores it (a weakref callback, a __del__), the command going on.
        if interrupts.received() and not interrupts.stopped():
            raise KeyboardInterrupt
    except (ConfigError, ResultsError, Refused, ClusterRefused) as error:
        stderr.print(str(error), markup=False)
        sys.exit(EXIT_REFUSED)
    except WorkerError as error:  # the cluster's environment, not the input: exit 3
        stderr.print(f"panc: {error}", markup=False)
        sys.exit(EXIT_INTERNAL)
    except OutputError as error:  # a full disk, a file-size limit: not written, exit 1
        stderr.print(str(error), markup=False)
        sys.exit(EXIT_NOT_OK)
    except typer.Exit as done:
        sys.exit(done.exit_code)
    except (typer.Abort, KeyboardInterrupt):  # Ctrl-C or SIGTERM (interrupts.py)
        stderr.print("aborted")
        sys.exit(EXIT_INTERRUPTED)
    except typer.TyperException as error:  # the command line itself: unknown option, ...
        show = getattr(error, "show", None)
        if show is None:
            stderr.print(f"Error: {error.format_message()}", markup=False)
        else:
            show()
        sys.exit(EXIT_REFUSED)
    except Exception as error:  # the one place an unexpected error becomes exit 3
        if debugging["on"]:
            traceback.print_exc()
        stderr.print(
            f"panc: internal error: {type(error).__name__}: {error} (run with --debug for the "
            "traceback)",
            markup=False,
        )
        sys.exit(EXIT_INTERNAL)
    sys.exit(code if isinstance(code, int) else EXIT_OK)
