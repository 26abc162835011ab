"""The PDF report as a reader meets it: its bookmarks, no blank page, no page holding a
stray column, headers broken only between words (`panc_cli.report.pdf`, `pdftable`).

The PDFs are read back by pypdf (the outline) and poppler's pdftotext (each page's
text), neither of which shares code with the writer.
"""

from __future__ import annotations

import subprocess
from dataclasses import dataclass
from pathlib import Path

import pytest
from conftest import write_run
from matplotlib.figure import Figure
from pypdf import PdfReader

from panc_cli.config import parse_experiment
from panc_cli.report import render_report
from panc_cli.report.figures import plan_figures
from panc_cli.report.pdf import STUDY_FIGURES
from panc_cli.report.pdftable import (
    PAGE,
    TEXT_WIDTH,
    Cell,
    Column,
    Row,
    TextPages,
    column_groups,
    text_width,
    wrap,
)
from panc_cli.report.tables import claims_heading, load_report, metric_tables
from panc_cli.report.worlds import plan_study_figures

ONE_CASE = "nominal-plain-ctc"
STUDY = """\
name: pdf-study
simulation: {duration: 0.5}
grid: {scenario: [disturbed], knc: [neural], torque: [ctc, tnc]}
study:
  sweep:
    disturbance.f_s: [[1.5, 1.5], [3.0, 3.0]]
  samples: 2
  seed: 5
  vary:
    robot.mass: {uniform: {low: 20.0, high: 26.0}}
"""


@dataclass(frozen=True)
class Bookmark:
    title: str
    level: int
    page: int  # from 1


def bookmarks(pdf: Path) -> list[Bookmark]:
    """The outline of `pdf`, depth first, as pypdf reads it."""
    reader = PdfReader(pdf, strict=True)
    found: list[Bookmark] = []

    def walk(items: list, level: int) -> None:
        for item in items:
            if isinstance(item, list):
                walk(item, level + 1)
            else:
                page = reader.get_destination_page_number(item) + 1
                found.append(Bookmark(item.title, level, page))

    walk(reader.outline, 0)
    return found


def page_texts(pdf: Path) -> list[str]:
    """The text of each page of `pdf`, by pdftotext (pages end with a form feed)."""
    done = subprocess.run(
        ["pdftotext", "-layout", str(pdf), "-"], capture_output=True, text=True, check=True
    )
    return done.stdout.split("\f")[:-1]


def assert_no_blank_page(pdf: Path) -> None:
    """Each page has more on it than its number."""
    for number, text in enumerate(page_texts(pdf), start=1):
        words = text.split()
        assert words and words != [str(number)], f"page {number} of {pdf} is blank"


def assert_metrics_pages_hold_their_columns(pdf: Path, results: Path, cases: list[str]) -> None:
    """Every metric's name appears whole (its header never broke inside it), and no page
    holds a lone metric when there are more."""
    names = [n for t in metric_tables(load_report(results, cases)) for n in t.columns]
    texts = page_texts(pdf)
    for name in names:
        assert any(name in text.split() for text in texts), f"{name} broken or missing"
    for number, text in enumerate(texts, start=1):
        held = [n for n in names if n in text.split()]
        if held and len(names) > 1:
            assert len(held) >= 2, f"page {number} holds only {held}"


def assert_bookmarks(pdf: Path, results: Path, cases: list[str], study: bool = False) -> None:
    """One bookmark per section, per metrics table and per study part, then one per group
    of figures with its figures under it, in page order, each on the page it names."""
    report = load_report(results, cases)
    marks = bookmarks(pdf)
    texts = page_texts(pdf)
    assert [m.page for m in marks] == sorted(m.page for m in marks), "not in page order"
    top = [m.title for m in marks if m.level == 0]
    groups = [g.title for g in report.groups]
    sections = ["Title page", *(["Study: every world"] if study else []), claims_heading(report)]
    assert top == [*sections, "Metrics", "Cases", *([STUDY_FIGURES] if study else []), *groups]
    under_metrics = [m.title for m in marks[top.index("Metrics") :] if m.level == 1]
    for table in metric_tables(report):
        assert table.title in under_metrics
    figure_groups = {*groups, STUDY_FIGURES}
    for mark in marks:  # a section's, a table's, a study part's: on the page of its heading
        heading = "panc report:" if mark.title == "Title page" else mark.title
        if mark.title not in figure_groups and "(fig-" not in mark.title:
            assert heading in texts[mark.page - 1], f"{mark} not on its page"
    # the figures: each under its group, named by title and id, on the page of its caption
    planned = plan_figures(report.groups).figures
    if study:
        assert report.study is not None
        planned = plan_study_figures(report.study) + planned
    figures = [m for m in marks if m.level == 1 and m.title.endswith(")") and "(fig-" in m.title]
    assert [m.title for m in figures] == [f"{f.title} ({f.id})" for f in planned]
    for mark, figure in zip(figures, planned):
        assert f"({figure.id})." in texts[mark.page - 1], f"{mark} not on its figure's page"
        group = next(m for m in reversed(marks[: marks.index(mark)]) if m.level == 0)
        titles = {g.id: g.title for g in report.groups}
        assert group.title == titles.get(figure.group, STUDY_FIGURES)


def test_the_short_runs_pdf_has_its_bookmarks(
    short_run: Path, short_report: tuple[Path, Path]
) -> None:
    pdf = short_report[1]
    assert_bookmarks(pdf, short_run, [])
    assert_no_blank_page(pdf)
    assert_metrics_pages_hold_their_columns(pdf, short_run, [])


@pytest.mark.slow
def test_the_paper_runs_pdf_has_its_bookmarks(
    paper_run: Path, paper_report: tuple[Path, Path]
) -> None:
    pdf = paper_report[1]
    assert_bookmarks(pdf, paper_run, [])
    assert_no_blank_page(pdf)
    assert_metrics_pages_hold_their_columns(pdf, paper_run, [])


def test_a_one_case_pdf(short_run: Path, tmp_path: Path) -> None:
    (pdf,) = render_report(short_run, tmp_path, ["pdf"], [ONE_CASE], jobs=1)
    assert_bookmarks(pdf, short_run, [ONE_CASE])
    assert_no_blank_page(pdf)
    assert_metrics_pages_hold_their_columns(pdf, short_run, [ONE_CASE])
    # a row a table: every metrics table on one page
    marks = bookmarks(pdf)
    titles = [m.title for m in marks]
    metrics = marks[titles.index("Metrics") + 1 : titles.index("Cases")]
    assert len(metrics) == len(metric_tables(load_report(short_run, [ONE_CASE])))
    assert len({m.page for m in metrics}) == 1


def test_a_studys_pdf(tmp_path: Path) -> None:
    results = write_run(parse_experiment(STUDY, "pdf-study.yaml"), tmp_path / "results")
    (pdf,) = render_report(results, tmp_path / "r", ["pdf"], jobs=1)
    assert_bookmarks(pdf, results, [], study=True)
    assert_no_blank_page(pdf)
    marks = [m.title for m in bookmarks(pdf)]
    study = marks.index("Study: every world")
    assert marks[study + 1 : study + 4] == [
        "The paper's claims over the worlds",
        "Worlds that end ok, and within 0.02 m",
        "The 10 worst worlds",
    ]


# The layout itself, on crafted tables.


def page_lines(pages: list[Figure]) -> list[list[str]]:
    """The lines of text drawn on each page."""
    return [[line for t in page.texts for line in t.get_text().split("\n")] for page in pages]


def test_a_header_widens_its_column_rather_than_break_an_identifier() -> None:
    pages = TextPages()
    names = ("rms_e_theta_tail", "settling_time_e_pos")
    columns = [Column("case", 1.0), *(Column(f"{n}\nrad", 0.3, right=True) for n in names)]
    pages.table(columns, [Row((Cell("a"), Cell("1"), Cell("2")))])
    (lines,) = page_lines(pages.pages)
    assert set(names) <= set(lines)  # each name whole on its line


def test_a_header_wraps_between_words_only() -> None:
    head = "claim, its test and its checks"
    lines = wrap(Cell(head, bold=True), 0.9)
    assert len(lines) > 1 and " ".join(lines) == head  # broken at spaces, nothing lost
    assert all(text_width(Cell(line, bold=True)) <= 0.9 for line in lines)
    assert wrap(Cell("rms_e_theta_tail"), 0.3) != ["rms_e_theta_tail"]  # only wider than all


def test_a_word_wider_than_its_column_is_broken_only_there() -> None:
    word = "x" * 5000  # a case id of a crafted file, say
    lines = wrap(Cell(f"a {word} b"), 2.0)
    assert lines[0] == "a" and "".join(lines[1:]).replace(" ", "") == f"{word}b"
    assert all(text_width(Cell(line)) <= 2.0 for line in lines)


def test_a_header_wider_than_the_page_stays_on_it() -> None:
    pages = TextPages()
    name = "metric_" + "x" * 300  # a metric's name in a crafted file
    pages.table([Column("case", 2.0), Column(name, 0.5)], [Row((Cell("a"), Cell("1")))])
    (lines,) = page_lines(pages.pages)
    head = [line for line in lines if "x" in line]
    assert "".join(head) == name and len(head) > 1
    assert all(text_width(Cell(line, bold=True)) <= TEXT_WIDTH - 2.0 for line in head)


def test_column_groups_are_the_fewest_and_fair() -> None:
    assert column_groups([1.0] * 13, 13.0) == [range(13)]
    assert [len(g) for g in column_groups([1.0] * 13, 12.0)] == [7, 6]  # not 12 + 1
    assert [len(g) for g in column_groups([1.0] * 25, 10.0)] == [9, 8, 8]
    assert column_groups([1.0, 5.0, 1.0], 3.0) == [range(1), range(1, 2), range(2, 3)]


def test_a_table_too_wide_is_set_in_column_groups_each_with_its_key() -> None:
    pages = TextPages()
    names = [f"metric_{k:02d}" for k in range(13)]
    width = (TEXT_WIDTH - 2.0) / 12 + 0.01  # 12 do not fit beside the key: two groups
    columns = [Column("case", 2.0), *(Column(n, width, right=True) for n in names)]
    rows = [
        Row((Cell("Nominal"),)),  # a label spanning the table: in each group
        Row((Cell("a case"), *(Cell(str(k)) for k in range(13)))),
    ]
    pages.table(columns, rows)
    (lines,) = page_lines(pages.pages)
    assert lines.count("case") == 2 and lines.count("Nominal") == 2
    assert lines.count("a case") == 2
    first = [n for n in names if lines.index(n) < lines.index("a case")]
    assert len(first) == 7 and set(names) <= set(lines)  # 7 + 6, not 12 + 1


def test_no_page_is_made_for_nothing_and_a_heading_keeps_with_its_table() -> None:
    pages = TextPages()
    pages.new_page()
    assert pages.pages == []  # an empty section: no page
    pages.heading("First")
    pages.table([Column("x", 1.0)], [Row((Cell(str(k)),)) for k in range(26)])
    pages.heading("Second", size=11, level=1)
    pages.paragraph("What the table below holds.")
    pages.table([Column("y", 1.0)], [Row((Cell(str(k)),)) for k in range(5)])
    pages.finish()
    first, second = page_lines(pages.pages)
    assert "First" in first and "Second" in second  # not left at the foot of the first
    assert "What the table below holds." in second and "y" in second
    assert [(m.title, m.level, m.page) for m in pages.marks] == [
        ("First", 0, 0),
        ("Second", 1, 1),
    ]
    assert all(0 < m.y < PAGE[1] for m in pages.marks)
