"""The machine panc runs on: the processors it may use.

They size `panc run`'s threads, `panc report`'s processes and `panc validate`'s estimate.
"""

from __future__ import annotations

import os


def available_cores() -> int:
    """The processors this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1
