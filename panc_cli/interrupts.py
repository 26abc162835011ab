"""Ctrl-C (SIGINT) and SIGTERM: the one place panc handles them.

`handled()`, around every command (cli.main), installs a handler for both that notes the
signal, and restores the previous handlers after. What the handler does then depends on
the work in hand:

- By default it raises KeyboardInterrupt at once in the main thread: a command whose
  work does not poll (report, plot, export, query, ...) ends there, with exit 130 and
  `aborted`, as does a run before its file exists (while the engine loads).
- Inside `polled()` (a run, once its results file exists) it only counts the signal.
  The run's loops call `check()` where stopping keeps the file consistent (between two
  kernel calls of a batch, between batches, between cases written; Dask's loop while it
  waits), which raises `Interrupted`. A KeyboardInterrupt raised by the handler could
  land anywhere, even inside a callback whose exceptions Python ignores (a weakref's, a
  `__del__`), and the run would go on; the count cannot be lost.
- Once a run has stopped (`check` raised), later signals are only counted, so that a
  second Ctrl-C cannot cut the message saying how to resume; except inside `cuttable()`,
  a wait after the stop that gives up on a second signal (a Dask cluster's shutdown).

The handler only counts, or raises: it runs between two bytecodes of the main thread,
whatever that thread holds. While a batch is in the compiled kernel, the
main thread runs no bytecode; the handler runs when the kernel's call returns, at most
`engine.simulate.CHUNK_SECONDS` later.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType
from typing import Any

# The signals handled, and the exit code of a command they stopped.
SIGNALS = (signal.SIGINT, signal.SIGTERM)
EXIT_INTERRUPTED = 130


class Interrupted(KeyboardInterrupt):
    """A signal stopped the work at a point where stopping is consistent (`check`).

    A KeyboardInterrupt, so that what handles Ctrl-C handles it, and `except Exception`
    (a batch's failure as a value) lets it through."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


class _State:
    """The signals received since `handled()` began, and whether the work polls."""

    def __init__(self) -> None:
        self.received: list[int] = []
        self.polled = False
        self.stopped = False  # a check() raised Interrupted
        self.cuttable = False  # inside cuttable(): a wait after the stop
        self.owner = os.getpid()


_state = _State()


def _handle(signum: int, _frame: FrameType | None) -> None:
    if os.getpid() != _state.owner:  # a forked child (report workers): the default action
        signal.signal(signum, signal.SIG_DFL)
        os.kill(os.getpid(), signum)
        return
    _state.received.append(signum)
    if _state.polled or (_state.stopped and not _state.cuttable):
        return
    raise KeyboardInterrupt


@contextmanager
def handled() -> Iterator[None]:
    """SIGINT and SIGTERM handled as this module says while the block runs, with a fresh
    state; the previous handlers after. Outside the main thread (where Python allows no
    handler) the block runs with the handlers as they are."""
    global _state
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _state = _State()
    previous = {signum: signal.signal(signum, _handle) for signum in SIGNALS}
    hook = sys.unraisablehook

    def unraisable(what: Any) -> None:
        # A KeyboardInterrupt of `_handle` that Python ignored: counted all the same (the
        # command ends with exit 130), so not shown as an error.
        if not issubclass(what.exc_type, KeyboardInterrupt):
            hook(what)

    sys.unraisablehook = unraisable
    try:
        yield
    finally:
        sys.unraisablehook = hook
        for signum, handler in previous.items():
            signal.signal(signum, handler)
        # Its signals are the block's: a library call after it (a run in the same
        # process) must not find them and stop at its first check.
        _state = _State()


@contextmanager
def polled() -> Iterator[None]:
    """While the block runs, a signal only sets the flag that `check` reads; a signal that
    came before the block stops it at once (it may have been swallowed where it landed)."""
    check()
    was, _state.polled = _state.polled, True
    try:
        yield
    finally:
        _state.polled = was


@contextmanager
def cuttable() -> Iterator[None]:
    """While the block runs, a signal raises KeyboardInterrupt even after a run stopped:
    for a wait after the stop that a second Ctrl-C ends at once."""
    was, _state.cuttable = _state.cuttable, True
    try:
        yield
    finally:
        _state.cuttable = was


def check() -> None:
    """Raise `Interrupted` if a signal came since `handled()` began; else nothing."""
    if _state.received:
        _state.stopped = True
        raise Interrupted(_state.received[0])


def received() -> int:
    """How many signals came since `handled()` began."""
    return len(_state.received)


def stopped() -> bool:
    """Whether a `check()` stopped the work since `handled()` began (a run, which says
    how to resume it)."""
    return _state.stopped
