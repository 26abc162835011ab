"""The refusals that reach the command line from below it, declared here, where importing
them loads nothing: `panc --version` and `--help` import `cli/__init__`, which catches them.

`ConfigError` is re-exported by `panc_cli.config`, `ResultsError` by `panc_cli.store`.
"""

from __future__ import annotations


class ConfigError(Exception):
    """The experiment file was refused. `problems` holds one line per problem."""

    def __init__(self, source: str, problems: list[str]) -> None:
        self.source = source
        self.problems = problems
        super().__init__(f"{source}: " + "; ".join(problems))

    def __str__(self) -> str:
        count = len(self.problems)
        head = f"{self.source}: {count} problem{'s' if count > 1 else ''}"
        return "\n".join([head, *(f"  {p}" for p in self.problems)])


class ResultsError(Exception):
    """A results file or run that cannot be used; the message says why."""
