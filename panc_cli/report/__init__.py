"""`panc report`: a results file as one self-contained HTML page and a PDF.

The report reads results files only (through `panc_cli.store.ResultsFile`); it never
simulates. Figures are drawn once each with matplotlib (Agg canvas) and written to every
format asked for.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from contextlib import nullcontext
from pathlib import Path

import matplotlib

from panc_cli.report.figures import STYLE, plan_figures
from panc_cli.report.html import figure_svg, write_html
from panc_cli.report.pdf import PdfReport
from panc_cli.report.tables import Report, load_report
from panc_cli.store import make_folder

FORMATS = ("html", "pdf")
FILE_NAME = "report"

__all__ = ["FORMATS", "Report", "load_report", "render_report"]


def render_report(
    results_path: str | Path,
    out_dir: str | Path | None = None,
    formats: Sequence[str] = FORMATS,
    cases: Sequence[str] = (),
    progress: Callable[[int, int], None] | None = None,
) -> list[Path]:
    """Write `report.html` and/or `report.pdf` of one results file into `out_dir`.

    out_dir: default `reports/<run_id>`. formats: names from FORMATS. cases: globs of the
    case ids to report (default every case). progress(done, total) is called as each
    figure is drawn. Returns the paths written, in the order of FORMATS. Raises
    ResultsError when the file is not a readable results file, or no case matches.
    """
    unknown = sorted(set(formats) - set(FORMATS))
    if unknown:
        raise ValueError(f"unknown report formats {unknown}; the formats are {FORMATS}")
    report = load_report(results_path, cases)
    plan = plan_figures(report.groups)
    folder = Path("reports") / report.run_id if out_dir is None else Path(out_dir)
    make_folder(folder)
    html_path, pdf_path = folder / f"{FILE_NAME}.html", folder / f"{FILE_NAME}.pdf"
    svgs: dict[str, str] = {}
    pdf_context = PdfReport(pdf_path, report) if "pdf" in formats else nullcontext()
    with matplotlib.rc_context(STYLE), pdf_context as pdf:
        for done, planned in enumerate(plan.figures):
            if progress is not None:
                progress(done, len(plan.figures))
            figure = planned.draw()
            if "html" in formats:
                svgs[planned.id] = figure_svg(figure, planned.id)
            if pdf is not None:
                pdf.add_figure(figure, planned)
    if progress is not None:
        progress(len(plan.figures), len(plan.figures))
    written = []
    if "html" in formats:
        written.append(write_html(report, plan, svgs, html_path))
    if pdf is not None:
        written.append(pdf_path)
    return written
