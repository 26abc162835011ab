"""The command line: a thin typer layer over the library (docs/cli.md).

Progress and messages go to stderr; data and written paths to stdout, the path last.
Exit codes: 0 done, 1 a case did not end ok, 2 input refused, 3 internal error,
130 interrupted.
"""

from __future__ import annotations

import atexit
import fnmatch
import functools
import gc
import re
import shlex
import sys
import textwrap
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any

import typer
import typer.core
import yaml
from rich.console import Console, RenderableType
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from panc_cli import __version__, interrupts, query
from panc_cli.api import Run, open_store
from panc_cli.config import (
    ROW_BYTES,
    ConfigError,
    Experiment,
    change_text,
    changes_from_defaults,
    load_experiment,
)
from panc_cli.executors import ClusterRefused, DaskExecutor, LocalExecutor, WorkerError
from panc_cli.interrupts import EXIT_INTERRUPTED
from panc_cli.machine import available_cores
from panc_cli.outputs import OutputError, atomic_output
from panc_cli.signals import BY_NAME
from panc_cli.status import RunStatus
from panc_cli.store import ResultsError, WriteFault, make_folder, resume_command, run_form
from panc_cli.study.expand import WorldCase
from panc_cli.vocabulary import closest_first, did_you_mean, plural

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
_debug = {"on": False}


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
    _debug["on"] = debug


ResultsDir = Annotated[
    Path,
    typer.Option(
        "--results-dir", metavar="DIR", help="Where the results files are.", show_default=True
    ),
]


Sets = Annotated[
    list[str] | None,
    typer.Option(
        "--set",
        metavar="PATH=VALUE",
        help="Set a key of the file, a YAML value at a dotted path, e.g. "
        "controllers.tnc.Ks=[25,12] (repeatable); recorded with the run.",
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

    On a Dask cluster:
    panc run experiments.yaml --executor dask --scheduler tcp://host:8786
    """
    # Imported here: the engine loads numba, which only this command needs.
    from panc_cli.runner import RunInterrupted, run_experiment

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
    experiment = load_experiment(experiments, sets or ())
    cases = list(experiment.cases)
    if only:
        cases = [c for c in cases if any(fnmatch.fnmatchcase(c.case_id, g) for g in only)]
        if not cases:
            ids = ", ".join(c.case_id for c in experiment.cases)
            raise Refused(f"--only {' '.join(only)}: no case matches; the cases are: {ids}")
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
        command = resume_command(str(experiments), only or (), sets or (), stop.path, options)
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
) -> None:
    """Validate the experiment file and print its expanded cases; run nothing.

    Example: panc validate experiments.yaml --changes
    """
    experiment = load_experiment(experiments, sets or ())
    by_id = {case.case_id: case for case in experiment.cases}
    if show is not None:
        if show not in by_id:
            hint = did_you_mean(show, list(by_id), cutoff=0.5)
            hint = hint + " " if hint else ""
            raise Refused(f"--show {show}: no such case; {hint}cases: {', '.join(by_id)}")
        case = by_id[show]
        typer.echo(f"# {case.case_id}: {case.label}")
        resolved = case.parameters.model_dump(mode="json")
        typer.echo(yaml.safe_dump(resolved, sort_keys=False, default_flow_style=None), nl=False)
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
    for case in experiment.cases:
        simulation = case.parameters.simulation
        typer.echo(
            f"{case.case_id}\t{case.label}\tdt={simulation.dt:g} s\t"
            f"T={simulation.duration:g} s\tsha256={case.config_sha256()[:12]}"
        )


# For `panc validate`'s estimate of a study: robot-steps a second on one core for the
# costliest case (TNC with the KNC neural term), as the benchmark measured it (README),
# and the bytes a case group takes beside its signals (attributes, scales, metrics).
ESTIMATE_RATE = 0.25e6
CASE_OVERHEAD_BYTES = 30_000


def _describe_study(experiment: Experiment) -> None:
    """A study's size before it runs: worlds, cases, robot-steps, an estimate of the time
    on this machine's cores and of the results file's size, and the file's cases."""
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
    for case in first:
        simulation = case.parameters.simulation
        typer.echo(
            f"{case.world.case}\t{case.label}\tdt={simulation.dt:g} s\tT={simulation.duration:g} s"
        )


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


query_app = typer.Typer(
    help="Ask the results store questions: runs, cases, metrics, signals, and diffs of runs.",
    no_args_is_help=True,
)
app.add_typer(query_app, name="query")

RunArg = Annotated[
    str,
    typer.Argument(
        metavar="RUN",
        help="A results file's path, a run id, `latest` (the newest complete run of a whole "
        "experiment) or `latest:NAME` (the newest of that name).",
    ),
]
Where = Annotated[
    list[str] | None,
    typer.Option(
        "--where",
        metavar="KEY=GLOB",
        help="KEY=GLOB on case attributes (torque=tnc, 'scenario=dist*', knc=neural), or "
        "KEY<op>NUMBER with < <= > >= == != on a number ('robot.mass>25', 'sample<10', "
        "'rms_e_pos_tail<0.05'); repeatable, every one must hold.",
    ),
]
Format = Annotated[str, typer.Option("--format", metavar="FORMAT", help="table, csv or json.")]
Metrics = Annotated[
    list[str] | None,
    typer.Option(
        "--metric", "-m", metavar="GLOB", help="Only the metrics matching this glob (repeatable)."
    ),
]


@dataclass(frozen=True)
class Output:
    """What a reading command prints on stdout: `table` as csv, as json (its records) and
    drawn for the terminal, unless `records` (for json) or `shown` (what the terminal
    draws, in order) say otherwise."""

    table: query.Table
    records: Any = None
    shown: Sequence[RenderableType] = ()


def output_options(
    formats: Sequence[str] = query.FORMATS,
) -> Callable[[Callable[..., Output]], Callable[..., None]]:
    """A reading command, whose `fmt` (its `--format`) is refused unless one of `formats`
    before anything is read, and whose `Output` `_output` prints in that format."""

    def decorate(command: Callable[..., Output]) -> Callable[..., None]:
        @functools.wraps(command)
        def checked(**options: Any) -> None:
            fmt = query.check_format(options["fmt"], formats)
            _output(command(**options), fmt)

        return checked

    return decorate


def _output(output: Output, fmt: str) -> None:
    """`output` on stdout in `fmt`: csv and json as plain text, `table` through rich."""
    if fmt == "json":
        records = output.table if output.records is None else output.records
        typer.echo(query.to_json(records), nl=False)
    elif fmt == "csv":
        typer.echo(query.to_csv(output.table), nl=False)
    else:
        stdout = Console()
        for shown in output.shown or (query.to_rich(output.table),):
            stdout.print(shown, markup=False)


RUN_LINE = 80  # columns: the line naming the run read says its changes if they fit


def _read_run(run: str, results_dir: Path) -> Run:
    """The run that RUN names, named on stderr with the form that chose it (`latest`,
    `latest:NAME`, a file or an id), its status if not complete and its `--only` and
    `--set`: `run 20261217T101500Z-heavy30 (latest:heavy30), --set robot.mass=29.85`."""
    chosen = open_store(results_dir).run(run)
    form = {"path": "the file given", "id": "its id"}.get(run_form(run), run)
    status = chosen.attrs.get("status")
    line = f"run {chosen.id} ({form})" + ("" if status == RunStatus.COMPLETE else f", {status}")
    only = [f"--only {' '.join(chosen.selection)}"] if chosen.selection else []
    said = ", ".join([*only, *(f"--set {change}" for change in chosen.sets)])
    if said and len(line) + 2 + len(said) > RUN_LINE:
        counted = [plural(len(chosen.sets), "--set change")] if chosen.sets else []
        said = ", ".join([*only, *counted]) + " (panc query runs)"
    line += f", {said}" if said else ""
    stderr.print(line, markup=False)
    return chosen


def _none_match(where: list[str] | None, cases: list) -> None:
    if where and not cases:
        given = " ".join(f"--where {shlex.quote(item)}" for item in where)
        every = " (every one must hold)" if len(where) > 1 else ""
        stderr.print(f"no case matches {given}{every}", markup=False)


@query_app.command("runs")
@output_options()
def query_runs(results_dir: ResultsDir = Path("results"), fmt: Format = "table") -> Output:
    """The runs in the store (oldest first): id, name, status, cases, --only, --set,
    which run `latest` and each `latest:NAME` read, time and path.

    Example: panc query runs --format csv
    """
    store = open_store(results_dir)
    runs, refused = store.scan()
    for error in refused:
        stderr.print(f"skipped: {error}", markup=False)
    return Output(query.runs_table(runs, store.latest_forms(runs)))


@query_app.command("cases")
@output_options()
def query_cases(
    run: RunArg = "latest",
    where: Where = None,
    results_dir: ResultsDir = Path("results"),
    fmt: Format = "table",
) -> Output:
    """The cases of a run with their status.

    Example: panc query cases latest --where 'status=*' --format json
    """
    chosen = _read_run(run, results_dir)
    cases = query.select_cases(chosen, where or [])
    _none_match(where, cases)
    return Output(query.cases_table(chosen, cases, brief=fmt == "table"))


@query_app.command("metrics")
@output_options()
def query_metrics(
    run: RunArg = "latest",
    where: Where = None,
    sort: Annotated[
        str | None,
        typer.Option(
            "--sort", metavar="METRIC", help="Sort by METRIC ascending, or by -METRIC descending."
        ),
    ] = None,
    metric: Metrics = None,
    results_dir: ResultsDir = Path("results"),
    fmt: Format = "table",
) -> Output:
    """The metrics table, one row per case.

    Example: panc query metrics --where torque=tnc --where 'scenario=dist*'
    --sort=-rms_e_pos_tail -m 'rms_*' --format csv
    """
    chosen = _read_run(run, results_dir)
    metrics = query.select_metrics(chosen, metric or [])
    cases = query.select_cases(chosen, where or [])
    cases = query.sort_cases(cases, sort, chosen.metric_names())
    _none_match(where, cases)
    return Output(query.metrics_table(chosen, cases, metrics, brief=fmt == "table", sort=sort))


@query_app.command("study")
@output_options()
def query_study(
    run: RunArg = "latest",
    metric: Metrics = None,
    where: Where = None,
    results_dir: ResultsDir = Path("results"),
    fmt: Format = "table",
) -> Output:
    """A study's metrics over its worlds, per sweep point and case: median, 5 % and 95 %
    quantiles, and the largest value with its world (default metric rms_e_pos_tail).

    Example: panc query study latest -m rms_e_pos_tail --where 'robot.mass>25'
    """
    chosen = _read_run(run, results_dir)
    metrics = query.select_metrics(chosen, metric or ["rms_e_pos_tail"])
    cases = query.select_cases(chosen, where or [])
    _none_match(where, cases)
    return Output(query.study_summary_table(chosen, cases, metrics))


@query_app.command("signal")
@output_options(query.DATA_FORMATS)
def query_signal(
    run: RunArg = "latest",
    case: Annotated[str, typer.Option("--case", metavar="ID", help="The case id.")] = ...,
    signal: Annotated[
        str, typer.Option("--signal", metavar="NAME", help="The signal name (docs/results.md).")
    ] = ...,
    every: Annotated[
        int, typer.Option("--every", metavar="N", help="Every N-th recorded sample.")
    ] = 1,
    start: Annotated[
        float | None, typer.Option("--from", metavar="T", help="From this time on, s.")
    ] = None,
    stop: Annotated[
        float | None, typer.Option("--to", metavar="T", help="Up to this time, s.")
    ] = None,
    results_dir: ResultsDir = Path("results"),
    fmt: Annotated[str, typer.Option("--format", metavar="FORMAT", help="csv or json.")] = "csv",
) -> Output:
    """One signal of one case: columns of time and its components.

    The csv header gives the units in the names (time_s, e_c_v_m/s, e_c_omega_rad/s).

    Example: panc query signal --case disturbed-neural-tnc --signal e_c --from 100 --to 101
    """
    if start is not None and stop is not None and start > stop:
        raise Refused(f"--from {start:g} --to {stop:g}: the window ends before it starts")
    data = _read_run(run, results_dir).case(case).signal(signal)
    return Output(query.signal_table(data.between(start, stop), every))


@query_app.command("diff")
@output_options()
def query_diff(
    run_a: Annotated[
        str,
        typer.Argument(
            metavar="RUN_A", help="The first run: a path, a run id, `latest` or `latest:NAME`."
        ),
    ],
    run_b: Annotated[
        str,
        typer.Argument(
            metavar="RUN_B", help="The second run: a path, a run id, `latest` or `latest:NAME`."
        ),
    ],
    where: Where = None,
    everything: Annotated[
        bool, typer.Option("--all", help="Also list the metrics that did not change.")
    ] = False,
    metric: Metrics = None,
    results_dir: ResultsDir = Path("results"),
    fmt: Format = "table",
) -> Output:
    """Two runs side by side: the parameters that differ, and each metric's change b - a.

    Example: panc query diff 20260101T000000Z-paper latest --where torque=tnc -m 'rms_*'
    """
    diff = query.diff_runs(
        _read_run(run_a, results_dir),
        _read_run(run_b, results_dir),
        where or [],
        everything,
        metric or [],
    )
    for side, only in (("a", diff.only_a), ("b", diff.only_b)):
        if only:
            stderr.print(f"only in run {side}: {', '.join(only)}", markup=False)
    stderr.print(f"{diff.unchanged_metrics} metric values are the same in both runs")
    runs = f"a = {diff.run_a}\nb = {diff.run_b}"
    shown = (runs, query.to_rich(diff.parameters), query.to_rich(diff.metrics))
    return Output(query.diff_table(diff), query.diff_record(diff), shown)


def _refuse_a_folder(out: Path) -> None:
    """Refuse an --out FILE that is a folder: the file would not replace it."""
    if out.is_dir():
        raise Refused(f"--out {out}: that is a folder; name a file")


@app.command("export")
def export_command(
    run: RunArg = "latest",
    case: Annotated[str, typer.Option("--case", metavar="ID", help="The case id.")] = ...,
    out: Annotated[
        Path,
        typer.Option("--out", metavar="FILE", help="The file to write: FILE.csv or FILE.nc."),
    ] = ...,
    results_dir: ResultsDir = Path("results"),
) -> None:
    """Every signal of one case into one file, csv or NetCDF.

    FILE.csv: a column per component, units in the names (time_s, q_x_m, ...).
    FILE.nc: NetCDF-4 with named dimensions (needs xarray and h5netcdf).

    Example: panc export latest --case disturbed-neural-tnc --out dnt.csv
    """
    chosen = _read_run(run, results_dir).case(case)
    if out.suffix not in (".csv", ".nc"):
        raise Refused(f"--out {out}: name a .csv or a .nc file")
    _refuse_a_folder(out)
    try:  # everything is made before the folder and the file, so a refusal writes nothing
        if out.suffix == ".csv":
            names, values = chosen.columns()
            text = query.to_csv(query.Table(names, values.tolist(), title=chosen.id))
            data = text.encode()
        else:
            import h5netcdf  # noqa: F401 - the engine to_netcdf needs, optional like xarray

            # In memory: HDF5 writing to a full disk would fail again as it is closed.
            data = bytes(chosen.to_xarray().to_netcdf(engine="h5netcdf"))
    except ImportError as missing:
        raise Refused(f"--out {out}: {missing}; pip install xarray h5netcdf") from None
    make_folder(out.parent)
    with atomic_output(out) as temporary:
        temporary.write_bytes(data)
    typer.echo(str(out))


@app.command("claims")
@output_options()
def claims_command(
    run: RunArg = "latest",
    world: Annotated[
        str | None,
        typer.Option(
            "--world",
            metavar="WORLD",
            help="For a study, the one world whose claims to test (p0.s000; default: all).",
        ),
    ] = None,
    results_dir: ResultsDir = Path("results"),
    fmt: Format = "table",
) -> Output:
    """The paper-claims table (docs/claims.md): each claim's outcome and numbers.

    A study: per sweep point, how many worlds reproduce each claim (k / N,
    95 % Wilson interval) and the worst world's numbers, from the study's
    table; --world gives one world's claims table.

    Example: panc claims latest --format json
    """
    chosen = _read_run(run, results_dir)
    if chosen.is_study and world is None:
        count = len(chosen.worlds())
        stderr.print(
            f"a study of {plural(count, 'world')}: each claim over its worlds "
            "(--world WORLD: one world's checks)",
            markup=False,
        )
        summaries = chosen.claims()
        complete = chosen.attrs.get("status") == RunStatus.COMPLETE
        points = chosen.study_definition()["points"] if complete else []
        return Output(
            query.study_claims_table(summaries, points),
            query.study_claims_records(summaries, points),
            (query.study_claims_rich(summaries, points),),
        )
    if world is not None:
        picked, records = chosen.world_records(world)
        count = len(chosen.worlds())
        stderr.print(
            f"a study of {plural(count, 'world')}: the claims of world {picked} "
            "(--world chooses one)",
            markup=False,
        )
        results = chosen.claims(records)
    else:
        results = chosen.claims()
    return Output(
        query.claims_table(results), query.claims_records(results), (query.claims_rich(results),)
    )


@app.command("report")
def report_command(
    run: RunArg = "latest",
    out: Annotated[
        Path | None,
        typer.Option(
            "--out", metavar="DIR", help="The folder to write into (default: reports/<run_id>)."
        ),
    ] = None,
    formats: Annotated[
        str,
        typer.Option(
            "--format", metavar="FORMATS", help="What to write, comma-separated: html, pdf."
        ),
    ] = "html,pdf",
    cases: Annotated[
        list[str] | None,
        typer.Option(
            "--case", metavar="GLOB", help="Report only the cases matching this glob (repeatable)."
        ),
    ] = None,
    jobs: Annotated[
        int | None,
        typer.Option(
            "--jobs", min=1, metavar="N", help="Processes to draw on (default: every core)."
        ),
    ] = None,
    world: Annotated[
        str | None,
        typer.Option(
            "--world",
            metavar="WORLD",
            help="For a study, the world to report (p0.s000; default its first).",
        ),
    ] = None,
    results_dir: ResultsDir = Path("results"),
) -> None:
    """Render a run's figures, metrics and claims as report.html (self-contained) and report.pdf.

    Example: panc report --case 'disturbed-*' --out reports/disturbed
    """
    # Imported here: matplotlib is slow to import and only this command needs it.
    from panc_cli.report import FORMATS, render_report

    chosen = [name.strip() for name in formats.split(",") if name.strip()]
    for name in chosen or [""]:
        if name not in FORMATS:
            valid = closest_first(name, FORMATS)
            raise Refused(
                f"--format {formats}: unknown format {name!r}; the formats are "
                f"{', '.join(valid)} (comma-separated, e.g. --format html,pdf)"
            )
    read = _read_run(run, results_dir)
    columns = (TextColumn("figures"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn())
    with Progress(*columns, console=stderr, transient=True) as bar:
        task = bar.add_task("figures", total=None)

        def drawn(done: int, total: int) -> None:
            bar.update(task, completed=done, total=total)

        paths = render_report(read, out, chosen, cases or (), drawn, jobs, world)
    for path in paths:
        typer.echo(str(path))


@app.command("plot")
def plot_command(
    run: RunArg = "latest",
    cases: Annotated[
        list[str],
        typer.Option(
            "--case",
            metavar="ID",
            help="A case id or glob (repeatable); several cases are overlaid.",
        ),
    ] = ...,
    signal: Annotated[
        str, typer.Option("--signal", metavar="NAME", help="The signal name (docs/results.md).")
    ] = ...,
    out: Annotated[
        Path | None,
        typer.Option(
            "--out",
            metavar="FILE",
            help="FILE.png or FILE.svg (default: reports/<run_id>-<case>-<signal>.png).",
        ),
    ] = None,
    world: Annotated[
        str | None,
        typer.Option(
            "--world",
            metavar="WORLD",
            help="For a study, the world (p0.s000) whose cases --case names by the "
            "experiment's ids.",
        ),
    ] = None,
    results_dir: ResultsDir = Path("results"),
) -> None:
    """One signal of one or more cases against time, as a PNG or an SVG file.

    Each case is drawn in its control's colour, as in the report; cases of
    the same control in different line styles.

    Example: panc plot --case 'disturbed-neural-*' --signal e_c --out e_c.svg
    """
    # Imported here: matplotlib is slow to import and only plot and report need it.
    from panc_cli.report.plot import SUFFIXES, default_path, render_signal

    chosen = _read_run(run, results_dir)
    path = default_path(chosen.id, cases, signal, world) if out is None else out
    if path.suffix not in SUFFIXES:
        raise Refused(f"--out {path}: name a .png or a .svg file")
    _refuse_a_folder(path)
    data = render_signal(chosen, cases, signal, path.suffix, world)  # before anything is written
    make_folder(path.parent)
    with atomic_output(path) as temporary:
        temporary.write_bytes(data)
    typer.echo(str(path))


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
        code = app(standalone_mode=False)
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
        if _debug["on"]:
            traceback.print_exc()
        stderr.print(
            f"panc: internal error: {type(error).__name__}: {error} (run with --debug for the "
            "traceback)",
            markup=False,
        )
        sys.exit(EXIT_INTERNAL)
    sys.exit(code if isinstance(code, int) else EXIT_OK)
