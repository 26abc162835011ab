"""Crash safety: SIGKILL at many moments, `--resume`, Ctrl-C and SIGTERM (issue: reliability
4, 5, 8; issue 28, 9b).

The experiment here has eight one-second cases in four batches of two (their
`record_every` differ), so a run flushes eight times and a kill can land between any two.
Two families of kill points: points observed in the file of a real `panc run` subprocess
(held open while the kill is sent), and deterministic kills inside the writer (at the
N-th HDF5 call of a case being written).
"""

from __future__ import annotations

import signal
import subprocess
import sys
import textwrap
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

import numba
import numpy as np
import pytest
from conftest import PANC, panc_here, shared_once, short_text, write_run
from rich.console import Console

from panc_cli.config import Case, Experiment, load_experiment, parse_experiment
from panc_cli.engine.simulate import run_batch
from panc_cli.executors import LocalExecutor, Recorded, Simulate
from panc_cli.runner import record, run_experiment
from panc_cli.store import PARTIAL, ResultsError, ResultsFile, RunWriter, journal, utc_now, writer

CRASH_YAML = """\
name: crash
simulation: {dt: 0.001, duration: 1.0, record_every: 10}
grid: {scenario: [nominal, disturbed], knc: [plain, neural], torque: [ctc, tnc]}
overrides:
  nominal-neural-ctc: {simulation: {record_every: 11}}
  nominal-neural-tnc: {simulation: {record_every: 11}}
  disturbed-plain-ctc: {simulation: {record_every: 12}}
  disturbed-plain-tnc: {simulation: {record_every: 12}}
  disturbed-neural-ctc: {simulation: {record_every: 13}}
  disturbed-neural-tnc: {simulation: {record_every: 13}}
"""
CASES = 8
QUIET = Console(stderr=True, quiet=True)


def crash_experiment() -> Experiment:
    return parse_experiment(CRASH_YAML, "crash.yaml")


def crash_reference_once(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The crash experiment run once for the session, uninterrupted."""
    (path,) = shared_once(
        tmp_path_factory, "crash-reference", lambda f: [write_run(crash_experiment(), f)]
    )
    return path


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The crash experiment run once, uninterrupted."""
    return crash_reference_once(tmp_path_factory)


def assert_same_case(got: ResultsFile, want: ResultsFile, case_id: str) -> None:
    """Bitwise-equal signals, time, metrics and case attributes (wall time aside)."""
    a, b = got.case_attrs(case_id), want.case_attrs(case_id)
    for key in ("status", "message", "steps_completed", "config_sha256", "config_json"):
        assert a[key] == b[key], (case_id, key)
    assert got.signal_names(case_id) == want.signal_names(case_id)
    for name in want.signal_names(case_id):
        t_got, v_got, _ = got.signal(case_id, name)
        t_want, v_want, _ = want.signal(case_id, name)
        np.testing.assert_array_equal(t_got, t_want)  # tolerance: none, bitwise
        np.testing.assert_array_equal(v_got, v_want, err_msg=f"{case_id} {name}")
    assert got.metrics(case_id) == pytest.approx(want.metrics(case_id), rel=0, abs=0, nan_ok=True)


def assert_same_run(got: Path, want: Path) -> None:
    with ResultsFile(got) as a, ResultsFile(want) as b:
        assert sorted(a.case_ids()) == sorted(b.case_ids())
        assert a.attrs["status"] == "complete"
        for case_id in b.case_ids():
            assert_same_case(a, b, case_id)


def survivors(results_dir: Path, reference: Path) -> tuple[Path | None, list[str]]:
    """After a kill: no file, or one `.partial` (with, if the kill landed in a change, its
    undo journal) whose finished cases equal the reference."""
    files = sorted(results_dir.glob("*"))
    if not files:
        return None, []
    assert files[0].name.endswith(".h5" + PARTIAL), files
    assert [file.name for file in files[1:]] in ([], [files[0].name + ".journal"]), files
    if files[0].stat().st_size == 0:  # killed between reserving the id and writing it
        with pytest.raises(ResultsError, match="nothing to resume"):
            resume(files[0], results_dir)
        return None, []
    with ResultsFile(files[0]) as got, ResultsFile(reference) as want:
        assert got.attrs["status"] == "running"  # the kill left no time to close it
        finished = got.case_ids()
        for case_id in finished:
            assert_same_case(got, want, case_id)
    return files[0], finished


def resume(partial: Path, results_dir: Path) -> Path:
    experiment = crash_experiment()
    outcome = run_experiment(
        experiment, experiment.cases, results_dir, resume=str(partial), console=QUIET
    )
    assert outcome.path == partial.with_name(partial.name[: -len(PARTIAL)])
    return outcome.path


# Where a SIGKILL lands in a real `panc run`: before it made any file, or once the file
# holds at least N finished cases (four batches of two). The test holds the `.partial`
# open to read it, and the writer's next change waits for it (ResultsFile): the kill is
# sent while the file is as read, so the case count read is where the kill landed.
KILL_POINTS = {
    "before any file": None,
    "first batch written": 2,
    "half the cases written": 4,
    "all but the last batch": 6,
    "every case written, not closed": CASES,
}


def finished_now(results_dir: Path) -> tuple[ResultsFile | None, int]:
    """The run's `.partial` held open, and its finished cases; (None, 0) if there is no
    readable file yet."""
    partials = list(results_dir.glob("*" + PARTIAL)) if results_dir.exists() else []
    if not partials or partials[0].stat().st_size == 0:
        return None, 0
    try:
        held = ResultsFile(partials[0])
    except ResultsError:  # reserved, its skeleton not yet written
        return None, 0
    return held, len(held.case_ids())


@pytest.mark.parametrize("point", KILL_POINTS)
def test_sigkill_at_an_observed_point_then_resume(
    tmp_path: Path, reference: Path, point: str
) -> None:
    experiments = tmp_path / "crash.yaml"
    experiments.write_text(CRASH_YAML)
    results_dir = tmp_path / "results"
    process = subprocess.Popen(
        [*PANC, "run", str(experiments), "--results-dir", str(results_dir)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    wanted = KILL_POINTS[point]
    held, finished = None, 0
    deadline = time.monotonic() + 180  # generous: only a hung run reaches it
    while wanted is not None and process.poll() is None and time.monotonic() < deadline:
        held, finished = finished_now(results_dir)
        if held is not None and finished >= wanted:
            break
        if held is not None:
            held.close()
        time.sleep(0.005)
    process.send_signal(signal.SIGKILL)
    code = process.wait(timeout=60)
    if held is not None:
        held.close()
    assert code == -signal.SIGKILL, f"the run ended ({code}) before {point}"
    if wanted is None:  # killed during its imports: nothing on disk, nothing blocks a run
        assert not results_dir.exists() or not list(results_dir.iterdir())
        assert_same_run(write_run(crash_experiment(), results_dir), reference)
        return
    assert held is not None, f"no file within the deadline for {point}"
    # the kill landed at `point`: `finished` cases on disk, the run not closed
    assert wanted <= finished <= CASES and (finished < CASES or wanted == CASES)
    partial, kept = survivors(results_dir, reference)
    assert partial is not None and len(kept) == finished, (point, finished, kept)
    print(f"kill at {point}: {finished} finished cases kept")
    assert_same_run(resume(partial, results_dir), reference)


# Kill inside the writer, at a byte of the file: the file-size limit (RLIMIT_FSIZE) of a
# real `panc run` with the system's default action for SIGXFSZ (CPython ignores it), so
# that the write that would pass the limit kills the process, the file cut at the limit.
# The bytes where each case ends on disk come from an uninterrupted run watched between
# cases (`case_ends`); every run of this test writes the same bytes, its experiment
# named `crash.yaml` in its working folder, one case a batch.
LIMITED_SCRIPT = textwrap.dedent(
    """
    import resource, signal, sys
    import panc_cli.runner as runner
    from panc_cli.cli import main
    from panc_cli.engine.simulate import compile_engine

    runner.MAX_BATCH = 1  # as `case_ends` watched it: a batch, the unit written, a case
    compile_engine()  # loaded from numba's cache before the limit, which would stop it
    signal.signal(signal.SIGXFSZ, signal.SIG_DFL)
    limit = int(sys.argv[1])
    resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    sys.argv = ["panc", "run", *sys.argv[2:]]
    main()
    """
)


class Sized(LocalExecutor):
    """The local executor, one case a batch, that keeps the largest size any file of the
    run has reached (`peak`: the `.partial`, or its undo journal, which the file-size
    limit bounds alike) before each case is simulated and once the last is written
    (`sizes`, bytes). A change may write past where it leaves the file (HDF5 frees space
    at its flush), so the limit that stops case k + 1 is the peak once case k is written.
    """

    def __init__(self, results_dir: Path, peak: list[int]) -> None:
        super().__init__(1)
        self.results_dir = results_dir
        self.sizes: list[int] = []
        self.peak = peak

    def plan(self, cases: Sequence[Case], max_batch: int) -> list[list[Case]]:
        return super().plan(cases, 1)

    def completed(
        self,
        batches: Sequence[Sequence[Case]],
        simulate: Simulate,
        report: Callable[[int, int, int], None],
    ) -> Iterator[tuple[int, list[Recorded]]]:
        (partial,) = self.results_dir.glob("*" + PARTIAL)
        self.peak[0] = max(self.peak[0], partial.stat().st_size)
        self.sizes.append(self.peak[0])
        for done in super().completed(batches, simulate, report):
            yield done  # the runner writes the case before asking for the next
            self.sizes.append(self.peak[0])


def case_ends(folder: Path, monkeypatch: pytest.MonkeyPatch) -> tuple[list[int], int]:
    """The size of the file when it holds its skeleton alone, then each case more, and
    the size the whole run reaches (its close too): the uninterrupted run of the crash
    experiment, as `panc run crash.yaml` in `folder`."""
    folder.mkdir()
    (folder / "crash.yaml").write_text(CRASH_YAML)
    monkeypatch.chdir(folder)
    peak = [0]

    def data(file: writer._UndoFile, view: memoryview, offset: int) -> None:
        peak[0] = max(peak[0], offset + len(view))
        put_data(file, view, offset)

    def kept(file: journal.Journal, data: bytes) -> None:
        peak[0] = max(peak[0], file.end + len(data))
        put_kept(file, data)

    put_data, put_kept = writer._UndoFile._put, journal.Journal._put
    monkeypatch.setattr(writer._UndoFile, "_put", data)
    monkeypatch.setattr(journal.Journal, "_put", kept)
    sized = Sized(Path("results"), peak)
    experiment = load_experiment("crash.yaml")
    run_experiment(experiment, experiment.cases, Path("results"), console=QUIET, executor=sized)
    monkeypatch.undo()
    return sized.sizes, peak[0]


def run_limited(folder: Path, limit: int) -> subprocess.CompletedProcess[str]:
    folder.mkdir()
    (folder / "crash.yaml").write_text(CRASH_YAML)
    return subprocess.run(
        [sys.executable, "-c", LIMITED_SCRIPT, str(limit), "crash.yaml"],
        cwd=folder,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )


def limits(ends: list[int]) -> dict[str, tuple[int, int | None]]:
    """Named file-size limits, each with the finished cases a kill there must keep (None:
    the file reserved, nothing written)."""
    third_start, third_end = ends[2], ends[3]
    return {
        "the file reserved, its skeleton not written": (0, None),
        "skeleton whole, first case's first byte": (ends[0], 0),
        "third case, its first byte": (third_start + 1, 2),
        "third case, middle": ((third_start + third_end) // 2, 2),
        "third case, its last byte": (third_end - 1, 2),
        "third case whole, fourth's first byte": (third_end, 3),
        "last case, its last byte": (ends[CASES] - 1, CASES - 1),
    }


def test_sigkill_inside_the_writer_then_resume(
    tmp_path: Path, reference: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    ends, whole = case_ends(tmp_path / "sizes", monkeypatch)
    assert len(ends) == CASES + 1 and ends == sorted(set(ends))  # each case adds bytes
    kept: dict[str, int | None] = {}
    for index, (name, (limit, _)) in enumerate(limits(ends).items()):
        folder = tmp_path / f"kill-{index}"
        done = run_limited(folder, limit)
        assert done.returncode == -signal.SIGXFSZ, (name, done.returncode, done.stderr[-2000:])
        (partial,) = (folder / "results").glob("*" + PARTIAL)
        assert partial.stat().st_size <= limit, name  # the kill landed at the limit
        partial, finished = survivors(folder / "results", reference)
        kept[name] = None if partial is None else len(finished)
        if partial is not None:
            assert_same_run(resume(partial, folder / "results"), reference)
    print(f"kill point -> finished cases kept: {kept}")
    assert kept == {name: keeps for name, (_, keeps) in limits(ends).items()}
    # At the size the whole run reaches (its close writes past the last case's, a heap
    # for the status: HDF5 allocates it there) nothing passes the limit.
    assert whole >= ends[CASES]
    done = run_limited(tmp_path / "kill-none", whole)
    assert done.returncode == 0, done.stderr[-2000:]
    assert_same_run(next((tmp_path / "kill-none" / "results").glob("*.h5")), reference)


def test_resume_refuses_when_the_experiment_changed(tmp_path: Path) -> None:
    experiment = crash_experiment()
    writer = RunWriter.create(tmp_path, experiment, utc_now())
    writer.expect([case.case_id for case in experiment.cases])
    writer.write_batch([record(run_batch([experiment.cases[0]])[0])])
    partial = writer.close("incomplete")
    before = partial.read_bytes()
    changed = CRASH_YAML.replace("record_every: 10}", "record_every: 20}")
    (tmp_path / "changed.yaml").write_text(changed)
    with pytest.raises(
        ResultsError, match="experiment changed for finished cases nominal-plain-ctc"
    ):
        changed_experiment = parse_experiment(changed, "changed.yaml")
        run_experiment(
            changed_experiment,
            changed_experiment.cases,
            tmp_path,
            resume=str(partial),
            console=QUIET,
        )
    cli = panc_here("run", str(tmp_path / "changed.yaml"), "--resume", str(partial))
    assert cli.returncode == 2, cli.stderr
    assert "experiment changed" in cli.stderr and "Traceback" not in cli.stderr
    assert partial.read_bytes() == before  # refused: the file is untouched
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["changed.yaml", partial.name])


# The first two batches of 100 s cases (seconds each, however fast the machine): a signal
# sent as the second batch starts lands in its middle, where only the checks inside a
# batch stop it within a second. The last two, after the stop, stay 1 s long.
LONG_YAML = (
    CRASH_YAML.replace("duration: 1.0", "duration: 100.0")
    .replace("record_every: 12}", "record_every: 12, duration: 1.0}")
    .replace("record_every: 13}", "record_every: 13, duration: 1.0}")
)


@pytest.fixture(scope="module")
def long_reference(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The crash experiment with 100 s cases, run once, uninterrupted."""
    return write_run(parse_experiment(LONG_YAML, "long.yaml"), tmp_path_factory.mktemp("long"))


def test_ctrl_c_stops_within_a_second_and_prints_the_resume_command(
    tmp_path: Path,
    long_reference: Path,
) -> None:
    stop_a_long_run(tmp_path, long_reference, signal.SIGINT)


def test_sigterm_stops_a_run_as_ctrl_c_does(
    tmp_path: Path,
    long_reference: Path,
) -> None:
    stop_a_long_run(tmp_path, long_reference, signal.SIGTERM)


def stop_a_long_run(
    tmp_path: Path,
    reference: Path,
    signum: int,
) -> None:
    """`signum` to a real `panc run` once its first batch is on disk: it stops within a
    second, exit 130, its finished cases kept, and the printed command (through `main()`
    here: the stop was the real process's) resumes it."""
    experiments = tmp_path / "crash.yaml"
    experiments.write_text(LONG_YAML)
    results_dir = tmp_path / "results"
    process = subprocess.Popen(
        [*PANC, "run", str(experiments), "--results-dir", str(results_dir)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    # Generous: on a loaded machine loading the compiled engine alone takes seconds.
    deadline = time.monotonic() + 180
    held, finished = finished_now(results_dir)
    while finished < 2 and process.poll() is None and time.monotonic() < deadline:
        if held is not None:
            held.close()
        time.sleep(0.005)
        held, finished = finished_now(results_dir)
    assert held is not None and finished == 2, "the first batch was not written in time"
    # Sent while the file is held open, so that the run is in its second batch (the
    # next write waits for this reader), and the file let go at once.
    process.send_signal(signum)
    sent = time.monotonic()
    held.close()
    _, err = process.communicate(timeout=30)
    stopped_after = time.monotonic() - sent
    assert process.returncode == 130, err
    assert stopped_after < 1.0  # seconds
    assert "Traceback" not in err and "interrupted; finished cases are kept in" in err
    (partial,) = results_dir.glob("*" + PARTIAL)
    command = f"panc run {experiments} --resume {partial}"
    assert command in err.replace("\n", "")
    with ResultsFile(partial) as got:
        assert got.attrs["status"] == "incomplete"
        assert len(got.case_ids()) == 2  # the second batch's results dropped
    done = panc_here(*command.split()[1:])
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip().splitlines()[-1] == str(partial)[: -len(PARTIAL)]
    assert_same_run(Path(done.stdout.strip().splitlines()[-1]), reference)


# `panc run` whose second case written (one a batch) drops the last reference to an object with a
# weakref callback, and the callback gets a real SIGINT: where Python's own handler put
# the KeyboardInterrupt, it was ignored ("Exception ignored in: ...") and the run went on
# to finish with exit 0.
SIGNAL_IN_A_CALLBACK = textwrap.dedent(
    """
    import signal, sys, weakref
    import panc_cli.runner as runner
    import panc_cli.store as store
    from panc_cli.cli import main

    runner.MAX_BATCH = 1  # a batch, the unit written, of one case
    write_batch, written = store.RunWriter.write_batch, []
    class Dropped:
        pass
    def write_and_drop(self, *args, **kwargs):
        write_batch(self, *args, **kwargs)
        written.append(1)
        if len(written) == 2:
            dropped = Dropped()
            ref = weakref.ref(dropped, lambda _: signal.raise_signal(signal.SIGINT))
            del dropped  # the callback runs here, and the handler inside it
    store.RunWriter.write_batch = write_and_drop
    sys.argv = ["panc", "run", *sys.argv[1:]]
    main()
    """
)


def test_a_signal_inside_a_weakref_callback_still_stops_the_run(
    tmp_path: Path,
    reference: Path,
) -> None:
    experiments = tmp_path / "crash.yaml"
    experiments.write_text(CRASH_YAML)
    results_dir = tmp_path / "results"
    done = subprocess.run(
        [sys.executable, "-c", SIGNAL_IN_A_CALLBACK, str(experiments), "--results-dir",
         str(results_dir)],
        capture_output=True, text=True, timeout=120, check=False,
    )  # fmt: skip
    assert done.returncode == 130, done.stderr
    assert "Traceback" not in done.stderr and "Exception ignored" not in done.stderr
    (partial,) = results_dir.glob("*" + PARTIAL)
    command = f"panc run {experiments} --resume {partial}"
    assert command in done.stderr.replace("\n", "")
    with ResultsFile(partial) as kept:
        assert kept.attrs["status"] == "incomplete"
        assert len(kept.case_ids()) == 2  # stopped at the check after the second case
    resumed = panc_here(*command.split()[1:])
    assert resumed.returncode == 0, resumed.stderr
    assert_same_run(Path(resumed.stdout.strip().splitlines()[-1]), reference)


def test_the_same_experiment_twice_gives_bitwise_equal_signals(
    tmp_path: Path, reference: Path
) -> None:
    assert_same_run(write_run(crash_experiment(), tmp_path), reference)


class Watching(LocalExecutor):
    """The local executor, in batches of three cases, that opens the run's `.partial`
    read-only before each batch starts and once the last is written, and keeps what is
    on disk each time (`seen`), with the threads numba had in each batch (`threads`)."""

    def __init__(self, results_dir: Path, jobs: int) -> None:
        super().__init__(jobs)
        self.results_dir = results_dir
        self.seen: list[tuple[str, dict[str, str]]] = []
        self.threads: list[int] = []
        self.batches: list[list[str]] = []

    def plan(self, cases: Sequence[Case], max_batch: int) -> list[list[Case]]:
        return super().plan(cases, 3)

    def look(self) -> None:
        (partial,) = self.results_dir.glob("*" + PARTIAL)
        with ResultsFile(partial) as on_disk:
            statuses = {c: on_disk.case_attrs(c)["status"] for c in on_disk.case_ids()}
            self.seen.append((on_disk.attrs["status"], statuses))

    def completed(
        self,
        batches: Sequence[Sequence[Case]],
        simulate: Simulate,
        report: Callable[[int, int, int], None],
    ) -> Iterator[tuple[int, list[Recorded]]]:
        def counted(
            batch: Sequence[Case], progress: Callable[[int, int], None] | None
        ) -> list[Recorded]:
            self.threads.append(numba.get_num_threads())
            return simulate(batch, progress)

        self.batches = [[c.case_id for c in batch] for batch in batches]
        self.look()  # the skeleton alone
        for index, records in super().completed(batches, counted, report):
            yield index, records  # the runner writes the batch before asking for the next
            self.look()


def watched_run(results_dir: Path, jobs: int) -> tuple[Path, Watching]:
    """The 12 paper cases over 0.2 s, in four batches of three, watched between batches."""
    experiment = parse_experiment(short_text(0.2), "short.yaml")
    watching = Watching(results_dir, jobs)
    path = run_experiment(
        experiment, experiment.cases, results_dir, console=QUIET, executor=watching
    ).path
    return path, watching


def assert_batch_by_batch(path: Path, watching: Watching) -> None:
    """Before each batch, the file held exactly the batches before it, each case with its
    status; the run was `running` until it closed."""
    with ResultsFile(path) as done:
        assert done.attrs["status"] == "complete"
        final = {c: done.case_attrs(c)["status"] for c in done.case_ids()}
    assert len(final) == 12 and set(final.values()) == {"ok"}
    assert [len(batch) for batch in watching.batches] == [3, 3, 3, 3]
    written = [c for batch in watching.batches for c in batch]
    expected = [("running", {c: final[c] for c in written[: 3 * k]}) for k in range(5)]
    assert watching.seen == expected


def test_each_batch_is_on_disk_before_the_next_starts(tmp_path: Path) -> None:
    path, watching = watched_run(tmp_path, jobs=1)
    assert_batch_by_batch(path, watching)
    assert watching.threads == [1] * 4


def test_batches_on_two_threads_are_each_on_disk_as_they_finish(tmp_path: Path) -> None:
    """A real two-thread run (numba's pool has two threads or more, and each batch runs
    on two), written batch by batch, bit for bit the run on one thread."""
    assert numba.config.NUMBA_NUM_THREADS >= 2, "this machine has one core: no second thread"
    path, watching = watched_run(tmp_path / "two", jobs=2)
    assert_batch_by_batch(path, watching)
    assert watching.threads == [2] * 4
    one, alone = watched_run(tmp_path / "one", jobs=1)
    assert alone.threads == [1] * 4
    assert_same_run(path, one)
