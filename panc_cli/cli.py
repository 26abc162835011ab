"""The command line: a thin typer layer over the library (spec: cli.md).

Progress and messages go to stderr; data and written paths to stdout, the path last.
Exit codes: 0 done, 1 a case did not end ok, 2 input refused, 3 internal error.
"""

from __future__ import annotations

import fnmatch
import sys
import traceback
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console

from panc_cli.config import ConfigError, load_experiment
from panc_cli.runner import RunInterrupted, run_experiment
from panc_cli.store import ResultsError

EXIT_OK, EXIT_NOT_OK, EXIT_REFUSED, EXIT_INTERNAL = 0, 1, 2, 3

app = typer.Typer(
    help="Reproduce and extend the PANC paper: simulate, store, report and query.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
stderr = Console(stderr=True, highlight=False)
_debug = {"on": False}


class Refused(Exception):
    """The input was refused (exit 2); the message says what and how to fix it."""


@app.callback()
def _options(
    debug: Annotated[
        bool, typer.Option("--debug", help="Show the traceback of an internal error.")
    ] = False,
) -> None:
    _debug["on"] = debug


ResultsDir = Annotated[
    Path, typer.Option("--results-dir", help="Where the results files are.", show_default=True)
]


@app.command()
def run(
    experiments: Annotated[Path, typer.Argument(help="The experiment file (YAML).")],
    results_dir: ResultsDir = Path("results"),
    only: Annotated[
        list[str] | None,
        typer.Option("--only", help="Run only the cases whose id matches this glob (repeatable)."),
    ] = None,
    resume: Annotated[
        str | None,
        typer.Option("--resume", help="Finish an interrupted run (a path or run id)."),
    ] = None,
) -> None:
    """Validate, expand and simulate every case; write results/<run_id>.h5.

    Example: panc run experiments.yaml --only 'disturbed-*'
    """
    experiment = load_experiment(experiments)
    cases = list(experiment.cases)
    if only:
        cases = [c for c in cases if any(fnmatch.fnmatchcase(c.case_id, g) for g in only)]
        if not cases:
            ids = ", ".join(c.case_id for c in experiment.cases)
            raise Refused(f"--only {' '.join(only)}: no case matches; the cases are: {ids}")
    try:
        outcome = run_experiment(experiment, cases, results_dir, resume=resume, console=stderr)
    except RunInterrupted as stop:
        stderr.print(f"[yellow]interrupted[/]; finished cases are kept in {stop.path}")
        stderr.print(f"resume with: panc run {experiments} --resume {stop.path}")
        raise typer.Exit(130) from None
    failed = [r for r in outcome.results if r.status != "ok"]
    for result in failed:
        stderr.print(f"[red]{result.case.case_id}: {result.status}[/]: {result.message}")
    typer.echo(str(outcome.path))
    if failed:
        raise typer.Exit(EXIT_NOT_OK)


@app.command()
def validate(
    experiments: Annotated[Path, typer.Argument(help="The experiment file (YAML).")],
) -> None:
    """Validate the experiment file and print its expanded cases; run nothing.

    Example: panc validate experiments.yaml
    """
    experiment = load_experiment(experiments)
    typer.echo(f"{experiment.source}: {len(experiment.cases)} cases")
    for case in experiment.cases:
        simulation = case.parameters.simulation
        typer.echo(
            f"{case.case_id}\t{case.label}\tdt={simulation.dt:g} s\t"
            f"T={simulation.duration:g} s\tsha256={case.config_sha256()[:12]}"
        )


def main() -> None:
    """Entry point: run the app, mapping library errors to exit codes in one place."""
    try:
        app(standalone_mode=False)
    except (ConfigError, ResultsError, Refused) as error:
        stderr.print(str(error), markup=False)
        sys.exit(EXIT_REFUSED)
    except typer.Exit as done:
        sys.exit(done.exit_code)
    except (typer.Abort, KeyboardInterrupt):
        stderr.print("aborted")
        sys.exit(130)
    except Exception as error:  # the one place an unexpected error becomes exit 3
        import click

        if isinstance(error, click.ClickException):
            error.show()
            sys.exit(EXIT_REFUSED)
        if _debug["on"]:
            traceback.print_exc()
        stderr.print(
            f"panc: internal error: {type(error).__name__}: {error} (run with --debug for the "
            "traceback)",
            markup=False,
        )
        sys.exit(EXIT_INTERNAL)
    sys.exit(EXIT_OK)
