"""The report of one world of a study (issue 25, item 5): its metrics tables, its claims
section and the command that runs the world again, in the HTML page and the PDF's pages.

The study here keeps the default store (a few signals), so that the world's figures are
not drawn, as in a study made with `panc run examples/robustness.yaml`; its file asks
for 12 samples and the run is made with `--set study.samples=3`, so that the world ids
(`p0.s2`) are padded otherwise than the file alone would pad them (`p0.s02`).
"""

from __future__ import annotations

import html
import json
import re
import shlex
from pathlib import Path

import numpy as np
import pytest
from conftest import panc_here, panc_process

import panc_cli as panc
from panc_cli.number import number
from panc_cli.report import load_report
from panc_cli.report.pdf import text_pages
from panc_cli.report.spec import Kind
from panc_cli.report.tables import metric_tables
from panc_cli.report.worlds import BAND_QUANTILES, load_study, plan_study_figures, rerun_command
from panc_cli.signals import SIGNALS, recorded
from panc_cli.store import ResultsFile

WORLDS = """\
name: worlds
simulation: {duration: 0.5}
grid: {scenario: [nominal, disturbed], knc: [neural], torque: [ctc, tnc]}
study:
  samples: 12
  seed: 5
  vary:
    robot.mass: {uniform: {low: 20.0, high: 26.0}}
"""
FILE = "my worlds.yaml"  # a name a shell must be given quoted
SAMPLES = "study.samples=3"
EVERY = "study.store=[" + ", ".join(s.name for s in SIGNALS) + "]"


def run_study(folder: Path, *options: str) -> Path:
    """`panc run FILE --set study.samples=3 OPTIONS` in `folder`; its results file."""
    folder.mkdir(exist_ok=True)
    (folder / FILE).write_text(WORLDS)
    done = panc_process("run", FILE, "--set", SAMPLES, *options, cwd=folder)
    assert done.returncode == 0, done.stderr
    (path,) = (folder / "results").glob("*.h5")
    return path


@pytest.fixture(scope="module")
def study_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return run_study(tmp_path_factory.mktemp("study"))


def report_page(path: Path, out: Path, *options: str) -> str:
    """`panc report PATH --format html --out OUT OPTIONS`: the page it writes."""
    done = panc_here("report", path, "--format", "html", "--out", out, *options)
    assert done.returncode == 0, done.stderr
    return (out / "report.html").read_text()


def commands(page: str) -> list[str]:
    """The commands of the worst worlds' table of a report page, as a shell reads them."""
    return [html.unescape(c) for c in re.findall(r"<td><code>(.*?)</code></td></tr>", page)]


def text_of(path: Path) -> list[str]:
    """Every text of the PDF's text pages of the report of `path`'s world p0.s1."""
    pages = text_pages(load_report(path, world="p0.s1"))
    return [text.get_text() for page in pages for text in page.texts]


def test_the_reported_world_fills_every_metrics_table(study_run: Path, tmp_path: Path) -> None:
    """A world whose cases kept too few signals has no figure, but its metrics: a row
    per case in every table, each value the one its case's row of the file holds."""
    report = load_report(study_run, world="p0.s1")
    assert report.figures_note and report.groups == []  # no figure of the world
    tables = metric_tables(report)
    assert len(tables) >= 3
    with ResultsFile(study_run) as results:
        for table in tables:
            rows = [row for _, rows in table.sections for row in rows]
            assert sorted(row.case_id for row in rows) == sorted(r.case_id for r in report.cases)
            for row in rows:
                stored = results.metrics(f"{row.case_id}.p0.s1")
                want = [number(stored.get(name, np.nan)) for name in table.columns]
                assert [cell.text for cell in row.cells] == want, (table.title, row.case_id)
    page = report_page(study_run, tmp_path, "--world", "p0.s1")
    metrics = page[page.index('<section id="metrics">') : page.index('<section id="figures">')]
    figures = page[page.index('<section id="figures">') : page.index('<section id="cases">')]
    assert html.escape(report.figures_note) in figures  # the Figures section says why none
    # a row per case in each table, under its group's title row
    assert metrics.count('title="nominal-neural-tnc"') == len(tables)
    assert metrics.count('<tr class="group">') == 2 * len(tables)
    # In the PDF, each table's page names the case and holds its row's values (tables
    # that fit side by side share a page and its case column).
    pages = [[t.get_text() for t in page.texts] for page in text_pages(report)]
    for table in tables:
        [page] = [texts for texts in pages if table.title in texts]
        assert "Control 3 (TNC)\ndisturbed-neural-tnc" in page, table.title
        [row] = [
            r
            for _, rows in table.sections
            for r in rows
            if r.case_id.startswith("disturbed-neural-tnc")
        ]
        assert all(cell.text in page for cell in row.cells), table.title


def test_the_claims_section_names_its_world(study_run: Path, tmp_path: Path) -> None:
    page = report_page(study_run, tmp_path, "--world", "p0.s1")
    claims = page[page.index('<section id="claims">') :]
    first = "The claims of world p0.s1 alone, one of the study&#x27;s 3 worlds, tested on its"
    assert claims.startswith(f'<section id="claims"><h2>Claims of world p0.s1</h2><p>{first}')
    said = text_of(study_run)
    assert "Claims of world p0.s1" in said  # the claims' pages, and the title page's
    assert "Claims of world p0.s1 (details on the next pages)" in said
    assert any(t.startswith("The claims of world p0.s1 alone") for t in said)


def test_the_printed_command_runs_the_world_again_bit_for_bit(
    study_run: Path, tmp_path: Path
) -> None:
    """The worst worlds' command, parsed as a shell does and run through panc in the
    folder of the study, writes each case of its world with the same ids, the same
    stored signals and the same metrics, bit for bit, and every signal besides."""
    page = report_page(study_run, tmp_path)
    printed = commands(page)
    assert len(printed) == 3  # fewer worlds than the table's ten: each
    command = next(c for c in printed if "'*.p0.s2'" in c)
    assert command == f"panc run 'my worlds.yaml' --only '*.p0.s2' --set {SAMPLES} --set '{EVERY}'"
    # the report's note on the world with no figure gives the same command
    assert html.escape(command.replace("s2", "s0")) in page
    # and the PDF, its lines wrapped between words
    assert any(command in " ".join(t.split()) for t in text_of(study_run))
    words = shlex.split(command)
    assert words[:2] == ["panc", "run"]
    again = panc_process(*words[1:], cwd=study_run.parent.parent)
    assert again.returncode == 0, again.stderr
    (rerun,) = set((study_run.parent).glob("*.h5")) - {study_run}
    with ResultsFile(study_run) as study, ResultsFile(rerun) as world:
        world_ids = [i for i in study.case_ids() if i.endswith(".p0.s2")]
        assert len(world_ids) == 4 and sorted(world.case_ids()) == sorted(world_ids)
        for case_id in world_ids:
            kept = study.signal_names(case_id)
            every = {s.name for s in recorded(case_id.split(".")[0].rsplit("-", 1)[1])}
            assert set(kept) < set(world.signal_names(case_id)) == every
            for name in kept:
                np.testing.assert_array_equal(
                    world.signal(case_id, name)[1], study.signal(case_id, name)[1]
                )
            assert world.metrics(case_id) == pytest.approx(
                study.metrics(case_id), rel=0, abs=0, nan_ok=True
            )


def test_a_study_of_some_cases_reruns_each_of_them_in_the_world(tmp_path: Path) -> None:
    """A run of `--only` cases: the command names each of them in the world (its globs
    would run the cases of every world), and runs just them again."""
    path = run_study(tmp_path, "--only", "*-tnc.*")
    page = report_page(path, tmp_path, "--world", "p0.s1")
    command = next(c for c in commands(page) if "s1" in c)
    only = "--only nominal-neural-tnc.p0.s1 --only disturbed-neural-tnc.p0.s1"
    assert command == f"panc run 'my worlds.yaml' {only} --set {SAMPLES} --set '{EVERY}'"
    again = panc_process(*shlex.split(command)[1:], cwd=tmp_path)
    assert again.returncode == 0, again.stderr
    (rerun,) = set((tmp_path / "results").glob("*.h5")) - {path}
    with ResultsFile(rerun) as world:
        assert set(world.case_ids()) == {"nominal-neural-tnc.p0.s1", "disturbed-neural-tnc.p0.s1"}


def test_the_command_reads_the_file_as_untrusted_text() -> None:
    """What the run's attributes record is quoted for the shell; what is not a list of
    text is left out, and a file that does not record its experiment's path (an older
    panc wrote it) gets the placeholder docs/cli.md names."""
    attrs = {"experiment_path": "it's $HOME.yaml", "set": json.dumps(["a.b=1; rm -rf /"])}
    words = shlex.split(rerun_command(attrs, "p0.s1", ["c"]))
    assert words == ["panc", "run", "it's $HOME.yaml", "--only", "*.p0.s1", "--set",
                     "a.b=1; rm -rf /", "--set", EVERY]  # fmt: skip
    older = rerun_command({"set": "not json"}, "p1.s017", ["c"])
    assert older == f"panc run EXPERIMENTS.yaml --only '*.p1.s017' --set '{EVERY}'"


def test_the_band_of_the_position_error_is_the_quantiles_over_the_worlds(
    study_run: Path,
) -> None:
    """Per case: the 5, 50 and 95 % quantiles of e_pos over its 3 worlds at each recorded
    time, equal to those of each world's e read alone; drawn as a band and a median."""
    run = panc.open_store(study_run.parent).run(str(study_run))
    study = load_study(run)
    assert study is not None and set(study.bands) == set(study.cases)
    for case, band in study.bands.items():
        worlds = [c for c in run.case_ids() if c.startswith(f"{case}.")]
        errors = [np.hypot(*run.case(c).signal("e").values[:, :2].T) for c in worlds]
        assert band.worlds == len(worlds) == 3
        expected = np.quantile(np.array(errors), BAND_QUANTILES, axis=0)
        np.testing.assert_allclose(band.quantiles, expected, rtol=0, atol=1e-15)
        assert np.array_equal(band.time, run.case(worlds[0]).signal("e").time)
    [planned] = [f for f in plan_study_figures(study) if f.id == "fig-study-e-pos-band"]
    spec = planned.spec()
    assert [p.title for p in spec.panels] == ["nominal, KNC neural", "disturbed, KNC neural"]
    kinds = [[s.kind for s in panel.series] for panel in spec.panels]
    assert kinds == [[Kind.BAND, Kind.LINE] * 2] * 2  # CTC and TNC of each group
