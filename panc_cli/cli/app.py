"""The typer app: its global options, the message console, exit codes and refusals.

Also the options that commands of both kinds share (`--results-dir`).
"""

from __future__ import annotations

import inspect
import re
from pathlib import Path
from typing import Annotated, Any

import typer
import typer.core
from rich.console import Console

from panc_cli import __version__

EXIT_OK, EXIT_NOT_OK, EXIT_REFUSED, EXIT_INTERNAL = 0, 1, 2, 3


def _tidy_help(command: Any, ctx: typer.Context) -> None:
    """`command`'s help (and, for a group, its commands') as a terminal should show it.

    typer's rich help gives every option a type, a plain flag's `<bool>` too (its plain
    help does not): a flag's empty metavar shows none. And rich markup mode keeps a
    docstring's single newlines, which break sentences wherever the source did: the lines
    of a paragraph are joined, rich wrapping them at the terminal's width, except a line
    that is a command (`panc ...`), kept on a line of its own.
    """
    for param in command.get_params(ctx):  # the help option is made here, then kept
        if isinstance(param, typer.core.TyperOption) and param.is_flag and param.metavar is None:
            param.metavar = ""
    if command.help:
        text = inspect.cleandoc(command.help)
        command.help = re.sub(r"(?<=\S)\n(?=\S)(?!panc )", " ", text)
    for sub in getattr(command, "commands", {}).values():
        _tidy_help(sub, ctx)


class _Commands(typer.core.TyperGroup):
    """The commands, whose Ctrl-C reaches `main` (typer would make it a silent exit 130),
    and whose help is tidied for the terminal (`_tidy_help`) before it is shown."""

    def invoke(self, ctx: typer.Context) -> object:
        try:
            return super().invoke(ctx)
        except KeyboardInterrupt:
            raise typer.Abort() from None

    def format_help(self, ctx: typer.Context, formatter: Any) -> None:
        _tidy_help(self, ctx)
        super().format_help(ctx, formatter)

    def get_command(self, ctx: typer.Context, name: str) -> Any:
        command = super().get_command(ctx, name)
        if command is not None:
            _tidy_help(command, ctx)
        return command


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
