"""The report's figures: what each of the paper's Figs. 7-37 shows, its id and caption.

A figure is planned as a `PlannedFigure` (stable id, title, caption) for each group of
cases (`groups`) and drawn only when a writer asks for it (by `mpl`), so that one
figure at a time is in memory.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import partial

from matplotlib.figure import Figure

from panc_cli.laws import CTC, LAW, LAWS, TorqueLaw
from panc_cli.metrics import true_inertia
from panc_cli.number import number
from panc_cli.record import CaseData
from panc_cli.report.groups import Group, control_name, safe_id
from panc_cli.report.mpl import (
    ZOOM_AFTER,
    draw_disturbances,
    draw_errors,
    draw_inertia,
    draw_rows,
    draw_torques,
    draw_xy,
)
from panc_cli.signals import records
from panc_cli.status import Status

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
    """A figure to draw: `draw()` returns a matplotlib Figure of size `mpl.FIG_SIZE`.

    Within `mpl.drawing()`, the figure is good until the next `draw()` of any
    PlannedFigure, which may empty it and draw on it again (`mpl._new_figure`).
    """

    id: str
    group: str
    title: str
    caption: str
    draw: Callable[[], Figure] = field(repr=False)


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
    draw: Callable[[], Figure],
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
    return PlannedFigure(fig_id, group.id, title, caption, draw)


def _plan_xy(roles: _GroupRoles) -> PlannedFigure:
    """The paths in the plane, with the reference."""
    what = (
        f"Trajectory of {roles.controls} in the plane, with the reference (21) dashed; the "
        "squares mark the reference start, the dots the robot starts."
    )
    return _planned_figure(roles.group, "xy", "Trajectory", what, partial(draw_xy, roles.group))


def _plan_errors(roles: _GroupRoles) -> PlannedFigure:
    """The posture errors e."""
    what = f"Posture errors e_x, e_y, e_θ (inertial frame) of {roles.controls}."
    draw = partial(draw_errors, roles.group)
    return _planned_figure(roles.group, "errors", "Posture errors", what, draw)


def _plan_torques(roles: _GroupRoles) -> PlannedFigure:
    """The torques τ̄, whole and without the start."""
    what = (
        f"Control torques τ̄ of {roles.controls}; bottom: the same without the first "
        f"{ZOOM_AFTER:.0%} of the run, whose peak hides the rest."
    )
    draw = partial(draw_torques, roles.group)
    return _planned_figure(roles.group, "torques", "Control torques", what, draw)


def _plan_ec(roles: _GroupRoles) -> list[PlannedFigure]:
    """One figure of e_c and P_hat_v per control, id `fig-ec-<group>-<torque>`."""
    figures = []
    for case in roles.group.cases:
        torque, name = case.attrs["torque"], control_name(case)
        what = (
            f"Auxiliary velocity tracking errors e_c (60) of {name} and the KNC neural output "
            "P̂_v(σ*) (52); P̂_v is zero throughout without the neural term."
        )
        draw = partial(
            draw_rows, f"e_c and P̂_v of {name}{roles.where}", [case], ["e_c", "P_hat_v"]
        )
        fig_id = f"fig-ec-{roles.group.id}-{torque}"
        title = f"e_c and P̂_v, {name}"
        figures.append(
            _planned_figure(roles.group, f"ec-{torque}", title, what, draw, [case], fig_id)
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
    draw = partial(draw_rows, f"Filtered tracking errors s{roles.where}", [roles.tnc], ["s"])
    return [
        _planned_figure(roles.group, "s", "Filtered tracking errors s", what, draw, [roles.tnc])
    ]


def _plan_sigma(roles: _GroupRoles) -> PlannedFigure:
    """The sliding surfaces σ and σ̇."""
    what = f"Sliding surfaces σ (26) and their derivatives σ̇ of {roles.controls}."
    rows = ["sigma", "sigma_dot"]
    draw = partial(draw_rows, f"Sliding surfaces{roles.where}", roles.group.cases, rows)
    return _planned_figure(roles.group, "sigma", "Sliding surfaces σ, σ̇", what, draw)


def _plan_sigma_star(roles: _GroupRoles) -> PlannedFigure:
    """The new sliding surfaces σ* and σ̇*."""
    what = f"New sliding surfaces σ* (46) and their derivatives σ̇* of {roles.controls}."
    rows = ["sigma_star", "sigma_star_dot"]
    draw = partial(draw_rows, f"New sliding surfaces{roles.where}", roles.group.cases, rows)
    return _planned_figure(roles.group, "sigma-star", "New sliding surfaces σ*, σ̇*", what, draw)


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
    draw = partial(draw_disturbances, roles.group, roles.tnc)
    return _planned_figure(roles.group, "disturbances", "Disturbances and P̂_s", what, draw)


def _plan_velocities(roles: _GroupRoles) -> PlannedFigure:
    """The velocities v and the KNC commands v_c, each against v_ref."""
    what = (
        f"Measured velocities v (top) and KNC commands v_c (52) (bottom) of {roles.controls}, "
        "with the reference velocities v_ref (21) dashed."
    )
    draw = partial(
        draw_rows,
        f"Velocities{roles.where}",
        roles.group.cases,
        ["v", "v_c"],
        {"v": "v_ref", "v_c": "v_ref"},
    )
    return _planned_figure(roles.group, "velocities", "Velocities v, v_c, v_ref", what, draw)


def _plan_inertia(roles: _GroupRoles) -> list[PlannedFigure]:
    """The inertia estimates Ĥ of NNC and TNC; none without either."""
    if not roles.estimators:
        return []
    what = (
        f"Estimates Ĥ11, Ĥ22 of the inertia matrix (62) by {_control_names(roles.estimators)}, "
        f"with the true m and I (82) dashed. {ctc_model(roles.group.cases)}"
    ).rstrip()
    draw = partial(draw_inertia, roles.group, roles.estimators)
    title = "Inertia estimates Ĥ"
    return [_planned_figure(roles.group, "inertia", title, what, draw, roles.estimators)]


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
