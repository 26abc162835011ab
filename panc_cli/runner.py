"""A run: cases through the engine into a results file, with progress and resume."""

from __future__ import annotations

import json
import time
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from rich.console import Console
from rich.progress import (
    BarColumn,
    Progress,
    TaskProgressColumn,
    TextColumn,
    TimeRemainingColumn,
)

from panc_cli.config import Case, Experiment
from panc_cli.cores import available_cores
from panc_cli.engine.kernel import set_threads
from panc_cli.engine.simulate import (
    CaseResult,
    compile_engine,
    failed,
    plan_batches,
    run_batch,
    steps_of,
)
from panc_cli.metrics import CaseData, compute_metrics
from panc_cli.store import PARTIAL, ResultsError, RunWriter, resolve_run, utc_now
from panc_cli.vocabulary import plural

# Cases per batch: a batch is the unit of work written to disk (and lost to a kill).
MAX_BATCH = 1024


class RunInterrupted(Exception):
    """Ctrl-C during a run; `path` is the resumable `.partial` file."""

    def __init__(self, path: Path) -> None:
        super().__init__(str(path))
        self.path = path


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
    resume: str, results_dir: Path, experiment: Experiment, cases: Sequence[Case]
) -> tuple[RunWriter, dict[str, str]]:
    """The writer of the run to finish, and its finished cases (id -> config hash).

    Refuses a run whose finished cases were made from other parameters than `cases`.
    """
    path = resolve_run(resume, results_dir)
    if not path.name.endswith(PARTIAL):
        raise ResultsError(f"{path}: this run is complete; there is nothing to resume")
    writer = RunWriter(path)
    wanted = {c.case_id: c.config_sha256() for c in cases}
    done = writer.finished_cases()
    changed = [
        case_id for case_id, sha in done.items() if case_id in wanted and wanted[case_id] != sha
    ]
    if changed:
        writer.abandon()
        raise ResultsError(
            f"{path}: the experiment changed for finished cases {', '.join(changed)}; "
            "resume only with the experiment file that started the run, or start a new run"
        )
    writer.record_experiment(experiment)
    return writer, done


def run_experiment(
    experiment: Experiment,
    cases: Sequence[Case],
    results_dir: Path,
    resume: str | None = None,
    console: Console | None = None,
    jobs: int | None = None,
    selection: Sequence[str] = (),
    run_name: str | None = None,
) -> RunOutcome:
    """Simulate `cases` and write them to a new results file (or finish `resume`).

    selection: the `--only` globs that chose `cases`, and run_name the `--name`, both
    recorded in the file and its run id (RunWriter.create).

    Batches run one after another, each on `jobs` threads (default: every core this
    process may use); each batch's cases are written and flushed as soon as it finishes.
    """
    console = console or Console(stderr=True)
    set_threads(available_cores() if jobs is None else jobs)
    results_dir = Path(results_dir)
    if cases:  # before any file is made: compiling may take a while, and be interrupted
        _prepare_engine(console)
    if resume is not None:
        writer, done = _open_resume(resume, results_dir, experiment, cases)
    else:
        writer = RunWriter.create(results_dir, experiment, utc_now(), selection, run_name)
        done = {}
    # _open_resume refused any finished case whose parameters changed.
    kept = [c.case_id for c in cases if c.case_id in done]
    todo = [c for c in cases if c.case_id not in done]
    try:
        results = _simulate_and_write(plan_batches(todo, MAX_BATCH), writer, console)
    except KeyboardInterrupt:
        writer.close("incomplete")
        raise RunInterrupted(writer.path) from None
    except BaseException:
        writer.close("incomplete")
        raise
    note = _short_tails(results)
    if note:
        console.print(note, markup=False)
    not_ok = [(case_id, *writer.case_status(case_id)) for case_id in kept]
    not_ok = [item for item in not_ok if item[1] != "ok"]
    not_ok += [(r.case.case_id, r.status, r.message) for r in results if r.status != "ok"]
    path = writer.close("complete")
    return RunOutcome(path, results, not_ok)


def _simulate_and_write(
    batches: Sequence[Sequence[Case]], writer: RunWriter, console: Console
) -> list[CaseResult]:
    """Run the batches one after another, writing each batch's cases as it finishes, with
    a progress bar for all cases and one per batch (time reached, rate, then statuses)."""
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

        for index, batch in enumerate(batches):
            batch_results = _guarded(batch, lambda k, n, index=index: report(index, k, n))
            for result in batch_results:
                writer.write_case(*record(result))
            results.extend(batch_results)
            done = _summary(batch_results)
            progress.update(tasks[index], completed=steps_of(batch[0]), clock=done)
            progress.update(overall, advance=len(batch_results))
            progress.refresh()
    return results


def _summary(results: Sequence[CaseResult]) -> str:
    """A finished batch in a few words: the time its cases reached, and their statuses."""
    dt = results[0].case.parameters.simulation.dt
    reached = max(r.steps_completed for r in results) * dt
    if len(results) == 1:
        (result,) = results
        return f"{result.status} at t = {result.steps_completed * dt:.4g} s"
    counts = Counter(r.status for r in results)
    return f"t = {reached:.4g} s, " + ", ".join(f"{n:,} {status}" for status, n in counts.items())


def _short_tails(results: Sequence[CaseResult]) -> str:
    """A note on the cases that ran to their end in less time than their tail window, or ''."""
    short = [
        r.case.parameters.metrics.tail_window
        for r in results
        if r.status == "ok" and r.time[-1] - r.time[0] < r.case.parameters.metrics.tail_window
    ]
    if not short:
        return ""
    return (
        f"note: {plural(len(short), 'case')} ran for less than the tail window "
        f"({max(short):g} s): their tail metrics cover the whole run (metric tail_duration)"
    )


def record(result: CaseResult) -> tuple[CaseData, dict[str, float]]:
    """What the results file keeps of an engine result: the case group's record (its
    attributes of docs/results.md, status and signals) and its metrics."""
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
        "steps_completed": result.steps_completed,
        "dt": simulation.dt,
        "record_every": simulation.record_every,
        "wall_time_s": result.wall_time_s,
    }
    data = CaseData(
        case.case_id, result.status, result.time, result.signals, json.loads(config_json), attrs
    )
    tail_window = case.parameters.metrics.tail_window
    return data, compute_metrics(result.time, result.signals, tail_window)


def _prepare_engine(console: Console) -> None:
    """Load the compiled engine, or compile it on a machine's first run, and say so."""
    with console.status("loading the engine (the first run on a machine compiles it)"):
        seconds = compile_engine()
    if seconds is not None:
        console.print(f"compiling the engine, once: {seconds:.1f} s")


def _guarded(batch: Sequence[Case], report: Callable[[int, int], None]) -> list[CaseResult]:
    """run_batch, but an unexpected error fails that batch's cases, not the run."""
    try:
        return run_batch(batch, report)
    except Exception as error:  # failure is a value: the other batches go on
        return failed(batch, error)
