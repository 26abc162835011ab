"""Outputs complete under their final name, or absent (`panc_cli.outputs`): `panc report`,
`panc plot` and `panc export` under real faults (a file-size limit, a full tmpfs) and
real signals (SIGINT, SIGTERM, SIGKILL of the report's parent), each through the real
command. An older complete file under the name is left byte for byte as it was.
"""

from __future__ import annotations

import hashlib
import os
import resource
import shutil
import signal
import subprocess
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from conftest import PANC, run_main

CASE = "nominal-plain-ctc"  # the case of the fewest figures
WAIT = 300.0  # s: the longest a step of a test waits for what it awaits, on a busy machine


def _contents(folder: Path) -> dict[str, bytes]:
    """Every file under `folder` by its relative path, with its bytes."""
    return {
        str(path.relative_to(folder)): path.read_bytes()
        for path in sorted(folder.rglob("*"))
        if path.is_file()
    }


def _digests(files: dict[str, bytes]) -> dict[str, str]:
    """The sha256 of each file of `_contents`: what the tests compare, since pytest would
    take minutes to explain a difference of the bytes themselves."""
    return {name: hashlib.sha256(data).hexdigest() for name, data in files.items()}


def _limited(limit: int) -> Callable[[], None]:
    """A child's preexec_fn: files written may grow to `limit` bytes (then EFBIG)."""

    def limit_size() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    return limit_size


def _panc(*args: str, limit: int | None = None) -> subprocess.CompletedProcess[str]:
    """`panc ARGS` in a process of its own, its file size limited to `limit` bytes."""
    return subprocess.run(
        [*PANC, *args],
        capture_output=True,
        text=True,
        check=False,
        timeout=WAIT,
        preexec_fn=None if limit is None else _limited(limit),
    )


def _commands(results: Path, folder: Path) -> dict[str, tuple[str, ...]]:
    """Each writing command, by the file it writes into `folder` (NAMES)."""
    return {
        "report.pdf": ("report", str(results), "--case", CASE, "--format", "pdf", "--out"),
        "report.html": ("report", str(results), "--case", CASE, "--format", "html", "--out"),
        "e_c.png": ("plot", str(results), "--case", CASE, "--signal", "e_c", "--out"),
        "e_c.svg": ("plot", str(results), "--case", CASE, "--signal", "e_c", "--out"),
        "case.csv": ("export", str(results), "--case", CASE, "--out"),
        "case.nc": ("export", str(results), "--case", CASE, "--out"),
    }


def _out(name: str, folder: Path) -> str:
    """The --out of the command writing `name`: the folder for a report, else the file."""
    return str(folder if name.startswith("report.") else folder / name)


@pytest.fixture(scope="module")
def written(short_run: Path, tmp_path_factory: pytest.TempPathFactory) -> dict[str, bytes]:
    """Each output of `_commands`, written once without a fault: name -> bytes. Through
    the console entry point in this process: only a command under a fault needs a
    process of its own."""
    folder = tmp_path_factory.mktemp("written")
    with pytest.MonkeyPatch.context() as monkeypatch:
        for name, command in _commands(short_run, folder).items():
            assert run_main([*command, _out(name, folder)], monkeypatch) == 0, name
    files = _contents(folder)
    assert sorted(files) == sorted(_commands(short_run, folder))
    return files


def _assert_failed_cleanly(done: subprocess.CompletedProcess[str], path: Path, cause: str) -> None:
    """Exit 1, one message naming `path` and `cause`, no traceback, nothing on stdout."""
    assert done.returncode == 1, done.stderr
    message = " ".join(done.stderr.split())
    assert f"{path}: cannot write it ({cause})" in message, done.stderr
    assert "Traceback" not in done.stderr and done.stdout == ""


NAMES = ("report.pdf", "report.html", "e_c.png", "e_c.svg", "case.csv", "case.nc")


@pytest.mark.parametrize("name", NAMES)
def test_a_file_size_limit_leaves_the_older_file_as_it_was(
    name: str, short_run: Path, written: dict[str, bytes], tmp_path: Path
) -> None:
    """Written again under RLIMIT_FSIZE at a third of its size (CPython ignores SIGXFSZ,
    so the write gets EFBIG): the older file stays, byte for byte, and nothing else."""
    (tmp_path / name).write_bytes(written[name])
    limit = len(written[name]) // 3
    done = _panc(*_commands(short_run, tmp_path)[name], _out(name, tmp_path), limit=limit)
    _assert_failed_cleanly(done, tmp_path / name, "File too large")
    assert "unchanged" in done.stderr
    assert _digests(_contents(tmp_path)) == _digests({name: written[name]})


def test_a_limit_the_page_alone_exceeds_names_the_page_and_leaves_neither_file(
    short_run: Path, written: dict[str, bytes], tmp_path: Path
) -> None:
    """Both files, the limit between their sizes: the page (written by a second process
    within the PDF's block) fails, and the message names it, not the PDF."""
    html, pdf = len(written["report.html"]), len(written["report.pdf"])
    assert pdf < html
    command = ("report", str(short_run), "--case", CASE, "--out", str(tmp_path))
    done = _panc(*command, limit=(pdf + html) // 2)
    _assert_failed_cleanly(done, tmp_path / "report.html", "File too large")
    assert "no report.html was written" in done.stderr and "report.pdf:" not in done.stderr
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("name", ["report.pdf", "e_c.png", "case.nc"])
def test_a_limit_with_no_older_file_leaves_no_file(
    name: str, short_run: Path, written: dict[str, bytes], tmp_path: Path
) -> None:
    limit = len(written[name]) // 3
    done = _panc(*_commands(short_run, tmp_path)[name], _out(name, tmp_path), limit=limit)
    _assert_failed_cleanly(done, tmp_path / name, "File too large")
    assert f"no {name} was written" in done.stderr
    assert list(tmp_path.iterdir()) == []


@pytest.fixture
def small_tmpfs(tmp_path: Path) -> Iterator[Path]:
    """A 512 KiB tmpfs mounted on a folder of `tmp_path` (as root only: mount(8))."""
    if os.geteuid() != 0:
        pytest.skip("mounting a tmpfs needs root; the file-size limit tests cover the rest")
    folder = tmp_path / "tmpfs"
    folder.mkdir()
    subprocess.run(["mount", "-t", "tmpfs", "-o", "size=512k", "tmpfs", str(folder)], check=True)
    try:
        yield folder
    finally:
        subprocess.run(["umount", str(folder)], check=True)


@pytest.mark.parametrize("name", ["report.pdf", "e_c.png", "case.csv"])
def test_a_full_disk_leaves_the_older_file_as_it_was(
    name: str, short_run: Path, written: dict[str, bytes], small_tmpfs: Path
) -> None:
    """On a tmpfs filled but for a third of the file's size: ENOSPC, the older file kept."""
    (small_tmpfs / name).write_bytes(written[name])
    free = shutil.disk_usage(small_tmpfs).free
    filler = small_tmpfs / "filler"
    filler.write_bytes(b"\0" * (free - len(written[name]) // 3))
    done = _panc(*_commands(short_run, small_tmpfs)[name], _out(name, small_tmpfs))
    _assert_failed_cleanly(done, small_tmpfs / name, "No space left on device")
    filler.unlink()
    assert _digests(_contents(small_tmpfs)) == _digests({name: written[name]})


def _started_report(results: Path, out: Path) -> subprocess.Popen[str]:
    """`panc report` of every case, HTML and PDF, into `out`, once its PDF is part written
    under its temporary name (the SVGs drawn by a worker process meanwhile)."""
    process = subprocess.Popen(
        [*PANC, "report", str(results), "--out", str(out), "--jobs", "2"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    _wait_for(lambda: any(p.stat().st_size > 0 for p in out.glob(".report.pdf.*.tmp")))
    assert process.poll() is None, process.communicate()
    return process


def _wait_for(condition: Callable[[], bool]) -> None:
    """Return once `condition()` holds; fail after WAIT seconds."""
    deadline = time.monotonic() + WAIT
    while not condition():
        assert time.monotonic() < deadline, "waited too long"
        time.sleep(0.05)


@pytest.fixture
def older_report(short_run: Path, tmp_path: Path, written: dict[str, bytes]) -> Path:
    """A folder holding a complete report.pdf and report.html (of one case)."""
    out = tmp_path / "report"
    out.mkdir()
    for name in ("report.pdf", "report.html"):
        (out / name).write_bytes(written[name])
    return out


def test_ctrl_c_during_a_report_exits_130_and_leaves_the_older_files(
    short_run: Path, older_report: Path, written: dict[str, bytes]
) -> None:
    before = _digests(_contents(older_report))
    process = _started_report(short_run, older_report)
    process.send_signal(signal.SIGINT)
    out, err = process.communicate(timeout=WAIT)
    assert process.returncode == 130, err
    assert err.strip().splitlines()[-1] == "aborted" and "Traceback" not in err
    assert out == ""
    assert _digests(_contents(older_report)) == before  # no temporary file is left either


def test_sigterm_during_a_report_leaves_no_file_under_its_final_name(
    short_run: Path, older_report: Path, tmp_path: Path
) -> None:
    """In a new folder, no report; in one with an older report, that report as it was."""
    before = _digests(_contents(older_report))
    fresh = tmp_path / "fresh"
    fresh.mkdir()
    for out in (older_report, fresh):
        process = _started_report(short_run, out)
        process.terminate()
        process.communicate(timeout=WAIT)
        assert process.returncode != 0
    assert not (fresh / "report.pdf").exists() and not (fresh / "report.html").exists()
    now = _digests(_contents(older_report))
    kept = {name: digest for name, digest in now.items() if name in before}
    assert kept == before


def _children(pid: int) -> list[int]:
    """The pids of the processes whose parent is `pid` (Linux's /proc)."""
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:  # it ended meanwhile
            continue
        if int(fields[1]) == pid:
            found.append(int(stat.parent.name))
    return found


def _alive(pid: int) -> bool:
    """Whether `pid` runs (neither gone nor a zombie that no one has reaped yet)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def test_the_report_workers_end_when_their_parent_is_killed(
    short_run: Path, tmp_path: Path
) -> None:
    out = tmp_path / "report"
    out.mkdir()
    process = _started_report(short_run, out)
    _wait_for(lambda: bool(_children(process.pid)))
    workers = _children(process.pid)
    process.kill()
    process.wait(timeout=WAIT)  # not its pipes: a worker left alive holds them open
    try:
        _wait_for(lambda: not any(_alive(pid) for pid in workers))
    finally:
        for pid in filter(_alive, workers):  # left blocked on its queue, if the test fails
            os.kill(pid, signal.SIGKILL)
        process.communicate(timeout=WAIT)
    assert not (out / "report.pdf").exists() and not (out / "report.html").exists()
