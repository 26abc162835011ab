"""The one output function of the reading commands: a table, csv or json (docs/cli.md).

A command returns an `Output`; `output_options` checks its `--format` and prints it.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import typer
from rich.console import Console, RenderableType

from panc_cli.query import formats


@dataclass(frozen=True)
class Output:
    """What a reading command prints on stdout: `table` as csv, as json (its records) and
    drawn for the terminal, unless `records` (for json) or `shown` (what the terminal
    draws, in order) say otherwise."""

    table: formats.Table
    records: Any = None
    shown: Sequence[RenderableType] = ()


def output_options(
    allowed: Sequence[str] = formats.FORMATS,
) -> Callable[[Callable[..., Output]], Callable[..., None]]:
    """A reading command, whose `fmt` (its `--format`) is refused unless one of `allowed`
    before anything is read, and whose `Output` `_output` prints in that format."""

    def decorate(command: Callable[..., Output]) -> Callable[..., None]:
        @functools.wraps(command)
        def checked(**options: Any) -> None:
            fmt = formats.check_format(options["fmt"], allowed)
            _output(command(**options), fmt)

        return checked

    return decorate


def _output(output: Output, fmt: str) -> None:
    """`output` on stdout in `fmt`: csv and json as plain text, `table` through rich."""
    if fmt == "json":
        records = output.table if output.records is None else output.records
        typer.echo(formats.to_json(records), nl=False)
    elif fmt == "csv":
        typer.echo(formats.to_csv(output.table), nl=False)
    else:
        from panc_cli.query import layout  # here: it loads the claims (numpy), --help must not

        stdout = Console()
        for shown in output.shown or (layout.to_rich(output.table),):
            stdout.print(shown, markup=False)
