"""The report's figures: what each of the paper's Figs. 7-37 shows, its id and caption.

A figure is planned as a `PlannedFigure` (stable id, title, caption) for each group of
cases (`groups`); what it shows (`spec.FigureSpec`) is made only when a renderer asks
for it, so that one figure's data at a time is in memory.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from functools import partial

import numpy as np

from panc_cli.laws import CTC, LAW, LAWS, TorqueLaw
from panc_cli.metrics import torque_limit, true_inertia
from panc_cli.number import number
from panc_cli.record import CaseData
from panc_cli.report.groups import Group, control_name, safe_id
from panc_cli.report.spec import (
    REFERENCE_COLOUR,
    REFERENCE_WIDTH,
    Dash,
    FigureSpec,
    Kind,
    Marker,
    Panel,
    Series,
    Text,
    axis_label,
    fit_range,
)
from panc_cli.signals import BY_NAME, records
from panc_cli.status import Status

ZOOM_AFTER = 0.02  # the torques' second row leaves out this fraction of the run
D_V_LABEL = Text(r"$d_v$ (80)", "d_v (80)")
REFERENCE_LABEL = Text.plain("reference")
TRUE_VALUE_LABEL = Text.plain("true value")
START = {"size": 6.0, "width": 1.0}  # points: a start's marker and its edge
# The paper's figure of each kind, by group (scenario, KNC neural); None: no figure.
PAPER_FIGURE: dict[str, dict[tuple[str, bool], str]] = {
    "xy": {
        ("nominal", False): "Fig. 7",
        ("nominal", True): "Fig. 8",
        ("disturbed", False): "Fig. 13",
        ("disturbed", True): "Fig. 28",
    },
    "errors": {("disturbed", False): "Fig. 14", ("disturbed", True): "Fig. 29"},
    "torques": {("disturbed", False): "Fig. 15", ("disturbed", True): "Fig. 30"},
    "ec-ctc": {("disturbed", False): "Fig. 16", ("disturbed", True): "Fig. 31"},
    "ec-nnc": {("disturbed", False): "Fig. 17", ("disturbed", True): "Fig. 32"},
    "ec-tnc": {("disturbed", False): "Fig. 18", ("disturbed", True): "Fig. 33"},
    "s": {("disturbed", False): "Fig. 19", ("disturbed", True): "Fig. 34"},
    "sigma": {
        ("disturbed", False): "Figs. 20 (σ) and 21 (σ̇)",
        ("disturbed", True): "Fig. 35 (σ; σ̇ is presumably the uncaptioned Fig. 36)",
    },
    "sigma-star": {
        ("disturbed", False): "Figs. 22 (σ*) and 23 (σ̇*)",
        ("disturbed", True): "Fig. 37 (σ*)",
    },
    "disturbances": {("disturbed", False): "Fig. 24"},
    "velocities": {("disturbed", False): "Fig. 25"},
    "inertia": {
        ("nominal", False): "Figs. 9 (NNC) and 10 (TNC)",
        ("nominal", True): "Figs. 11 (NNC) and 12 (TNC)",
        ("disturbed", False): "Figs. 26 (NNC) and 27 (TNC)",
    },
}


@dataclass
class PlannedFigure:
    """A figure to draw: `spec()` returns what it shows (`spec.FigureSpec`), made from
    the cases when asked, for a renderer (`mpl.render`, `bokeh.render`) to draw."""

    id: str
    group: str
    title: str
    caption: str
    spec: Callable[[], FigureSpec] = field(repr=False)


@dataclass
class Plan:
    """The figures of a report, in report order, and what each group's figures leave out."""

    figures: list[PlannedFigure]
    omitted: dict[str, list[str]]  # group id -> what its figures leave out, and why


def _paper_ref(group: Group, kind: str) -> str:
    """The caption's sentence on the paper's figure of this kind for this group."""
    if group.key is None:
        return "No figure of the paper: this case is not one of the paper's twelve."
    found = PAPER_FIGURE.get(kind, {}).get(group.key)
    if found:
        return f"Corresponds to the paper's {found} (section {group.section()})."
    return f"The paper has no figure of this; section {group.section()} describes it in words."


def _status_note(cases: Sequence[CaseData], ranged: bool = True) -> str:
    """What a caption says of the cases that did not end ok (ranged: y ranges follow ok)."""
    notes = [
        f"C({c.case_id}) ended {c.status} at t = {c.time[-1]:.3g} s (dotted)."
        for c in cases
        if c.status != Status.OK and len(c.time)
    ]
    if notes and ranged and any(c.status == Status.OK for c in cases):
        notes.append("The y ranges follow the cases that ended ok.")
    return " ".join(notes)


def _control_names(cases: Sequence[CaseData]) -> str:
    """'Control 1 (CTC), Control 2 (NNC)': the cases' controls, for a caption."""
    return ", ".join(control_name(c) for c in cases)


@dataclass(frozen=True)
class _GroupRoles:
    """A group's cases by the part they play in its figures, and the captions' words."""

    group: Group
    tnc: CaseData | None  # the one control that has s (61) and P_hat_s (65)
    estimators: tuple[CaseData, ...]  # NNC and TNC: the controls that estimate H (62)
    controls: str  # the names of all the group's controls

    @classmethod
    def of(cls, group: Group) -> _GroupRoles:
        """The roles of `group`'s cases."""
        tnc = next((c for c in group.cases if _records_P_hat_s(LAW[c.attrs["torque"]])), None)
        estimators = tuple(c for c in group.cases if LAW[c.attrs["torque"]].estimates_inertia)
        return cls(group, tnc, estimators, _control_names(group.cases))

    @property
    def where(self) -> str:
        """': <group title>', the end of a drawn figure's title."""
        return f": {self.group.title}"


def _planned_figure(
    group: Group,
    kind: str,
    title: str,
    what: str,
    spec: Callable[[], FigureSpec],
    drawn: Sequence[CaseData] | None = None,
    fig_id: str = "",
) -> PlannedFigure:
    """A figure of `kind`, id `fig_id` or `fig-<kind>-<group>` (made safe: `safe_id`).

    Its caption is `what`, then the paper's figure of it, then what the cases drawn
    (`drawn`, default all the group's) that did not end ok did.
    """
    drawn = group.cases if drawn is None else drawn
    notes = (what, _paper_ref(group, kind), _status_note(drawn, ranged=kind != "xy"))
    caption = " ".join(part for part in notes if part)
    fig_id = safe_id(fig_id or f"fig-{kind}-{group.id}")
    return PlannedFigure(fig_id, group.id, title, caption, spec)


def _control_style(case: CaseData) -> dict[str, object]:
    """A case's own series: its control's colour, dotted if it did not end ok."""
    dash = Dash.SOLID if case.status == Status.OK else Dash.DOTTED
    return {"colour": LAW[case.attrs["torque"]].colour, "dash": dash}


def reference_style(case: CaseData, label: Text) -> dict[str, object]:
    """A reference dashed over the lines: black, or the control's colour when it is that
    case's own (a per-case override, `distinct`)."""
    colour = REFERENCE_COLOUR if label == REFERENCE_LABEL else LAW[case.attrs["torque"]].colour
    return {"colour": colour, "dash": Dash.DASHED, "width": REFERENCE_WIDTH, "on_top": True}


def same_samples(a: CaseData, b: CaseData, name: str) -> bool:
    """Whether signal `name` of b agrees with that of a, b recorded no longer than a.

    Compared at the times both recorded, which must be all of b's but perhaps its last
    (a case that stops records the step it stopped at, off the common grid).
    """
    _, in_a, in_b = np.intersect1d(a.time, b.time, assume_unique=True, return_indices=True)
    return len(in_b) >= len(b.time) - 1 and np.allclose(
        a.signals[name][in_a], b.signals[name][in_b], equal_nan=True
    )


@dataclass(frozen=True)
class SharedSignal:
    """One distinct version of a signal that the cases should share."""

    label: Text  # the legend's label
    case: CaseData  # the case it is taken from
    values: np.ndarray  # (N, components): the signal of `case`, at case.time


def distinct(cases: Sequence[CaseData], name: str, label: Text) -> list[SharedSignal]:
    """A signal that the cases should share (a reference, a disturbance): each distinct one.

    The longest is labelled `label`; a case that stopped early shares it when its samples
    agree. One that differs (a per-case override) is labelled with its control, so that
    nothing drawn is silently taken from another case.
    """
    found: list[SharedSignal] = []
    for case in sorted(cases, key=lambda c: -len(c.time)):
        if not any(same_samples(shared.case, case, name) for shared in found):
            own = Text.plain(control_name(case))
            label_here = (
                label
                if not found
                else Text(f"{label.math}, {own.math}", f"{label.text}, {own.text}")
            )
            found.append(SharedSignal(label_here, case, case.signals[name]))
    return found


def _case_series(
    cases: Sequence[CaseData], name: str, k: int
) -> tuple[list[Series], tuple[float, float] | None]:
    """Component k of signal `name` of each case, in its control's style, and the y range.

    When some of the cases ended ok and some did not, the y range is that of the ones
    that did (a case that diverged must not flatten the others); else None, the data's.
    """
    series = [
        Series(
            Kind.LINE,
            case.time,
            case.signals[name][:, k],
            label=Text.plain(control_name(case)),
            **_control_style(case),
        )
        for case in cases
    ]
    ok = [c.signals[name][:, k] for c in cases if c.status == Status.OK]
    y_range = fit_range(np.concatenate(ok)) if ok and len(ok) < len(cases) else None
    return series, y_range


def xy_panel(
    references: Sequence[tuple[np.ndarray, Text, dict[str, object]]],
    robots: Sequence[tuple[np.ndarray, Text, dict[str, object]]],
    x_range: tuple[float, float] | None = None,
    y_range: tuple[float, float] | None = None,
) -> Panel:
    """Paths in the plane, x and y in m, equal in scale: each reference q_r (21) (N, 3)
    with its legend label and look, its start a square; then each robot's q (1) (N, 3),
    its start a dot. x_range, y_range: what is shown at first, None: the data's."""
    series = []
    for paths, marker in ((references, Marker.SQUARE), (robots, Marker.CIRCLE)):
        for path, label, style in paths:
            series.append(Series(Kind.PATH, path[:, 0], path[:, 1], label=label, **style))
            start = {"colour": style["colour"], "marker": marker, **START}
            series.append(Series(Kind.MARKER, path[:1, 0], path[:1, 1], **start))
    return Panel(
        tuple(series),
        axis_label("q", 1),
        x_label=axis_label("q", 0),
        x_range=x_range,
        y_range=y_range,
        equal_aspect=True,
    )


def _xy_spec(group: Group) -> FigureSpec:
    """The robots' paths (x, y) in m, with the references dashed and every start marked."""
    references = [
        (reference.values, reference.label, reference_style(reference.case, reference.label))
        for reference in distinct(group.cases, "q_r", REFERENCE_LABEL)
    ]
    robots = [
        (case.signals["q"], Text.plain(control_name(case)), _control_style(case))
        for case in group.cases
    ]
    panel = xy_panel(references, robots)
    return FigureSpec(f"Trajectory tracking: {group.title}", (panel,), shared_time=False)


def _rows_spec(
    title: str,
    cases: Sequence[CaseData],
    rows: Sequence[str],
    references: dict[str, str] | None = None,
) -> FigureSpec:
    """Each row a signal, each column one of its two components; the cases overlaid.

    references: row signal -> the signal drawn dashed black with it (e.g. v -> v_ref).
    """
    panels = []
    for name in rows:
        reference = (references or {}).get(name)
        shared = distinct(cases, reference, REFERENCE_LABEL) if reference else []
        for k in range(2):
            series = [
                Series(
                    Kind.LINE,
                    ref.case.time,
                    ref.values[:, k],
                    label=ref.label,
                    **reference_style(ref.case, ref.label),
                )
                for ref in shared
            ]
            own, y_range = _case_series(cases, name, k)
            panels.append(Panel(tuple(series + own), axis_label(name, k), y_range=y_range))
    return FigureSpec(title, tuple(panels), cols=2)


def _limits(cases: Sequence[CaseData]) -> list[tuple[float, float]]:
    """The distinct torque limits (tau_1,max, tau_2,max) of the cases that have one."""
    found: list[tuple[float, float]] = []
    for case in cases:
        limit = torque_limit(case)
        if limit is not None and limit not in found:
            found.append(limit)
    return found


def _limit_lines(cases: Sequence[CaseData], k: int) -> tuple[Series, ...]:
    """+-tau_k,max of each distinct torque limit of `cases` (82)-(84), dashed as true
    values are; the legend names each limit once."""
    limits = _limits(cases)
    return tuple(
        Series(
            Kind.HLINE,
            None,
            np.array(sign * limit[k]),
            label=Text.plain("torque limit" + (f" {n + 1}" if n else "")) if sign > 0 else None,
            **reference_style(cases[0], REFERENCE_LABEL),
        )
        for n, limit in enumerate(limits)
        for sign in (1.0, -1.0)
    )


def _torques_spec(group: Group) -> FigureSpec:
    """Torques over the whole run, and again without the start, whose peak hides the rest;
    the torque limits dashed where the cases have them."""
    spec = _rows_spec(f"Control torques: {group.title}", group.cases, ["tau", "tau"])
    if _limits(group.cases):
        panels = tuple(
            replace(panel, series=(*_limit_lines(group.cases, k % 2), *panel.series))
            for k, panel in enumerate(spec.panels)
        )
        spec = replace(spec, panels=panels)
    shown = [c for c in group.cases if c.status == Status.OK] or list(group.cases)
    start = min(float(c.time[0]) for c in shown)
    after = start + ZOOM_AFTER * (max(float(c.time[-1]) for c in shown) - start)
    zoomed = tuple(
        replace(
            panel,
            y_range=fit_range(
                np.concatenate([c.signals["tau"][c.time >= after, k] for c in shown])
            )
            or panel.y_range,
            note=f"t ≥ {after:.3g} s, y zoomed",
        )
        for k, panel in enumerate(spec.panels[2:])
    )
    return replace(spec, panels=spec.panels[:2] + zoomed)


def friction_label(of: str = "") -> Text:
    """The legend label of the Coulomb friction τ_p (81), of a control if `of` is given:
    `τ_p (81)`, `τ_p of TNC (81)`."""
    said = f" of {of}" if of else ""
    return Text(rf"$\tau_p${said} (81)", f"τ_p{said} (81)")


def _zero_line() -> Series:
    """The zero an error tends to, dashed black under the lines."""
    return Series(
        Kind.HLINE, None, np.array(0.0), REFERENCE_COLOUR, dash=Dash.DASHED, width=REFERENCE_WIDTH
    )


def _errors_spec(group: Group) -> FigureSpec:
    """e_x, e_y, e_theta: one signal of three components, drawn as three rows."""
    panels = []
    for k in range(3):
        own, y_range = _case_series(group.cases, "e", k)
        panels.append(Panel((_zero_line(), *own), axis_label("e", k), y_range=y_range))
    return FigureSpec(f"Posture errors: {group.title}", tuple(panels))


def _disturbances_spec(group: Group, tnc: CaseData | None) -> FigureSpec:
    """d_v (80) and tau_p (81) of every case; P_hat_s (65) of TNC against its tau_p."""
    d_v = distinct(group.cases, "d_v", D_V_LABEL)
    rows: list[list[Panel]] = [[], [], []]
    for k in range(2):
        series = tuple(
            Series(
                Kind.LINE,
                shared.case.time,
                shared.values[:, k],
                REFERENCE_COLOUR
                if shared.label == D_V_LABEL
                else LAW[shared.case.attrs["torque"]].colour,
                label=shared.label,
            )
            for shared in d_v
        )
        rows[0].append(Panel(series, axis_label("d_v", k)))
        own, y_range = _case_series(group.cases, "tau_p", k)
        rows[1].append(Panel(tuple(own), axis_label("tau_p", k), y_range=y_range))
        if tnc is not None:
            law = LAW[tnc.attrs["torque"]]
            label = friction_label(law.label)
            friction = Series(
                Kind.LINE,
                tnc.time,
                tnc.signals["tau_p"][:, k],
                label=label,
                **reference_style(tnc, REFERENCE_LABEL),
            )
            own, y_range = _case_series([tnc], "P_hat_s", k)
            rows[2].append(Panel((friction, *own), axis_label("P_hat_s", k), y_range=y_range))
    panels = tuple(panel for row in rows for panel in row)
    return FigureSpec(f"Disturbances (80), (81): {group.title}", panels, cols=2)


def true_inertia_line(case: CaseData, k: int, label: Text, style: dict[str, object]) -> Series:
    """The true m (k = 0) or I (k = 1) of the case's robot (82), a line across the panel
    of Ĥ (62) in `style`, labelled `label`."""
    return Series(Kind.HLINE, None, np.array(true_inertia(case)[k]), label=label, **style)


def _inertia_spec(group: Group, estimators: Sequence[CaseData]) -> FigureSpec:
    """H_hat11, H_hat22 of NNC and TNC against the true m and I of (82), dashed."""
    true_values: dict[tuple[float, float], CaseData] = {}
    for case in estimators:
        true_values.setdefault(true_inertia(case), case)
    style = reference_style(estimators[0], REFERENCE_LABEL)
    panels = []
    for k in range(2):
        lines = [
            true_inertia_line(
                case, k, Text.plain(TRUE_VALUE_LABEL.text + (f" {n + 1}" if n else "")), style
            )
            for n, case in enumerate(true_values.values())
        ]
        own, y_range = _case_series(estimators, "H_hat", k)
        panels.append(Panel((*lines, *own), axis_label("H_hat", k), y_range=y_range))
    return FigureSpec(f"Inertia estimates Ĥ (62): {group.title}", tuple(panels), cols=2)


def _plan_xy(roles: _GroupRoles) -> PlannedFigure:
    """The paths in the plane, with the reference."""
    what = (
        f"Trajectory of {roles.controls} in the plane, with the reference (21) dashed; the "
        "squares mark the reference start, the dots the robot starts."
    )
    return _planned_figure(roles.group, "xy", "Trajectory", what, partial(_xy_spec, roles.group))


def _plan_errors(roles: _GroupRoles) -> PlannedFigure:
    """The posture errors e."""
    what = f"Posture errors e_x, e_y, e_θ (inertial frame) of {roles.controls}."
    spec = partial(_errors_spec, roles.group)
    return _planned_figure(roles.group, "errors", "Posture errors", what, spec)


def _plan_torques(roles: _GroupRoles) -> PlannedFigure:
    """The torques τ̄, whole and without the start."""
    limited = _limits(roles.group.cases)
    limits = " The torque limits ±τ_max (82)-(84) are dashed." if limited else ""
    what = (
        f"Control torques τ̄ of {roles.controls}; bottom: the same without the first "
        f"{ZOOM_AFTER:.0%} of the run, whose peak hides the rest.{limits}"
    )
    spec = partial(_torques_spec, roles.group)
    return _planned_figure(roles.group, "torques", "Control torques", what, spec)


def _plan_ec(roles: _GroupRoles) -> list[PlannedFigure]:
    """One figure of e_c and P_hat_v per control, id `fig-ec-<group>-<torque>`."""
    figures = []
    for case in roles.group.cases:
        torque, name = case.attrs["torque"], control_name(case)
        what = (
            f"Auxiliary velocity tracking errors e_c (60) of {name} and the KNC neural output "
            "P̂_v(σ*) (52); P̂_v is zero throughout without the neural term."
        )
        spec = partial(
            _rows_spec, f"e_c and P̂_v of {name}{roles.where}", [case], ["e_c", "P_hat_v"]
        )
        fig_id = f"fig-ec-{roles.group.id}-{torque}"
        title = f"e_c and P̂_v, {name}"
        figures.append(
            _planned_figure(roles.group, f"ec-{torque}", title, what, spec, [case], fig_id)
        )
    return figures


def _plan_s(roles: _GroupRoles) -> list[PlannedFigure]:
    """The filtered tracking errors s of TNC; none without a TNC case."""
    if roles.tnc is None:
        return []
    what = (
        f"Filtered tracking errors s (61) of {control_name(roles.tnc)}, the only control that "
        "has them."
    )
    spec = partial(_rows_spec, f"Filtered tracking errors s{roles.where}", [roles.tnc], ["s"])
    return [
        _planned_figure(roles.group, "s", "Filtered tracking errors s", what, spec, [roles.tnc])
    ]


def _plan_sigma(roles: _GroupRoles) -> PlannedFigure:
    """The sliding surfaces σ and σ̇."""
    what = f"Sliding surfaces σ (26) and their derivatives σ̇ of {roles.controls}."
    rows = ["sigma", "sigma_dot"]
    spec = partial(_rows_spec, f"Sliding surfaces{roles.where}", roles.group.cases, rows)
    return _planned_figure(roles.group, "sigma", "Sliding surfaces σ, σ̇", what, spec)


def _plan_sigma_star(roles: _GroupRoles) -> PlannedFigure:
    """The new sliding surfaces σ* and σ̇*."""
    what = f"New sliding surfaces σ* (46) and their derivatives σ̇* of {roles.controls}."
    rows = ["sigma_star", "sigma_star_dot"]
    spec = partial(_rows_spec, f"New sliding surfaces{roles.where}", roles.group.cases, rows)
    return _planned_figure(roles.group, "sigma-star", "New sliding surfaces σ*, σ̇*", what, spec)


def _plan_disturbances(roles: _GroupRoles) -> PlannedFigure:
    """The disturbances d_v and τ_p, and TNC's P_hat_s against its τ_p."""
    if roles.tnc is not None:
        robust = (
            f"; bottom: the RBFNN output P̂_s(s) (65) of {control_name(roles.tnc)}'s robust "
            "term against its friction τ_p, dashed"
        )
    else:
        robust = f"; P̂_s (65) is omitted: no {_laws_that(_records_P_hat_s)} case in this group"
    what = (
        "Top: the kinematic disturbance d_v (80); middle: the Coulomb friction τ_p (81) of "
        f"{roles.controls}{robust}. Both disturbances are zero in the nominal scenario."
    )
    spec = partial(_disturbances_spec, roles.group, roles.tnc)
    return _planned_figure(roles.group, "disturbances", "Disturbances and P̂_s", what, spec)


def _plan_velocities(roles: _GroupRoles) -> PlannedFigure:
    """The velocities v and the KNC commands v_c, each against v_ref."""
    what = (
        f"Measured velocities v (top) and KNC commands v_c (52) (bottom) of {roles.controls}, "
        "with the reference velocities v_ref (21) dashed."
    )
    spec = partial(
        _rows_spec,
        f"Velocities{roles.where}",
        roles.group.cases,
        ["v", "v_c"],
        {name: BY_NAME[name].against for name in ("v", "v_c")},
    )
    return _planned_figure(roles.group, "velocities", "Velocities v, v_c, v_ref", what, spec)


def _plan_inertia(roles: _GroupRoles) -> list[PlannedFigure]:
    """The inertia estimates Ĥ of NNC and TNC; none without either."""
    if not roles.estimators:
        return []
    what = (
        f"Estimates Ĥ11, Ĥ22 of the inertia matrix (62) by {_control_names(roles.estimators)}, "
        f"with the true m and I (82) dashed. {ctc_model(roles.group.cases)}"
    ).rstrip()
    spec = partial(_inertia_spec, roles.group, roles.estimators)
    title = "Inertia estimates Ĥ"
    return [_planned_figure(roles.group, "inertia", title, what, spec, roles.estimators)]


def ctc_model(cases: Sequence[CaseData]) -> str:
    """What Control 1 (CTC) takes for H, from the configuration of the CTC cases among
    `cases`: its own model H̄₀ (85), `controllers.ctc.H_bar`, against the plant's H̄ =
    diag(m, I) (82), `robot.mass` and `robot.inertia`; "" without a CTC case."""
    said = []
    for case in cases:
        if case.attrs.get("torque") != CTC.name:
            continue
        m0, I0 = (float(x) for x in case.config["parameters"]["controllers"][CTC.name]["H_bar"])
        mass, inertia = true_inertia(case)
        model = f"its model H̄₀ = diag({number(m0)}, {number(I0)}) {CTC.H_hat_equation}"
        if (m0, I0) == (mass, inertia):
            sentence = f"{model} is the plant's m and I"
        else:
            plant = f"m = {number(mass)} kg, I = {number(inertia)} kg m²"
            sentence = f"{model} is not the plant's {plant}"
        if sentence not in said:
            said.append(sentence)
    if not said:
        return ""
    return f"{CTC.title} estimates nothing and is not drawn: {'; '.join(said)}."


def _records_P_hat_s(law: TorqueLaw) -> bool:
    """Whether cases of `law` record s and P_hat_s (61), (65)."""
    return records(law.name, "P_hat_s")


def _laws_that(has: Callable[[TorqueLaw], bool]) -> str:
    """The declared laws with a facet, as a caption names them: `NNC or TNC`."""
    return " or ".join(law.name.upper() for law in LAWS if has(law))


def _omitted(roles: _GroupRoles) -> list[str]:
    """What the group's figures leave out, and why."""
    notes = []
    if roles.tnc is None:
        notes.append(
            f"filtered tracking errors s (61) and P̂_s (65): no {_laws_that(_records_P_hat_s)} case"
        )
    if not roles.estimators:
        ctc = ctc_model(roles.group.cases).removesuffix(".")
        said = f" ({ctc})" if ctc else ""
        notes.append(
            f"inertia estimates Ĥ: no {_laws_that(lambda law: law.estimates_inertia)} case{said}"
        )
    return notes


def plan_figures(groups: Sequence[Group]) -> Plan:
    """Every figure of every group, in report order, with ids `fig-<kind>-<group>`.

    The per-control figures of e_c and P_hat_v have ids `fig-ec-<group>-<torque>`.
    """
    figures: list[PlannedFigure] = []
    omitted: dict[str, list[str]] = {}
    for group in groups:
        roles = _GroupRoles.of(group)
        figures += [
            _plan_xy(roles),
            _plan_errors(roles),
            _plan_torques(roles),
            *_plan_ec(roles),
            *_plan_s(roles),
            _plan_sigma(roles),
            _plan_sigma_star(roles),
            _plan_disturbances(roles),
            _plan_velocities(roles),
            *_plan_inertia(roles),
        ]
        omitted[group.id] = _omitted(roles)
    return Plan(figures, omitted)
