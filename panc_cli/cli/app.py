"""The typer app: its global options, the message console, exit codes and refusals.

Also the options that commands of both kinds share (`--results-dir`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
import typer.core
from rich.console import Console

from panc_cli import __version__

EXIT_OK, EXIT_NOT_OK, EXIT_REFUSED, EXIT_INTERNAL = 0, 1, 2, 3


class _Commands(typer.core.TyperGroup):
    """The commands, whose Ctrl-C reaches `main` (typer would make it a silent exit 130)."""

    def invoke(self, ctx: typer.Context) -> object:
        try:
            return super().invoke(ctx)
        except KeyboardInterrupt:
            raise typer.Abort() from None


app = typer.Typer(
    cls=_Commands,
    help="Reproduce and extend the PANC paper: simulate, store, report and query.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
)
stderr = Console(stderr=True, highlight=False, soft_wrap=True)  # messages stay greppable
debugging = {"on": False}


class Refused(Exception):
    """The input was refused (exit 2); the message says what and how to fix it."""


def _version(shown: bool) -> None:
    if shown:
        typer.echo(f"panc {__version__}")
        raise typer.Exit()


@app.callback()
def _options(
    debug: Annotated[
        bool, typer.Option("--debug", help="Show the traceback of an internal error.")
    ] = False,
    version: Annotated[
        bool,
        typer.Option(
            "--version", callback=_version, is_eager=True, help="Print panc's version and exit."
        ),
    ] = False,
) -> None:
    debugging["on"] = debug


ResultsDir = Annotated[
    Path,
    typer.Option(
        "--results-dir", metavar="DIR", help="Where the results files are.", show_default=True
    ),
]
