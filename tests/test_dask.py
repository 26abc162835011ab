"""`panc run --executor dask` (issue 16): the same file as a local run, and its faults.

Every test here starts real processes: `panc run` and, on 127.0.0.1, a `dask scheduler`
and `dask worker`s (tests/dask_cluster.py), or the LocalCluster panc starts itself; every
wait is bounded. Files are compared with the local executor's, signals bitwise.
"""

from __future__ import annotations

import io
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from conftest import PANC, PAPER, ROOT, panc_process, run_main, short_text, write_run
from dask_cluster import OTHER_VERSION, START_SECONDS, WITHOUT_PANC, Cluster, free_port
from rich.console import Console
from test_reliability_crash import assert_same_case, assert_same_run
from test_study import SMALL

import panc_cli
from panc_cli.config import parse_experiment
from panc_cli.executors import ClusterRefused, DaskExecutor
from panc_cli.store import PARTIAL, ResultsFile

QUIET = Console(stderr=True, quiet=True)
# Seconds a `panc run` of this module may take before the test fails instead of hanging.
RUN_SECONDS = 180
# Extra cases of 40 s, three kinds in turn, each its own start: on one thread a batch of a
# few takes tenths of a second, so that a kill that follows a look at once lands inside one.
# A row every 40 steps: 1000 rows, so that a case's signals are about 320 kB on disk.
MANY_CASES, MANY_DURATION, MANY_RECORD_EVERY = 40, 40.0, 40
KINDS = (
    ("nominal", "plain", "ctc"),
    ("disturbed", "neural", "tnc"),
    ("disturbed", "plain", "nnc"),
)


def many_text(duration: float = MANY_DURATION, record_every: int = MANY_RECORD_EVERY) -> str:
    """An experiment of one grid case and MANY_CASES extra cases of `duration` seconds."""
    lines = [
        "name: many",
        f"simulation: {{duration: {duration}, record_every: {record_every}}}",
        "grid: {scenario: [disturbed], knc: [neural], torque: [tnc]}",
        "cases:",
    ]
    for i in range(MANY_CASES):
        scenario, knc, torque = KINDS[i % len(KINDS)]
        start = f"{{relative: [0.2, -0.3, {0.5 + 0.001 * i:.3f}]}}"
        lines.append(
            f"  w{i:03d}: {{scenario: {scenario}, knc: {knc}, torque: {torque}, "
            f"robot: {{q0: {start}}}}}"
        )
    return "\n".join(lines) + "\n"


def _file_and_reference(folder: Path, text: str) -> tuple[Path, Path]:
    """`text` as folder/many.yaml, and its run by the local executor."""
    (folder / "many.yaml").write_text(text)
    return folder / "many.yaml", write_run(parse_experiment(text, "many.yaml"), folder / "local")


@pytest.fixture(scope="module")
def many(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """The many-case file, and its run by the local executor."""
    return _file_and_reference(tmp_path_factory.mktemp("many"), many_text())


@pytest.fixture(scope="module")
def short(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """The paper suite shortened to 2 s, and its run by the local executor."""
    folder = tmp_path_factory.mktemp("short")
    (folder / "short.yaml").write_text(short_text(2.0))
    reference = write_run(parse_experiment(short_text(2.0), "short.yaml"), folder / "local")
    return folder / "short.yaml", reference


@pytest.fixture(scope="module")
def two_workers(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Cluster]:
    """A scheduler and two workers of one thread, for the tests that leave it whole: a
    worker killed comes back, started again by its nanny. Each test waits for both."""
    with Cluster(tmp_path_factory.mktemp("cluster")) as cluster:
        cluster.add_worker(nanny=True)
        cluster.add_worker(nanny=True)
        yield cluster


def the_file(results_dir: Path, pattern: str = "*.h5") -> Path:
    (path,) = results_dir.glob(pattern)
    return path


def wait_for(condition: object, seconds: float, what: str) -> None:
    """Poll `condition()` every 20 ms; fail the test after `seconds`."""
    deadline = time.monotonic() + seconds
    while not condition():  # type: ignore[operator]
        if time.monotonic() > deadline:
            pytest.fail(f"waited {seconds:g} s for {what}")
        time.sleep(0.02)


def finished_in(results_dir: Path) -> int:
    """The cases of the `.partial` file in `results_dir`, read while its run may still
    write it: 0 before the file is there or while it cannot be read."""
    partials = list(results_dir.glob("*" + PARTIAL)) if results_dir.exists() else []
    try:
        with ResultsFile(partials[0]) as results:
            return len(results.case_ids())
    except Exception:  # none yet, or caught between two writes
        return 0


def written_bytes(results_dir: Path) -> int:
    """The size of the `.partial` file in `results_dir`, 0 before it is there."""
    partials = list(results_dir.glob("*" + PARTIAL)) if results_dir.exists() else []
    return partials[0].stat().st_size if partials else 0


def test_a_local_cluster_writes_the_file_of_the_local_executor(
    tmp_path: Path, short: tuple[Path, Path]
) -> None:
    """A 3 s suite: the cluster takes longer to start than to run it, and says so; its
    workers' scratch folder is not left in the working folder."""
    experiments, reference = short
    done = panc_process(
        "run", str(experiments), "--executor", "dask", "--jobs", "2",
        "--results-dir", str(tmp_path / "results"), cwd=tmp_path, timeout=RUN_SECONDS,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "Dask: 2 workers, 2 threads at a LocalCluster" in done.stderr
    said = " ".join(done.stderr.split())
    assert re.search(
        r"note: starting the Dask cluster on this machine took [\d.]+ s, longer than the "
        r"[\d.]+ s it then ran the cases for; a run this small is quicker without it "
        r"\(--executor local\)",
        said,
    ), said
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results"]
    assert re.search(r"all cases .*100% [\d,]+ robot-steps/s", done.stderr), done.stderr
    assert_same_run(Path(done.stdout.strip().splitlines()[-1]), reference)


def test_a_study_on_a_local_cluster_equals_the_local_executors(tmp_path: Path) -> None:
    experiments = tmp_path / "small.yaml"
    experiments.write_text(SMALL)
    reference = write_run(parse_experiment(SMALL, str(experiments)), tmp_path / "local")
    done = panc_process(
        "run", str(experiments), "--executor", "dask", "--jobs", "2",
        "--results-dir", str(tmp_path / "dask"), timeout=RUN_SECONDS,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    got_path = Path(done.stdout.strip().splitlines()[-1])
    assert_same_run(got_path, reference)
    with ResultsFile(got_path) as got, ResultsFile(reference) as want:
        (table_got, _), (table_want, _) = got.table("study"), want.table("study")
        assert list(table_got) == list(table_want)
        for column, values in table_want.items():
            if column != "wall_time_s":
                np.testing.assert_array_equal(table_got[column], values, err_msg=column)


def readme_commands() -> list[str]:
    """The commands of README's "Beyond one machine" that start a cluster by hand."""
    text = (ROOT / "README.md").read_text()
    section = text.split("## Beyond one machine", 1)[1].split("\n## ", 1)[0]
    block = re.search(r"```text\n(.*?)```", section, re.DOTALL)
    assert block, "no command block in Beyond one machine"
    commands = [line.split("  #", 1)[0].strip() for line in block.group(1).splitlines()]
    return [command for command in commands if command]


def test_the_readme_commands_run_on_loopback(tmp_path: Path, short: tuple[Path, Path]) -> None:
    scheduler, worker, run = readme_commands()
    assert scheduler.startswith("dask scheduler --host ") and worker.startswith("dask worker ")
    assert run.startswith("panc run experiments.yaml --executor dask --scheduler ")
    port = str(free_port())

    def loopback(command: str) -> list[str]:
        words = command.replace("SCHEDULER_HOST", "127.0.0.1").replace("8786", port).split()
        if words[:2] == ["dask", "scheduler"]:
            words[words.index("--host") + 1] = "127.0.0.1"  # loopback only, whatever it says
        return [str(Path(PANC[0]).parent / words[0]), *words[1:]]

    reference = short[1]
    shutil.copy(PAPER, tmp_path / "experiments.yaml")
    processes = []
    try:
        for command in (scheduler, worker):
            log = open(tmp_path / f"{command.split()[1]}.log", "wb")  # noqa: SIM115
            processes.append(subprocess.Popen(loopback(command), stdout=log, stderr=log))
        done = subprocess.run(
            [*loopback(run), "--set", "simulation.duration=2", "--results-dir", "results"],
            cwd=tmp_path, capture_output=True, text=True, timeout=RUN_SECONDS, check=False,
        )  # fmt: skip
    finally:
        for process in reversed(processes):
            process.terminate()
            process.wait(timeout=30)
    assert done.returncode == 0, done.stderr
    assert "Dask: 1 worker" in done.stderr
    assert_same_run(tmp_path / done.stdout.strip().splitlines()[-1], reference)


def test_a_worker_killed_during_a_batch_its_batch_runs_again_elsewhere(
    tmp_path: Path, many: tuple[Path, Path], two_workers: Cluster
) -> None:
    experiments, reference = many
    results_dir = tmp_path / "results"
    cluster = two_workers
    cluster.client.wait_for_workers(2, timeout=START_SECONDS)
    process = subprocess.Popen(
        [*PANC, "run", str(experiments), "--executor", "dask", "--scheduler",
         cluster.address, "--results-dir", str(results_dir)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    victim, pid = sorted(cluster.worker_pids().items())[0]
    wait_for(lambda: finished_in(results_dir) > 0, 60, "a finished batch")
    # A batch takes tenths of a second; the kill follows the look at once.
    wait_for(lambda: cluster.client.processing([victim])[victim], 60, "a batch on it")
    os.kill(pid, signal.SIGKILL)
    kept = finished_in(results_dir)
    out, err = process.communicate(timeout=RUN_SECONDS)
    assert process.returncode == 0, err
    print(f"worker killed with {kept} of {MANY_CASES + 1} cases written")
    assert kept < MANY_CASES + 1
    assert_same_run(Path(out.strip().splitlines()[-1]), reference)


def test_the_client_killed_its_partial_file_resumes_with_either_executor(
    tmp_path: Path, many: tuple[Path, Path], two_workers: Cluster
) -> None:
    experiments, reference = many
    results_dir = tmp_path / "results"
    cluster = two_workers
    cluster.client.wait_for_workers(2, timeout=START_SECONDS)
    dask = ["--executor", "dask", "--scheduler", cluster.address]
    process = subprocess.Popen(
        [*PANC, "run", str(experiments), *dask, "--results-dir", str(results_dir)],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    wait_for(lambda: finished_in(results_dir) > 0, 60, "a finished batch")
    partial = the_file(results_dir, "*" + PARTIAL)
    process.send_signal(signal.SIGKILL)
    assert process.wait(timeout=30) == -signal.SIGKILL
    with ResultsFile(partial) as kept:
        assert kept.attrs["status"] == "running"  # killed: no time to close it
        assert 0 < len(kept.case_ids()) < MANY_CASES + 1
    other = tmp_path / "other"
    other.mkdir()
    shutil.copy(partial, other / partial.name)
    for executor, folder in (([], results_dir), (dask, other)):
        done = panc_process(
            "run", str(experiments), *executor, "--results-dir", str(folder),
            "--resume", str(folder / partial.name), timeout=RUN_SECONDS,
        )  # fmt: skip
        assert done.returncode == 0, done.stderr
        assert_same_run(Path(done.stdout.strip().splitlines()[-1]), reference)


def test_ctrl_c_with_a_local_cluster_keeps_the_finished_batches_and_resumes(
    tmp_path: Path, many: tuple[Path, Path]
) -> None:
    stop_a_local_cluster_run(tmp_path, many, signal.SIGINT)


def test_sigterm_with_a_local_cluster_keeps_the_finished_batches_and_resumes(
    tmp_path: Path, many: tuple[Path, Path]
) -> None:
    stop_a_local_cluster_run(tmp_path, many, signal.SIGTERM)


def stop_a_local_cluster_run(tmp_path: Path, many: tuple[Path, Path], signum: int) -> None:
    """`signum` to a real `panc run` on a LocalCluster (of one worker: the stop does not
    depend on how many) once a case is on disk: exit 130, its finished batches kept, and
    the printed command resumes it."""
    experiments, reference = many
    results_dir = tmp_path / "results"
    process = subprocess.Popen(
        [*PANC, "run", str(experiments), "--jobs", "1", "--executor", "dask",
         "--results-dir", str(results_dir)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    # A case's signals (about 320 kB) on disk: its size tells, where reading a file that
    # is being written may fail.
    wait_for(lambda: written_bytes(results_dir) > 320_000, 60, "a finished case")
    partial = the_file(results_dir, "*" + PARTIAL)
    process.send_signal(signum)
    sent = time.monotonic()
    _, err = process.communicate(timeout=60)
    assert process.returncode == 130, err
    assert time.monotonic() - sent < 15  # s: the cluster's shutdown included
    assert "Traceback" not in err
    command = f"panc run {experiments} --jobs 1 --executor dask --resume {partial}"
    assert command in err.replace("\n", "")
    with ResultsFile(partial) as kept:
        assert kept.attrs["status"] == "incomplete"
        assert len(kept.case_ids()) < MANY_CASES + 1
    done = panc_process(*command.split()[1:], timeout=RUN_SECONDS)
    assert done.returncode == 0, done.stderr
    assert_same_run(Path(done.stdout.strip().splitlines()[-1]), reference)


def children(pid: int) -> set[int]:
    """The processes that `pid` started, and theirs, from /proc."""
    found: set[int] = set()
    for task in Path(f"/proc/{pid}/task").iterdir():
        for child in (task / "children").read_text().split():
            found |= {int(child), *children(int(child))}
    return found


def running(pid: int) -> bool:
    """Whether process `pid` is there and not a zombie (one nothing has reaped yet)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except (FileNotFoundError, ProcessLookupError):
        return False


def test_a_second_ctrl_c_leaves_the_local_cluster_without_waiting(
    tmp_path: Path, many: tuple[Path, Path]
) -> None:
    experiments, _ = many
    results_dir = tmp_path / "results"
    process = subprocess.Popen(
        [*PANC, "run", str(experiments), "--executor", "dask", "--results-dir",
         str(results_dir)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    said: list[str] = []
    reader = threading.Thread(target=lambda: said.extend(process.stderr or []))
    reader.start()
    wait_for(lambda: written_bytes(results_dir) > 320_000, 60, "a finished case")
    partial = the_file(results_dir, "*" + PARTIAL)
    cluster = children(process.pid)  # the LocalCluster's worker processes among them
    process.send_signal(signal.SIGINT)
    wait_for(lambda: any("stopping the Dask cluster" in line for line in said), 60, "a stop")
    process.send_signal(signal.SIGINT)
    assert process.wait(timeout=60) == 130
    reader.join(timeout=60)
    err = "".join(said)
    assert "Traceback" not in err and "aborted" not in err, err
    assert f"--executor dask --resume {partial}" in err.replace("\n", "")
    with ResultsFile(partial) as kept:
        assert kept.attrs["status"] == "incomplete"
    wait_for(lambda: not any(running(pid) for pid in cluster), 30, "the workers to end")


@pytest.mark.parametrize(
    "address",
    ["not a url", "tcp://127.0.0.1", "127.0.0.1:8786", "tcp://a host:8786"],
)
def test_a_malformed_scheduler_address_is_refused_before_connecting(
    tmp_path: Path,
    address: str,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    (tmp_path / "short.yaml").write_text(short_text(0.1))
    run = ["run", str(tmp_path / "short.yaml"), "--executor", "dask"]
    results = ["--results-dir", str(tmp_path / "results")]
    said = "not a Dask scheduler address; give it as tcp://HOST:PORT"
    # --scheduler: refused before Dask is loaded, here, where importing it fails (the
    # refusal would then be another one, that Dask is missing).
    with monkeypatch.context() as no_dask:
        no_dask.setitem(sys.modules, "distributed", None)
        code = run_main([*run, "--scheduler", address, *results], monkeypatch)
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.startswith(f"--scheduler {address!r}") and said in err, err
    assert "Traceback" not in err
    assert not (tmp_path / "results").exists()  # nothing written
    # --scheduler-file: Dask loaded first, so a real process, which ends without a word
    # from Dask's threads at exit.
    scheduler_file = tmp_path / "scheduler.json"
    scheduler_file.write_text(json.dumps({"type": "Scheduler", "address": address}))
    done = panc_process(*run, "--scheduler-file", str(scheduler_file), *results, timeout=60)
    assert done.returncode == 2, done.stderr
    assert done.stderr.startswith(f"--scheduler-file {scheduler_file}"), done.stderr
    assert said in done.stderr
    assert "Traceback" not in done.stderr and "Exception ignored" not in done.stderr
    assert not (tmp_path / "results").exists()  # nothing written


def _run_until_a_batch_is_written(
    experiments: Path, address: str, results_dir: Path
) -> subprocess.Popen[str]:
    """`panc run` of `experiments` on the scheduler at `address`, its output captured as
    text, once its first batch is in `results_dir`."""
    process = subprocess.Popen(
        [*PANC, "run", str(experiments), "--executor", "dask", "--scheduler", address,
         "--results-dir", str(results_dir)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    wait_for(lambda: finished_in(results_dir) > 0, 60, "a finished batch")
    return process


def test_a_scheduler_lost_mid_run_keeps_the_finished_batches_and_resumes(
    tmp_path: Path, many: tuple[Path, Path]
) -> None:
    experiments, reference = many
    results_dir = tmp_path / "results"
    with Cluster(tmp_path) as cluster:
        cluster.add_worker()
        process = _run_until_a_batch_is_written(experiments, cluster.address, results_dir)
        cluster.lose_scheduler()
        _, err = process.communicate(timeout=RUN_SECONDS)
    assert process.returncode == 1, err
    assert "Traceback" not in err and "ERROR" not in err, err
    partial = the_file(results_dir, "*" + PARTIAL)
    lost = f"panc: the Dask scheduler at {cluster.address} was lost"
    assert err.count(lost) == 1 and f"finished cases are kept in {partial}" in err
    command = f"panc run {experiments} --executor dask --scheduler {cluster.address} --resume"
    assert f"{command} {partial}" in err.replace("\n", "")
    with ResultsFile(partial) as kept, ResultsFile(reference) as want:
        assert kept.attrs["status"] == "incomplete"
        assert 0 < len(kept.case_ids()) < MANY_CASES + 1
        for case_id in kept.case_ids():
            assert_same_case(kept, want, case_id)
    (tmp_path / "again").mkdir()
    with Cluster(tmp_path / "again", port=cluster.port) as again:  # the scheduler back
        again.add_worker()
        done = panc_process(*command.split()[1:], str(partial), timeout=RUN_SECONDS)
    assert done.returncode == 0, done.stderr
    assert_same_run(Path(done.stdout.strip().splitlines()[-1]), reference)


def test_no_scheduler_at_the_address_exits_2_within_10_s(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "short.yaml").write_text(short_text(0.1))
    address = f"tcp://127.0.0.1:{free_port()}"
    scheduler_file = tmp_path / "scheduler.json"
    scheduler_file.write_text(f'{{"type": "Scheduler", "address": "{address}"}}')
    missing = tmp_path / "missing.json"
    run = ["run", str(tmp_path / "short.yaml"), "--executor", "dask"]
    results = ["--results-dir", str(tmp_path / "results")]
    started = time.monotonic()  # a real process for the address, as a user gives it
    done = panc_process(*run, "--scheduler", address, *results, timeout=60)
    assert time.monotonic() - started < 10  # s, process start included
    assert done.returncode == 2, done.stderr
    said = f"no Dask scheduler answered at {address} within"
    assert said in done.stderr and "Traceback" not in done.stderr
    assert not (tmp_path / "results").exists()  # nothing written
    for where, said in (  # the same command in this process, from a scheduler file
        (["--scheduler-file", str(scheduler_file)], f"{address} (from --scheduler-file "),
        (["--scheduler-file", str(missing)], f"--scheduler-file {missing}: no such file"),
    ):
        started = time.monotonic()
        code = run_main([*run, *where, *results], monkeypatch)
        assert time.monotonic() - started < 10  # s
        err = capsys.readouterr().err
        assert code == 2, err
        assert said in err and "Traceback" not in err
        assert not (tmp_path / "results").exists()  # nothing written


@pytest.mark.parametrize(
    ("prelude", "found"),
    [(WITHOUT_PANC, "has no panc (its Python"), (OTHER_VERSION, "has panc 0.0.1")],
    ids=["without-panc", "another-version"],
)
def test_a_worker_unfit_for_panc_exits_3_naming_it(
    tmp_path: Path, prelude: str, found: str
) -> None:
    (tmp_path / "short.yaml").write_text(short_text(0.1))
    with Cluster(tmp_path) as cluster:
        cluster.add_worker(prelude)
        (worker,) = cluster.client.nthreads()
        done = panc_process(
            "run", str(tmp_path / "short.yaml"), "--executor", "dask", "--scheduler",
            cluster.address, "--results-dir", str(tmp_path / "results"), timeout=RUN_SECONDS,
        )  # fmt: skip
    assert done.returncode == 3, done.stderr
    said = f"panc: the Dask worker at {worker} {found}"
    assert said in done.stderr and f"this client panc {panc_cli.__version__}" in done.stderr
    assert "Traceback" not in done.stderr
    assert not (tmp_path / "results").exists()  # refused before the file


def test_a_worker_with_another_version_joining_late_stops_the_run_at_exit_3(
    tmp_path: Path, many: tuple[Path, Path]
) -> None:
    experiments, reference = many
    results_dir = tmp_path / "results"
    with Cluster(tmp_path) as cluster:
        first = cluster.add_worker()
        process = _run_until_a_batch_is_written(experiments, cluster.address, results_dir)
        # The first worker held still while the other one joins: the scheduler gives the
        # late worker batches still queued, however fast the first would have run them.
        first.send_signal(signal.SIGSTOP)
        try:
            cluster.add_worker(OTHER_VERSION)
        finally:
            first.send_signal(signal.SIGCONT)
        _, err = process.communicate(timeout=RUN_SECONDS)
    assert process.returncode == 3, err
    assert "has panc 0.0.1, this client panc" in err and "Traceback" not in err
    with ResultsFile(the_file(results_dir, "*" + PARTIAL)) as kept, ResultsFile(reference) as want:
        assert kept.attrs["status"] == "incomplete"
        assert len(kept.case_ids()) < MANY_CASES + 1
        for case_id in kept.case_ids():  # finished batches only, each equal to the local one
            assert_same_case(kept, want, case_id)


def test_options_that_do_not_go_together_are_refused(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "short.yaml").write_text(short_text(0.1))
    for options, said in (
        (["--scheduler", "tcp://127.0.0.1:1"], "--scheduler needs --executor dask"),
        (["--executor", "threads"], "--executor threads: choose local or dask"),
        (["--executor", "dask", "--scheduler", "tcp://a:1", "--scheduler-file", "f"],
         "give one, not both"),
        (["--executor", "dask", "--scheduler", "tcp://a:1", "--jobs", "2"],
         "leave --jobs out"),
    ):  # fmt: skip
        code = run_main(["run", str(tmp_path / "short.yaml"), *options], monkeypatch)
        err = capsys.readouterr().err
        assert code == 2, (options, err)
        assert said in err and "Traceback" not in err
    with pytest.raises(ClusterRefused):
        DaskExecutor("tcp://a:1", Path("f"))


def test_a_scheduler_address_is_tcp_host_port() -> None:
    for address in ("tcp://10.0.0.5:8786", "tcp://node-1.cluster:1", "tcp://[::1]:65535"):
        assert DaskExecutor(address).scheduler == address
    for address in (
        "", "tls://10.0.0.5:8786", "tcp://10.0.0.5:0", "tcp://10.0.0.5:65536",
        "tcp://10.0.0.5:port", "tcp://:8786", "tcp://[::1:8786", "tcp://::1:8786",
        "tcp://[10.0.0.5]:8786", "tcp://-node:8786", "tcp://user@node:8786",
        "tcp://node:8786/path", "tcp://node:8786 ",
    ):  # fmt: skip
        with pytest.raises(ClusterRefused, match=r"give it as tcp://HOST:PORT"):
            DaskExecutor(address)


def test_dask_batches_give_every_worker_thread_work() -> None:
    experiment = parse_experiment(many_text(), "many.yaml")
    executor = DaskExecutor()
    executor.threads = 2
    batches = executor.plan(experiment.cases, max_batch=1024)
    assert len(batches) >= 4 * 2
    assert sorted(c.case_id for b in batches for c in b) == sorted(
        c.case_id for c in experiment.cases
    )


def test_the_cluster_note_is_said_only_when_starting_took_longer_than_running() -> None:
    """The rule of the note, on a DaskExecutor whose LocalCluster started `ready_in` s
    before the cases ran for 5 s; a scheduler's cluster (no LocalCluster) says nothing."""
    said = []
    for ready_in, local in ((4.0, True), (6.0, True), (6.0, False)):
        executor = DaskExecutor()
        out = io.StringIO()
        executor.console = Console(file=out, width=200)
        executor.cluster = object() if local else None
        executor.ready_in, executor.ready_at = ready_in, time.monotonic() - 5.0
        executor._say_if_it_did_not_pay()
        said.append(out.getvalue())
    assert said[0] == "" and said[2] == ""
    assert said[1].startswith("note: starting the Dask cluster on this machine took 6.0 s")


def test_a_connection_closed_while_a_result_is_gathered_is_the_scheduler_lost() -> None:
    """The scheduler lost while a finished batch's result is gathered through it: the
    future raises a CommClosedError (seen once under load, then told as a batch that
    failed, exit 3), not the cancellation the others get. Both are the scheduler lost;
    another error of a batch is the batch's."""
    from distributed.comm import CommClosedError

    from panc_cli.errors import WorkerError
    from panc_cli.executors import SchedulerLost

    class Failed:
        def __init__(self, error: Exception) -> None:
            self.error = error

        def result(self) -> bytes:
            raise self.error

    cancelled = Exception("cancelled")
    cancelled.reason = "scheduler-connection-lost"  # type: ignore[attr-defined]
    batch = parse_experiment(short_text(0.1), "s.yaml").cases[:2]
    for error in (CommClosedError("in <TCP (closed) ConnectionPool.gather>: closed"), cancelled):
        executor = DaskExecutor()
        with pytest.raises(SchedulerLost, match="was lost"):
            executor._records(Failed(error), batch)
        assert executor.lost
    executor = DaskExecutor()
    with pytest.raises(WorkerError, match="the batch of 2 cases from nominal-plain-ctc failed"):
        executor._records(Failed(ValueError("bad")), batch)
    assert not executor.lost
