"""The report's SVG figures drawn in worker processes, beside the PDF's in the parent.

A figure is drawn by matplotlib in pure Python, about half a second of one core per
format, so the report is drawn on every core: the parent writes the PDF while the
workers draw the HTML page's SVGs. Each worker loads the report from the results file
once (`start`) and draws the figures it is given by their index in the plan (`svg`);
the plan is the same in every process, as it is made from the file alone. Workers are
spawned, not forked: they inherit neither the parent's threads (a progress bar's) nor
its state.
"""

from __future__ import annotations

import signal
from collections.abc import Iterator, Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from contextlib import contextmanager
from multiprocessing import get_context
from pathlib import Path

import matplotlib

from panc_cli.report.figures import STYLE, Plan, plan_figures
from panc_cli.report.html import figure_svg
from panc_cli.report.tables import load_report

_PLAN: dict[str, Plan] = {}  # in a worker: "plan", the plan of the report it draws


def start(results_path: str, cases: Sequence[str]) -> None:
    """A worker's initializer: load the report of `results_path`, `cases` kept."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is for the parent to handle
    _PLAN["plan"] = plan_figures(load_report(results_path, cases).groups)


def svg(index: int) -> tuple[str, str]:
    """(figure id, inline SVG) of the figure at `index` of the plan."""
    planned = _PLAN["plan"].figures[index]
    with matplotlib.rc_context(STYLE):
        return planned.id, figure_svg(planned.draw(), planned.id)


@contextmanager
def svg_futures(
    results_path: Path, cases: Sequence[str], figures: int, workers: int
) -> Iterator[list[Future[tuple[str, str]]]]:
    """The SVGs of figures 0 .. figures - 1 being drawn by `workers` processes.

    Leaving the block before they are done (an error, Ctrl-C) cancels those not started.
    """
    pool = ProcessPoolExecutor(
        workers,
        mp_context=get_context("spawn"),
        initializer=start,
        initargs=(str(results_path), tuple(cases)),
    )
    try:
        yield [pool.submit(svg, index) for index in range(figures)]
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
