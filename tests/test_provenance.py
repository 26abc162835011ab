"""What a run says of itself (issue 28): which run a command read, which run `latest` and
`latest:NAME` read, the report's provenance and captions from the run's configuration,
and the claims read with their context. Through the real commands, on 3 s runs."""

from __future__ import annotations

import json
import math
import re
import shutil
from pathlib import Path

import h5py
import pytest
from conftest import panc_here, panc_process, run_main, short_text

from panc_cli.claims import PAPER_T, ClaimCase, context
from panc_cli.report.figures import plan_figures
from panc_cli.report.pdf import text_pages
from panc_cli.report.tables import load_report, provenance_rows

HEAVY = "robot.mass=29.85372"
FORMAT_1_FILE = Path(__file__).parent / "data" / "format1" / "20261217T192530Z-format1-plain.h5"


@pytest.fixture(scope="module")
def variants(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A results folder with a 3 s run of the paper's cases, then the same with
    `--set robot.mass=29.85372 --name heavy30`, then its disturbed cases alone."""
    folder = tmp_path_factory.mktemp("variants")
    (folder / "short.yaml").write_text(short_text())
    runs = (
        (),
        ("--set", HEAVY, "--name", "heavy30"),
        ("--only", "disturbed-*"),
    )
    for extra in runs:
        done = panc_process("run", "short.yaml", *extra, cwd=folder, timeout=600)
        assert done.returncode == 0, done.stderr
    return folder


def run_ids(folder: Path) -> list[str]:
    return sorted(path.name.removesuffix(".h5") for path in (folder / "results").glob("*.h5"))


def test_query_runs_shows_name_selection_sets_and_what_latest_reads(
    variants: Path,
) -> None:
    done = panc_here("query", "runs", "--format", "json", cwd=variants)
    assert done.returncode == 0, done.stderr
    rows = {row["name"]: row for row in json.loads(done.stdout)}
    assert set(rows) == {"short", "heavy30", "short-only-disturbed"}
    assert rows["short"]["set"] == rows["short"]["selection"] == ""
    assert rows["heavy30"]["set"] == HEAVY and rows["heavy30"]["selection"] == ""
    assert rows["short-only-disturbed"]["selection"] == "disturbed-*"
    assert rows["short-only-disturbed"]["cases"] == 6
    # `latest` is the newest run of every case: the named variant, which the table shows
    assert rows["heavy30"]["latest"] == "latest latest:heavy30"
    assert rows["short"]["latest"] == "latest:short"
    assert rows["short-only-disturbed"]["latest"] == "latest:short-only-disturbed"
    assert {row["status"] for row in rows.values()} == {"complete"}


READERS = (
    ("claims",),
    ("query", "cases"),
    ("query", "metrics"),
    ("query", "signal", "--case", "nominal-plain-ctc", "--signal", "e"),
    ("plot", "--case", "nominal-plain-ctc", "--signal", "e", "--out", "e.png"),
    ("export", "--case", "nominal-plain-ctc", "--out", "e.csv"),
    ("report", "--format", "html", "--case", "nominal-plain-ctc", "--jobs", "1", "--out", "r"),
)


@pytest.mark.parametrize("command", READERS, ids=lambda c: " ".join(c[:2]))
def test_every_reading_command_names_the_run_it_read(
    variants: Path,
    command: tuple[str, ...],
    monkeypatch: pytest.MonkeyPatch,
    capfd: pytest.CaptureFixture[str],
) -> None:
    monkeypatch.chdir(variants)
    heavy = next(i for i in run_ids(variants) if i.endswith("-heavy30"))
    expected = {
        "latest": f"run {heavy} (latest), --set {HEAVY}",
        "latest:heavy30": f"run {heavy} (latest:heavy30), --set {HEAVY}",
        heavy: f"run {heavy} (its id), --set {HEAVY}",
        f"results/{heavy}.h5": f"run {heavy} (the file given), --set {HEAVY}",
    }
    for run, line in expected.items():
        name, *rest = command
        args = [name, run, *rest] if name != "query" else [name, rest[0], run, *rest[1:]]
        assert run_main(args, monkeypatch) == 0
        err = capfd.readouterr().err
        assert line in err.splitlines(), (args, err)
        assert len(line) <= 80
    short = next(i for i in run_ids(variants) if i.endswith("-short"))
    name, *rest = command
    args = [name, "latest:short", *rest] if name != "query" else [name, rest[0], "latest:short"]
    if name == "query":
        args += rest[1:]
    assert run_main(args, monkeypatch) == 0
    assert f"run {short} (latest:short)" in capfd.readouterr().err.splitlines()


def test_a_long_line_counts_the_changes_instead(
    variants: Path,
) -> None:
    only = next(i for i in run_ids(variants) if "-only-" in i)
    done = panc_here("query", "cases", only, cwd=variants)
    assert done.returncode == 0
    line = done.stderr.splitlines()[0]
    assert line == f"run {only} (its id), --only disturbed-*"


def pdf_text(results: Path) -> str:
    """Every text drawn on the PDF's text pages, joined by spaces."""
    pages = text_pages(load_report(results))
    return " ".join(" ".join(t.get_text().split()) for page in pages for t in page.texts)


def test_the_report_of_a_heavier_plant_says_what_made_it(variants: Path, tmp_path: Path) -> None:
    done = panc_process(
        "report", "latest:heavy30", "--format", "html", "--out", str(tmp_path), cwd=variants,
        timeout=600,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    html = (tmp_path / "report.html").read_text()
    text = re.sub(r"\s+", " ", re.sub(r"<[^>]+>", " ", html)).replace("&#x27;", "'")
    assert "--set robot.mass=29.85372" in text
    assert "--only none: every case of the experiment" in text
    assert "values not at the paper's (every case) robot.mass: 29.85372 (paper: 22.9644)" in text
    assert "run name heavy30" in text
    assert "is the plant's m and I" not in text  # the sentence of a model that matches
    ctc = (
        "Control 1 (CTC) estimates nothing and is not drawn: its model H̄₀ = diag(22.96, "
        "0.4732) (85) is not the plant's m = 29.85 kg, I = 0.4732 kg m²."
    )
    assert text.count(ctc) == 4  # the inertia figure of each of the four groups
    results = next((variants / "results").glob("*-heavy30.h5"))
    pdf = pdf_text(results)
    for said in ("robot.mass=29.85372", "robot.mass: 29.85372 (paper: 22.9644)", "heavy30"):
        assert said in pdf
    # the resolved sha256 that the file records, beside the file's; an older file
    # (written before it was recorded) shows none
    with h5py.File(results, "r") as file:
        resolved = file.attrs["experiment_resolved_sha256"]
        assert resolved != file.attrs["experiment_sha256"]  # the --set changed the file
    assert f"resolved experiment sha256 (after every --set) {resolved}" in text
    assert f"resolved experiment sha256 (after every --set) {resolved}" in pdf
    # Such a file is of format 1, which format 2 followed (a format-2 file without the
    # attribute is refused as damaged): a format-1 file of tests/data, without the
    # attributes that came with it.
    older = tmp_path / "older.h5"
    shutil.copy(FORMAT_1_FILE, older)
    assert "resolved experiment sha256" in pdf_text(older)
    with h5py.File(older, "a") as file:
        for key in ("experiment_resolved", "experiment_resolved_sha256", "experiment_path"):
            del file.attrs[key]
    assert "resolved experiment sha256" not in pdf_text(older)


def test_the_paper_values_say_ctc_has_the_plants_model(variants: Path) -> None:
    report = load_report(next((variants / "results").glob("*-short.h5")))
    captions = [f.caption for f in plan_figures(report.groups).figures if "inertia" in f.id]
    assert captions and all(
        "its model H̄₀ = diag(22.96, 0.4732) (85) is the plant's m and I." in c for c in captions
    )
    changes = (
        "values not at the paper's (every case)",
        "simulation.duration: 3.0 (paper: 125.66370614359172)",
    )
    assert changes in provenance_rows(report)


def test_claims_of_a_short_run_are_read_with_their_context(
    variants: Path,
) -> None:
    done = panc_here("claims", "latest:short", "--format", "json", cwd=variants)
    assert done.returncode == 0, done.stderr
    claims = json.loads(done.stdout)
    evaluated = [c for c in claims if c["outcome"] != "not applicable"]
    assert evaluated
    for claim in evaluated:
        assert claim["context"].startswith("a run of 3 s, shorter than the paper's T = 40π s")
    table = panc_here("claims", "latest:short", cwd=variants)
    said = " ".join(table.stdout.split())
    assert said.count("read with: a run of 3 s, shorter than the paper's T = 40π s") == len(
        evaluated
    )
    rows = panc_here("claims", "latest:short", "--format", "csv", cwd=variants)
    assert rows.stdout.splitlines()[0].endswith(",note,context")


def case(t_end: float, settled: float) -> ClaimCase:
    return ClaimCase("ok", "nominal", False, "ctc", {}, (), t_end=t_end, settled=settled)


def test_the_context_rule() -> None:
    """docs/claims.md's rule: shorter than 40π s (by over 0.1 s); the tail's start
    t_end - 25 s before a case's settling time (NaN: never settles, not counted)."""
    full = PAPER_T - 0.05
    assert context(("a", "b"), {"a": case(full, 85.25), "b": case(full, math.nan)}) == ""
    late = context(("a", "b"), {"a": case(full, 101.0), "b": case(full, 8.0)})
    assert late == (
        "the 25 s tail starts at t = 100.6 s, before e_pos settles (within 0.02 m) in 1 of "
        "its 2 cases, the last C(a) at 101 s"
    )
    assert context(("a",), {"a": case(full, 101.0)}, tail=False) == ""
    short = context(("a",), {"a": case(30.0, 8.32)})
    assert short == (
        "a run of 30 s, shorter than the paper's T = 40π s; the 25 s tail starts at t = 5 s, "
        "before e_pos settles (within 0.02 m) in C(a), at 8.32 s"
    )
    assert context(("a",), {"a": case(30.0, 4.9)}, tail=True).endswith("T = 40π s")
