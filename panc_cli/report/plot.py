"""`panc plot`: one signal of the cases of one or more runs, against time or in the plane.

Reads the signals of each case through `panc_cli.api` (one dataset a signal drawn,
nothing else) and draws them as the report draws its figures (`mpl.render` of a
`FigureSpec`): the same colours per control, the references and true values in the
report's style (`figures`), the same thinning for drawing. Nothing here imports the
engine.
"""

from __future__ import annotations

import io
import math
import re
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import replace
from fnmatch import fnmatchcase
from functools import partial
from pathlib import Path

import numpy as np

from panc_cli.api import QueryError, Run, unknown
from panc_cli.laws import LAW
from panc_cli.metrics import true_inertia
from panc_cli.record import CaseData
from panc_cli.report.figures import (
    REFERENCE_LABEL,
    TRUE_VALUE_LABEL,
    friction_label,
    reference_style,
    same_samples,
    true_inertia_line,
    xy_panel,
)
from panc_cli.report.groups import safe_id
from panc_cli.report.mpl import LEGEND_COLUMNS, drawing, render
from panc_cli.report.spec import (
    Dash,
    FigureSpec,
    Kind,
    Panel,
    Series,
    Text,
    axis_label,
    fit_range,
    plain,
)
from panc_cli.signals import BY_NAME
from panc_cli.status import Status
from panc_cli.store import ResultsError
from panc_cli.study.world import world_case_id

SUFFIXES = (".png", ".svg")
PNG_DPI = 150  # a FIG_SIZE figure is then 1200 x 750 pixels
# `--component xy` of q: the path in the plane (x, y), as the report's trajectory figure.
XY = "xy"
NUMBER = re.compile("[1-9][0-9]*")  # a component by number from 1, in ASCII digits
# A signal is drawn with the one it is drawn against (`Signal.against`): the reference it
# follows, q_r and v_ref (21), or the true value it estimates, τ_p (81) for P̂_s (65), as
# the report's figures draw them, and q for q_measured; Ĥ (62) against the robot's m and
# I (82) (`true_inertia`).
TRUE_INERTIA = "H_hat"
TRUTH_LABEL = {"tau_p": friction_label(), "q": TRUE_VALUE_LABEL}  # the others: REFERENCE_LABEL
# About how many characters of the legend's font a row of a FIG_SIZE figure holds, and
# how many more each entry takes (its line, the gaps): the legend's columns are as many
# as its longest label leaves room for, LEGEND_COLUMNS at most.
LEGEND_CHARACTERS, LEGEND_ENTRY = 120, 10
# The looks of the cases of one control, in turn: a dash pattern, and the control's
# colour in a shade of its own (`_shade_of`), mixed with at most DARKEST of black (kept
# well apart from the black of a reference) or LIGHTEST of white.
OVERLAY_DASHES = (Dash.SOLID, Dash.DASHED, Dash.DASHDOT, Dash.DOTTED)
DARKEST, LIGHTEST = 0.45, 0.6


def default_path(
    run_id: str,
    cases: Sequence[str],
    signal: str,
    world: str | None = None,
    others: Sequence[str] = (),
    component: str | None = None,
    start: float | None = None,
    stop: float | None = None,
) -> Path:
    """`reports/<run_id>-<case>-<signal>.png`, `<run_id>-<world>-...` for a study's world.

    <case>: the --case globs joined by `+`, `*` written `all` and any other character
    but letters, digits, `_`, `.`, `-` as `_`; others: the ids of the runs overlaid,
    each after a `+` (`<run_id>+<other>-...`); component: `-<component>` after the signal
    (its name, `component_name`); start, stop: the window, s, `-from<start>-to<stop>`
    after that (either left out when open), so that two windows are two files.
    """
    names = "+".join(safe_id(glob.replace("*", "all")) for glob in cases)
    runs = "+".join([run_id, *others])
    of = f"{runs}-{safe_id(world)}" if world else runs
    shown = f"{signal}-{safe_id(component)}" if component else signal
    for bound, value in (("from", start), ("to", stop)):
        shown += f"-{bound}{safe_id(f'{value:g}')}" if value is not None else ""
    return Path("reports") / f"{of}-{names}-{shown}.png"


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


def component_index(signal: str, component: str | None) -> int | str | None:
    """The component `--component` names: its index from 0 in the signal's components
    (`BY_NAME`), given by name (`omega`) or by number from 1 (`2`, in ASCII digits, no
    leading 0), `XY` for the path of q in the plane, None for every component.
    `QueryError` for an unknown signal, and for any other component, listing them.
    """
    if signal not in BY_NAME:
        raise unknown("signal", signal, BY_NAME)
    if component is None:
        return None
    names = BY_NAME[signal].components
    if component in names:
        return names.index(component)
    if NUMBER.fullmatch(component) and int(component) <= len(names):
        return int(component) - 1
    if signal == "q" and component == XY:
        return XY
    numbers = f"1 to {len(names)}" if len(names) > 2 else "1 or 2"
    path = f", or {XY} for the path in the plane" if signal == "q" else ""
    raise QueryError(
        f"--component {component}: signal {signal} has no such component; its components "
        f"are {', '.join(names)}, or by number {numbers}{path}"
    )


def component_name(signal: str, component: str | None) -> str | None:
    """The name of the component `--component` names (`component_index`), as the
    signal's components give it: `omega` for `2` of e_c; `xy`; None for every one."""
    index = component_index(signal, component)
    return index if index is None or index == XY else BY_NAME[signal].components[index]


def _cases(
    run: Run, globs: Sequence[str], names: Sequence[str], world: str | None
) -> list[CaseData]:
    """Of each case that `globs` match, of the run or by the experiment's ids of a study's
    world (`Run.world_records`, as the report chooses it): the signal `names[0]`, and
    those of `names[1:]` that it records (a reference, a true value); its configuration
    only for the true inertia of `H_hat`, the one signal drawn against it."""
    signal, extra = names[0], names[1:]
    if world is None:
        found = []
        for case_id in matching_cases(run, globs):
            case = run.case(case_id)
            data = case.signal(signal)
            recorded = case.signal_names()
            values = {signal: data.values}
            values |= {n: case.signal(n).values for n in extra if n in recorded}
            status = str(case.attrs.get("status", ""))
            config = case.config if signal == TRUE_INERTIA else {}
            found.append(CaseData(case_id, status, data.time, values, config, dict(case.attrs)))
        return found
    picked, records = run.world_records(world)
    found = []
    for case_id in _matching(list(records), globs, f"{run.id}, world {picked}"):
        record = records[case_id]
        if signal not in record.signals:  # the case's own words: not kept, or not TNC
            run.case(world_case_id(case_id, picked)).signal(signal)
        values = {n: record.signals[n] for n in names if n in record.signals}
        found.append(replace(record, signals=values))
    return found


def within(case: CaseData, start: float | None, stop: float | None) -> CaseData:
    """The case's samples with start <= time <= stop, s (either bound may be open)."""
    keep = np.ones(len(case.time), dtype=bool)
    if start is not None:
        keep &= case.time >= start
    if stop is not None:
        keep &= case.time <= stop
    signals = {name: values[keep] for name, values in case.signals.items()}
    return replace(case, time=case.time[keep], signals=signals)


def _window(cases: Sequence[CaseData], start: float | None, stop: float | None) -> str:
    """Refuse (`QueryError`) a window --from START --to STOP that is empty or holds no
    recorded sample of any of the cases; one that holds some is cut to them. Returns
    how the command line gave it (`--from 0.5 --to 2`)."""
    said = " ".join(
        f"--{bound} {value:g}"
        for bound, value in (("from", start), ("to", stop))
        if value is not None
    )
    for bound, value in (("from", start), ("to", stop)):
        if value is not None and not math.isfinite(value):
            raise QueryError(
                f"--{bound} {value}: not a time; give a finite number of seconds "
                f"(--{bound} 0.5), or leave --{bound} out for the run's "
                f"{'start' if bound == 'from' else 'end'}"
            )
    if start is not None and stop is not None and stop <= start:
        raise QueryError(f"{said}: the window is empty; --to must come after --from")
    if not any(len(within(case, start, stop).time) for case in cases):
        times = [case.time for case in cases if len(case.time)]
        first = min(float(t[0]) for t in times) if times else 0.0
        last = max(float(t[-1]) for t in times) if times else 0.0
        raise QueryError(
            f"{said}: outside the recorded time; the cases drawn record t = {first:g} to "
            f"{last:g} s"
        )
    return said


def shade(colour: str, amount: float) -> str:
    """`colour` (#RRGGBB) mixed with black (amount < 0) or white (amount > 0), |amount|
    the share of black or white, from 0 to 1."""
    rgb = np.array([int(colour[i : i + 2], 16) for i in (1, 3, 5)], dtype=float)
    mixed = rgb + abs(amount) * ((255.0 if amount > 0 else 0.0) - rgb)
    return "#" + "".join(f"{round(c):02X}" for c in mixed)


def _shade_of(i: int, n: int) -> float:
    """The shade of the i-th (from 0) of n cases of one control (`shade`'s amount): the
    first in the control's own colour, the others darker and lighter in turn, spread
    evenly up to DARKEST and LIGHTEST, so that no two of the n are alike."""
    if i == 0:
        return 0.0
    if i % 2:
        return -DARKEST * ((i + 1) // 2) / (n // 2)
    return LIGHTEST * (i // 2) / ((n - 1) // 2)


def _looks(cases: Sequence[CaseData]) -> list[dict[str, object]]:
    """Each case's colour and dash: its control's colour, the cases of one control each in
    a shade of its own (`_shade_of`) and the dash patterns in turn (OVERLAY_DASHES)."""
    count = Counter(case.attrs["torque"] for case in cases)
    of_control: Counter[str] = Counter()
    looks = []
    for case in cases:
        torque = case.attrs["torque"]
        i = of_control[torque]
        of_control[torque] += 1
        amount = _shade_of(i, count[torque])
        dash = OVERLAY_DASHES[i % len(OVERLAY_DASHES)]
        looks.append({"colour": shade(LAW[torque].colour, amount), "dash": dash})
    return looks


def _labels(cases: Sequence[CaseData], names: Sequence[str]) -> list[Text]:
    """Each case's legend entry: its name, with its status if not ok."""
    return [
        Text.plain(name if case.status == Status.OK else f"{name}, {case.status}")
        for name, case in zip(names, cases)
    ]


def _columns(case: CaseData, name: str, columns: slice) -> CaseData:
    """The case with only these columns of signal `name`, to compare them alone
    (`same_samples`); the case itself if it does not record `name`."""
    if name not in case.signals:
        return case
    return replace(case, signals={name: case.signals[name][:, columns]})


def _groups(
    cases: Sequence[CaseData], having: Sequence[int], agree: Callable[[CaseData, CaseData], bool]
) -> list[list[int]]:
    """The indices `having` of `cases` in groups that agree (`agree(longer, shorter)`):
    each group longest case first, the groups in the order of their first case."""
    groups: list[list[int]] = []
    for i in sorted(having, key=lambda i: -len(cases[i].time)):
        group = next((g for g in groups if agree(cases[g[0]], cases[i])), None)
        if group is None:
            groups.append([i])
        else:
            group.append(i)
    return sorted(groups, key=min)


def _whose(
    group: Sequence[int], having: Sequence[int], names: Sequence[str], runs: Sequence[str]
) -> str:
    """What tells a group of the cases (`_groups`) from the others: for each run among
    them, the run when the runs differ and every case of that run is in the group, else
    the cases' names."""
    parts = []
    for run in dict.fromkeys(runs[i] for i in sorted(group)):
        own = [i for i in sorted(group) if runs[i] == run]
        every = len(own) == sum(runs[i] == run for i in having)
        parts += [run] if every and len(set(runs)) > 1 else [names[i] for i in own]
    return ", ".join(parts)


def _drawn_against(
    cases: Sequence[CaseData],
    having: Sequence[int],
    agree: Callable[[CaseData, CaseData], bool],
    label: Text,
    names: Sequence[str],
    runs: Sequence[str],
    looks: Sequence[dict[str, object]],
) -> list[tuple[CaseData, Text, dict[str, object]]]:
    """A reference or true value, once for each group of the cases that agree on it
    (`_groups`): the longest case of the group, its legend entry and its look. One alone
    in the report's style (black, dashed, `label`); several each in the look's colour of
    its group's first case, labelled by whose it is (`_whose`)."""
    groups = _groups(cases, having, agree)
    found = []
    for group in groups:
        style = reference_style(cases[group[0]], REFERENCE_LABEL)
        text = label
        if len(groups) > 1:
            whose = _whose(group, having, names, runs)
            text = Text(f"{label.math}, {plain(whose)}", f"{label.text}, {whose}")
            style["colour"] = looks[min(group)]["colour"]
        found.append((cases[group[0]], text, style))
    return found


def _against(
    cases: Sequence[CaseData],
    name: str,
    k: int,
    names: Sequence[str],
    runs: Sequence[str],
    looks: Sequence[dict[str, object]],
) -> list[Series]:
    """What component k of signal `name` is drawn against, dashed over the cases' lines:
    its reference or true value (`Signal.against`, TRUE_INERTIA), once per distinct one
    (`_drawn_against`)."""
    series = []
    truth = BY_NAME[name].against
    if truth:
        label = TRUTH_LABEL.get(truth, REFERENCE_LABEL)
        having = [i for i, case in enumerate(cases) if truth in case.signals]
        column = [_columns(case, truth, slice(k, k + 1)) for case in cases]
        agree = partial(same_samples, name=truth)
        for case, text, style in _drawn_against(column, having, agree, label, names, runs, looks):
            values = case.signals[truth][:, 0]
            series.append(Series(Kind.LINE, case.time, values, label=text, **style))
    if name == TRUE_INERTIA:
        having = list(range(len(cases)))

        def same(a: CaseData, b: CaseData) -> bool:
            return true_inertia(a)[k] == true_inertia(b)[k]

        for case, text, style in _drawn_against(
            cases, having, same, TRUE_VALUE_LABEL, names, runs, looks
        ):
            series.append(true_inertia_line(case, k, text, style))
    return series


def signal_spec(
    title: str,
    cases: Sequence[CaseData],
    name: str,
    component: int | None = None,
    labels: Sequence[str] | None = None,
    runs: Sequence[str] | None = None,
) -> FigureSpec:
    """Signal `name` (N, components) of each case against time, a panel per component
    (only `component`'s, an index from 0, if given).

    Each case in its control's colour (its law's), those of one control told apart by a
    shade and a dash pattern (`_looks`); the legend names each case (`labels`, default
    its id). A reference or true value is drawn dashed with it (`_against`); runs: the
    run each case is of (`run_labels`), None for one run. When some cases ended ok and
    some did not, the y ranges are those of the ones that did.
    """
    names = list(labels or [case.case_id for case in cases])
    texts = _labels(cases, names)
    looks = _looks(cases)
    of_run = list(runs or [""] * len(cases))
    shown = range(cases[0].signals[name].shape[1]) if component is None else [component]
    ok = [c.signals[name] for c in cases if c.status == Status.OK]
    panels = []
    for k in shown:
        own = [
            Series(Kind.LINE, case.time, case.signals[name][:, k], label=text, **look)
            for case, text, look in zip(cases, texts, looks)
        ]
        y_range = None
        if ok and len(ok) < len(cases):
            y_range = fit_range(np.concatenate([values[:, k] for values in ok]))
        series = (*_against(cases, name, k, names, of_run, looks), *own)
        panels.append(Panel(series, axis_label(name, k), y_range=y_range))
    return FigureSpec(title, tuple(panels))


def path_spec(
    title: str,
    cases: Sequence[CaseData],
    labels: Sequence[str] | None = None,
    runs: Sequence[str] | None = None,
) -> FigureSpec:
    """The robots' paths (x, y of q) in m, with the references q_r (21) dashed and every
    start marked, as the report's trajectory figure; the cases' looks, and the
    references', as `signal_spec`'s."""
    names = list(labels or [case.case_id for case in cases])
    texts = _labels(cases, names)
    looks = _looks(cases)
    of_run = list(runs or [""] * len(cases))
    having = [i for i, case in enumerate(cases) if "q_r" in case.signals]
    plane = [_columns(case, "q_r", slice(0, 2)) for case in cases]
    agree = partial(same_samples, name="q_r")
    references = [
        (case.signals["q_r"], text, style)
        for case, text, style in _drawn_against(
            plane, having, agree, REFERENCE_LABEL, names, of_run, looks
        )
    ]
    robots = [(case.signals["q"], text, look) for case, text, look in zip(cases, texts, looks)]
    ok = [case.signals["q"] for case in cases if case.status == Status.OK]
    x_range = y_range = None
    if ok and len(ok) < len(cases):  # a case that diverged must not shrink the others
        x_range, y_range = (fit_range(np.concatenate([q[:, k] for q in ok])) for k in (0, 1))
    panel = xy_panel(references, robots, x_range, y_range)
    return FigureSpec(title, (panel,), shared_time=False)


def run_labels(runs: Sequence[Run]) -> list[str]:
    """How the legend names each run: by its name (`paper`, `heavy30`) when the runs'
    names differ, else by its id."""
    names = [run.name for run in runs]
    return names if len(set(names)) == len(names) else [run.id for run in runs]


def plot_spec(
    runs: Sequence[Run],
    globs: Sequence[str],
    signal: str,
    world: str | None = None,
    component: str | None = None,
    start: float | None = None,
    stop: float | None = None,
) -> tuple[FigureSpec, str]:
    """The figure of `signal` of the cases matching `globs` in each of `runs`, overlaid,
    and what it leaves out: "" or a sentence naming the cases without a sample in the
    window (drawn, they would be a legend entry of nothing).

    world: of a study, the world whose cases `globs` name by the experiment's ids, in
    every run. component: one component (`component_index`), or `xy` for the path of q.
    start, stop: the window, s (`_window`). The legend names the cases by their ids
    for one run, the runs (`run_labels`) for one case of several, else `<run>: <case>`.
    The title names the run by its id, several runs as the legend does. Raises
    `QueryError` for an unknown signal or component, a signal that a matching case does
    not record (s and P_hat_s outside TNC, a signal a study did not keep), a glob that
    matches no case of a run, an unknown world, and an empty window or one outside the
    recorded time.
    """
    index = component_index(signal, component)
    names = ["q", "q_r"] if index == XY else [signal]
    names += [BY_NAME[signal].against] if BY_NAME[signal].against and index != XY else []
    cases, labels = [], []
    named_runs = run_labels(runs) if len(runs) > 1 else [runs[0].id]
    for run, run_label in zip(runs, named_runs):
        found = _cases(run, globs, names, world)
        cases += found
        labels += [(run_label, case.case_id) for case in found]
    said = _window(cases, start, stop)
    cases = [within(case, start, stop) for case in cases]
    where = " and ".join(named_runs)
    where += f", world {world}" if world is not None else ""
    ids = {case_id for _, case_id in labels}
    if len(runs) > 1 and len(ids) == 1:  # one case of each run: the legend names the runs
        where = f"{ids.pop()} of {where}"
        named = [run_label for run_label, _ in labels]
    else:
        named = [case_id if len(runs) == 1 else f"{of}: {case_id}" for of, case_id in labels]
    of_run = [run_label for run_label, _ in labels]
    empty = [name for name, case in zip(named, cases) if not len(case.time)]
    note = f"{said}: no sample of {', '.join(empty)} in the window; left out" if empty else ""
    kept = [i for i, case in enumerate(cases) if len(case.time)]
    cases, named, of_run = ([items[i] for i in kept] for items in (cases, named, of_run))
    if index == XY:
        spec = path_spec(f"Trajectory (q, x-y): {where}", cases, named, of_run)
    else:
        part = "" if index is None else f" {BY_NAME[signal].components[index]}"
        title = f"{BY_NAME[signal].long_name} ({signal}{part}): {where}"
        spec = signal_spec(title, cases, signal, index, named, of_run)
    longest = max(len(entry.label.text) for entry in spec.legend_entries())
    fits = LEGEND_CHARACTERS // (longest + LEGEND_ENTRY)
    return replace(spec, legend_columns=max(1, min(LEGEND_COLUMNS, fits))), note


def render_signal(spec: FigureSpec, suffix: str) -> bytes:
    """The figure of `spec` (`plot_spec`), as the bytes of a file; suffix: `.png` or `.svg`."""
    buffer = io.BytesIO()
    with drawing():
        figure = render(spec)
        if suffix == ".svg":
            figure.savefig(buffer, format="svg", metadata={"Date": None})
        else:
            figure.savefig(buffer, format="png", dpi=PNG_DPI)
    return buffer.getvalue()
