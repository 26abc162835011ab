"""Writing a run's file (issue 28, items 1, 2, 4 and 6): what `--resume` accepts, what a
file records of its experiment, write faults (a file-size limit, a full disk), and
readers of a `.partial` while it is written or after a kill.

Faults are real: RLIMIT_FSIZE in the `panc run` process, a 2 MB tmpfs when the tests run
as root. A resumed run is compared with an uninterrupted one dataset by dataset, bit for
bit (the files' bytes differ: run ids and times do).
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import resource
import shlex
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import h5py
import numpy as np
import pytest
from conftest import PANC, PAPER, panc_here, panc_process, short_text, write_run
from test_reliability_crash import CRASH_YAML, crash_reference_once

from panc_cli.config import parse_experiment
from panc_cli.store import PARTIAL, ResultsFile, RunWriter, utc_now

ROOT = Path(__file__).resolve().parent.parent
NEURAL = [f"{s}-neural-{t}" for s in ("nominal", "disturbed") for t in ("ctc", "nnc", "tnc")]


def bits(values: np.ndarray) -> np.ndarray:
    """The raw bytes of an array: equal arrays of NaNs compare equal, -0.0 and 0.0 not."""
    return np.ascontiguousarray(values).view(np.uint8)


def case_bits(results: ResultsFile, case_id: str) -> dict[str, bytes]:
    """The raw bytes of every number a file holds of one case: its time, its signals and
    its metrics."""
    data = results.case_data(case_id)
    found = {"time": bits(data.time).tobytes()}
    found.update({name: bits(values).tobytes() for name, values in data.signals.items()})
    metrics = np.array([data.metrics[name] for name in sorted(data.metrics)])
    found["metrics"] = bits(metrics).tobytes()
    return found


def assert_bitwise_equal_runs(got: Path, want: Path) -> None:
    """Every case of `want` is in `got` with the same time, signals and metrics, bit for
    bit, the same metric names and the same attributes (the wall time aside), and the
    same study table, column by column, bit for bit."""
    with ResultsFile(got) as a, ResultsFile(want) as b:
        assert a.attrs["status"] == "complete"
        assert sorted(a.case_ids()) == sorted(b.case_ids())
        for case_id in b.case_ids():
            assert case_bits(a, case_id) == case_bits(b, case_id), case_id
            assert sorted(a.metrics(case_id)) == sorted(b.metrics(case_id)), case_id
            x, y = a.case_attrs(case_id), b.case_attrs(case_id)
            assert {k: v for k, v in x.items() if k != "wall_time_s"} == {
                k: v for k, v in y.items() if k != "wall_time_s"
            }, case_id
        want_table, got_table = b.table("study"), a.table("study")
        assert (want_table is None) == (got_table is None)
        if want_table is not None and got_table is not None:
            assert list(got_table[0]) == list(want_table[0])
            for column, values in want_table[0].items():
                if column == "wall_time_s":
                    continue
                if values.dtype == object:
                    assert got_table[0][column].tolist() == values.tolist(), column
                else:
                    assert np.array_equal(bits(got_table[0][column]), bits(values)), column


def file_digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def one_line(text: str) -> str:
    return " ".join(text.split())


# --- item 2: the resolved experiment -------------------------------------------------


def test_a_run_records_its_resolved_experiment_beside_the_file(tmp_path: Path) -> None:
    experiments = tmp_path / "short.yaml"
    experiments.write_text(short_text(0.2))
    done = panc_here(
        "run",
        str(experiments),
        "--set",
        "robot.mass=29.85372",
        "--only",
        "nominal-plain-ctc",
        "--results-dir",
        str(tmp_path / "results"),
    )
    assert done.returncode == 0, done.stderr
    with ResultsFile(done.stdout.strip().splitlines()[-1]) as run:
        attrs = run.attrs
    assert attrs["experiment_yaml"] == short_text(0.2)  # verbatim: 29.85 is not in it
    assert "29.85372" not in attrs["experiment_yaml"]
    resolved = json.loads(attrs["experiment_resolved"])
    assert resolved["robot"]["mass"] == 29.85372
    assert resolved["simulation"]["duration"] == 0.2
    assert attrs["experiment_resolved"] == json.dumps(resolved, sort_keys=True)
    digest = hashlib.sha256(attrs["experiment_resolved"].encode()).hexdigest()
    assert attrs["experiment_resolved_sha256"] == digest
    assert attrs["experiment_path"] == str(experiments)


# --- item 1: what --resume accepts ---------------------------------------------------


def interrupted_run(
    folder: Path,
    text: str,
    source: str,
    sets: tuple[str, ...] = (),
    selection: tuple[str, ...] = (),
) -> Path:
    """A `.partial` of `text` stopped before its first case, as Ctrl-C leaves one."""
    experiment = parse_experiment(text, source, sets)
    writer = RunWriter.create(folder, experiment, utc_now(), selection)
    return writer.close("incomplete")


def test_a_study_is_not_resumed_into_the_paper_runs_file(tmp_path: Path) -> None:
    """The issue's example: `panc run examples/robustness.yaml --resume <paper>.partial`."""
    results = tmp_path / "results"
    partial = interrupted_run(results, PAPER.read_text(), "experiments.yaml")
    before = file_digest(partial)
    study = ROOT / "examples" / "robustness.yaml"
    where = ("--resume", str(partial), "--results-dir", str(results))
    done = panc_here("run", str(study), *where)
    assert done.returncode == 2, done.stderr
    said = one_line(done.stderr)
    assert "Traceback" not in done.stderr
    assert f"{partial}: cannot resume this run with what was asked" in said
    assert f'experiment name: "paper" in the run, "robustness" in {study}' in said
    assert "resolved experiment (the file after every --set) differs at 11 keys: " in said
    assert "cases: {} in the run, not set now" in said
    assert f"resume it with: panc run experiments.yaml --resume {partial}" in said
    assert file_digest(partial) == before  # refused: not a byte written
    assert sorted(results.iterdir()) == [partial]


def test_resume_refuses_another_selection_or_set_and_names_the_right_command(
    tmp_path: Path,
) -> None:
    experiments = tmp_path / "short.yaml"
    experiments.write_text(short_text(0.2))
    results = tmp_path / "results"
    partial = interrupted_run(
        results, short_text(0.2), str(experiments), ("robot.mass=29.85372",), ("nominal-*",)
    )
    before = file_digest(partial)
    common = ("--results-dir", str(results), "--resume", str(partial))
    refused = panc_here("run", str(experiments), "--only", "disturbed-*", *common)
    assert refused.returncode == 2, refused.stderr
    said = one_line(refused.stderr)
    assert "experiment name" not in said
    assert "differs at 1 key: robot.mass: 29.85372 in the run, 22.9644 now" in said
    assert "--only: 'nominal-*' in the run, 'disturbed-*' asked" in said
    command = (
        f"panc run {experiments} --only 'nominal-*' --set robot.mass=29.85372 --resume {partial}"
    )
    assert f"resume it with: {command}" in said
    assert file_digest(partial) == before
    # The command it names finishes the run.
    done = panc_here(*shlex.split(command)[1:], "--results-dir", str(results))
    assert done.returncode == 0, done.stderr
    with ResultsFile(done.stdout.strip().splitlines()[-1]) as run:
        assert run.case_ids() == [c for c in run.case_ids() if c.startswith("nominal-")]
        assert len(run.case_ids()) == 6
        assert json.loads(run.attrs["experiment_resolved"])["robot"]["mass"] == 29.85372


def test_an_older_file_without_its_resolved_experiment_is_compared_by_what_it_has(
    tmp_path: Path,
) -> None:
    experiments = tmp_path / "crash.yaml"
    experiments.write_text(CRASH_YAML)
    results = tmp_path / "results"
    partial = interrupted_run(results, CRASH_YAML, str(experiments), ("robot.mass=25",))
    with h5py.File(partial, "a") as file:
        for key in ("experiment_resolved", "experiment_resolved_sha256", "experiment_path"):
            del file.attrs[key]
    before = file_digest(partial)
    common = ("--results-dir", str(results), "--resume", str(partial))
    refused = panc_here("run", str(experiments), *common)
    assert refused.returncode == 2, refused.stderr
    said = one_line(refused.stderr)
    assert '--set: ["robot.mass=25"] in the run, [] asked' in said
    assert f"resume it with: panc run {experiments} --set robot.mass=25 --resume" in said
    assert file_digest(partial) == before
    done = panc_here("run", str(experiments), "--set", "robot.mass=25", *common)
    assert done.returncode == 0, done.stderr
    with ResultsFile(done.stdout.strip().splitlines()[-1]) as run:
        assert len(run.case_ids()) == 8
        assert json.loads(run.attrs["experiment_resolved"])["robot"]["mass"] == 25


# --- item 4: write faults ------------------------------------------------------------


@pytest.fixture(scope="module")
def crash_reference(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The crash experiment (eight cases, four batches) run once, uninterrupted."""
    return crash_reference_once(tmp_path_factory)


def limited(limit: int) -> Callable[[], None]:
    """A preexec_fn that limits the size of every file the process writes to `limit`
    bytes (CPython ignores SIGXFSZ, so writes past it fail with EFBIG)."""
    return lambda: resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))


def panc_run_limited(limit: int, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [*PANC, "run", *args],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
        preexec_fn=limited(limit),
    )


def assert_fault_reported(
    done: subprocess.CompletedProcess[str], partial: Path, cause: str
) -> str:
    """The fault's message: exit 1, one message naming the file and the cause, the
    resume command; no traceback. Returns the resume command."""
    assert done.returncode == 1, done.stderr
    assert "Traceback" not in done.stderr and "Exception ignored" not in done.stderr
    assert "internal error" not in done.stderr
    said = one_line(done.stderr)
    assert f"panc run: could not write {partial}: {cause}" in said
    assert f"its finished cases are kept in {partial}" in said
    (command,) = re.findall(r"resume with: (panc run .*? --resume \S+)", said)
    assert command.endswith(f"--resume {partial}")
    return command


def finished_cases(partial: Path) -> dict[str, dict[str, bytes]]:
    """What a `panc query cases` shows of a `.partial` (exit 0, never "damaged"), and the
    raw bytes of every number of its finished cases."""
    listed = panc_here("query", "cases", str(partial))
    assert listed.returncode == 0, listed.stderr
    assert "damaged" not in listed.stderr
    with ResultsFile(partial) as results:
        kept = {case_id: case_bits(results, case_id) for case_id in results.case_ids()}
    assert all(case_id in listed.stdout for case_id in kept)
    return kept


@pytest.mark.parametrize("share", [0.15, 0.5, 0.85, 0.99])
def test_a_file_size_limit_ends_the_run_cleanly_and_a_resume_gives_the_same_run(
    tmp_path: Path,
    crash_reference: Path,
    share: float,
) -> None:
    experiments = tmp_path / "crash.yaml"
    experiments.write_text(CRASH_YAML)
    results = tmp_path / "results"
    limit = int(crash_reference.stat().st_size * share)
    done = panc_run_limited(limit, str(experiments), "--results-dir", str(results))
    (partial,) = results.glob(f"*{PARTIAL}")
    command = assert_fault_reported(done, partial, "File too large (EFBIG)")
    assert command == f"panc run {experiments} --resume {partial}"
    kept = finished_cases(partial)
    with ResultsFile(partial) as run:
        assert run.attrs["status"] == "incomplete"
    # Under the same limit, a resume fails the same way and keeps every finished case.
    again = panc_run_limited(limit, *shlex.split(command)[2:])
    assert_fault_reported(again, partial, "File too large (EFBIG)")
    kept_again = finished_cases(partial)
    assert {case: kept_again[case] for case in kept} == kept  # nothing rewritten or cut
    # The limit lifted (this process has none), the resume finishes a run equal to the
    # uninterrupted one.
    resumed = panc_here(*shlex.split(command)[1:])
    assert resumed.returncode == 0, resumed.stderr
    final = Path(resumed.stdout.strip().splitlines()[-1])
    assert final == partial.with_name(partial.name[: -len(PARTIAL)])
    assert_bitwise_equal_runs(final, crash_reference)
    print(f"limit {limit} B: {len(kept)} cases kept, then {len(kept_again)}")


def test_a_file_size_limit_below_the_new_files_size_leaves_no_file(
    tmp_path: Path, crash_reference: Path
) -> None:
    experiments = tmp_path / "crash.yaml"
    experiments.write_text(CRASH_YAML)
    results = tmp_path / "results"
    done = panc_run_limited(2000, str(experiments), "--results-dir", str(results))
    assert done.returncode == 1, done.stderr
    assert "Traceback" not in done.stderr
    said = one_line(done.stderr)
    assert "could not write" in said and "File too large (EFBIG)" in said
    assert "nothing was written; run it again once that is fixed" in said
    assert list(results.iterdir()) == []


@contextmanager
def tmpfs(folder: Path, size: str) -> Iterator[Path]:
    """A tmpfs of `size` mounted at `folder` (root only), unmounted at the end."""
    folder.mkdir()
    mount = ["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(folder)]
    subprocess.run(mount, check=True)
    try:
        yield folder
    finally:
        subprocess.run(["umount", "-l", str(folder)], check=False)


@pytest.mark.skipif(os.geteuid() != 0, reason="mounting a tmpfs needs root (CI runs as root)")
def test_a_full_disk_ends_the_run_cleanly_and_a_resume_gives_the_same_run(tmp_path: Path) -> None:
    # two batches (a batch is the unit written): the disk fills in the second
    other = ", ".join(f"{case}: {{simulation: {{record_every: 9}}}}" for case in NEURAL)
    text = short_text(5.0).replace("overrides: {}", f"overrides: {{{other}}}")
    assert other in text
    experiments = tmp_path / "short.yaml"
    experiments.write_text(text)
    reference = write_run(parse_experiment(text, str(experiments)), tmp_path / "reference")
    assert reference.stat().st_size > 2 * 2**20  # more than the disk holds
    with tmpfs(tmp_path / "disk", "2m") as disk:
        done = panc_process("run", str(experiments), "--results-dir", str(disk))
        (partial,) = disk.glob(f"*{PARTIAL}")
        command = assert_fault_reported(done, partial, "No space left on device (ENOSPC)")
        kept = finished_cases(partial)
        assert 0 < len(kept) < 12
        refused = panc_process(*shlex.split(command)[1:])  # the disk still full
        assert_fault_reported(refused, partial, "No space left on device (ENOSPC)")
        again = finished_cases(partial)
        assert {case: data for case, data in again.items() if case in kept} == kept
        subprocess.run(["mount", "-o", "remount,size=16m", str(disk)], check=True)
        resumed = panc_here(*shlex.split(command)[1:])
        assert resumed.returncode == 0, resumed.stderr
        assert_bitwise_equal_runs(Path(resumed.stdout.strip().splitlines()[-1]), reference)


# --- item 6: reading a .partial ------------------------------------------------------

# `panc run` of batches of one case each, each at least 50 ms long: the file changes
# many times a second for seconds, however fast the machine.
ONE_CASE_BATCHES = textwrap.dedent(
    """
    import sys, time
    import panc_cli.runner as runner
    from panc_cli.cli import main
    runner.MAX_BATCH = 1
    simulate = runner._simulate_batch
    def paced(*args):
        time.sleep(0.05)
        return simulate(*args)
    runner._simulate_batch = paced
    sys.argv = ["panc", "run", *sys.argv[1:]]
    main()
    """
)
# Worlds of the study that the readers read while it runs, of 8 cases each, a batch a
# case: enough batches for READS reads while the run writes, and the hold after them.
MANY_SAMPLES = 15
MANY_CASES = CRASH_YAML.replace("name: crash", "name: many") + textwrap.dedent(
    f"""\
    study:
      samples: {MANY_SAMPLES}
      seed: 1
      vary:
        robot.mass: {{uniform: {{low: 20.0, high: 26.0}}}}
    """
)
READS, API_READS = 12, 30  # `panc query cases` while the run writes, and between them


def digest_of_partial(partial: Path) -> str:
    """`file_digest` of `partial`, or of its `.h5` if its run has renamed it (an atomic
    rename, after which the `.partial` never comes back)."""
    try:
        return file_digest(partial)
    except FileNotFoundError:
        return file_digest(partial.with_name(partial.name[: -len(PARTIAL)]))


def test_readers_of_a_partial_being_written_see_finished_cases_never_damage(
    tmp_path: Path,
) -> None:
    experiments = tmp_path / "many.yaml"
    experiments.write_text(MANY_CASES)
    results = tmp_path / "results"
    writer = subprocess.Popen(
        [sys.executable, "-c", ONE_CASE_BATCHES, str(experiments), "--results-dir", str(results)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    seen: list[int] = []
    try:
        deadline = time.monotonic() + 120
        while not list(results.glob(f"*{PARTIAL}")) and time.monotonic() < deadline:
            time.sleep(0.02)
        (partial,) = results.glob(f"*{PARTIAL}")
        while len([n for n in seen if n > 0]) < READS and len(seen) < 5 * READS:
            if writer.poll() is not None:
                break
            for _ in range(API_READS):  # in this process: the API's reader
                with ResultsFile(partial) as run:
                    for case_id in run.case_ids()[-3:]:
                        run.metrics(case_id)
                        run.signal(case_id, "e")
            # `panc query cases` here too: another process than the writer, as a user's
            listed = panc_here(
                "query", "cases", str(partial), "--format", "csv"
            )  # fmt: skip
            assert "damaged" not in listed.stderr, listed.stderr
            assert listed.returncode == 0, listed.stderr
            seen.append(len(listed.stdout.strip().splitlines()) - 1)
        # Holding the file open holds its writer: nothing of it changes meanwhile. Its
        # rename to `.h5` at the end does not wait for the reader, and keeps the bytes.
        held = writer.poll() is None
        if held:
            with ResultsFile(partial) as run:
                before = (digest_of_partial(partial), run.case_ids())
                time.sleep(1.0)
                assert (digest_of_partial(partial), run.case_ids()) == before
    finally:
        _, err = writer.communicate(timeout=600)
    assert writer.returncode == 0, err
    print(f"cases seen by each read: {seen}; the writer held by a reader: {held}")
    assert seen == sorted(seen)  # finished cases stay
    assert len([n for n in seen if 0 < n < 8 * MANY_SAMPLES]) >= 2  # read while the run wrote


FEW_CASES = MANY_CASES.replace(f"samples: {MANY_SAMPLES}", "samples: 2")


@pytest.fixture(scope="module")
def few_reference(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """The study of two samples (sixteen cases): its experiment file, and its run made
    once, uninterrupted, from that file."""
    experiments = tmp_path_factory.mktemp("few") / "many.yaml"
    experiments.write_text(FEW_CASES)
    experiment = parse_experiment(FEW_CASES, str(experiments))
    return experiments, write_run(experiment, experiments.parent / "reference")


def test_a_run_killed_while_writing_its_study_table_is_incomplete_not_damaged(
    tmp_path: Path,
    few_reference: tuple[Path, Path],
) -> None:
    """A `/study` group half made (no `columns`, written last): the readers say the run is
    incomplete and give the command that finishes it, which does."""
    experiments, reference = few_reference
    results = tmp_path / "results"
    results.mkdir()
    partial = results / (reference.name + PARTIAL)
    shutil.copy(reference, partial)
    with h5py.File(partial, "a") as file:
        file.attrs["status"] = "running"
        file.attrs["run_id"] = reference.name.removesuffix(".h5")
        del file["study"].attrs["columns"]
        del file["study/claim_options"]
    for command in (["query", "cases"], ["query", "study"], ["claims"]):
        done = panc_here(*command, str(partial))
        said = one_line(done.stderr)
        assert done.returncode == 2, done.stderr
        assert "damaged" not in said and "run the experiment again" not in said
        assert f"{partial}: this run is incomplete: it was stopped while it wrote" in said
        assert "its /study table (status running); its finished cases are kept" in said
        assert f"Finish it with: panc run {experiments} --resume {partial}" in said
    resumed = panc_here("run", str(experiments), "--resume", str(partial))
    assert resumed.returncode == 0, resumed.stderr
    assert_bitwise_equal_runs(Path(resumed.stdout.strip().splitlines()[-1]), reference)


# `panc run` that kills itself (SIGKILL) in the middle of writing its study table, after
# its N-th column.
KILL_IN_TABLE = textwrap.dedent(
    """
    import os, signal, sys
    import h5py
    from panc_cli import store
    from panc_cli.cli import main
    target, made = int(sys.argv[1]), []
    write_table, create_dataset = store.RunWriter.write_table, h5py.Group.create_dataset
    def table(self, *args):
        h5py.Group.create_dataset = column
        return write_table(self, *args)
    def column(self, *args, **kwargs):
        made.append(1)
        if len(made) == target:
            os.kill(os.getpid(), signal.SIGKILL)
        return create_dataset(self, *args, **kwargs)
    store.RunWriter.write_table = table
    sys.argv = ["panc", "run", *sys.argv[2:]]
    main()
    """
)


@pytest.mark.parametrize("column", [1, 30])
def test_a_sigkill_inside_the_study_table_leaves_a_readable_resumable_file(
    tmp_path: Path,
    column: int,
    few_reference: tuple[Path, Path],
) -> None:
    experiments, reference = few_reference
    results = tmp_path / "results"
    where = ("--results-dir", str(results))
    killed = subprocess.run(
        [sys.executable, "-c", KILL_IN_TABLE, str(column), str(experiments), *where],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert killed.returncode == -signal.SIGKILL, killed.stderr[-2000:]
    (partial,) = results.glob(f"*{PARTIAL}")
    # The kill landed inside the table's change, before its flush: the file is as the
    # last case left it, no table on disk, every case listed.
    with h5py.File(partial, "r") as file:
        assert "study" not in file
    listed = panc_here("query", "cases", str(partial))
    assert "damaged" not in listed.stderr and "Traceback" not in listed.stderr
    assert listed.returncode == 0 and "(the file given), running" in listed.stderr
    assert len(listed.stdout.strip().splitlines()) > 16
    resumed = panc_here("run", str(experiments), "--resume", str(partial))
    assert resumed.returncode == 0, resumed.stderr
    assert_bitwise_equal_runs(Path(resumed.stdout.strip().splitlines()[-1]), reference)
