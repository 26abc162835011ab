"""`panc run` with the time spent writing its results file measured: the child process of
benchmarks/study.py and benchmarks/engine.py.

    python -P benchmarks/timed_run.py CHECKOUT OUT.json EXPERIMENT [panc run options]

Runs `panc run EXPERIMENT ...` with the panc_cli of CHECKOUT (put first on sys.path: run
it with `python -P`, so that the current folder does not come before it), the methods
of its RunWriter that write timed: `write_batch` and `write_table` (results format 2),
or `write_case` and `write_table` (format 1, which has no `write_batch`). When the run
ends, writes {"writing_s": seconds inside those methods, "methods": their names} to
OUT.json, and exits with `panc run`'s exit code.
"""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

checkout, out = sys.argv[1:3]
sys.path.insert(0, checkout)

from panc_cli import store  # noqa: E402
from panc_cli.cli import main  # noqa: E402

spent = [0.0]  # seconds inside the timed methods


def timed(write: Callable[..., Any]) -> Callable[..., Any]:
    """`write`, adding the seconds each call takes to `spent`."""

    def call(*args: Any, **kwargs: Any) -> Any:
        started = time.perf_counter()
        try:
            return write(*args, **kwargs)
        finally:
            spent[0] += time.perf_counter() - started

    return call


batches = hasattr(store.RunWriter, "write_batch")
methods = ("write_batch" if batches else "write_case", "write_table")
for name in methods:
    setattr(store.RunWriter, name, timed(getattr(store.RunWriter, name)))
sys.argv = ["panc", "run", *sys.argv[3:]]
try:
    main()
finally:
    Path(out).write_text(json.dumps({"writing_s": spent[0], "methods": methods}))
