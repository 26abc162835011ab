"""The processors this process may use, for `panc run`'s threads and `panc report`'s
processes."""

from __future__ import annotations

import os


def available_cores() -> int:
    """The processors this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1
