"""Batches on several processes: many robots, or batches of different shapes, at once.

A step of a small batch costs NumPy's per-call overhead, whatever its size (twelve
cases cost 1.24x one case), so splitting a small batch only doubles that cost; a
large batch is arithmetic, which two processes share. Batches are therefore split
across workers only down to MIN_SPLIT cases. Results do not depend on how cases are
batched: a case's arithmetic never mixes with another row's.
"""

from __future__ import annotations

import ctypes
import multiprocessing
import multiprocessing.pool
import os
import queue as queues
import signal
import sys
from collections.abc import Callable, Iterator, Sequence

from panc_cli.config import Case
from panc_cli.engine.simulate import CaseResult, failed, run_batch

# (batch index, step reached, steps of the batch)
BatchProgress = Callable[[int, int, int], None]
POLL_SECONDS = 0.2
PR_SET_PDEATHSIG = 1  # prctl(2): the signal a process gets when its parent dies
# Fewest cases in each part of a split batch. Measured on 2 cores: 1000 robots as two
# processes of 500 run 1.4x to 1.8x faster than one; the twelve paper cases as two of
# six, no faster (2x the CPU time for 1.04x the wall time).
MIN_SPLIT = 128


def available_cores() -> int:
    """The processors this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def spread(
    batches: Sequence[Sequence[Case]], workers: int, min_split: int = MIN_SPLIT
) -> list[list[Case]]:
    """Halve the largest batch until there are `workers` batches or the largest would
    be cut below `min_split` cases per part."""
    out = [list(batch) for batch in batches]
    while out and len(out) < workers:
        largest = max(range(len(out)), key=lambda i: len(out[i]))
        batch = out[largest]
        if len(batch) < 2 * min_split:
            break
        half = (len(batch) + 1) // 2
        out[largest : largest + 1] = [batch[:half], batch[half:]]
    return out


_progress_queue: multiprocessing.Queue | None = None


def _start_worker(progress_queue: multiprocessing.Queue) -> None:
    """In each worker: report progress through the queue, leave Ctrl-C to the parent,
    and die with the parent (a killed run leaves no process computing for nobody)."""
    global _progress_queue
    _progress_queue = progress_queue
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform == "linux":
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL)


def _guarded(batch: Sequence[Case], report: Callable[[int, int], None]) -> list[CaseResult]:
    """run_batch, but an unexpected error fails that batch's cases, not the run."""
    try:
        return run_batch(batch, report)
    except Exception as error:  # failure is a value: the other batches go on
        return failed(batch, error)


def _run_in_worker(index: int, batch: list[Case]) -> list[CaseResult]:
    def report(k: int, n: int) -> None:
        if _progress_queue is not None:
            _progress_queue.put((index, k, n))

    return _guarded(batch, report)


class Workers:
    """Worker processes for batches, forked when made: make them before opening files
    (a forked child would hold the parent's open files, and their locks, until it ends).

    With `count` <= 1, or where the platform does not fork, batches run in this process.
    Use as a context manager; leaving it (Ctrl-C included) terminates the workers.
    """

    def __init__(self, count: int) -> None:
        self.count = count
        self._queue: multiprocessing.Queue | None = None
        self._pool: multiprocessing.pool.Pool | None = None
        if count > 1 and "fork" in multiprocessing.get_all_start_methods():
            context = multiprocessing.get_context("fork")
            self._queue = context.Queue()
            self._pool = context.Pool(count, _start_worker, (self._queue,))

    def __enter__(self) -> Workers:
        return self

    def __exit__(self, *exc: object) -> None:
        if self._pool is not None:
            self._pool.terminate()
            self._pool.join()

    def run(
        self, batches: Sequence[Sequence[Case]], progress: BatchProgress | None = None
    ) -> Iterator[tuple[int, list[CaseResult]]]:
        """Run the batches, yielding (batch index, its results) as each batch finishes."""
        if self._pool is None or self._queue is None or len(batches) <= 1:
            for index, batch in enumerate(batches):

                def report(k: int, n: int, index: int = index) -> None:
                    if progress is not None:
                        progress(index, k, n)

                yield index, _guarded(batch, report)
            return
        pending = {
            index: self._pool.apply_async(_run_in_worker, (index, list(batch)))
            for index, batch in enumerate(batches)
        }
        while pending:
            _drain(self._queue, progress, POLL_SECONDS)
            for index in [i for i, result in pending.items() if result.ready()]:
                yield index, pending.pop(index).get()
        _drain(self._queue, progress, 0.0)


def _drain(
    progress_queue: multiprocessing.Queue, progress: BatchProgress | None, timeout: float
) -> None:
    """Pass on every progress report queued, waiting up to `timeout` s for the first."""
    try:
        item = progress_queue.get(timeout=timeout) if timeout else progress_queue.get_nowait()
        while True:
            if progress is not None:
                progress(*item)
            item = progress_queue.get_nowait()
    except queues.Empty:
        return
