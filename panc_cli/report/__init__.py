"""`panc report`: a results file as one self-contained HTML page and a PDF.

The report reads results files only (through `panc_cli.store.ResultsFile`); it never
simulates. Each figure is planned once (`figures`, `spec`) and drawn by Bokeh for the
page (`bokeh`, `html`) and by matplotlib for the PDF (`mpl`, `pdf`). With both formats
and two cores or more, a worker process writes the page while this one draws the PDF
(`workers`); on one core, each figure's data is made once for both files.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from contextlib import ExitStack
from pathlib import Path

from panc_cli.api import Run
from panc_cli.machine import available_cores
from panc_cli.outputs import atomic_output, failed
from panc_cli.report.figures import Plan, plan_figures
from panc_cli.report.html import PageFigure, page_figure, write_html
from panc_cli.report.tables import Report, load_report
from panc_cli.report.workers import FORK, page_future
from panc_cli.report.worlds import plan_study_figures
from panc_cli.store import make_folder

FORMATS = ("html", "pdf")
FILE_NAME = "report"

__all__ = ["FORMATS", "Report", "load_report", "render_report"]


def render_report(
    results_path: str | Path | Run,
    out_dir: str | Path | None = None,
    formats: Sequence[str] = FORMATS,
    cases: Sequence[str] = (),
    progress: Callable[[int, int], None] | None = None,
    jobs: int | None = None,
    world: str | None = None,
) -> list[Path]:
    """Write `report.html` and/or `report.pdf` of one results file (or its run, opened)
    into `out_dir`.

    out_dir: default `reports/<run_id>`. formats: names from FORMATS. cases: globs of the
    case ids to report (default every case). progress(done, total) is called as each
    figure is drawn in each format (total: figures x formats; the page's, drawn in a
    worker, counted when it is written). jobs: processes to draw on (default every core):
    with both formats and two or more, a worker process writes the page while this one
    draws the PDF; with 1, both are drawn here, each figure's data made once. world: of
    a study, the world to report (default its first). Returns the paths written, in the
    order of FORMATS. Each file is complete under its name or not there
    (`outputs.atomic_output`). Raises ResultsError when the file is not a
    readable results file, or no case matches; OutputError when a file cannot be written.
    """
    unknown = sorted(set(formats) - set(FORMATS))
    if unknown:
        raise ValueError(f"unknown report formats {unknown}; the formats are {FORMATS}")
    if "pdf" in formats:  # imported here: the page alone needs no matplotlib
        from panc_cli.report.mpl import drawing, render
        from panc_cli.report.pdf import PdfReport

    report = load_report(results_path, cases, world)
    plan = plan_figures(report.groups)
    if report.study is not None:  # the study's figures first, then those of its world
        plan = Plan(plan_study_figures(report.study) + plan.figures, plan.omitted)
    folder = Path("reports") / report.run_id if out_dir is None else Path(out_dir)
    make_folder(folder)
    html_path, pdf_path = folder / f"{FILE_NAME}.html", folder / f"{FILE_NAME}.pdf"
    total = len(plan.figures) * len(formats)
    in_worker = "html" in formats and "pdf" in formats and (jobs or available_cores()) > 1 and FORK
    drawn = 0
    with ExitStack() as stack:
        # Each file under a temporary name, both renamed only when both are complete.
        html_out = stack.enter_context(atomic_output(html_path)) if "html" in formats else None
        pdf_out = stack.enter_context(atomic_output(pdf_path)) if "pdf" in formats else None

        def write_page() -> None:
            page = {f.id: page_figure(f, f.spec()) for f in plan.figures}
            write_html(report, plan, page, html_out)

        page_done = stack.enter_context(page_future(write_page)) if in_worker else None
        pdf = None
        if pdf_out is not None:
            # The PDF within the style too: its fonts are embedded as the style says when
            # it closes, in the type its pages were drawn with.
            stack.enter_context(drawing())
            pdf = stack.enter_context(PdfReport(pdf_out, report))
        page: dict[str, PageFigure] = {}
        for planned in plan.figures:
            if progress is not None:
                progress(drawn, total)
            spec = planned.spec()
            if html_out is not None and page_done is None:
                page[planned.id] = page_figure(planned, spec)
                drawn += 1
            if pdf is not None:
                pdf.add_figure(render(spec), planned)
                drawn += 1
        try:  # the page's own failure, not the PDF's block it is written within
            if page_done is not None:
                page_done.result()
            elif html_out is not None:
                write_html(report, plan, page, html_out)
        except OSError as error:
            raise failed(html_path, error) from None
    if progress is not None:
        progress(total, total)
    written = [html_path] if "html" in formats else []
    return written + ([pdf_path] if "pdf" in formats else [])
