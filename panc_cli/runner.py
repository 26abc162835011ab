"""A run: cases through the engine into a results file, with progress and resume."""

from __future__ import annotations

import dataclasses
import json
import shlex
import time
from collections import Counter
from collections.abc import Callable, Sequence
from contextlib import suppress
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.progress import (
    BarColumn,
    Progress,
    TaskProgressColumn,
    TextColumn,
    TimeRemainingColumn,
)

from panc_cli import interrupts
from panc_cli.claims import (
    OPTIONS_ATTRIBUTE,
    QUANTITIES_ATTRIBUTE,
    claim_options,
    claim_quantities,
)
from panc_cli.config import Case, Experiment
from panc_cli.engine.simulate import CaseResult, failed, run_batch, steps_of
from panc_cli.executors import Executor, LocalExecutor, Recorded, SchedulerLost
from panc_cli.metrics import compute_metrics
from panc_cli.number import number
from panc_cli.record import CaseData
from panc_cli.status import RunStatus, Status
from panc_cli.store import (
    PARTIAL,
    ResultsError,
    RunWriter,
    WriteFault,
    recorded_resume_command,
    resolve_run,
    sha256_hex,
    utc_now,
)
from panc_cli.study import table as study
from panc_cli.study.expand import WorldCase
from panc_cli.vocabulary import plural

# Cases per batch: a batch is the unit of work written to disk (and lost to a kill).
MAX_BATCH = 1024


class RunInterrupted(Exception):
    """A run stopped before its end; `path` is the resumable `.partial` file, `cause` why:
    None for a signal (Ctrl-C, SIGTERM), else what made the run impossible to finish."""

    def __init__(self, path: Path, cause: str | None = None) -> None:
        super().__init__(str(path) if cause is None else cause)
        self.path = path
        self.cause = cause


@dataclass
class RunOutcome:
    """What a run wrote: the file and the cases it simulated.

    not_ok: (case_id, status, message) of every case of the run that did not end ok,
    those a resume kept included.
    """

    path: Path
    results: list[CaseResult]
    not_ok: list[tuple[str, str, str]]


def _open_resume(
    resume: str,
    results_dir: Path,
    experiment: Experiment,
    cases: Sequence[Case],
    selection: Sequence[str],
) -> tuple[RunWriter, dict[str, str]]:
    """The writer of the run to finish, and its finished cases (id -> config hash).

    Refuses, writing nothing, a run of another experiment name, resolved experiment (the
    file after every `--set`) or `--only` selection, and one whose finished cases were
    made from other parameters than `cases`; the message names each difference and the
    command that resumes the run.
    """
    path = resolve_run(resume, results_dir)
    if not path.name.endswith(PARTIAL):
        raise ResultsError(f"{path}: this run is complete; there is nothing to resume")
    writer = RunWriter(path)
    try:
        try:
            recorded = writer.identity()
            done = writer.finished_cases()
        except (OSError, KeyError, RuntimeError, ValueError) as error:
            raise ResultsError(
                f"{path}: the results file is damaged and cannot be resumed ({error}); "
                "start a new run"
            ) from None
        problems = _identity_differences(recorded, experiment, selection)
        wanted = {c.case_id: c.config_sha256() for c in cases}
        changed = [case_id for case_id, sha in done.items() if wanted.get(case_id, sha) != sha]
        if changed:
            problems["cases"] = (
                f"the experiment changed for finished cases {', '.join(changed)} "
                "(their parameters differ)"
            )
        if problems:
            if "experiment_path" not in recorded and not {"name", "experiment"} & set(problems):
                recorded["experiment_path"] = experiment.source  # an older file: the same one
            raise ResultsError(
                f"{path}: cannot resume this run with what was asked:\n"
                + "".join(f"  {problem}\n" for problem in problems.values())
                + f"resume it with: {recorded_resume_command(recorded, path)}\n"
                + f"(or, to run {experiment.source} as asked, start a new run: no --resume)"
            )
        writer.record_experiment(experiment)
    except BaseException:
        writer.abandon()
        raise
    return writer, done


def _identity_differences(
    recorded: dict[str, Any], experiment: Experiment, selection: Sequence[str]
) -> dict[str, str]:
    """How a run's file (its root attributes `recorded`) differs from the experiment and
    `--only` globs of a resume: a line for each of the name, the resolved experiment (in
    an older file without it: the file's text and its `--set`s) and the selection."""
    problems = {}
    name = recorded.get("experiment_name")
    if name != experiment.name:
        problems["name"] = (
            f"experiment name: {json.dumps(name)} in the run, "
            f"{json.dumps(experiment.name)} in {experiment.source}"
        )
    if "experiment_resolved_sha256" in recorded:
        if recorded["experiment_resolved_sha256"] != sha256_hex(experiment.resolved_json):
            problems["experiment"] = "resolved experiment (the file after every --set) " + (
                _document_differences(recorded.get("experiment_resolved"), experiment)
            )
    else:
        sets, asked = recorded.get("set", "[]"), json.dumps(list(experiment.sets))
        if recorded.get("experiment_sha256") != experiment.sha256():
            problems["experiment"] = f"experiment file: {experiment.source} is not the run's"
        if sets != asked:
            problems["sets"] = f"--set: {sets} in the run, {asked} asked"
    run_globs = str(recorded.get("selection", "")).split()
    if sorted(set(run_globs)) != sorted(set(selection)):
        shown = f"{_globs(run_globs)} in the run, {_globs(selection)} asked"
        problems["selection"] = f"--only: {shown}"
    return problems


def _globs(globs: Sequence[str]) -> str:
    return " ".join(shlex.quote(glob) for glob in globs) if globs else "none (every case)"


# Differences of two resolved experiments listed by key path, at most this many.
SHOWN_DIFFERENCES = 6


def _document_differences(recorded: Any, experiment: Experiment) -> str:
    """Where a run's resolved experiment (JSON text from its file, not trusted) and
    `experiment`'s differ: at which key paths, one a line with both values."""
    try:
        run = json.loads(recorded)
    except (TypeError, ValueError):
        return "differs (its sha256)"
    paths = _changed_paths(run, json.loads(experiment.resolved_json), ())
    if not paths:
        return "differs (its sha256)"
    lines = [
        f"\n    {'.'.join(path) or '(the document)'}: {_value(a)} in the run, {_value(b)} now"
        for path, a, b in paths[:SHOWN_DIFFERENCES]
    ]
    more = len(paths) - SHOWN_DIFFERENCES
    lines += [f"\n    and {plural(more, 'more key')}"] if more > 0 else []
    return f"differs at {plural(len(paths), 'key')}:" + "".join(lines)


_ABSENT = object()


def _changed_paths(run: Any, asked: Any, path: tuple[str, ...]) -> list[tuple]:
    """(key path, run's value, asked value) wherever two JSON documents differ."""
    if isinstance(run, dict) and isinstance(asked, dict):
        keys = sorted(set(run) | set(asked), key=str)
        return [
            changed
            for key in keys
            for changed in _changed_paths(
                run.get(key, _ABSENT), asked.get(key, _ABSENT), (*path, str(key))
            )
        ]
    return [] if run == asked else [(path, run, asked)]


def _value(value: Any) -> str:
    """A value of a resolved experiment in a message: JSON, cut at 30 characters."""
    if value is _ABSENT:
        return "not set"
    text = json.dumps(value)
    return text if len(text) <= 30 else text[:27] + "..."


def run_experiment(
    experiment: Experiment,
    cases: Sequence[Case],
    results_dir: Path,
    resume: str | None = None,
    console: Console | None = None,
    jobs: int | None = None,
    selection: Sequence[str] = (),
    run_name: str | None = None,
    executor: Executor | None = None,
) -> RunOutcome:
    """Simulate `cases` and write them to a new results file (or finish `resume`).

    selection: the `--only` globs that chose `cases`, and run_name the `--name`, both
    recorded in the file and its run id (RunWriter.create).

    executor: where the batches run (executors.py); by default one after another in this
    process, each on `jobs` threads (default: every core this process may use). Each
    batch's cases are written and flushed as soon as it finishes.
    """
    console = console or Console(stderr=True)
    with executor or LocalExecutor(jobs) as chosen:
        if cases:  # before any file is made: compiling may take a while, and be interrupted
            chosen.start(console)
        # From here a signal stops the run at the next `interrupts.check`, keeping its file.
        with interrupts.polled():
            return _run(
                experiment, cases, Path(results_dir), resume, console, selection, run_name, chosen
            )


def _run(
    experiment: Experiment,
    cases: Sequence[Case],
    results_dir: Path,
    resume: str | None,
    console: Console,
    selection: Sequence[str],
    run_name: str | None,
    executor: Executor,
) -> RunOutcome:
    """run_experiment on a started executor that the caller closes."""
    if resume is not None:
        writer, done = _open_resume(resume, results_dir, experiment, cases, selection)
    else:
        writer = RunWriter.create(results_dir, experiment, utc_now(), selection, run_name)
        done = {}
    writer.expect([case.case_id for case in cases])
    # _open_resume refused any finished case whose parameters changed.
    kept = [c.case_id for c in cases if c.case_id in done]
    todo = [c for c in cases if c.case_id not in done]
    rows: dict[str, dict[str, object]] = {}
    try:
        results = _simulate_and_write(
            executor.plan(todo, MAX_BATCH), writer, console, executor, rows
        )
        if experiment.study is not None:
            _write_study_table(experiment, cases, writer, rows)
        interrupts.check()  # a signal until here leaves the run resumable, not complete
    except KeyboardInterrupt:  # interrupts.Interrupted; Python's own, in a library's use
        writer.close(RunStatus.INCOMPLETE)
        raise RunInterrupted(writer.path) from None
    except SchedulerLost as lost:
        writer.close(RunStatus.INCOMPLETE)
        raise RunInterrupted(writer.path, str(lost)) from None
    except BaseException:
        with suppress(WriteFault):  # the first failure is the one to tell
            writer.close(RunStatus.INCOMPLETE)
        raise
    note = _short_tails(results)
    if note:
        console.print(note, markup=False)
    not_ok = [(case_id, *writer.case_status(case_id)) for case_id in kept]
    not_ok = [item for item in not_ok if item[1] != Status.OK]
    not_ok += [(r.case.case_id, r.status, r.message) for r in results if r.status != Status.OK]
    path = writer.close(RunStatus.COMPLETE)
    return RunOutcome(path, results, not_ok)


def _write_study_table(
    experiment: Experiment,
    cases: Sequence[Case],
    writer: RunWriter,
    rows: dict[str, dict[str, object]],
) -> None:
    """The `/study` table of the run's cases, in the experiment's order: the rows of the
    cases written now (`rows`) and of those a resume kept, read back from their groups."""
    assert experiment.study is not None
    ordered = [
        rows[c.case_id] if c.case_id in rows else study.row(*writer.case_summary(c.case_id))
        for c in cases
    ]
    columns, metrics = study.columns(ordered)
    writer.write_table(
        "study",
        columns,
        {
            "definition": experiment.study.model_dump_json(exclude_none=True),
            "points": json.dumps(list(experiment.points)),
            "metrics": metrics,
        },
    )


def _simulate_and_write(
    batches: Sequence[Sequence[Case]],
    writer: RunWriter,
    console: Console,
    executor: Executor,
    rows: dict[str, dict[str, object]],
) -> list[CaseResult]:
    """Run the batches on `executor`, writing each batch's cases as it finishes, with a
    progress bar for all cases and, where the executor shows steps (local), one per batch
    (time reached, rate, then statuses); else the bar of all cases shows the robot-steps a
    second of the batches finished.

    Each study case written adds its row to `rows` (by case id). The results returned
    keep the statuses and the first and last recorded times, not the signals: a study's
    recordings would not fit in memory together."""
    columns = (
        TextColumn("{task.description}"),
        BarColumn(),
        TaskProgressColumn(),
        TextColumn("{task.fields[clock]}"),
        TimeRemainingColumn(),
    )
    results: list[CaseResult] = []
    with Progress(*columns, console=console, auto_refresh=False) as progress:
        count = sum(len(batch) for batch in batches)
        progress.console.print(f"{writer.run_id}: {plural(count, 'case')}", markup=False)
        overall = progress.add_task("all cases", total=count, clock="done")
        tasks = [
            progress.add_task(
                f"  {batch[0].case_id if len(batch) == 1 else plural(len(batch), 'case')}",
                total=steps_of(batch[0]),
                clock="t = 0.0 s",
            )
            for batch in batches
            if executor.shows_steps
        ]
        first_seen: dict[int, tuple[float, int]] = {}

        def report(index: int, k: int, _n: int) -> None:
            now = time.perf_counter()
            since, k0 = first_seen.setdefault(index, (now, k))
            rate = (k - k0) / (now - since) if now > since else 0.0
            dt = batches[index][0].parameters.simulation.dt
            clock = f"t = {k * dt:.1f} s, {rate:,.0f} steps/s"
            progress.update(tasks[index], completed=k, clock=clock)
            progress.refresh()

        started, robot_steps = time.perf_counter(), 0
        for index, records in executor.completed(batches, _simulate_batch, report):
            interrupts.check()  # a batch is on disk whole, or not at all
            writer.write_batch([data for _, data in records])
            rows.update(
                (result.case.case_id, study.row(data.attrs, data.metrics))
                for result, data in records
                if isinstance(result.case, WorldCase)
            )
            batch_results = [result for result, _ in records]
            # The records' signals view the batch's recording: freed before the next batch.
            del records
            results.extend(batch_results)
            if executor.shows_steps:
                done = _summary(batch_results)
                progress.update(tasks[index], completed=steps_of(batches[index][0]), clock=done)
                progress.update(overall, advance=len(batch_results))
            else:
                robot_steps += sum(r.steps_completed for r in batch_results)
                rate = robot_steps / (time.perf_counter() - started)
                clock = f"{rate:,.0f} robot-steps/s"
                progress.update(overall, advance=len(batch_results), clock=clock)
            progress.refresh()
    return results


def _summary(results: Sequence[CaseResult]) -> str:
    """A finished batch in a few words: the time its cases reached, and their statuses."""
    dt = results[0].case.parameters.simulation.dt
    reached = max(r.steps_completed for r in results) * dt
    if len(results) == 1:
        (result,) = results
        return f"{result.status} at t = {number(result.steps_completed * dt)} s"
    counts = Counter(r.status for r in results)
    return f"t = {number(reached)} s, " + ", ".join(
        f"{n:,} {status}" for status, n in counts.items()
    )


def _short_tails(results: Sequence[CaseResult]) -> str:
    """A note on the cases that ran to their end in less time than their tail window, or ''."""
    short = [
        r.case.parameters.metrics.tail_window
        for r in results
        if r.status == Status.OK and r.time[-1] - r.time[0] < r.case.parameters.metrics.tail_window
    ]
    if not short:
        return ""
    return (
        f"note: {plural(len(short), 'case')} ran for less than the tail window "
        f"({max(short):g} s): their tail metrics cover the whole run (metric tail_duration)"
    )


def record(result: CaseResult) -> CaseData:
    """What the results file keeps of an engine result: the case's record (its
    attributes of docs/results.md, status, signals and metrics). A study's case keeps the
    signals of its `store` and names its world; its metrics and its claim quantities
    (claims.claim_quantities) are computed from every signal."""
    case = result.case
    simulation = case.parameters.simulation
    config_json = case.config_json()
    attrs = {
        "case_id": case.case_id,
        "scenario": case.scenario,
        "knc_neural": case.knc_neural,
        "torque": case.torque,
        "label": case.label,
        "config_json": config_json,
        "config_sha256": case.config_sha256(),
        "status": result.status,
        "message": result.message,
        "steps": simulation.steps,
        "steps_completed": result.steps_completed,
        "dt": simulation.dt,
        "record_every": simulation.record_every,
        "wall_time_s": result.wall_time_s,
    }
    signals = result.signals
    config = json.loads(config_json)
    metrics = compute_metrics(result.time, signals, case.parameters.metrics.tail_window)
    if isinstance(case, WorldCase):
        world = case.world
        parameters = config["parameters"]
        quantities = claim_quantities(result.time, signals, parameters, metrics)
        attrs.update(
            study_case=world.case,
            study_world=world.index,
            study_point=world.point,
            study_sample=world.sample,
            study_values=json.dumps(world.values),
        )
        attrs[QUANTITIES_ATTRIBUTE] = json.dumps(quantities)
        attrs[OPTIONS_ATTRIBUTE] = json.dumps(claim_options(parameters))
        signals = {name: values for name, values in signals.items() if name in world.store}
    return CaseData(case.case_id, result.status, result.time, signals, config, attrs, metrics)


def _simulate_batch(
    batch: Sequence[Case], report: Callable[[int, int], None] | None
) -> list[Recorded]:
    """A batch's results, each with what the file keeps of it: what an executor runs. The
    results keep their first and last recorded times, not their signals (the records
    have those), so that a worker sends them once."""
    return [(_without_signals(result), record(result)) for result in _guarded(batch, report)]


def _without_signals(result: CaseResult) -> CaseResult:
    """The result with its first and last recorded times only, and no signals."""
    ends = result.time[[0, -1]] if len(result.time) else result.time
    return dataclasses.replace(result, time=ends, signals={})


def _guarded(batch: Sequence[Case], report: Callable[[int, int], None] | None) -> list[CaseResult]:
    """run_batch, but an unexpected error fails that batch's cases, not the run."""
    try:
        return run_batch(batch, report)
    except Exception as error:  # failure is a value: the other batches go on
        return failed(batch, error)
