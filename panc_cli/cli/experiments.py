"""The commands on an experiment file: `panc run` and `panc validate` (docs/cli.md)."""

from __future__ import annotations

import fnmatch
import re
import shlex
import textwrap
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from panc_cli.cli.app import EXIT_NOT_OK, Refused, ResultsDir, app, stderr
from panc_cli.interrupts import EXIT_INTERRUPTED
from panc_cli.machine import available_cores
from panc_cli.signals import BY_NAME
from panc_cli.vocabulary import did_you_mean, plural

# The config (pydantic), the store (h5py) and the engine (numba) are imported in the
# commands that use them: `panc --help` and `--version` load none of them.
if TYPE_CHECKING:
    from panc_cli.config import Case, Experiment


def load_experiment(path: Path, sets: Sequence[str], sweeps: Sequence[str]) -> Experiment:
    """The experiment file read, validated and expanded (`config.load_experiment`), the
    config and pydantic imported on the first call; run and validate both read it here."""
    from panc_cli import config

    return config.load_experiment(path, sets, sweeps)


Sets = Annotated[
    list[str] | None,
    typer.Option(
        "--set",
        metavar="PATH=VALUE",
        help="Set a key of the file, a YAML value at a dotted path, e.g. "
        "controllers.tnc.Ks=[25,12] (repeatable); recorded with the run.",
    ),
]
Sweeps = Annotated[
    list[str] | None,
    typer.Option(
        "--sweep",
        metavar="PATH=V1,V2,...",
        help="Sweep a parameter, as study.sweep in the file: YAML values split at the "
        "commas outside brackets, e.g. controllers.tnc.Ks=[20,12],[30,12] (repeatable: a "
        "full factorial); recorded with the run as the --set that sweeps it.",
    ),
]


@app.command()
def run(
    experiments: Annotated[
        Path, typer.Argument(metavar="EXPERIMENTS.yaml", help="The experiment file (YAML).")
    ],
    results_dir: ResultsDir = Path("results"),
    only: Annotated[
        list[str] | None,
        typer.Option(
            "--only",
            metavar="GLOB",
            help="Run only the cases whose id matches this glob (repeatable).",
        ),
    ] = None,
    resume: Annotated[
        str | None,
        typer.Option(
            "--resume", metavar="RUN", help="Finish an interrupted run (a path or run id)."
        ),
    ] = None,
    jobs: Annotated[
        int | None,
        typer.Option(
            "--jobs", min=1, metavar="N", help="Threads to simulate on (default: every core)."
        ),
    ] = None,
    sets: Sets = None,
    sweeps: Sweeps = None,
    name: Annotated[
        str | None,
        typer.Option(
            "--name",
            metavar="NAME",
            help="The run's name in its id (default: the experiment's; with --only, "
            "followed by -only-<globs>).",
        ),
    ] = None,
    executor: Annotated[
        str,
        typer.Option(
            "--executor",
            metavar="local|dask",
            help="Where the batches run: local (this process's threads) or dask (a Dask "
            "cluster: --scheduler, --scheduler-file, or else one started on this machine).",
        ),
    ] = "local",
    scheduler: Annotated[
        str | None,
        typer.Option(
            "--scheduler",
            metavar="ADDRESS",
            help="With --executor dask: the scheduler's address, e.g. tcp://10.0.0.5:8786.",
        ),
    ] = None,
    scheduler_file: Annotated[
        Path | None,
        typer.Option(
            "--scheduler-file",
            metavar="PATH",
            help="With --executor dask: the file that dask scheduler --scheduler-file wrote.",
        ),
    ] = None,
) -> None:
    """Validate, expand and simulate every case; write results/<run_id>.h5.

    Example: panc run experiments.yaml --only 'disturbed-*'

    A study over two gains:
    panc run experiments.yaml --sweep 'controllers.tnc.Ks=[20,12],[30,12]'

    On a Dask cluster:
    panc run experiments.yaml --executor dask --scheduler tcp://host:8786
    """
    from panc_cli.executors import DaskExecutor, LocalExecutor

    if name is not None and not re.fullmatch(r"[A-Za-z0-9_.-]+", name):
        raise Refused(f"--name {name}: use only letters, digits, _, . and -")
    if executor not in ("local", "dask"):
        raise Refused(f"--executor {executor}: choose local or dask")
    if executor == "local" and (scheduler is not None or scheduler_file is not None):
        given = "--scheduler" if scheduler is not None else "--scheduler-file"
        raise Refused(f"{given} needs --executor dask")
    chosen = (
        LocalExecutor(jobs)
        if executor == "local"
        else DaskExecutor(scheduler, scheduler_file, workers=jobs)
    )
    experiment = load_experiment(experiments, sets or (), sweeps or ())
    cases = list(experiment.cases)
    if only:
        cases = [c for c in cases if any(fnmatch.fnmatchcase(c.case_id, g) for g in only)]
        if not cases:
            ids = ", ".join(c.case_id for c in experiment.cases)
            raise Refused(f"--only {' '.join(only)}: no case matches; the cases are: {ids}")
    # After the checks: a refused file or option is told without loading numba.
    from panc_cli.runner import RunInterrupted, run_experiment
    from panc_cli.store import WriteFault, resume_command

    try:
        outcome = run_experiment(
            experiment,
            cases,
            results_dir,
            resume=resume,
            console=stderr,
            jobs=jobs,
            selection=only or (),
            run_name=name,
            executor=chosen,
        )
    except (RunInterrupted, WriteFault) as stop:
        options = [f"--jobs {jobs}"] if jobs is not None else []
        options += [f"--executor {executor}"] if executor != "local" else []
        options += [f"--scheduler {shlex.quote(scheduler)}"] if scheduler is not None else []
        if scheduler_file is not None:
            options += [f"--scheduler-file {shlex.quote(str(scheduler_file))}"]
        # the sweeps among the sets, as the run records them
        command = resume_command(str(experiments), only or (), experiment.sets, stop.path, options)
        if isinstance(stop, RunInterrupted) and stop.cause is None:
            stderr.print(f"[yellow]interrupted[/]; finished cases are kept in {stop.path}")
            stderr.print(f"resume with: {command}", markup=False)
            raise typer.Exit(EXIT_INTERRUPTED) from None
        if isinstance(stop, RunInterrupted):  # the run could not go on (a lost scheduler)
            stderr.print(
                f"panc: {stop.cause}; finished cases are kept in {stop.path}", markup=False
            )
            stderr.print(f"resume with: {command}", markup=False)
            raise typer.Exit(EXIT_NOT_OK) from None
        stderr.print(f"panc run: {stop}", markup=False)
        if not stop.kept:
            stderr.print("nothing was written; run it again once that is fixed", markup=False)
        else:
            stderr.print(
                f"its finished cases are kept in {stop.path}; once that is fixed,", markup=False
            )
            stderr.print(f"resume with: {command}", markup=False)
        raise typer.Exit(EXIT_NOT_OK) from None
    for case_id, status, message in outcome.not_ok:
        stderr.print(f"[red]{case_id}: {status}[/]: {message}")
    typer.echo(str(outcome.path))
    if outcome.not_ok:
        raise typer.Exit(EXIT_NOT_OK)


@app.command()
def validate(
    experiments: Annotated[
        Path, typer.Argument(metavar="EXPERIMENTS.yaml", help="The experiment file (YAML).")
    ],
    show: Annotated[
        str | None,
        typer.Option("--show", metavar="CASE", help="Print this case's resolved parameters."),
    ] = None,
    changes: Annotated[
        bool,
        typer.Option("--changes", help="Print, per case, every value not at the paper's."),
    ] = False,
    sets: Sets = None,
    sweeps: Sweeps = None,
) -> None:
    """Validate the experiment file and print a table of its expanded cases; run nothing.

    Example: panc validate experiments.yaml --changes
    """
    import yaml

    from panc_cli.config import change_text, changes_from_defaults

    experiment = load_experiment(experiments, sets or (), sweeps or ())
    by_id = {case.case_id: case for case in experiment.cases}
    if show is not None:
        if show not in by_id:
            hint = did_you_mean(show, list(by_id), cutoff=0.5)
            hint = hint + " " if hint else ""
            raise Refused(f"--show {show}: no such case; {hint}cases: {', '.join(by_id)}")
        case = by_id[show]
        typer.echo(f"# {case.case_id}: {case.label}")
        resolved = case.parameters.model_dump(mode="json")
        # PyYAML's width is a preference it passes by the indent and a word: 68 keeps
        # the paper's parameters within 80 columns.
        shown = yaml.safe_dump(resolved, sort_keys=False, default_flow_style=None, width=68)
        typer.echo(shown, nl=False)
        return
    if changes:
        for case in experiment.cases:
            differ = changes_from_defaults(case)
            typer.echo(f"{case.case_id}: {plural(len(differ), 'change')} from the paper")
            for path, (paper, value) in differ.items():
                typer.echo(f"  {change_text(path, paper, value)}")
        return
    if experiment.study is not None:
        _describe_study(experiment)
        return
    typer.echo(f"{experiment.source}: {plural(len(experiment.cases), 'case')}")
    _print_cases(
        [case.case_id for case in experiment.cases],
        experiment.cases,
        {"sha256": [case.config_sha256()[:12] for case in experiment.cases]},
    )


def _print_cases(ids: Sequence[str], cases: Sequence[Case], more: dict[str, list[str]]) -> None:
    """A table of `cases` on stdout, fitted to the terminal: each one's id (of `ids`),
    label, time step `dt` and duration `T` (s), then the columns of `more`."""
    from rich.console import Console

    from panc_cli.query.formats import Table
    from panc_cli.query.layout import to_rich

    table = Table(["case_id", "label", "dt", "T", *more], units={"dt": "s", "T": "s"})
    for k, (case_id, case) in enumerate(zip(ids, cases)):
        simulation = case.parameters.simulation
        row = [case_id, case.label, simulation.dt, simulation.duration]
        table.rows.append(row + [values[k] for values in more.values()])
    Console().print(to_rich(table), markup=False)


# For `panc validate`'s estimate of a study: robot-steps a second on one core for the
# costliest case (TNC with the KNC neural term), as the benchmark measured it (README),
# and the bytes a case group takes beside its signals (attributes, scales, metrics).
ESTIMATE_RATE = 0.25e6
CASE_OVERHEAD_BYTES = 30_000


def _describe_study(experiment: Experiment) -> None:
    """A study's size before it runs: worlds, cases, robot-steps, an estimate of the time
    on this machine's cores and of the results file's size, and the file's cases."""
    from panc_cli.config import ROW_BYTES
    from panc_cli.study.expand import WorldCase

    assert experiment.study is not None
    study = experiment.study
    cases = experiment.cases
    worlds = len({case.world.index for case in cases if isinstance(case, WorldCase)})
    first = [c for c in cases if isinstance(c, WorldCase) and c.world.index == 0]
    steps = sum(case.parameters.simulation.steps for case in cases)
    stored = sum(
        case.parameters.simulation.rows
        * (1 + sum(len(BY_NAME[name].components) for name in case.world.store))
        * 8
        + CASE_OVERHEAD_BYTES
        for case in cases
        if isinstance(case, WorldCase)
    )
    rows = max(case.parameters.simulation.rows for case in cases)
    cores = available_cores()
    seconds = steps / (ESTIMATE_RATE * cores)
    _echo_wrapped(
        f"{experiment.source}: a study of {plural(worlds, 'world')} "
        f"({plural(study.points, 'sweep point')} x {plural(study.samples, 'sample')}), "
        f"{plural(len(first), 'case')} in each: {plural(len(cases), 'run')}"
    )
    for path, values in study.sweep.items():
        typer.echo(f"  swept: {path}: {plural(len(values), 'value')}")
    for path, draw in study.vary.items():
        law = next(name for name, value in draw if value is not None)
        typer.echo(f"  drawn: {path}: {law}")
    typer.echo(f"  seed {study.seed}; signals kept: {', '.join(first[0].world.store) or 'none'}")
    _echo_wrapped(
        f"  {steps:,} robot-steps: about {_duration(seconds)} on {plural(cores, 'core')} "
        f"(at {ESTIMATE_RATE / 1e6:g} M robot-steps/s a core); results about "
        f"{stored / 1e9:.2g} GB"
    )
    _echo_wrapped(
        f"  memory: up to {rows:,} recorded rows a case ({rows * ROW_BYTES / 1e6:.3g} MB "
        "while its batch runs)"
    )
    _print_cases([case.world.case for case in first], first, {})


def _echo_wrapped(text: str) -> None:
    """A line of prose on stdout, wrapped to 79 columns, later lines indented."""
    typer.echo(textwrap.fill(text, 79, subsequent_indent="  ", break_on_hyphens=False))


def _duration(seconds: float) -> str:
    """A time to wait, in the unit that reads best: `40 s`, `12 min`, `3.5 h`."""
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"
