"""The report's SVG figures drawn in worker processes, beside the PDF's in the parent.

A figure is drawn by matplotlib in pure Python, about half a second of one core per
format, so the report is drawn on every core: the parent writes the PDF while the
workers draw the HTML page's SVGs, each figure given by its index in the plan (`svg`).
Workers are forked from the parent once it has loaded the report and planned its
figures, so they share them as they are and import nothing: a spawned worker would
import the caller's main module again, which a script without an
`if __name__ == "__main__"` guard cannot bear. Where there is no fork (Windows),
`FORK` is False and the parent draws everything.
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys
from collections.abc import Iterator
from concurrent.futures import Future, ProcessPoolExecutor
from contextlib import contextmanager
from multiprocessing import get_all_start_methods, get_context

from panc_cli.report.figures import Plan
from panc_cli.report.html import figure_svg
from panc_cli.report.mpl import drawing, render

FORK = "fork" in get_all_start_methods()
_PR_SET_PDEATHSIG = 1  # prctl(2), linux/prctl.h
_PLAN: dict[str, Plan] = {}  # "plan": the plan being drawn, which the workers inherit


def _worker_start(parent: int) -> None:
    """A worker's initializer: Ctrl-C is for the parent to handle, and the worker ends
    when the parent does (`parent`: its pid), on Linux by PR_SET_PDEATHSIG; otherwise a
    parent killed outright would leave it blocked on its queue forever."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform == "linux":
        libc = ctypes.CDLL(None)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
    if os.getppid() != parent:  # the parent died before the line above took effect
        os._exit(1)


def svg(index: int) -> tuple[str, str]:
    """(figure id, inline SVG) of the figure at `index` of the plan."""
    planned = _PLAN["plan"].figures[index]
    with drawing():
        return planned.id, figure_svg(render(planned.spec()), planned.id)


@contextmanager
def svg_futures(plan: Plan, workers: int) -> Iterator[list[Future[tuple[str, str]]]]:
    """The SVGs of every figure of `plan` being drawn by `workers` forked processes.

    Leaving the block before they are done (an error, Ctrl-C) cancels those not started;
    the workers end if this process is killed.
    """
    _PLAN["plan"] = plan
    pool = ProcessPoolExecutor(
        workers,
        mp_context=get_context("fork"),
        initializer=_worker_start,
        initargs=(os.getpid(),),
    )
    try:
        yield [pool.submit(svg, index) for index in range(len(plan.figures))]
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
        _PLAN.clear()
