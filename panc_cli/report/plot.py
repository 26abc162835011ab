"""`panc plot`: one signal of one or more cases of a run against time, as PNG or SVG.

Reads the signal of each case through `panc_cli.api` (one dataset a case, nothing
else) and draws it with the report's figure code (`mpl.draw_signal`): the same
colours per control, the same thinning for drawing. Nothing here imports the engine.
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from fnmatch import fnmatchcase
from pathlib import Path

from panc_cli.api import Run, unknown
from panc_cli.record import CaseData
from panc_cli.report.groups import safe_id
from panc_cli.report.mpl import draw_signal, drawing
from panc_cli.signals import BY_NAME
from panc_cli.store import ResultsError
from panc_cli.study.world import world_case_id

SUFFIXES = (".png", ".svg")
PNG_DPI = 150  # a FIG_SIZE figure is then 1200 x 750 pixels


def default_path(run_id: str, cases: Sequence[str], signal: str, world: str | None = None) -> Path:
    """`reports/<run_id>-<case>-<signal>.png`, `<run_id>-<world>-...` for a study's world;
    <case>: the --case globs joined by `+`, `*` written `all` and any other character but
    letters, digits, `_`, `.`, `-` as `_`."""
    names = "+".join(safe_id(glob.replace("*", "all")) for glob in cases)
    of = f"{run_id}-{safe_id(world)}" if world else run_id
    return Path("reports") / f"{of}-{names}-{signal}.png"


def _matching(ids: Sequence[str], globs: Sequence[str], where: str) -> list[str]:
    """The `ids` that match any of `globs`, in their order; `where`: whose ids they are.

    A glob that matches no id is refused (`QueryError`, a `ResultsError`): a plain id
    with the ids closest first, a pattern with all of them.
    """
    for glob in globs:
        if not any(fnmatchcase(i, glob) for i in ids):
            if not any(c in glob for c in "*?["):
                raise unknown("case", glob, ids, f"run {where}")
            raise ResultsError(
                f"--case {glob}: no case of {where} matches; its cases are: {', '.join(ids)}"
            )
    return [i for i in ids if any(fnmatchcase(i, glob) for glob in globs)]


def matching_cases(run: Run, globs: Sequence[str]) -> list[str]:
    """The ids of the run's cases that match any of `globs`, in file order (`_matching`)."""
    return _matching(run.case_ids(), globs, run.id)


def _cases(run: Run, globs: Sequence[str], signal: str, world: str | None) -> list[CaseData]:
    """`signal` of each case that `globs` match: of the run, or by the experiment's ids of
    a study's world (`Run.world_records`, as the report chooses it)."""
    if world is None:
        found = []
        for case_id in matching_cases(run, globs):
            case = run.case(case_id)
            data = case.signal(signal)
            status = str(case.attrs.get("status", ""))
            found.append(
                CaseData(case_id, status, data.time, {signal: data.values}, {}, dict(case.attrs))
            )
        return found
    picked, records = run.world_records(world)
    found = []
    for case_id in _matching(list(records), globs, f"{run.id}, world {picked}"):
        record = records[case_id]
        if signal not in record.signals:  # the case's own words: not kept, or not TNC
            run.case(world_case_id(case_id, picked)).signal(signal)
        values = {signal: record.signals[signal]}
        found.append(CaseData(case_id, record.status, record.time, values, {}, record.attrs))
    return found


def render_signal(
    run: Run, globs: Sequence[str], signal: str, suffix: str, world: str | None = None
) -> bytes:
    """The figure of `signal` of the cases matching `globs`, as the bytes of a file.

    suffix: `.png` or `.svg`. world: of a study, the world whose cases `globs` name by
    the experiment's ids. Raises `QueryError` for an unknown signal, or one that a
    matching case does not record (s and P_hat_s outside TNC, a signal a study did not
    keep), for a glob that matches no case, and for an unknown world.
    """
    if signal not in BY_NAME:
        raise unknown("signal", signal, BY_NAME)
    cases = _cases(run, globs, signal, world)
    where = run.id if world is None else f"{run.id}, world {world}"
    title = f"{BY_NAME[signal].long_name} ({signal}): {where}"
    buffer = io.BytesIO()
    with drawing():
        figure = draw_signal(title, cases, signal)
        if suffix == ".svg":
            figure.savefig(buffer, format="svg", metadata={"Date": None})
        else:
            figure.savefig(buffer, format="png", dpi=PNG_DPI)
    return buffer.getvalue()
