"""Batches on several processes: the paper's twelve cases on two cores.

A batch of a dozen cases costs about as much per step as a batch of six (the loop's
cost is NumPy's per-call overhead, not arithmetic), so splitting it across the
machine's cores divides the wall time. Results do not depend on how cases are
batched: a case's arithmetic never mixes with another row's.
"""

from __future__ import annotations

import multiprocessing
import os
import queue as queues
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait

from panc_cli.config import Case
from panc_cli.engine.simulate import CaseResult, run_batch

# (batch index, step reached, steps of the batch)
BatchProgress = Callable[[int, int, int], None]
POLL_SECONDS = 0.2


def available_cores() -> int:
    """The processors this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def spread(batches: Sequence[Sequence[Case]], workers: int) -> list[list[Case]]:
    """Split the largest batches until there are at least `workers` of them (if cases allow)."""
    out = [list(batch) for batch in batches]
    while len(out) < workers:
        largest = max(range(len(out)), key=lambda i: len(out[i]))
        batch = out[largest]
        if len(batch) < 2:
            break
        half = (len(batch) + 1) // 2
        out[largest : largest + 1] = [batch[:half], batch[half:]]
    return out


_progress_queue: multiprocessing.Queue | None = None


def _start_worker(progress_queue: multiprocessing.Queue) -> None:
    global _progress_queue
    _progress_queue = progress_queue


def _run_in_worker(index: int, batch: list[Case]) -> list[CaseResult]:
    def report(k: int, n: int) -> None:
        if _progress_queue is not None:
            _progress_queue.put((index, k, n))

    return run_batch(batch, report)


def run_batches(
    batches: Sequence[Sequence[Case]], workers: int, progress: BatchProgress | None = None
) -> Iterator[tuple[int, list[CaseResult]]]:
    """Run the batches, yielding (batch index, its results) as each batch finishes.

    With `workers` > 1 the batches run in that many forked processes (where the platform
    forks; elsewhere in this one). Fork before any other thread starts: a caller that
    shows progress refreshes it from `progress`, not from a thread of its own.
    """
    if workers <= 1 or len(batches) <= 1 or "fork" not in multiprocessing.get_all_start_methods():
        for index, batch in enumerate(batches):

            def report(k: int, n: int, index: int = index) -> None:
                if progress is not None:
                    progress(index, k, n)

            yield index, run_batch(batch, report)
        return

    context = multiprocessing.get_context("fork")
    progress_queue = context.Queue()
    with ProcessPoolExecutor(
        max_workers=min(workers, len(batches)),
        mp_context=context,
        initializer=_start_worker,
        initargs=(progress_queue,),
    ) as pool:
        pending: dict[Future[list[CaseResult]], int] = {
            pool.submit(_run_in_worker, index, list(batch)): index
            for index, batch in enumerate(batches)
        }
        try:
            while pending:
                done, _ = wait(pending, timeout=POLL_SECONDS, return_when=FIRST_COMPLETED)
                _drain(progress_queue, progress)
                for future in done:
                    yield pending.pop(future), future.result()
        except BaseException:
            pool.shutdown(wait=False, cancel_futures=True)
            raise
        finally:
            _drain(progress_queue, progress)


def _drain(progress_queue: multiprocessing.Queue, progress: BatchProgress | None) -> None:
    while True:
        try:
            index, k, n = progress_queue.get_nowait()
        except queues.Empty:
            return
        if progress is not None:
            progress(index, k, n)
