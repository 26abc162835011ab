"""`panc plot`: one signal of one or more cases of a run against time, as PNG or SVG.

Reads the signal of each case through `panc_cli.api` (one dataset a case, nothing
else) and draws it as the report draws its figures (`signal_spec`, `mpl.render`): the
same colours per control, the same thinning for drawing. Nothing here imports the
engine.
"""

from __future__ import annotations

import io
from collections import Counter
from collections.abc import Sequence
from fnmatch import fnmatchcase
from pathlib import Path

import numpy as np

from panc_cli.api import Run, unknown
from panc_cli.laws import LAW
from panc_cli.record import CaseData
from panc_cli.report.groups import safe_id
from panc_cli.report.mpl import drawing, render
from panc_cli.report.spec import Dash, FigureSpec, Kind, Panel, Series, Text, axis_label, fit_range
from panc_cli.signals import BY_NAME
from panc_cli.status import Status
from panc_cli.store import ResultsError
from panc_cli.study.world import world_case_id

SUFFIXES = (".png", ".svg")
PNG_DPI = 150  # a FIG_SIZE figure is then 1200 x 750 pixels
# The dash patterns of the cases of one control, in turn.
OVERLAY_DASHES = (Dash.SOLID, Dash.DASHED, Dash.DASHDOT, Dash.DOTTED)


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


def signal_spec(title: str, cases: Sequence[CaseData], name: str) -> FigureSpec:
    """Signal `name` (N, components) of each case against time, a panel per component.

    Each case in its control's colour (its law's); cases of the same control are told apart
    by the dash pattern (OVERLAY_DASHES) and the legend, which names each case. When some
    cases ended ok and some did not, the y ranges are those of the ones that did.
    """
    components = cases[0].signals[name].shape[1]
    series: list[list[Series]] = [[] for _ in range(components)]
    of_control: Counter[str] = Counter()
    for case in cases:
        torque = case.attrs["torque"]
        dash = OVERLAY_DASHES[of_control[torque] % len(OVERLAY_DASHES)]
        of_control[torque] += 1
        label = Text.plain(
            case.case_id if case.status == Status.OK else f"{case.case_id}, {case.status}"
        )
        for k in range(components):
            values = case.signals[name][:, k]
            colour = LAW[torque].colour
            series[k].append(Series(Kind.LINE, case.time, values, colour, label, dash))
    ok = [c.signals[name] for c in cases if c.status == Status.OK]
    panels = []
    for k in range(components):
        y_range = None
        if ok and len(ok) < len(cases):
            y_range = fit_range(np.concatenate([values[:, k] for values in ok]))
        panels.append(Panel(tuple(series[k]), axis_label(name, k), y_range=y_range))
    return FigureSpec(title, tuple(panels))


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
        figure = render(signal_spec(title, cases, signal))
        if suffix == ".svg":
            figure.savefig(buffer, format="svg", metadata={"Date": None})
        else:
            figure.savefig(buffer, format="png", dpi=PNG_DPI)
    return buffer.getvalue()
