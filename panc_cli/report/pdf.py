"""The PDF report through matplotlib's PdfPages: text pages, then one figure per page.

The text pages are the title page (provenance, the cases that did not end ok, the claims
in one line each), a study's pages, the claims with their checks, the metrics tables and
the cases, set as tables (`pdftable`). All pages are A4 landscape. The metrics tables
share their rows (the cases), so that those narrow enough go side by side on one page,
each under its title; one too wide for a page is split into column groups.

The PDF has bookmarks (its outline): one per section, each table of metrics under
Metrics and each part of a study under its section, and one per group of figures with
each figure under it, named by its title and id.
"""

from __future__ import annotations

import textwrap
from collections.abc import Sequence
from contextlib import suppress
from pathlib import Path
from types import TracebackType
from typing import BinaryIO

from matplotlib.backends.backend_pdf import Name, PdfFile, PdfPages, Reference
from matplotlib.figure import Figure

from panc_cli import __version__
from panc_cli.claims import NOT_APPLICABLE, NOT_REPRODUCED, REPRODUCED
from panc_cli.number import number
from panc_cli.report.figures import PlannedFigure
from panc_cli.report.mpl import place, plain
from panc_cli.report.pdftable import (
    GREY,
    INK,
    PAD_X,
    PAGE,
    TEXT_WIDTH,
    Cell,
    Column,
    Mark,
    Row,
    TextPages,
    text_width,
)
from panc_cli.report.tables import (
    CLAIM_DETAIL_HEAD,
    CLAIMS_HEADING,
    CLAIMS_MATRIX_NOTE,
    NO_CLAIM_QUANTITIES,
    MetricRow,
    MetricTable,
    Report,
    case_rows,
    claim_detail_rows,
    claims_detail_elsewhere,
    claims_heading,
    claims_matrix,
    claims_world_note,
    context_summary,
    metric_tables,
    provenance_rows,
)
from panc_cli.report.worlds import (
    GROUP,
    SHARE_HEAD,
    WITHIN,
    WORST,
    Study,
    definition_rows,
    point_label,
    share_rows,
    worst_worlds,
)
from panc_cli.status import Status

CAPTION_WIDTH = 150  # characters of a figure caption per line
CAPTION_LINE = 0.17  # in, the height of one line of a caption
GOOD, BAD, BEST, CONTEXT = "#17692c", "#b42318", "#e3f1e3", "#8a5a00"
GROUP_FILL = "#f0f0f0"
OUTCOME_COLOUR = {REPRODUCED: GOOD, NOT_REPRODUCED: BAD, NOT_APPLICABLE: GREY}
CASE_COLUMN = 2.6  # in, at most, the case column of a metrics table
METRIC_COLUMN = 1.2  # in, at most, a metric's column, unless its text needs more
METRIC_GAP = 0.1  # in, at least between the texts of two metrics, beyond the cells' padding
LABEL_COLUMN = 2.3  # in, the labels of the title page's provenance
TIGHT = 0.012  # in, above and below a row of the title page's tables (one page, it fits)
STUDY_FIGURES = "Study: figures over every world"  # the bookmark of group GROUP


def _title_page(pages: TextPages, report: Report) -> None:
    """Provenance, the cases that did not end ok, and the claims in one line each."""
    pages.heading(f"panc report: {report.run_id}", size=16, marks=["Title page"])
    rows = [(label, value) for label, value in provenance_rows(report)]
    rows.append(("results file", report.path.name))
    pages.table(
        (Column("", LABEL_COLUMN), Column("", TEXT_WIDTH - LABEL_COLUMN)),
        [Row((Cell(label, bold=True), Cell(value))) for label, value in rows],
        pad=TIGHT,
    )
    if problems := report.not_ok():
        pages.heading("Cases that did not end ok", size=11, level=1)
        pages.table(
            (Column("case", 2.2), Column("status", 1.0), Column("message", TEXT_WIDTH - 3.2)),
            [
                Row((Cell(c.case_id), Cell(c.status, bold=True, colour=BAD),
                     Cell(str(c.attrs.get("message", "")))))
                for c in problems
            ],
        )  # fmt: skip
    if not report.cases:
        pages.paragraph("This results file has no finished case.", colour=BAD)
    if report.figures_note:
        pages.paragraph(report.figures_note)
    pages.heading(f"{claims_heading(report)} (details on the next pages)", size=11, level=1)
    pages.table(
        (Column("id", 0.45), Column("outcome", 1.25), Column("kind", 0.8),
         Column("claim", TEXT_WIDTH - 2.5)),
        [
            Row((Cell(c.id, bold=True), _outcome(c.outcome), Cell(c.kind), Cell(c.paper)))
            for c in report.claims
        ],
        pad=TIGHT,
    )  # fmt: skip
    if said := context_summary(report.claims):
        pages.paragraph(said, colour=CONTEXT)


def _outcome(outcome: str) -> Cell:
    return Cell(outcome, bold=True, colour=OUTCOME_COLOUR[outcome])


def _claims(pages: TextPages, report: Report) -> None:
    """Every claim, its test, its checks (measured, threshold, verdict) and its note."""
    pages.heading(claims_heading(report))
    if said := claims_world_note(report):
        pages.paragraph(said)
    pages.paragraph(
        "Each check reads: what is measured, the number measured, the operator and the "
        "threshold, and whether it holds. Asserted claims hold under the model's defaults; "
        "reported ones are shown as they come out (docs/claims.md)."
    )
    columns = (
        Column("id", 0.45), Column("kind", 0.75), Column("claim, its test and its checks", 5.6),
        Column("measured", 1.0, right=True), Column("threshold", 1.15, right=True),
        Column("outcome", TEXT_WIDTH - 8.95),
    )  # fmt: skip
    rows = []
    for claim in report.claims:
        head = (Cell(claim.id, bold=True), Cell(claim.kind), Cell(claim.paper, bold=True))
        rows.append(Row((*head, Cell(""), Cell(""), _outcome(claim.outcome)), rule=True))
        if claim.context:
            said = Cell(f"Read with: {claim.context}", colour=CONTEXT)
            rows.append(Row((Cell(""), Cell(""), said)))
        rows.append(Row((Cell(""), Cell(""), Cell(f"Test: {claim.test}", colour=GREY))))
        for check in claim.checks:
            verdict = Cell("✓ holds", colour=GOOD) if check.holds else Cell("✗ fails", colour=BAD)
            rows.append(
                Row((Cell(""), Cell(""), Cell(check.what), Cell(number(check.measured), bold=True),
                     Cell(f"{check.op} {number(check.threshold)}"), verdict))
            )  # fmt: skip
        if claim.note:
            rows.append(Row((Cell(""), Cell(""), Cell(claim.note, colour=GREY, italic=True))))
    pages.table(columns, rows)


def _head(name: str, unit: str) -> str:
    """A metric's header: its name, whole on one line, over its unit."""
    return f"{name}\n{unit}" if unit else name


def _metric_column(table: MetricTable, k: int, over: str) -> Column:
    """Column `k` of `table`, as wide as its widest text (name, unit, numbers)."""
    name, unit = table.columns[k], table.units[k]
    texts = [Cell(name, bold=True), Cell(unit, bold=True)]
    for _, members in table.sections:
        texts += [Cell(row.cells[k].text, bold=row.cells[k].best) for row in members]
    width = max(map(text_width, texts)) + 2 * PAD_X + METRIC_GAP
    return Column(_head(name, unit), width, True, over)


def _case_cell(row: MetricRow) -> Cell:
    return Cell(f"{row.control}\n{row.case_id}", colour=INK if row.status == Status.OK else BAD)


def _bands(tables: Sequence[MetricTable], room: float) -> list[list[MetricTable]]:
    """`tables` in runs that go side by side within `room` in, in order; a table too
    wide for it alone is a run of its own (split into column groups as it is set)."""
    bands: list[list[MetricTable]] = []
    used = 0.0
    for table in tables:
        width = sum(_metric_column(table, k, "").width for k in range(len(table.columns)))
        if bands and used + width <= room:
            bands[-1].append(table)
            used += width
        else:
            bands.append([table])
            used = width
    return bands


def _metric_band(pages: TextPages, band: Sequence[MetricTable], case: Column) -> None:
    """The tables of `band` side by side, one row per case, each table's columns under
    its title when there are several."""
    titles = [table.title for table in band]
    over = len(band) > 1
    columns = [case] + [
        _metric_column(table, k, table.title if over else "")
        for table in band
        for k in range(len(table.columns))
    ]
    rows = []
    for sections in zip(*(table.sections for table in band), strict=True):
        rows.append(Row((Cell(sections[0][0], bold=True),), fill=GROUP_FILL))
        # a case's row of each table, side by side
        for parts in zip(*(members for _, members in sections), strict=True):
            cells = (
                Cell(c.text, bold=c.best, fill=BEST if c.best else None)
                for part in parts
                for c in part.cells
            )
            rows.append(Row((_case_cell(parts[0]), *cells)))
    pages.heading("; ".join(titles), size=11, level=1, marks=titles)
    pages.table(columns, rows, widest=METRIC_COLUMN)


def _metrics(pages: TextPages, report: Report) -> None:
    """Every metrics table, its rows in the groups of the figures, the best cells shaded;
    tables narrow enough share a page."""
    pages.heading("Metrics")
    pages.paragraph(
        "Per case, from docs/results.md. Shaded and bold: the best of the column within its "
        "group, among the cases that ended ok (lowest; mean e_c: closest to zero; H_hat: "
        "closest to the true value, Control 1 not ranked). A case that did not end ok is in "
        "red."
    )
    tables = metric_tables(report)
    cells = [_case_cell(r) for t in tables for _, rows in t.sections for r in rows]
    width = max(map(text_width, [Cell("case", bold=True), *cells])) + 2 * PAD_X
    case = Column("case", min(CASE_COLUMN, width))
    for band in _bands(tables, TEXT_WIDTH - case.width):
        _metric_band(pages, band, case)


def _cases(pages: TextPages, report: Report) -> None:
    """Every case: its label, status, message and the time it was simulated to."""
    pages.heading("Cases")
    columns = (
        Column("case", 2.2), Column("label", 3.6), Column("status", 0.9),
        Column("message", TEXT_WIDTH - 7.9), Column("simulated to", 1.2, right=True),
    )  # fmt: skip
    rows = [
        Row((Cell(i), Cell(label), Cell(status, colour=GOOD if status == Status.OK else BAD),
             Cell(message), Cell(end)))
        for i, label, status, message, end in case_rows(report)
    ]  # fmt: skip
    pages.table(columns, rows)


def _study(pages: TextPages, report: Report) -> None:
    """A study over all its worlds: its definition, the shares of worlds ok and within
    WITHIN, the worst worlds and the commands that run them again (its figures follow
    the text pages)."""
    study = report.study
    if study is None:
        return
    pages.heading("Study: every world")
    pages.paragraph(
        "Every world of the study, read from its table (one row per case: metrics, no "
        "signal); its figures come first after these pages, then those of one world when "
        "its cases kept every signal."
    )
    pages.table(
        (Column("", 1.2), Column("key path", 2.6), Column("values", TEXT_WIDTH - 3.8)),
        [Row(tuple(Cell(c) for c in row)) for row in definition_rows(study)],
    )
    pages.table(
        (Column("sweep point", TEXT_WIDTH),),
        [Row((Cell(point_label(study, p)),)) for p in range(len(study.points))],
    )
    _study_claims(pages, study)
    pages.heading(f"Worlds that end ok, and within {WITHIN:g} m", size=11, level=1)
    widths = (1.0, 2.6, 1.0, 1.4, 1.6)
    pages.table(
        tuple(Column(h, w, right=k >= 2) for k, (h, w) in enumerate(zip(SHARE_HEAD, widths))),
        [Row(tuple(Cell(c) for c in row)) for row in share_rows(study)],
    )
    pages.heading(f"The {WORST} worst worlds", size=11, level=1)
    pages.paragraph(
        "By the largest rms_e_pos_tail of their cases, those with a case that did not end ok "
        "first; the command runs one world again alone, with every signal (the same draws)."
    )
    columns = (
        Column("world", 0.9), Column("worst case", 1.9), Column("rms_e_pos_tail", 1.1, right=True),
        Column("not ok", 0.6, right=True), Column("drawn values, command", TEXT_WIDTH - 4.5),
    )  # fmt: skip
    rows = [
        Row((Cell(w.world, bold=True), Cell(w.case), Cell(number(w.tail)), Cell(str(w.not_ok)),
             Cell(f"{w.values}\n{w.command}")), rule=True)
        for w in worst_worlds(study)
    ]  # fmt: skip
    pages.table(columns, rows)


def _study_claims(pages: TextPages, study: Study) -> None:
    """The claims over the worlds: the point x claim matrix of k / N, and for a few points
    each cell's interval and worst world."""
    pages.heading(CLAIMS_HEADING, size=11, level=1)
    head, rows = claims_matrix(study)
    if not rows:
        pages.paragraph(NO_CLAIM_QUANTITIES)
        return
    pages.paragraph(CLAIMS_MATRIX_NOTE)
    width = min(0.75, (TEXT_WIDTH - 0.7) / (len(head) - 1))
    pages.table(
        (Column(head[0], 0.7), *(Column(h, width, right=True) for h in head[1:])),
        [Row(tuple(Cell(c) for c in row)) for row in rows],
    )
    detail = claim_detail_rows(study)
    if not detail:
        pages.paragraph(claims_detail_elsewhere(study))
        return
    widths = (0.6, 0.6, 0.9, 1.5, 0.5)
    columns = [
        Column(h, w, right=k in (2, 4)) for k, (h, w) in enumerate(zip(CLAIM_DETAIL_HEAD, widths))
    ]
    columns.append(Column(CLAIM_DETAIL_HEAD[-1], TEXT_WIDTH - sum(widths)))
    pages.table(tuple(columns), [Row(tuple(Cell(c) for c in row)) for row in detail])


def _text(report: Report) -> TextPages:
    """The pages before the figures, and their bookmarks: the title page, a study's, the
    claims, the metrics, the cases.

    Each section starts on a page of its own; a table runs onto as many as it needs.
    """
    pages = TextPages()
    for section in (_title_page, _study, _claims, _metrics, _cases):
        pages.new_page()
        section(pages, report)
    pages.finish()
    return pages


def text_pages(report: Report) -> list[Figure]:
    """The pages before the figures (`_text`)."""
    return _text(report).pages


class _OutlinedPages(PdfPages):
    """matplotlib's PdfPages, which writes `outline` as the PDF's bookmarks as it closes.

    matplotlib writes the document's catalog first, without an outline; the catalog is
    written again, with one, before the cross-reference table, which records where each
    object was written last, so that readers find the second. This reads matplotlib's
    PdfFile (its objects, pages and catalog), which PdfPages keeps in `_file`.
    """

    def __init__(self, file: BinaryIO, metadata: dict[str, str | None]) -> None:
        super().__init__(file, metadata=metadata)
        self.outline: list[Mark] = []

    def close(self) -> None:
        pdf = self._file
        if pdf is not None and self.outline:
            pdf.endStream()
            root = {"Type": Name("Catalog"), "Pages": pdf.pagesObject}
            root["Outlines"] = _write_outline(pdf, self.outline)
            root["PageMode"] = Name("UseOutlines")
            pdf.writeObject(pdf.rootObject, root)
        super().close()


def _write_outline(pdf: PdfFile, marks: Sequence[Mark]) -> Reference:
    """Write `marks` as an outline into matplotlib's PdfFile `pdf`; its reference.

    Each mark is the child of the last mark before it of a lower level. Every item is
    closed (its children shown when opened); each points at its page, its top at the
    mark's height.
    """
    root = pdf.reserveObject("outline")
    items = [pdf.reserveObject(f"bookmark {mark.title}") for mark in marks]
    parents: list[int | None] = []
    stack: list[int] = []  # the open items, each of a higher level than the one before
    for k, mark in enumerate(marks):
        while stack and marks[stack[-1]].level >= mark.level:
            stack.pop()
        parents.append(stack[-1] if stack else None)
        stack.append(k)
    children: dict[int | None, list[int]] = {}
    for k, parent in enumerate(parents):
        children.setdefault(parent, []).append(k)
    for k, mark in enumerate(marks):
        siblings = children[parents[k]]
        at = siblings.index(k)
        item = {
            "Title": mark.title,
            "Parent": root if parents[k] is None else items[parents[k]],
            "Dest": [pdf.pageList[mark.page], Name("XYZ"), None, (PAGE[1] - mark.y) * 72, None],
        }
        if at > 0:
            item["Prev"] = items[siblings[at - 1]]
        if at < len(siblings) - 1:
            item["Next"] = items[siblings[at + 1]]
        if below := children.get(k):
            item.update(First=items[below[0]], Last=items[below[-1]], Count=-len(below))
        pdf.writeObject(items[k], item)
    top = children[None]
    pdf.writeObject(
        root,
        {"Type": Name("Outlines"), "First": items[top[0]], "Last": items[top[-1]],
         "Count": len(top)},
    )  # fmt: skip
    return root


class PdfReport:
    """A PDF being written: `with PdfReport(path, report) as pdf: pdf.add_figure(...)`.

    Entering writes the text pages; each `add_figure` writes one figure page, under a
    bookmark of its group's.
    """

    def __init__(self, path: Path, report: Report) -> None:
        self.path = path
        self.report = report
        self.pages = 0
        metadata = {"Title": f"panc report: {report.run_id}", "Creator": f"panc {__version__}"}
        self._groups = {group.id: group.title for group in report.groups}
        self._groups[GROUP] = STUDY_FIGURES
        self._group: str | None = None  # that of the last figure
        # Opened here, so that a write that failed (a full disk) is not finished again.
        self._file = path.open("wb")
        self._pdf = _OutlinedPages(self._file, {**metadata, "CreationDate": None})

    def __enter__(self) -> PdfReport:
        try:
            text = _text(self.report)
            self._pdf.outline += text.marks
            for page in text.pages:
                self._save(page)
        except BaseException as error:
            self.__exit__(type(error), error, error.__traceback__)
            raise
        return self

    def add_figure(self, figure: Figure, planned: PlannedFigure) -> None:
        """Write `figure` as one page, its caption below it; the figure is resized."""
        if planned.group != self._group:
            title = self._groups.get(planned.group, planned.group)
            self._pdf.outline.append(Mark(title, 0, self.pages, 0.0))
            self._group = planned.group
        self._pdf.outline.append(Mark(f"{planned.title} ({planned.id})", 1, self.pages, 0.0))
        caption = f"{planned.title} ({planned.id}). {planned.caption}"
        lines = textwrap.wrap(caption, CAPTION_WIDTH, break_on_hyphens=False)  # ids whole
        figure.set_size_inches(*PAGE)
        height = CAPTION_LINE * len(lines) + 0.45
        place(figure, caption=height)
        text = plain("\n".join(lines))  # the caption names cases: text from the file
        figure.text(0.04, (height - 0.1) / PAGE[1], text, size=9, va="top")
        self._save(figure)

    def _save(self, figure: Figure) -> None:
        self.pages += 1
        figure.text(0.97, 0.015, str(self.pages), size=8, ha="right", color="#666")
        self._pdf.savefig(figure)

    def __exit__(
        self,
        kind: type[BaseException] | None,
        error: BaseException | None,
        trace: TracebackType | None,
    ) -> None:
        """Finish the PDF; after an error or Ctrl-C, only close its file, whose error
        (the same full disk) must not hide the first."""
        if kind is None:
            with self._file:
                self._pdf.close()
        else:
            with suppress(OSError):
                self._file.close()
