"""Shared fixtures: results files, and the reports of two of them, made once per test
session, however many pytest-xdist workers run it (`shared_once`)."""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import io
import json
import os
import re
import shutil
import subprocess
import sys
from collections.abc import Callable
from html import unescape
from pathlib import Path

import pytest
from rich.console import Console

from panc_cli.config import Case, Experiment, load_experiment, parse_experiment
from panc_cli.engine import simulate
from panc_cli.runner import run_experiment

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "experiments.yaml"
PANC = (sys.executable, "-m", "panc_cli")  # the real command


# The file that takes longest (about 100 s of real processes), handed out first: under
# `--dist loadfile` a worker takes a file at a time, and this one taken last would leave
# the other worker idle at the end.
LONGEST_FIRST = "test_dask.py"


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Collected tests in file order, but LONGEST_FIRST's first (a stable sort)."""
    items.sort(key=lambda item: item.path.name != LONGEST_FIRST)


def short_text(duration: float = 3.0) -> str:
    """The paper's experiment file, shortened to `duration` seconds."""
    text = PAPER.read_text()
    return text.replace("duration: 125.66370614359172", f"duration: {duration}").replace(
        "name: paper", "name: short"
    )


def write_run(experiment: Experiment, results_dir: Path) -> Path:
    """Run every case of `experiment` into `results_dir`; the results file's path."""
    quiet = Console(stderr=True, quiet=True)
    return run_experiment(experiment, experiment.cases, results_dir, console=quiet).path


def run_main(args: list[str], monkeypatch: pytest.MonkeyPatch) -> int:
    """`panc ARGS` through the console entry point, with its error handling; the exit code."""
    from panc_cli.cli import main

    monkeypatch.setattr(sys, "argv", ["panc", *args])
    with pytest.raises(SystemExit) as exit_:
        main()
    return exit_.value.code


def panc_here(*args: str | Path, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    """`panc ARGS` through the console entry point in this process (in `cwd` if given), its
    exit code and output as `panc_process` gives them (stdout and stderr not terminals,
    as in a process whose output is piped): for a command that needs no process of its
    own (no signal, limit or fault to suffer), without the start of a second interpreter."""
    out, err = io.StringIO(), io.StringIO()
    with pytest.MonkeyPatch.context() as local:
        if cwd is not None:
            local.chdir(cwd)
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = run_main([str(arg) for arg in args], local)
    return subprocess.CompletedProcess(
        ["panc", *map(str, args)], code, out.getvalue(), err.getvalue()
    )


def assert_chunks_make_one_run(
    cases: list[Case], monkeypatch: pytest.MonkeyPatch, every: int
) -> None:
    """`cases` run in chunks of a few steps, some starting between two of their control
    samples (every `every` steps), equal the run of one chunk bit for bit: what a robot
    holds between samples is in its state."""
    whole = simulate.run_batch(cases)
    monkeypatch.setattr(simulate, "CHUNK_SECONDS", 1e-9)
    calls: list[int] = []
    chunked = simulate.run_batch(cases, lambda k, n: calls.append(k))
    assert len(calls) > 50 and any(k % every for k in calls)
    for one, other in zip(chunked, whole, strict=True):
        assert one.status == other.status == "ok"
        for name, values in one.signals.items():
            assert values.tobytes() == other.signals[name].tobytes(), name


def run_refused(
    folder: Path, *options: str, results: str = "results"
) -> subprocess.CompletedProcess[str]:
    """`panc run e.yaml OPTIONS --results-dir RESULTS` in `folder` (`panc_here`), refused:
    exit 2 and nothing in the results folder; its output, for the message's checks."""
    done = panc_here("run", "e.yaml", *options, "--results-dir", results, cwd=folder)
    assert done.returncode == 2, done.stderr
    written = folder / results
    assert not written.exists() or not any(written.iterdir())
    return done


def panc_process(
    *args: str, cwd: Path | None = None, timeout: float | None = None
) -> subprocess.CompletedProcess[str]:
    """`panc ARGS` in a process of its own, its output captured as text, whatever its exit."""
    return subprocess.run(
        [*PANC, *args], cwd=cwd, capture_output=True, text=True, check=False, timeout=timeout
    )


def page_documents(html: str) -> dict[str, dict]:
    """The Bokeh document of each figure of a report page, by figure id (its JSON block)."""
    block = html.index('<script type="application/json" id="panc-figures">')
    text = html[html.index(">", block) + 1 : html.index("</script>", block)]
    return json.loads(text)["docs"]


def _document_texts(node: object, found: list[str]) -> None:
    """The texts a document draws: axis labels, titles, tick labels and series names."""
    if isinstance(node, dict):
        attributes = node.get("attributes")
        if isinstance(attributes, dict):
            for key in ("axis_label", "text", "title", "name"):
                if isinstance(attributes.get(key), str):
                    found.append(attributes[key])
            overrides = attributes.get("major_label_overrides")
            if isinstance(overrides, dict):
                found += [str(label) for _, label in overrides["entries"]]
        for value in node.values():
            _document_texts(value, found)
    elif isinstance(node, list):
        for value in node:
            _document_texts(value, found)


def drawn_texts(html: str) -> str:
    """Every text a report page's figures show, a line each: their titles and legend
    entries (HTML, unescaped) and what their Bokeh documents draw (`_document_texts`)."""
    found = [
        unescape(text)
        for text in re.findall(r'<div class="ftitle">(.*?)</div>', html)
        + re.findall(r'<span class="swatch"[^>]*></span>(.*?)</button>', html)
    ]
    _document_texts(page_documents(html), found)
    return "\n".join(found)


def shared_once(
    tmp_path_factory: pytest.TempPathFactory, name: str, make: Callable[[Path], list[Path]]
) -> list[Path]:
    """What `make` writes into a new folder `name`, made once for the whole test session:
    under pytest-xdist the workers share their session's temporary folder, and the first
    to ask makes it while the others wait on a lock (fcntl) and then read it."""
    root = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        root = root.parent  # the folder of every worker of this session
    made = root / f"{name}.json"  # written last: the folder is whole from then on
    with open(root / f"{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not made.exists():
            folder = root / name
            shutil.rmtree(folder, ignore_errors=True)  # a worker's attempt that failed
            folder.mkdir()
            made.write_text(json.dumps([str(path) for path in make(folder)]))
    return [Path(path) for path in json.loads(made.read_text())]


@pytest.fixture(scope="session")
def paper_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The full-length paper suite (experiments.yaml, T = 40 pi s), run once."""
    (path,) = shared_once(
        tmp_path_factory, "paper", lambda folder: [write_run(load_experiment(PAPER), folder)]
    )
    return path


@pytest.fixture(scope="session")
def short_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The twelve paper cases over 3 s, run once."""
    experiment = parse_experiment(short_text(), "short.yaml")
    (path,) = shared_once(tmp_path_factory, "short", lambda f: [write_run(experiment, f)])
    return path


@pytest.fixture(scope="session")
def ks_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The short run again, but with K_s,1 = 25 instead of 20 in disturbed-neural-tnc."""
    gain = "overrides: {disturbed-neural-tnc: {controllers: {tnc: {Ks: [25.0, 12.0]}}}}"
    text = short_text().replace("overrides: {}", gain)
    assert gain in text
    experiment = parse_experiment(text, "short-ks.yaml")
    (path,) = shared_once(tmp_path_factory, "ks", lambda f: [write_run(experiment, f)])
    return path


def _rendered_once(results: Path, out: Path) -> tuple[Path, Path]:
    """report.html and report.pdf of `results`, which rendering only reads.

    On one core (jobs=1): each figure is drawn once for both files, not once in a worker
    for the page and again for the PDF; the bytes are the same either way (test_report's
    test_drawn_on_one_core_or_several_the_files_are_the_same)."""
    from panc_cli.report import render_report  # matplotlib: only for the tests that draw

    before = hashlib.sha256(results.read_bytes()).hexdigest()
    html, pdf = render_report(results, out, ["html", "pdf"], jobs=1)
    assert hashlib.sha256(results.read_bytes()).hexdigest() == before
    return html, pdf


@pytest.fixture(scope="session")
def paper_report(paper_run: Path, tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """The paper run's report.html and report.pdf, rendered once; tests only read them."""
    html, pdf = shared_once(
        tmp_path_factory, "paper-report", lambda folder: list(_rendered_once(paper_run, folder))
    )
    return html, pdf


@pytest.fixture(scope="session")
def short_report(short_run: Path, tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """The short run's report.html and report.pdf, rendered once; tests only read them."""
    html, pdf = shared_once(
        tmp_path_factory, "short-report", lambda folder: list(_rendered_once(short_run, folder))
    )
    return html, pdf
