"""Crash safety: SIGKILL at many moments, `--resume`, Ctrl-C and SIGTERM (issue: reliability
4, 5, 8; issue 28, 9b).

The experiment here has eight one-second cases in four batches of two (their
`record_every` differ), so a run flushes eight times and a kill can land between any two.
Two families of kill points: wall-clock delays on a real `panc run` subprocess, and
deterministic kills inside the writer (at the N-th HDF5 call of a case being written).
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import h5py
import numpy as np
import pytest
from conftest import PANC, panc_process, short_text, write_run
from rich.console import Console

from panc_cli.config import Experiment, parse_experiment
from panc_cli.engine.simulate import run_batch
from panc_cli.runner import record, run_experiment
from panc_cli.store import PARTIAL, ResultsError, ResultsFile, RunWriter, utc_now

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


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The crash experiment run once, uninterrupted."""
    return write_run(crash_experiment(), tmp_path_factory.mktemp("reference"))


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
    """After a kill: no file, or one `.partial` whose finished cases equal the reference."""
    files = sorted(results_dir.glob("*"))
    if not files:
        return None, []
    assert len(files) == 1 and files[0].name.endswith(".h5" + PARTIAL), files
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


# Seconds after `panc run` starts (imports take about 0.35 s, each batch about 0.2 s).
KILL_DELAYS = (0.05, 0.4, 0.7, 1.0, 1.3, 1.6, 2.0)


@pytest.mark.parametrize("delay", KILL_DELAYS)
def test_sigkill_at_a_wall_clock_moment_then_resume(
    tmp_path: Path, reference: Path, delay: float
) -> None:
    experiments = tmp_path / "crash.yaml"
    experiments.write_text(CRASH_YAML)
    results_dir = tmp_path / "results"
    process = subprocess.Popen(
        [*PANC, "run", str(experiments), "--results-dir", str(results_dir)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    time.sleep(delay)
    process.send_signal(signal.SIGKILL)
    code = process.wait(timeout=60)
    if code == 0:  # finished before the kill: nothing to resume, and nothing lost
        assert_same_run(next(results_dir.glob("*.h5")), reference)
        return
    assert code == -signal.SIGKILL
    complete = list(results_dir.glob("*.h5")) if results_dir.exists() else []
    if complete:  # killed after the rename, while the run was closing
        assert_same_run(complete[0], reference)
        return
    partial, finished = survivors(results_dir, reference) if results_dir.exists() else (None, [])
    print(f"kill after {delay} s: {len(finished)} finished cases kept")
    if partial is not None:
        assert_same_run(resume(partial, results_dir), reference)


# Kill inside the writer, at the N-th call of an HDF5 write (datasets, attributes,
# flushes; `attrs[key] = value` goes through `create`), counted over the whole run.
# A first run without a kill lists the calls.
KILL_SCRIPT = textwrap.dedent(
    """
    import json, os, signal, sys
    import h5py
    from panc_cli.cli import main

    import panc_cli.store.writer as store

    target, calls = int(sys.argv[1]), []
    def counted(original, kind, name_at):
        def call(*args, **kwargs):
            calls.append(f"{kind}:{args[name_at] if len(args) > name_at else ''}")
            if len(calls) == target:
                os.kill(os.getpid(), signal.SIGKILL)
            return original(*args, **kwargs)
        return call
    # The skeleton's attributes go through h5py; a case group's through the store's own
    # writers (owner, name, ...).
    h5py.AttributeManager.create = counted(h5py.AttributeManager.create, "attr", 1)
    store._write_attribute = counted(store._write_attribute, "attr", 1)
    store._write_dataset = counted(store._write_dataset, "dataset", 1)
    h5py.File.flush = counted(h5py.File.flush, "flush", 1)
    sys.argv = ["panc", "run", *sys.argv[2:]]
    try:
        main()
    finally:
        print(json.dumps(calls), file=sys.stderr)
    """
)


def run_kill_script(folder: Path, target: int) -> subprocess.CompletedProcess[str]:
    folder.mkdir(parents=True)
    (folder / "crash.yaml").write_text(CRASH_YAML)
    command = [sys.executable, "-c", KILL_SCRIPT, str(target), str(folder / "crash.yaml")]
    return subprocess.run(
        [*command, "--results-dir", str(folder / "results")],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )


def kill_points(calls: list[str]) -> dict[str, int]:
    """Named 1-based call numbers: in the skeleton, inside the third case, at the end."""
    flushes = [i + 1 for i, c in enumerate(calls) if c == "flush:"]
    statuses = [i + 1 for i, c in enumerate(calls) if c == "attr:status"]
    # statuses: the skeleton's `running`, one per case, the closing one; a flush per case
    assert len(flushes) == CASES and len(statuses) == CASES + 2
    third_start = flushes[1] + 1
    return {
        "skeleton, first attribute": 1,
        "skeleton, last attribute": calls.index("attr:git_commit") + 1,
        "first case, first attribute": calls.index("attr:case_id") + 1,
        "third case, first attribute": third_start,
        "third case, first signal": calls.index("dataset:q", third_start) + 1,
        "third case, middle": (third_start + statuses[3]) // 2,
        "third case, its status": statuses[3],
        "third case, its flush": flushes[2],
        "fourth case, first attribute": flushes[2] + 1,
        "last case, its flush": flushes[-1],
        "closing status": statuses[-1],
    }


# What a kill at each point must keep: None for no file at all (the skeleton is built in
# memory and written at once), else the cases whose group was flushed with its status.
MUST_KEEP = {
    "skeleton, first attribute": None,
    "skeleton, last attribute": None,
    "first case, first attribute": 0,
    "third case, first attribute": 2,
    "third case, first signal": 2,
    "third case, middle": 2,
    "third case, its status": 2,
    "third case, its flush": 2,
    "fourth case, first attribute": 3,
    "last case, its flush": CASES - 1,
    "closing status": CASES,
}


def test_sigkill_inside_the_writer_then_resume(tmp_path: Path, reference: Path) -> None:
    counted = run_kill_script(tmp_path / "count", 0)
    assert counted.returncode == 0, counted.stderr[-2000:]
    points = kill_points(json.loads(counted.stderr.strip().splitlines()[-1]))
    kept: dict[str, int | None] = {}
    for name, target in points.items():
        folder = tmp_path / f"kill-{target}"
        done = run_kill_script(folder, target)
        assert done.returncode == -signal.SIGKILL, (name, done.stderr[-2000:])
        partial, finished = survivors(folder / "results", reference)
        kept[name] = None if partial is None else len(finished)
        if partial is not None:
            assert_same_run(resume(partial, folder / "results"), reference)
    print(f"kill point -> finished cases kept: {kept}")
    assert kept == MUST_KEEP


def test_resume_refuses_when_the_experiment_changed(tmp_path: Path) -> None:
    experiment = crash_experiment()
    writer = RunWriter.create(tmp_path, experiment, utc_now())
    writer.write_case(*record(run_batch([experiment.cases[0]])[0]))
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
    cli = panc_process("run", str(tmp_path / "changed.yaml"), "--resume", str(partial))
    assert cli.returncode == 2, cli.stderr
    assert "experiment changed" in cli.stderr and "Traceback" not in cli.stderr
    assert partial.read_bytes() == before  # refused: the file is untouched
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["changed.yaml", partial.name])


def test_ctrl_c_stops_within_a_second_and_prints_the_resume_command(tmp_path: Path) -> None:
    stop_a_long_run(tmp_path, signal.SIGINT)


def test_sigterm_stops_a_run_as_ctrl_c_does(tmp_path: Path) -> None:
    stop_a_long_run(tmp_path, signal.SIGTERM)


def stop_a_long_run(tmp_path: Path, signum: int) -> None:
    """`signum` to a real `panc run` once a batch is on disk: it stops within a second,
    exit 130, its finished cases kept, and the printed command resumes it."""
    # 300 times the crash experiment's length, so that the interrupt lands mid-run even
    # with the compiled engine on every core.
    long_yaml = CRASH_YAML.replace("duration: 1.0", "duration: 300.0")
    reference = write_run(parse_experiment(long_yaml, "long.yaml"), tmp_path / "reference")
    experiments = tmp_path / "crash.yaml"
    experiments.write_text(long_yaml)
    results_dir = tmp_path / "results"
    process = subprocess.Popen(
        [*PANC, "run", str(experiments), "--results-dir", str(results_dir)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    # Generous: on a loaded machine loading the compiled engine alone takes seconds.
    deadline = time.monotonic() + 180
    while not list(results_dir.glob("*.partial")) and time.monotonic() < deadline:
        time.sleep(0.02)
    (partial,) = results_dir.glob("*.partial")
    # Once a case's signals (about 9.6 MB) are on disk, however busy the machine: three
    # batches at least are still to run. Its size tells, where reading a file that is
    # being written may fail.
    while time.monotonic() < deadline and partial.stat().st_size < 9_000_000:
        time.sleep(0.02)
    assert partial.stat().st_size >= 9_000_000, "no batch was written within the deadline"
    process.send_signal(signum)
    sent = time.monotonic()
    _, err = process.communicate(timeout=30)
    stopped_after = time.monotonic() - sent
    assert process.returncode == 130, err
    assert stopped_after < 1.0  # seconds
    assert "Traceback" not in err and "interrupted; finished cases are kept in" in err
    command = f"panc run {experiments} --resume {partial}"
    assert command in err.replace("\n", "")
    with ResultsFile(partial) as got:
        assert got.attrs["status"] == "incomplete"
        assert len(got.case_ids()) < CASES
    done = panc_process(*command.split()[1:])
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip().splitlines()[-1] == str(partial)[: -len(PARTIAL)]
    assert_same_run(Path(done.stdout.strip().splitlines()[-1]), reference)


# `panc run` whose second case written drops the last reference to an object with a
# weakref callback, and the callback gets a real SIGINT: where Python's own handler put
# the KeyboardInterrupt, it was ignored ("Exception ignored in: ...") and the run went on
# to finish with exit 0.
SIGNAL_IN_A_CALLBACK = textwrap.dedent(
    """
    import signal, sys, weakref
    import panc_cli.store as store
    from panc_cli.cli import main

    write_case, written = store.RunWriter.write_case, []
    class Dropped:
        pass
    def write_and_drop(self, *args, **kwargs):
        write_case(self, *args, **kwargs)
        written.append(1)
        if len(written) == 2:
            dropped = Dropped()
            ref = weakref.ref(dropped, lambda _: signal.raise_signal(signal.SIGINT))
            del dropped  # the callback runs here, and the handler inside it
    store.RunWriter.write_case = write_and_drop
    sys.argv = ["panc", "run", *sys.argv[1:]]
    main()
    """
)


def test_a_signal_inside_a_weakref_callback_still_stops_the_run(
    tmp_path: Path, reference: Path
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
    resumed = panc_process(*command.split()[1:], timeout=120)
    assert resumed.returncode == 0, resumed.stderr
    assert_same_run(Path(resumed.stdout.strip().splitlines()[-1]), reference)


def test_the_same_experiment_twice_gives_bitwise_equal_signals(
    tmp_path: Path, reference: Path
) -> None:
    assert_same_run(write_run(crash_experiment(), tmp_path), reference)


def test_each_batch_is_on_disk_before_the_next_starts(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import panc_cli.runner as runner

    events: list[str] = []
    run_batch_ = runner.run_batch
    flush = h5py.File.flush

    def batch(cases: list, progress: object = None) -> list:
        events.append(f"batch of {len(cases)}")
        return run_batch_(cases, progress)

    def flushed(self: h5py.File) -> None:
        events.append("flush")
        flush(self)

    monkeypatch.setattr(runner, "MAX_BATCH", 3)
    monkeypatch.setattr(runner, "run_batch", batch)
    monkeypatch.setattr(h5py.File, "flush", flushed)
    experiment = parse_experiment(short_text(0.2), "short.yaml")
    quiet = Console(stderr=True, quiet=True)
    runner.run_experiment(experiment, experiment.cases, tmp_path, console=quiet, jobs=1)
    assert events == ["batch of 3", "flush", "flush", "flush"] * 4


def test_batches_on_two_threads_are_each_on_disk_as_they_finish(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import panc_cli.runner as runner

    events: list[str] = []
    run_batch_ = runner.run_batch
    flush = h5py.File.flush

    def batch(cases: list, progress: object = None) -> list:
        events.append(f"batch of {len(cases)}")
        return run_batch_(cases, progress)

    def flushed(self: h5py.File) -> None:
        events.append("flush")
        flush(self)

    monkeypatch.setattr(runner, "MAX_BATCH", 3)
    monkeypatch.setattr(runner, "run_batch", batch)
    monkeypatch.setattr(h5py.File, "flush", flushed)
    experiment = parse_experiment(short_text(0.2), "short.yaml")
    quiet = Console(stderr=True, quiet=True)
    path = runner.run_experiment(
        experiment, experiment.cases, tmp_path, console=quiet, jobs=2
    ).path
    assert events == ["batch of 3", "flush", "flush", "flush"] * 4
    assert_same_run(path, write_run(experiment, tmp_path / "alone"))
