"""The library's errors that `cli.main` turns into exit codes, declared here, where
importing them loads nothing: `panc --version` and `--help` import the module that
catches them, and so stay clear of pydantic, numpy and h5py.

`ConfigError` is re-exported by `panc_cli.config`, `ResultsError` by `panc_cli.store`,
`ClusterRefused` and `WorkerError` by `panc_cli.executors`.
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


class ClusterRefused(Exception):
    """The cluster cannot be used as asked (exit 2): Dask missing, no scheduler at the
    address or scheduler file, no worker, options that do not go together."""


class WorkerError(Exception):
    """A worker could not simulate a batch (exit 3): no panc or another version, or an
    error on the worker; the message names the worker where Dask tells which."""
