"""`panc plot`: one signal of one or more cases of a run against time, as PNG or SVG.

Reads the signal of each case through `panc_cli.api` (one dataset a case, nothing
else) and draws it with the report's figure code (`figures.draw_signal`): the same
colours per control, the same thinning for drawing. Nothing here imports the engine.
"""

from __future__ import annotations

import io
import re
from collections.abc import Sequence
from fnmatch import fnmatchcase
from pathlib import Path

from panc_cli.api import Run, unknown
from panc_cli.metrics import CaseData
from panc_cli.report.figures import draw_signal, drawing
from panc_cli.signals import BY_NAME
from panc_cli.store import ResultsError

SUFFIXES = (".png", ".svg")
PNG_DPI = 150  # a FIG_SIZE figure is then 1200 x 750 pixels
_UNSAFE = re.compile(r"[^A-Za-z0-9_.-]")


def default_path(run_id: str, cases: Sequence[str], signal: str) -> Path:
    """`reports/<run_id>-<case>-<signal>.png`; <case>: the --case globs joined by `+`,
    `*` written `all` and any other character but letters, digits, `_`, `.`, `-` as `_`."""
    names = "+".join(_UNSAFE.sub("_", glob.replace("*", "all")) for glob in cases)
    return Path("reports") / f"{run_id}-{names}-{signal}.png"


def matching_cases(run: Run, globs: Sequence[str]) -> list[str]:
    """The ids of the run's cases that match any of `globs`, in file order.

    A glob that matches no case is refused (`QueryError`, a `ResultsError`): a plain id
    with the run's cases closest first, a pattern with all of them.
    """
    ids = run.case_ids()
    for glob in globs:
        if not any(fnmatchcase(i, glob) for i in ids):
            if not any(c in glob for c in "*?["):
                raise unknown("case", glob, ids, f"run {run.id}")
            raise ResultsError(
                f"--case {glob}: no case of {run.id} matches; its cases are: {', '.join(ids)}"
            )
    return [i for i in ids if any(fnmatchcase(i, glob) for glob in globs)]


def render_signal(run: Run, globs: Sequence[str], signal: str, suffix: str) -> bytes:
    """The figure of `signal` of the cases matching `globs`, as the bytes of a file.

    suffix: `.png` or `.svg`. Raises `QueryError` for an unknown signal, or one that a
    matching case does not record (s and P_hat_s outside TNC), and for a glob that
    matches no case.
    """
    if signal not in BY_NAME:
        raise unknown("signal", signal, BY_NAME)
    cases = []
    for case_id in matching_cases(run, globs):
        case = run.case(case_id)
        data = case.signal(signal)
        status = str(case.attrs.get("status", ""))
        cases.append(CaseData(case_id, status, data.time, {signal: data.values}, {}, case.attrs))
    title = f"{BY_NAME[signal].long_name} ({signal}): {run.id}"
    buffer = io.BytesIO()
    with drawing():
        figure = draw_signal(title, cases, signal)
        if suffix == ".svg":
            figure.savefig(buffer, format="svg", metadata={"Date": None})
        else:
            figure.savefig(buffer, format="png", dpi=PNG_DPI)
    return buffer.getvalue()
