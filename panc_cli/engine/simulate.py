"""The driver: batches of cases through the compiled kernel, a chunk of steps a call.

The kernel (`kernel.advance`) steps every robot of a batch; this module packs the cases
(`pack`), calls it a chunk of steps at a time so that progress moves and Ctrl-C stops
within CHUNK_SECONDS, and turns the robots' status codes into results and messages.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numba
import numpy as np

from panc_cli.config import ROW_BYTES, Case
from panc_cli.engine import kernel
from panc_cli.engine.pack import Packed, batch_key, pack, record_steps, steps_of
from panc_cli.signals import recorded
from panc_cli.status import Status

__all__ = [
    "CaseResult",
    "compile_engine",
    "failed",
    "plan_batches",
    "record_steps",
    "run_batch",
    "steps_of",
]

Progress = Callable[[int, int], None]
# A kernel call's target wall time, s: the progress bar moves, and Ctrl-C is seen, this often.
CHUNK_SECONDS = 0.1
# Robot-steps a second assumed for a batch's first call; each call's time corrects the
# next (up to 4 times longer). Low: a Ctrl-C waits for the call in progress, and a loaded
# machine's cores run 0.1 to 0.5 M robot-steps/s.
FIRST_GUESS_RATE = 1e5
# The recording of one batch is held in memory until its cases are written; bytes at
# most. A study's peak memory is about this plus the process (benchmarks/study.py).
RECORDING_BYTES = 256 * 2**20
# The kernel's result codes as statuses: the one place that maps them.
STATUS = {kernel.OK: Status.OK, kernel.DIVERGED: Status.DIVERGED, kernel.SINGULAR: Status.SINGULAR}


@dataclass
class CaseResult:
    """What the engine produced for one case, with the `Case` it simulated.

    `signals[name]` is (N, components), a view of its batch's recording; `time` is (N,),
    s. The runner turns it into the record that the results file keeps
    (`record.CaseData`).
    """

    case: Case
    status: Status
    message: str
    steps_completed: int
    time: np.ndarray
    signals: dict[str, np.ndarray]
    wall_time_s: float = 0.0


def recording_bytes(case: Case) -> int:
    """The bytes one case's recording takes in memory while its batch runs."""
    return case.parameters.simulation.rows * ROW_BYTES


def plan_batches(
    cases: Sequence[Case], max_batch: int = 4096, max_bytes: int = RECORDING_BYTES
) -> list[list[Case]]:
    """Group cases into batches of equal `batch_key`, each of at most `max_batch` cases
    and, but for a batch of one, of at most `max_bytes` of recording."""
    groups: dict[tuple[float, int, int, int, int, int], list[Case]] = {}
    for case in cases:
        groups.setdefault(batch_key(case), []).append(case)
    batches = []
    for group in groups.values():
        size = max(1, min(max_batch, max_bytes // recording_bytes(group[0])))
        batches += [group[start : start + size] for start in range(0, len(group), size)]
    return batches


def failed(cases: Sequence[Case], error: Exception) -> list[CaseResult]:
    """The results of a batch that raised `error`: every case `failed`, with no signals."""
    message = Status.FAILED.message(cases=len(cases), error=f"{type(error).__name__}: {error}")
    return [CaseResult(case, Status.FAILED, message, 0, np.zeros(0), {}) for case in cases]


class _Arrays:
    """The kernel's working arrays for a packed batch: state, recording and statuses."""

    def __init__(self, packed: Packed) -> None:
        B = len(packed.X0)
        self.packed = packed
        self.X = packed.X0.copy()
        self.out = np.zeros((B, packed.rows, kernel.R["_width"]))
        self.count = np.zeros(B, dtype=np.int64)
        self.status = np.full(B, kernel.RUNNING, dtype=np.int64)
        self.info = np.zeros((B, kernel.INFO_WIDTH))

    def advance(self, k0: int, k1: int) -> None:
        """Steps k0 ... k1 - 1 of every running robot."""
        p = self.packed
        order, starts = schedule(p.work, self.status == kernel.RUNNING, numba.get_num_threads())
        kernel.advance(
            k0,
            k1,
            p.n,
            p.record_every,
            p.dt,
            p.parameters,
            p.options,
            self.X,
            self.out,
            self.count,
            self.status,
            self.info,
            order,
            starts,
        )


def schedule(work: np.ndarray, running: np.ndarray, threads: int) -> tuple[np.ndarray, np.ndarray]:
    """Which robots each thread steps, so that the threads finish together: thread t takes
    order[starts[t] : starts[t + 1]].

    work (B,): each robot's `step_work`; running (B,): bool. The running robots, costliest
    first, are dealt to the threads back and forth (0, 1, ..., T - 1, T - 1, ..., 0, 0, 1,
    ...), which evens out the threads' sums of work. Returns order and starts (T + 1,),
    int64.
    """
    robots = np.flatnonzero(running)
    robots = robots[np.argsort(-work[robots], kind="stable")]
    lap, seat = np.divmod(np.arange(len(robots)), threads)
    thread = np.where(lap % 2 == 0, seat, threads - 1 - seat)
    order = robots[np.argsort(thread, kind="stable")].astype(np.int64)
    starts = np.zeros(threads + 1, dtype=np.int64)
    starts[1:] = np.cumsum(np.bincount(thread, minlength=threads))
    return order, starts


def compile_engine() -> float | None:
    """Make the kernel ready: load it from numba's cache, or compile it (and cache it).

    Returns the seconds compiling took, or None when the cache had it (or this process
    already did). Call it before timing or showing progress.
    """
    if kernel.advance.signatures:
        return None
    started = time.perf_counter()
    (case,) = _probe()
    _Arrays(pack([case])).advance(0, 0)
    misses = sum(kernel.advance.stats.cache_misses.values())
    return time.perf_counter() - started if misses else None


def _probe() -> tuple[Case, ...]:
    from panc_cli.config import parse_experiment

    text = "name: probe\nsimulation: {duration: 0.001}\ngrid: {torque: [ctc]}\n"
    return parse_experiment(text).cases[:1]


def run_batch(cases: Sequence[Case], progress: Progress | None = None) -> list[CaseResult]:
    """Simulate the cases of one batch (equal `batch_key`) in the kernel.

    Returns one CaseResult per case, in the order given. `progress(k, n)` is called after
    each chunk of steps with the step reached.
    """
    started = time.perf_counter()
    arrays = _Arrays(pack(cases))
    n = arrays.packed.n
    chunk = max(1, int(CHUNK_SECONDS * FIRST_GUESS_RATE / len(cases)))
    k = 0
    while k <= n and (arrays.status == kernel.RUNNING).any():
        k1 = min(n + 1, k + chunk)
        began = time.perf_counter()
        arrays.advance(k, k1)
        took = time.perf_counter() - began
        chunk = max(1, int(chunk * min(4.0, CHUNK_SECONDS / max(took, 1e-6))))
        k = k1
        if progress is not None:
            progress(min(k, n), n)
    share = (time.perf_counter() - started) / len(cases)
    return [_result(case, arrays, row, share) for row, case in enumerate(cases)]


def _result(case: Case, arrays: _Arrays, row: int, wall_time_s: float) -> CaseResult:
    """Case `row` of a finished batch: its status, message and recorded signals."""
    code, count = int(arrays.status[row]), int(arrays.count[row])
    recording = arrays.out[row, :count]
    # Views of the batch's recording, not copies: a batch is held in memory once.
    signals = {
        s.name: recording[:, kernel.R[s.name] : kernel.R[s.name] + len(s.components)]
        for s in recorded(case.torque)
    }
    status = STATUS[code]
    step = int(arrays.info[row, 0]) if status != Status.OK else arrays.packed.n
    return CaseResult(
        case=case,
        status=status,
        message=_message(case, status, arrays.info[row]),
        steps_completed=step,
        time=recording[:, kernel.R_T].copy(),
        signals=signals,
        wall_time_s=wall_time_s,
    )


def _message(case: Case, status: Status, info: np.ndarray) -> str:
    """What a robot's status and details say, in words (its form); '' for ok."""
    dt = case.parameters.simulation.dt
    k = int(info[0])
    if status == Status.SINGULAR:
        D, D_previous = info[1], info[2]
        sample = "sample" if case.parameters.sample_every > 1 else "step"  # D's before
        before = f" (was {D_previous:.3g} a {sample} before)" if k else ""
        return status.message(t=k * dt, D=D, before=before)
    if status == Status.DIVERGED:
        speed, mask = info[1], int(info[3])
        names = [name for j, name in enumerate(kernel.STATES) if mask >> j & 1]
        bound = case.parameters.simulation.divergence_bound
        cause = (
            f"{', '.join(names)} not finite"
            if names
            else f"|v| = {speed:.3g} exceeds the bound {bound:g}"
        )
        return status.message(t=(k + 1) * dt, cause=cause)
    return status.message()
