"""The PDF report through matplotlib's PdfPages: text pages, then one figure per page.

The text pages are the title page (provenance, the cases that did not end ok, the claims
in one line each), the claims with their checks, and the metrics tables. All pages are
A4 landscape; text is set in a monospaced font, `LINES_PER_PAGE` lines a page.
"""

from __future__ import annotations

import textwrap
from pathlib import Path
from types import TracebackType

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.backends.backend_pdf import PdfPages
from matplotlib.figure import Figure

from panc_cli import __version__
from panc_cli.report.figures import PlannedFigure, place
from panc_cli.report.tables import Report, metric_tables, number, provenance_rows

PAGE = (11.69, 8.27)  # in, A4 landscape
LINES_PER_PAGE = 50
TEXT_WIDTH = 150  # characters of the monospaced text per line
CAPTION_WIDTH = 150  # characters of a figure caption per line
CAPTION_LINE = 0.17  # in, the height of one line of a caption
NAME_WIDTH = 26  # characters of the case column of a metrics table
VALUE_WIDTH = 14


def _wrap(text: str, indent: str = "", width: int = TEXT_WIDTH) -> list[str]:
    return textwrap.wrap(text, width, initial_indent=indent, subsequent_indent=indent) or [""]


def _title_lines(report: Report) -> list[str]:
    lines = [f"{label:<20}{value}" for label, value in provenance_rows(report)]
    lines.append(f"{'results file':<20}{report.path.name}")
    if problems := report.not_ok():
        lines += ["", "CASES THAT DID NOT END OK"]
        for c in problems:
            lines += _wrap(f"{c.case_id}: {c.status}: {c.attrs.get('message', '')}", "  ")
    if not report.cases:
        lines += ["", "This results file has no finished case."]
    lines += ["", "CLAIMS (details on the next pages)"]
    for claim in report.claims:
        lines += _wrap(f"{claim.id:<4}{claim.outcome:<16}{claim.kind:<10}{claim.paper}")
    return lines


def _claim_lines(report: Report) -> list[str]:
    lines = ["Each check reads: measured op threshold, and whether it holds.", ""]
    for claim in report.claims:
        lines += _wrap(f"{claim.id}  {claim.outcome.upper()}  ({claim.kind})  {claim.paper}")
        lines += _wrap(f"test: {claim.test}", "    ")
        for check in claim.checks:
            verdict = "holds" if check.holds else "FAILS"
            lines += _wrap(
                f"{verdict}  {check.what}: {number(check.measured)} {check.op} "
                f"{number(check.threshold)}",
                "    ",
            )
        if claim.note:
            lines += _wrap(claim.note, "    ")
        lines.append("")
    return lines


def _split(name: str) -> tuple[str, str]:
    """A column name over two header lines, cut at an underscore when it is too long."""
    if len(name) < VALUE_WIDTH - 1:
        return "", name
    cuts = [i for i, c in enumerate(name) if c == "_" and i < VALUE_WIDTH - 1]
    cut = min(cuts, key=lambda i: abs(len(name) / 2 - i)) if cuts else VALUE_WIDTH - 2
    return name[:cut], name[cut:]


def _metric_lines(report: Report) -> list[str]:
    lines = [
        "Per case, from docs/results.md. * marks the best of a column within its group, among the "
        "cases that ended ok",
        "(lowest; mean e_c: closest to zero; H_hat: closest to the true value, Control 1 not "
        "ranked).",
    ]
    for table in metric_tables(report):
        lines += ["", table.title.upper()]
        heads = [_split(name) for name in table.columns]
        for line in range(2):
            lines.append(" " * NAME_WIDTH + "".join(f"{h[line]:>{VALUE_WIDTH}}" for h in heads))
        lines.append(" " * NAME_WIDTH + "".join(f"{unit:>{VALUE_WIDTH}}" for unit in table.units))
        for title, rows in table.sections:
            lines.append(title)
            for row in rows:
                cells = "".join(
                    f"{cell.text + ('*' if cell.best else ' '):>{VALUE_WIDTH}}"
                    for cell in row.cells
                )
                lines.append(f"  {row.case_id[: NAME_WIDTH - 3]:<{NAME_WIDTH - 2}}{cells}")
    return lines


def text_pages(report: Report) -> list[tuple[str, list[str]]]:
    """The text pages: (heading, lines) each, at most LINES_PER_PAGE lines."""
    pages = []
    blocks = (
        (f"panc report: {report.run_id}", _title_lines(report)),
        ("Claims", _claim_lines(report)),
        ("Metrics", _metric_lines(report)),
    )
    for heading, lines in blocks:
        for start in range(0, len(lines), LINES_PER_PAGE):
            title = heading if start == 0 else f"{heading} (continued)"
            pages.append((title, lines[start : start + LINES_PER_PAGE]))
    return pages


class PdfReport:
    """A PDF being written: `with PdfReport(path, report) as pdf: pdf.add_figure(...)`.

    Entering writes the text pages; each `add_figure` writes one figure page.
    """

    def __init__(self, path: Path, report: Report) -> None:
        self.path = path
        self.report = report
        self.pages = 0
        metadata = {"Title": f"panc report: {report.run_id}", "Creator": f"panc {__version__}"}
        self._pdf = PdfPages(path, metadata={**metadata, "CreationDate": None})

    def __enter__(self) -> PdfReport:
        for heading, lines in text_pages(self.report):
            page = Figure(figsize=PAGE)
            FigureCanvasAgg(page)
            page.text(0.05, 0.94, heading, size=15, weight="bold", va="top")
            text = "\n".join(lines)
            page.text(0.05, 0.88, text, family="monospace", size=8, va="top", linespacing=1.25)
            self._save(page)
        return self

    def add_figure(self, figure: Figure, planned: PlannedFigure) -> None:
        """Write `figure` as one page, its caption below it; the figure is resized."""
        caption = f"{planned.title} ({planned.id}). {planned.caption}"
        lines = textwrap.wrap(caption, CAPTION_WIDTH)
        figure.set_size_inches(*PAGE)
        height = CAPTION_LINE * len(lines) + 0.45
        place(figure, caption=height)
        figure.text(0.04, (height - 0.1) / PAGE[1], "\n".join(lines), size=9, va="top")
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
        self._pdf.close()
