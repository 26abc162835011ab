"""The commands that read a run: query, claims, export, report and plot (docs/cli.md)."""

from __future__ import annotations

import shlex
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from panc_cli.cli.app import Refused, ResultsDir, app, stderr
from panc_cli.cli.output import Output, output_options
from panc_cli.outputs import atomic_output
from panc_cli.query import formats
from panc_cli.status import RunStatus
from panc_cli.vocabulary import closest_first, plural

# The API and the store (numpy, h5py), the tables and the report (matplotlib) are
# imported in the commands that use them: `panc --help` and `--version` load none of them.
if TYPE_CHECKING:
    from panc_cli.api import Run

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


def world_option(help: str) -> Any:
    """The `--world WORLD` option of a reading command, its help saying what it picks."""
    return Annotated[str | None, typer.Option("--world", metavar="WORLD", help=help)]


RUN_LINE = 80  # columns: the line naming the run read says its changes if they fit


def _read_run(run: str, results_dir: Path) -> Run:
    """The run that RUN names, named on stderr with the form that chose it (`latest`,
    `latest:NAME`, a file or an id), its status if not complete and its `--only` and
    `--set`: `run 20261217T101500Z-heavy30 (latest:heavy30), --set robot.mass=29.85`."""
    from panc_cli.api import open_store
    from panc_cli.store import run_form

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
    from panc_cli.api import open_store
    from panc_cli.query.tables import runs_table

    store = open_store(results_dir)
    runs, refused = store.scan()
    for error in refused:
        stderr.print(f"skipped: {error}", markup=False)
    return Output(runs_table(runs, store.latest_forms(runs)))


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
    from panc_cli.query.select import select_cases
    from panc_cli.query.tables import cases_table

    chosen = _read_run(run, results_dir)
    cases = select_cases(chosen, where or [])
    _none_match(where, cases)
    return Output(cases_table(chosen, cases, brief=fmt == "table"))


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
    from panc_cli.query.select import select_cases, select_metrics, sort_cases
    from panc_cli.query.tables import metrics_table

    chosen = _read_run(run, results_dir)
    metrics = select_metrics(chosen, metric or [])
    cases = select_cases(chosen, where or [])
    cases = sort_cases(cases, sort, chosen.metric_names())
    _none_match(where, cases)
    return Output(metrics_table(chosen, cases, metrics, brief=fmt == "table", sort=sort))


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
    from panc_cli.query.layout import to_rich
    from panc_cli.query.select import select_cases, select_metrics
    from panc_cli.query.tables import study_summary_sections, study_summary_table

    chosen = _read_run(run, results_dir)
    metrics = select_metrics(chosen, metric or ["rms_e_pos_tail"])
    cases = select_cases(chosen, where or [])
    _none_match(where, cases)
    summary = study_summary_table(chosen, cases, metrics)
    return Output(summary, shown=(to_rich(*study_summary_sections(chosen, summary)),))


@query_app.command("signal")
@output_options(formats.DATA_FORMATS)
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

    The csv header gives the units in the names (time_s, e_c_v_m_per_s, e_c_omega_rad_per_s).

    Example: panc query signal --case disturbed-neural-tnc --signal e_c --from 100 --to 101
    """
    from panc_cli.query.tables import signal_table

    if start is not None and stop is not None and start > stop:
        raise Refused(f"--from {start:g} --to {stop:g}: the window ends before it starts")
    data = _read_run(run, results_dir).case(case).signal(signal)
    return Output(signal_table(data.between(start, stop), every))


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
    sort: Annotated[
        str,
        typer.Option(
            "--sort",
            metavar="COLUMN",
            help="Order the metrics by a column: change or change_percent (largest "
            "first, by size), a, b, metric or case_id (the runs' order).",
        ),
    ] = "case_id",
    results_dir: ResultsDir = Path("results"),
    fmt: Format = "table",
) -> Output:
    """Two runs side by side: the parameters that differ, and each metric's change from a
    to b.

    Example: panc query diff 20260101T000000Z-paper latest -m 'rms_*' --sort change_percent
    """
    from panc_cli.query.diff import (
        METRIC_COLUMNS,
        diff_record,
        diff_runs,
        diff_table,
        parameters_shown,
    )
    from panc_cli.query.layout import to_rich

    if sort not in METRIC_COLUMNS:
        valid = ", ".join(closest_first(sort, METRIC_COLUMNS))
        raise Refused(f"--sort {sort}: not a column of the metrics; the columns are {valid}")
    diff = diff_runs(
        _read_run(run_a, results_dir),
        _read_run(run_b, results_dir),
        where or [],
        everything,
        metric or [],
        sort,
    )
    for side, only in (("a", diff.only_a), ("b", diff.only_b)):
        if only:
            stderr.print(f"only in run {side}: {', '.join(only)}", markup=False)
    stderr.print(f"{diff.unchanged_metrics} metric values are the same in both runs")
    runs = f"a = {diff.run_a}\nb = {diff.run_b}"
    if diff.same and not everything:
        said = f"no differences: the {plural(diff.cases, 'case')} of both runs have the same"
        shown: tuple[Any, ...] = (runs, f"{said} parameters and metrics")
    else:
        parameters = (
            to_rich(parameters_shown(diff)) if diff.parameters.rows else "no parameter differs"
        )
        shown = (runs, parameters, to_rich(diff.metrics))
    return Output(diff_table(diff), diff_record(diff), shown)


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

    FILE.csv: a column per component, units in the names (time_s, q_x_m,
    e_c_v_m_per_s, ...). FILE.nc: CF-1.10 NetCDF-4, a variable per component
    (e_c_v, units m/s) and one per metric (rms_e_pos_tail); needs the analysis
    extra (xarray and h5netcdf).

    Example: panc export latest --case disturbed-neural-tnc --out dnt.nc
    """
    from panc_cli.api import ANALYSIS_INSTALL
    from panc_cli.store import make_folder

    chosen = _read_run(run, results_dir).case(case)
    if out.suffix not in (".csv", ".nc"):
        raise Refused(f"--out {out}: name a .csv or a .nc file")
    _refuse_a_folder(out)
    try:  # everything is made before the folder and the file, so a refusal writes nothing
        if out.suffix == ".csv":
            names, values = chosen.columns()
            text = formats.to_csv(formats.Table(names, values.tolist(), title=chosen.id))
            data = text.encode()
        else:
            import h5netcdf  # noqa: F401 - the engine to_netcdf needs, optional like xarray

            # In memory: HDF5 writing to a full disk would fail again as it is closed.
            data = bytes(chosen.to_xarray().to_netcdf(engine="h5netcdf"))
    except ImportError as missing:
        raise Refused(f"--out {out}: {missing}; {ANALYSIS_INSTALL}") from None
    make_folder(out.parent)
    with atomic_output(out) as temporary:
        temporary.write_bytes(data)
    typer.echo(str(out))


@app.command("claims")
@output_options()
def claims_command(
    run: RunArg = "latest",
    world: world_option(
        "For a study, the one world whose claims to test (p0.s000; default: all)."
    ) = None,
    results_dir: ResultsDir = Path("results"),
    fmt: Format = "table",
) -> Output:
    """The paper-claims table (docs/claims.md): each claim's outcome and numbers.

    A study: per sweep point, how many worlds reproduce each claim (k / N,
    95 % Wilson interval) and the worst world's numbers, from the study's
    table; --world gives one world's claims table.

    Example: panc claims latest --format json
    """
    from panc_cli.query.layout import claims_rich, study_claims_rich
    from panc_cli.query.tables import (
        claims_records,
        claims_table,
        study_claims_records,
        study_claims_table,
    )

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
            study_claims_table(summaries, points),
            study_claims_records(summaries, points),
            (study_claims_rich(summaries, points),),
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
    return Output(claims_table(results), claims_records(results), (claims_rich(results),))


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
    world: world_option("For a study, the world to report (p0.s000; default its first).") = None,
    results_dir: ResultsDir = Path("results"),
) -> None:
    """Render a run's figures, metrics and claims as report.html (self-contained) and report.pdf.

    Example: panc report --case 'disturbed-*' --out reports/disturbed
    """
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
    )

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
    component: Annotated[
        str | None,
        typer.Option(
            "--component",
            metavar="NAME|INDEX",
            help="Only this component, by name (omega) or number from 1 (2); `xy` for q: "
            "the path in the plane.",
        ),
    ] = None,
    start: Annotated[
        float | None, typer.Option("--from", metavar="SECONDS", help="From this time on, s.")
    ] = None,
    stop: Annotated[
        float | None, typer.Option("--to", metavar="SECONDS", help="Up to this time, s.")
    ] = None,
    others: Annotated[
        list[str] | None,
        typer.Option(
            "--run",
            metavar="RUN",
            help="Another run to overlay (repeatable): the cases --case names are drawn "
            "from RUN and from each --run, the legend naming the runs.",
        ),
    ] = None,
    out: Annotated[
        Path | None,
        typer.Option(
            "--out",
            metavar="FILE",
            help="FILE.png or FILE.svg (default: reports/<run_id>-<case>-<signal>.png; "
            "with --component, --from, --to: <signal>-<component>-from<T>-to<T>, "
            "e.g. tau-1-from0.5).",
        ),
    ] = None,
    world: world_option(
        "For a study, the world (p0.s000) whose cases --case names by the experiment's ids."
    ) = None,
    results_dir: ResultsDir = Path("results"),
) -> None:
    """One signal of one or more cases, as a PNG or an SVG file: against time, or in the plane.

    Each case is drawn in its control's colour, as in the report; cases of
    the same control in different shades and line styles. A reference (q_r,
    v_ref) and a true value (of H_hat, P_hat_s) are drawn dashed with the
    signal. --run overlays the same cases of other runs: one list of --case
    for every run, rather than a --case RUN:CASE each.

    Example: panc plot --case disturbed-neural-tnc --signal tau --component 1
    --from 0.5 --run latest:heavy30
    """
    from panc_cli.report.plot import (
        SUFFIXES,
        component_name,
        default_path,
        plot_spec,
        render_signal,
    )
    from panc_cli.store import make_folder

    runs = [_read_run(run, results_dir)]
    for other in others or []:
        read = _read_run(other, results_dir)
        if any(read.path == known.path for known in runs):
            raise Refused(f"--run {other}: run {read.id} is drawn already")
        runs.append(read)
    ids = [chosen.id for chosen in runs]
    shown = component_name(signal, component)
    path = out or default_path(ids[0], cases, signal, world, ids[1:], shown, start, stop)
    if path.suffix not in SUFFIXES:
        raise Refused(f"--out {path}: name a .png or a .svg file")
    _refuse_a_folder(path)
    spec, left_out = plot_spec(runs, cases, signal, world, component, start, stop)
    if left_out:
        stderr.print(left_out, markup=False)
    data = render_signal(spec, path.suffix)  # before anything is written
    make_folder(path.parent)
    with atomic_output(path) as temporary:
        temporary.write_bytes(data)
    typer.echo(str(path))
