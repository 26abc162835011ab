"""Concurrency (issue: reliability 6): runs side by side, readers beside a writer.

Two `panc run` in one results directory write two files; a `.partial` has one writer at
a time; `panc query`, `panc report` and ResultsFile read finished files while a run
writes another.
"""

from __future__ import annotations

import re
import signal
import subprocess
import threading
import time
from pathlib import Path

from conftest import PANC, panc_here, panc_process, short_text
from test_reliability_crash import CRASH_YAML, assert_same_case, finished_now

from panc_cli.config import parse_experiment
from panc_cli.store import PARTIAL, ResultsFile, RunWriter, reserve_run_id, utc_now


def test_two_runs_at_once_write_two_files(tmp_path: Path) -> None:
    experiments = tmp_path / "crash.yaml"
    experiments.write_text(CRASH_YAML)
    command = [*PANC, "run", str(experiments), "--results-dir", str(tmp_path / "results")]
    runs = [subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)]
    runs.append(
        subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    )
    outputs = [run.communicate(timeout=120) for run in runs]
    assert [run.returncode for run in runs] == [0, 0], [err for _, err in outputs]
    paths = [Path(out.strip().splitlines()[-1]) for out, _ in outputs]
    assert paths[0] != paths[1]
    assert sorted((tmp_path / "results").iterdir()) == sorted(paths)  # no .partial left
    with ResultsFile(paths[0]) as first, ResultsFile(paths[1]) as second:
        assert first.attrs["run_id"] != second.attrs["run_id"]
        assert first.attrs["status"] == second.attrs["status"] == "complete"
        assert sorted(first.case_ids()) == sorted(second.case_ids())
        assert len(first.case_ids()) == 8
        for case_id in first.case_ids():
            assert_same_case(first, second, case_id)


def test_runs_reserving_in_the_same_second_take_different_ids(tmp_path: Path) -> None:
    now = utc_now()
    ids: list[str] = []
    start = threading.Barrier(16)

    def reserve() -> None:
        start.wait()
        ids.append(reserve_run_id(tmp_path, "same", now)[0])

    threads = [threading.Thread(target=reserve) for _ in range(16)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    base = f"{now.strftime('%Y%m%dT%H%M%SZ')}-same"
    assert len(ids) == 16
    assert set(ids) == {base} | {f"{base}-{n}" for n in range(2, 17)}
    partials = list(tmp_path.glob("*.h5" + PARTIAL))
    assert len(partials) == 16
    assert all(p.stat().st_mode & 0o111 == 0 for p in partials)  # data, not programs


def test_a_run_renamed_while_another_reserves_is_not_clobbered(tmp_path: Path) -> None:
    """The race: run A renames `<id>.h5.partial` to `<id>.h5` just as run B checks `<id>`."""
    now = utc_now()
    base = f"{now.strftime('%Y%m%dT%H%M%SZ')}-race"

    def finish_a_first(run_id: str) -> bytes:
        if run_id == base:  # A's rename lands after B saw no `<id>.h5` nor `<id>.h5.partial`
            (tmp_path / f"{base}.h5").write_bytes(b"run A")
        return b""

    run_id, _ = reserve_run_id(tmp_path, "race", now, finish_a_first)
    assert run_id == f"{base}-2"
    assert (tmp_path / f"{base}.h5").read_bytes() == b"run A"
    assert sorted(p.name for p in tmp_path.iterdir()) == [f"{base}-2.h5{PARTIAL}", f"{base}.h5"]


def test_a_partial_has_one_writer(tmp_path: Path) -> None:
    experiment = parse_experiment(CRASH_YAML, "crash.yaml")
    writer = RunWriter.create(tmp_path, experiment, utc_now())
    (tmp_path / "crash.yaml").write_text(CRASH_YAML)
    try:
        done = panc_process("run", str(tmp_path / "crash.yaml"), "--resume", str(writer.path))
    finally:
        writer.close("incomplete")
    assert done.returncode == 2, done.stderr
    assert "another panc run is writing this file" in " ".join(done.stderr.split())
    assert "Traceback" not in done.stderr


def test_readers_read_finished_files_while_a_run_writes(
    tmp_path: Path,
    short_run: Path,
) -> None:
    results = tmp_path / "results"
    results.mkdir()
    finished = results / short_run.name
    finished.write_bytes(short_run.read_bytes())
    experiments = tmp_path / "long.yaml"
    experiments.write_text(short_text().replace("name: short", "name: long"))
    writer = subprocess.Popen(
        [*PANC, "run", str(experiments), "--results-dir", str(results)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        deadline = time.monotonic() + 180  # generous: only a hung run reaches it
        held, _ = finished_now(results)
        while held is None and writer.poll() is None and time.monotonic() < deadline:
            time.sleep(0.005)
            held, _ = finished_now(results)
        assert held is not None, "the run's file was not made in time"
        # Its skeleton held open, the run waits to write its first case (ResultsFile),
        # however short the run: it is still writing when paused. Paused, it holds its
        # file open for writing however long the readers take on a busy machine.
        assert writer.poll() is None
        writer.send_signal(signal.SIGSTOP)
        held.close()
        with ResultsFile(short_run) as want:
            for _ in range(3):
                with ResultsFile(finished) as got:
                    assert got.attrs["status"] == "complete"
                    for case_id in want.case_ids():
                        assert_same_case(got, want, case_id)
        # `latest` is the newest finished run, never the one being written
        # The readers in this process: another process than the writer, as a user's.
        cases = panc_here("query", "cases", "--results-dir", str(results))
        assert cases.returncode == 0, cases.stderr
        assert f"cases of {finished.name[:-3]}" in cases.stdout
        ids = re.findall(r"(?:nominal|disturbed)-(?:plain|neural)-[a-z]{3}", cases.stdout)
        assert len(set(ids)) == 12
        metrics = panc_here("query", "metrics", str(finished), "--format", "csv")
        assert metrics.returncode == 0, metrics.stderr
        assert len(metrics.stdout.strip().splitlines()) == 13  # a header and twelve cases
        assert writer.poll() is None  # the run was writing all along
        out = ("--format", "html", "--out", str(tmp_path / "r"))
        report = panc_here("report", str(finished), *out)
        assert report.returncode == 0, report.stderr
        assert (tmp_path / "r" / "report.html").stat().st_size > 10_000
    finally:
        writer.send_signal(signal.SIGCONT)
        _, err = writer.communicate(timeout=300)
    assert writer.returncode == 0, err
    assert len(list(results.glob("*.h5"))) == 2 and not list(results.glob("*" + PARTIAL))
