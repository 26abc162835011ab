"""The report's HTML page written in a worker process, beside the PDF in the parent.

matplotlib draws the PDF's pages in pure Python, most of a report's time; the page's
figures (Bokeh documents, `html.page_figure`) take about a second more. With two cores
or more, a worker process makes and writes the page while the parent draws the PDF.
The worker is forked from the parent once it has loaded the report and planned its
figures, so that it shares them as they are and imports nothing: a spawned worker would
import the caller's main module again, which a script without an
`if __name__ == "__main__"` guard cannot bear. Where there is no fork (Windows),
`FORK` is False and the parent writes both.
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys
from collections.abc import Callable, Iterator
from concurrent.futures import Future, ProcessPoolExecutor
from contextlib import contextmanager
from multiprocessing import get_all_start_methods, get_context

FORK = "fork" in get_all_start_methods()
_PR_SET_PDEATHSIG = 1  # prctl(2), linux/prctl.h
_PAGE: dict[str, Callable[[], None]] = {}  # "write": what the worker is to do, inherited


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


def _write_page() -> None:
    _PAGE["write"]()


@contextmanager
def page_future(write: Callable[[], None]) -> Iterator[Future[None]]:
    """`write()` (the page made and written) running in one forked worker process.

    Leaving the block waits for it; the worker ends if this process is killed.
    """
    _PAGE["write"] = write
    pool = ProcessPoolExecutor(
        1,
        mp_context=get_context("fork"),
        initializer=_worker_start,
        initargs=(os.getpid(),),
    )
    try:
        yield pool.submit(_write_page)
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
        _PAGE.clear()
