"""The report's figures: the paper's Figs. 7-37 regenerated from a results file.

Cases are grouped as the paper groups them (nominal | disturbed x KNC plain | neural)
and Controls 1-3 are overlaid in each figure; a case outside the paper's grid is a group
of its own. A figure is planned as a `PlannedFigure` (stable id, title, caption) and
drawn only when a writer asks for it, so that one figure at a time is in memory.

Lines are thinned for drawing only (`envelope`, `thin`); the stored data never changes.
"""

from __future__ import annotations

import re
from collections import Counter
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from functools import partial
from typing import NamedTuple

import matplotlib
import numpy as np
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.text import Text
from matplotlib.transforms import offset_copy

from panc_cli.laws import CTC, LAW
from panc_cli.metrics import true_inertia
from panc_cli.number import number
from panc_cli.record import CaseData
from panc_cli.report.textcache import shared_text
from panc_cli.signals import BY_NAME, records
from panc_cli.status import Status
from panc_cli.vocabulary import TORQUES, is_paper_case, knc_variant

# References dashed black, over the controls' lines so that they stay visible.
REFERENCE = {"color": "black", "linestyle": "--", "linewidth": 1.0, "zorder": 2.5}
LINE_WIDTH = 1.1
# `panc plot`: the line styles of the cases of one control, in turn.
OVERLAY_STYLES = ("-", "--", "-.", ":")
DRAW_BUCKETS = 600  # a time series is drawn from at most this many (min, max) pairs
XY_POINTS = 4000  # a trajectory is drawn from at most this many points
FIG_SIZE = (8.0, 5.0)  # in, as drawn for the HTML page
# Layout, in inches: margins around the axes, gaps between them, the title and legend.
MARGIN_LEFT, MARGIN_RIGHT, MARGIN_BOTTOM = 0.8, 0.15, 0.5
GAP_WIDTH, GAP_HEIGHT = 0.85, 0.18
TITLE_Y = 0.08  # from the top edge to the top of the title
LEGEND_ROW = 0.22
LEGEND_COLUMNS = 5
ZOOM_AFTER = 0.02  # the torques' second row leaves out this fraction of the run
SECTION = {"nominal": "4.1", "disturbed": "4.2"}
_NOT_IN_ID = re.compile(r"[^A-Za-z0-9_.-]")
D_V_LABEL = r"$d_v$ (80)"
STYLE = {
    "font.size": 9.0,
    "axes.titlesize": 9.0,
    "axes.labelsize": 9.0,
    "legend.fontsize": 8.5,
    "figure.titlesize": 10.5,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "svg.fonttype": "none",
    "svg.hashsalt": "panc-report",
    "pdf.fonttype": 42,
}

# Mathtext symbols of each signal's components, as the paper writes them.
SYMBOL = {
    "q": (r"$x$", r"$y$", r"$\theta$"),
    "e": (r"$e_x$", r"$e_y$", r"$e_\theta$"),
    "v_ref": (r"$v_{l_r}$", r"$\omega_{a_r}$"),
    "v": (r"$v_l$", r"$\omega_a$"),
    "v_c": (r"$v_{c_1}$", r"$v_{c_2}$"),
    "sigma": (r"$\sigma_1$", r"$\sigma_2$"),
    "sigma_dot": (r"$\dot\sigma_1$", r"$\dot\sigma_2$"),
    "sigma_star": (r"$\sigma^*_1$", r"$\sigma^*_2$"),
    "sigma_star_dot": (r"$\dot\sigma^*_1$", r"$\dot\sigma^*_2$"),
    "e_c": (r"$e_{c_1}$", r"$e_{c_2}$"),
    "tau": (r"$\bar\tau_1$", r"$\bar\tau_2$"),
    "H_hat": (r"$\hat H_{11}$", r"$\hat H_{22}$"),
    "P_hat_v": (r"$\hat P_{v_1}$", r"$\hat P_{v_2}$"),
    "d_v": (r"$\delta_{v_l}$", r"$\delta_{\omega_a}$"),
    "tau_p": (r"$\tau_{p_1}$", r"$\tau_{p_2}$"),
    "s": (r"$s_1$", r"$s_2$"),
    "P_hat_s": (r"$\hat P_{s_1}$", r"$\hat P_{s_2}$"),
}


@contextmanager
def drawing() -> Iterator[None]:
    """Within the block, figures are drawn in STYLE, each shape of figure on one figure
    emptied each time (`_new_figure`), texts measured and parsed once for all of them
    (`textcache`). The figures are those drawn without it, byte for byte."""
    with matplotlib.rc_context(STYLE), shared_text():
        _SHAPES.append({})
        try:
            yield
        finally:
            _SHAPES.pop()


class GroupKey(NamedTuple):
    """One of the paper's four groups of cases."""

    scenario: str  # 'nominal' or 'disturbed'
    neural: bool  # whether KNC has its neural term


GROUP_ORDER = (
    GroupKey("nominal", False),
    GroupKey("nominal", True),
    GroupKey("disturbed", False),
    GroupKey("disturbed", True),
)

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


@dataclass(frozen=True)
class Group:
    """Cases drawn together: one of the paper's four groups, or one case of its own.

    key: that of a paper group, None for a case outside the grid.
    cases: in the order CTC, NNC, TNC.
    """

    id: str
    title: str
    key: GroupKey | None
    cases: tuple[CaseData, ...]

    def section(self) -> str:
        """The paper's section of this group, '' outside the paper's grid."""
        if self.key is None:
            return ""
        if self.key.scenario == "disturbed" and self.key.neural:
            return "4.3"
        return SECTION[self.key.scenario]


@dataclass
class PlannedFigure:
    """A figure to draw: `draw()` returns a matplotlib Figure of size FIG_SIZE.

    Within `drawing()`, the figure is good until the next `draw()` of any PlannedFigure,
    which may empty it and draw on it again (`_new_figure`).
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


def plain(text: str) -> str:
    """`text` drawn by matplotlib as it is, never parsed as mathtext: each `$` as `\\$`.

    For every string read from a results file (case ids, labels, statuses, names, drawn
    values) wherever a figure draws it, and for whole titles, which carry such strings;
    panc's own labels (SYMBOL, D_V_LABEL) stay mathtext. A `$` parsed would be an error
    (exit 3) or a string silently set as math.
    """
    return text.replace("$", r"\$")


def safe_id(text: str) -> str:
    """`text` with every character but letters, digits, `_`, `.` and `-` written `_`: a
    name from a results file made fit for an HTML id, a link, an SVG reference, a file."""
    return _NOT_IN_ID.sub("_", text)


def _by_torque(cases: Sequence[CaseData]) -> tuple[CaseData, ...]:
    """The cases in the order of TORQUES: CTC, NNC, TNC."""
    return tuple(sorted(cases, key=lambda c: TORQUES.index(c.attrs["torque"])))


def _paper_group(key: GroupKey, cases: Sequence[CaseData]) -> Group:
    """The group of the paper's cases of `key`, id `<scenario>-<plain|neural>`."""
    term = "with" if key.neural else "without"
    title = f"{key.scenario.capitalize()}, KNC {term} the neural term"
    return Group(f"{key.scenario}-{knc_variant(key.neural)}", title, key, _by_torque(cases))


def group_cases(cases: Sequence[CaseData]) -> list[Group]:
    """The paper's groups in the paper's order, then each other case on its own.

    A case with no recorded sample (failed before its first step) has nothing to draw:
    it is in no group, only in the list of cases that did not end ok.
    """
    grid: dict[GroupKey, list[CaseData]] = {}
    own = []
    for case in cases:
        if len(case.time) == 0:
            continue
        a = case.attrs
        key = GroupKey(a["scenario"], bool(a["knc_neural"]))
        if is_paper_case(case.case_id, key.scenario, key.neural, a["torque"]):
            grid.setdefault(key, []).append(case)
        else:
            own.append(case)
    groups = [_paper_group(key, grid[key]) for key in GROUP_ORDER if key in grid]
    taken = {g.id for g in groups}
    for case in own:
        group_id = safe_id(case.case_id)
        while group_id in taken:
            group_id += "-case"
        taken.add(group_id)
        groups.append(Group(group_id, f"{case.case_id}: {case.attrs['label']}", None, (case,)))
    return groups


def envelope(
    time: np.ndarray, values: np.ndarray, buckets: int = DRAW_BUCKETS
) -> tuple[np.ndarray, np.ndarray]:
    """Thin a series for drawing: the min and max sample of each of `buckets` runs.

    time, values: (N,). Keeps the first and last samples and every run's extremes, so
    that chattering stays visible. Returns (time, values), at most 2 buckets + 2 long.
    """
    n = len(values)
    if n <= 2 * buckets:
        return time, values
    size = -(-n // buckets)
    padded = np.concatenate([values, np.full(size * buckets - n, values[-1])])
    blocks = padded.reshape(buckets, size)
    starts = np.arange(buckets) * size
    picks = np.concatenate(
        [starts + blocks.argmin(axis=1), starts + blocks.argmax(axis=1), [0, n - 1]]
    )
    index = np.unique(np.minimum(picks, n - 1))  # a pick in the padding is the last sample
    return time[index], values[index]


def thin(values: np.ndarray, points: int = XY_POINTS) -> np.ndarray:
    """Every k-th row of values (N, ...) and the last, at most about `points` rows."""
    step = max(1, int(np.ceil(len(values) / points)))
    index = np.unique(np.append(np.arange(0, len(values), step), len(values) - 1))
    return values[index] if len(values) else values


def control_name(case: CaseData) -> str:
    """'Control 1 (CTC)', with the status when the case did not end ok."""
    name = LAW[case.attrs["torque"]].title
    return name if case.status == Status.OK else f"{name}, {case.status}"


def _units(text: str) -> str:
    """Units as mathtext: 'm/s^2' -> 'm/s$^2$'."""
    return text.replace("^2", "$^2$")


def axis_label(name: str, k: int) -> str:
    """The label of component k of signal `name`, with its units: '$e_x$ (m)'."""
    signal = BY_NAME[name]
    symbol = SYMBOL.get(name, tuple(f"{name} {c}" for c in signal.components))[k]
    return f"{symbol} ({_units(signal.units[k])})"


class _Shape(NamedTuple):
    """A figure of some (rows, cols) of axes, kept to be emptied and drawn again."""

    figure: Figure
    axes: np.ndarray  # (rows, cols) of Axes
    title: Text


# Within `drawing()`: the figure of each shape, made in that block's STYLE.
_SHAPES: list[dict[tuple[int, int], _Shape]] = []


def _new_figure(title: str, rows: int, cols: int) -> tuple[Figure, np.ndarray]:
    """A FIG_SIZE figure titled `title` and its axes (rows, cols), sharing the x axis.

    Within `drawing()`, the figure of each shape is made once, then emptied for the next
    figure of that shape (`_empty`): making the axes and their ticks takes a good part
    of the time a figure takes to draw. So a figure is good until the next one of its
    shape is drawn, and the style it was made in is the block's.
    """
    shapes = _SHAPES[-1] if _SHAPES else {}
    if (rows, cols) not in shapes:
        figure = Figure(figsize=FIG_SIZE)
        FigureCanvasAgg(figure)
        axes = figure.subplots(rows, cols, sharex=True, squeeze=False)
        shapes[(rows, cols)] = _Shape(figure, axes, figure_title(figure, title))
        return figure, axes
    shape = shapes[(rows, cols)]
    _empty(shape)
    shape.title.set_text(plain(title))
    return shape.figure, shape.axes


def figure_title(figure: Figure, title: str) -> Text:
    """The figure's title, TITLE_Y in below its top edge, as plain text (`plain`)."""
    below_top = offset_copy(figure.transFigure, fig=figure, y=-TITLE_Y, units="inches")
    return figure.suptitle(plain(title), x=0.5, y=1.0, va="top", transform=below_top)


def figure_legend(figure: Figure, handles: dict[str, Artist]) -> None:
    """One legend for the figure (label -> handle), in rows under its title."""
    figure.legend(
        list(handles.values()),
        list(handles),
        loc="upper center",
        bbox_to_anchor=(0.5, 1.0),
        bbox_transform=offset_copy(
            figure.transFigure, fig=figure, y=-TITLE_Y - 0.25, units="inches"
        ),
        ncols=min(len(handles), LEGEND_COLUMNS),
        frameon=False,
        borderaxespad=0.0,
    )


def _empty(shape: _Shape) -> None:
    """Take back a drawn figure to what `_new_figure` first made: FIG_SIZE, no title,
    no artist but the axes', no label, the view limits (0, 1) and scaled to the data."""
    figure = shape.figure
    figure.set_size_inches(FIG_SIZE)
    for artist in [*figure.legends, *figure.texts]:
        if artist is not shape.title:
            artist.remove()
    for ax in shape.axes.flat:
        for artist in [*ax.lines, *ax.texts, *ax.patches, *ax.collections, *ax.images]:
            artist.remove()
        if ax.legend_ is not None:
            ax.legend_.remove()
        ax.set_xlabel("")
        ax.set_ylabel("")
        ax.set_aspect("auto", adjustable="box")
        ax.relim()
        ax.set_xlim(0.0, 1.0, auto=True)
        ax.set_ylim(0.0, 1.0, auto=True)


def place(figure: Figure, caption: float = 0.0) -> None:
    """Lay the axes out with margins fixed in inches, for the figure's current size.

    caption: inches kept free under the axes. Fixed margins are much faster than
    matplotlib's constrained layout, which would take most of the report's time.
    """
    width, height = figure.get_size_inches()
    rows, cols = figure.axes[0].get_subplotspec().get_gridspec().get_geometry()
    entries = len(figure.legends[0].legend_handles) if figure.legends else 0
    top = TITLE_Y + 0.3 + LEGEND_ROW * -(-entries // LEGEND_COLUMNS)
    bottom = MARGIN_BOTTOM + caption
    axis_width = (width - MARGIN_LEFT - MARGIN_RIGHT - (cols - 1) * GAP_WIDTH) / cols
    axis_height = (height - top - bottom - (rows - 1) * GAP_HEIGHT) / rows
    figure.subplots_adjust(
        left=MARGIN_LEFT / width,
        right=1 - MARGIN_RIGHT / width,
        bottom=bottom / height,
        top=1 - top / height,
        wspace=GAP_WIDTH / axis_width,
        hspace=GAP_HEIGHT / axis_height,
    )


def _series(ax: Axes, case: CaseData, values: np.ndarray, **style: object) -> None:
    """Draw one component (N,) of a case against its time axis, thinned."""
    time, shown = envelope(case.time, values)
    marker = "o" if len(shown) < 3 else None  # a case that stopped at once is a dot
    ax.plot(time, shown, marker=marker, markersize=3, **style)


def _control_style(case: CaseData) -> dict[str, object]:
    """The line style of a case's own signals: its control's colour, dotted if not ok."""
    style: dict[str, object] = {"color": LAW[case.attrs["torque"]].colour, "linewidth": LINE_WIDTH}
    if case.status != Status.OK:
        style["linestyle"] = ":"
    return style


def _set_range(ax: Axes, values: np.ndarray) -> None:
    """The y range of `ax` to just hold the finite `values` (any shape)."""
    values = values[np.isfinite(values)]
    if len(values):
        low, high = float(values.min()), float(values.max())
        pad = 0.05 * (high - low) or 0.05 * max(abs(high), 1e-9)
        ax.set_ylim(low - pad, high + pad)


def _finish(figure: Figure, axes: np.ndarray, time_axis: bool = True) -> None:
    """Time labels on the bottom row, one legend for the figure, the layout."""
    if time_axis:
        for ax in axes[-1]:
            ax.set_xlabel("t (s)")
    flat = axes.ravel()
    handles: dict[str, Artist] = {}
    for ax in flat:
        for handle, label in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(label, handle)
    if handles:
        figure_legend(figure, handles)
    figure.align_ylabels(flat)
    place(figure)


def _draw_cases(ax: Axes, cases: Sequence[CaseData], name: str, k: int) -> None:
    """Component k of signal `name` of each case, in its control's colour, drawn last.

    When some of the cases ended ok and some did not, the y range is that of the ones
    that did: a case that diverged must not flatten the others.
    """
    for case in cases:
        values = case.signals[name][:, k]
        _series(ax, case, values, label=plain(control_name(case)), **_control_style(case))
    ok = [c.signals[name][:, k] for c in cases if c.status == Status.OK]
    if ok and len(ok) < len(cases):
        _set_range(ax, np.concatenate(ok))


def draw_signal(title: str, cases: Sequence[CaseData], name: str) -> Figure:
    """Signal `name` (N, components) of each case against time, a row per component.

    Each case in its control's colour (its law's); cases of the same control are told apart
    by the line style (OVERLAY_STYLES) and the legend, which names each case.
    """
    figure, axes = _new_figure(title, cases[0].signals[name].shape[1], 1)
    of_control: Counter[str] = Counter()
    for case in cases:
        torque = case.attrs["torque"]
        style = {
            **_control_style(case),
            "linestyle": OVERLAY_STYLES[of_control[torque] % len(OVERLAY_STYLES)],
        }
        of_control[torque] += 1
        label = plain(
            case.case_id if case.status == Status.OK else f"{case.case_id}, {case.status}"
        )
        for k, ax in enumerate(axes[:, 0]):
            _series(ax, case, case.signals[name][:, k], label=label, **style)
    ok = [c.signals[name] for c in cases if c.status == Status.OK]
    for k, ax in enumerate(axes[:, 0]):
        ax.set_ylabel(axis_label(name, k))
        if ok and len(ok) < len(cases):
            _set_range(ax, np.concatenate([values[:, k] for values in ok]))
    _finish(figure, axes)
    return figure


def _reference_style(case: CaseData, label: str) -> dict[str, object]:
    """A reference dashed: black, or in the control's colour when it is that case's own."""
    if label == "reference":
        return dict(REFERENCE)
    return {**REFERENCE, "color": LAW[case.attrs["torque"]].colour}


def _same_samples(a: CaseData, b: CaseData, name: str) -> bool:
    """Whether signal `name` of b agrees with that of a, b recorded no longer than a.

    Compared at the times both recorded, which must be all of b's but perhaps its last
    (a case that stops records the step it stopped at, off the common grid).
    """
    _, in_a, in_b = np.intersect1d(a.time, b.time, assume_unique=True, return_indices=True)
    return len(in_b) >= len(b.time) - 1 and np.allclose(
        a.signals[name][in_a], b.signals[name][in_b], equal_nan=True
    )


class SharedSignal(NamedTuple):
    """One distinct version of a signal that the cases should share."""

    label: str  # the legend's label
    case: CaseData  # the case it is taken from
    values: np.ndarray  # (N, components): the signal of `case`, at case.time


def _distinct(cases: Sequence[CaseData], name: str, label: str) -> list[SharedSignal]:
    """A signal that the cases should share (a reference, a disturbance): each distinct one.

    The longest is labelled `label`; a case that stopped early shares it when its samples
    agree. One that differs (a per-case override) is labelled with its control, so that
    nothing drawn is silently taken from another case.
    """
    found: list[SharedSignal] = []
    for case in sorted(cases, key=lambda c: -len(c.time)):
        if not any(_same_samples(shared.case, case, name) for shared in found):
            label_here = label if not found else f"{label}, {plain(control_name(case))}"
            found.append(SharedSignal(label_here, case, case.signals[name]))
    return found


def _draw_xy(group: Group) -> Figure:
    """The robots' paths (x, y) in m, with the references dashed and every start marked."""
    figure, axes = _new_figure(f"Trajectory tracking: {group.title}", 1, 1)
    ax = axes[0, 0]
    for reference in _distinct(group.cases, "q_r", "reference"):
        path = thin(reference.values)
        style = _reference_style(reference.case, reference.label)
        ax.plot(path[:, 0], path[:, 1], label=reference.label, **style)
        ax.plot(*reference.values[0, :2], marker="s", color=style["color"], linestyle="none")
    for case in group.cases:
        q = case.signals["q"]
        path = thin(q)
        style = _control_style(case)
        ax.plot(path[:, 0], path[:, 1], label=plain(control_name(case)), **style)
        ax.plot(*q[0, :2], marker="o", color=style["color"], linestyle="none")
    ax.set_xlabel(axis_label("q", 0))
    ax.set_ylabel(axis_label("q", 1))
    ax.set_aspect("equal", adjustable="datalim")
    _finish(figure, axes, time_axis=False)
    return figure


def _draw_rows(
    title: str,
    cases: Sequence[CaseData],
    rows: Sequence[str],
    references: dict[str, str] | None = None,
) -> Figure:
    """Each row a signal, each column one of its two components; the cases overlaid.

    references: row signal -> the signal drawn dashed black with it (e.g. v -> v_ref).
    """
    figure, axes = _new_figure(title, len(rows), 2)
    for r, name in enumerate(rows):
        reference = (references or {}).get(name)
        shared = _distinct(cases, reference, "reference") if reference else []
        for k in range(2):
            ax = axes[r, k]
            ax.set_ylabel(axis_label(name, k))
            for ref in shared:
                style = _reference_style(ref.case, ref.label)
                _series(ax, ref.case, ref.values[:, k], label=ref.label, **style)
            _draw_cases(ax, cases, name, k)
    _finish(figure, axes)
    return figure


def _draw_torques(group: Group) -> Figure:
    """Torques over the whole run, and again without the start, whose peak hides the rest."""
    figure = _draw_rows(f"Control torques: {group.title}", group.cases, ["tau", "tau"])
    shown = [c for c in group.cases if c.status == Status.OK] or list(group.cases)
    start = min(float(c.time[0]) for c in shown)
    after = start + ZOOM_AFTER * (max(float(c.time[-1]) for c in shown) - start)
    for k, ax in enumerate(figure.axes[2:]):
        _set_range(ax, np.concatenate([c.signals["tau"][c.time >= after, k] for c in shown]))
        # A legend of no entries is a note that matplotlib places where it hides least.
        ax.legend(handles=[], title=f"t ≥ {after:.3g} s, y zoomed", loc="best", fontsize=8)
    return figure


def _draw_errors(group: Group) -> Figure:
    """e_x, e_y, e_theta: one signal of three components, drawn as three rows."""
    figure, axes = _new_figure(f"Posture errors: {group.title}", 3, 1)
    for k in range(3):
        ax = axes[k, 0]
        ax.set_ylabel(axis_label("e", k))
        ax.axhline(0.0, **{**REFERENCE, "zorder": 1.0})
        _draw_cases(ax, group.cases, "e", k)
    _finish(figure, axes)
    return figure


def _draw_disturbances(group: Group, tnc: CaseData | None) -> Figure:
    """d_v (80) and tau_p (81) of every case; P_hat_s (65) of TNC against its tau_p."""
    rows = 3 if tnc is not None else 2
    figure, axes = _new_figure(f"Disturbances (80), (81): {group.title}", rows, 2)
    d_v = _distinct(group.cases, "d_v", D_V_LABEL)
    for k in range(2):
        ax = axes[0, k]
        ax.set_ylabel(axis_label("d_v", k))
        for shared in d_v:
            colour = (
                "black" if shared.label == D_V_LABEL else LAW[shared.case.attrs["torque"]].colour
            )
            style = {"color": colour, "linewidth": LINE_WIDTH}
            _series(ax, shared.case, shared.values[:, k], label=shared.label, **style)
        axes[1, k].set_ylabel(axis_label("tau_p", k))
        _draw_cases(axes[1, k], group.cases, "tau_p", k)
        if tnc is not None:
            ax = axes[2, k]
            ax.set_ylabel(axis_label("P_hat_s", k))
            friction = tnc.signals["tau_p"][:, k]
            _series(ax, tnc, friction, label=r"$\tau_p$ of Control 3 (81)", **REFERENCE)
            _draw_cases(ax, [tnc], "P_hat_s", k)
    _finish(figure, axes)
    return figure


def _draw_inertia(group: Group, estimators: Sequence[CaseData]) -> Figure:
    """H_hat11, H_hat22 of NNC and TNC against the true m and I of (82), dashed."""
    figure, axes = _new_figure(f"Inertia estimates Ĥ (62): {group.title}", 1, 2)
    true_values: list[tuple[float, float]] = []
    for case in estimators:
        pair = true_inertia(case)
        if pair not in true_values:
            true_values.append(pair)
    for k in range(2):
        ax = axes[0, k]
        ax.set_ylabel(axis_label("H_hat", k))
        for n, pair in enumerate(true_values):
            ax.axhline(pair[k], label="true value" + (f" {n + 1}" if n else ""), **REFERENCE)
        _draw_cases(ax, estimators, "H_hat", k)
    _finish(figure, axes)
    return figure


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
        tnc = next((c for c in group.cases if records(c.attrs["torque"], "P_hat_s")), None)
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
    return _planned_figure(roles.group, "xy", "Trajectory", what, partial(_draw_xy, roles.group))


def _plan_errors(roles: _GroupRoles) -> PlannedFigure:
    """The posture errors e."""
    what = f"Posture errors e_x, e_y, e_θ (inertial frame) of {roles.controls}."
    draw = partial(_draw_errors, roles.group)
    return _planned_figure(roles.group, "errors", "Posture errors", what, draw)


def _plan_torques(roles: _GroupRoles) -> PlannedFigure:
    """The torques τ̄, whole and without the start."""
    what = (
        f"Control torques τ̄ of {roles.controls}; bottom: the same without the first "
        f"{ZOOM_AFTER:.0%} of the run, whose peak hides the rest."
    )
    draw = partial(_draw_torques, roles.group)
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
            _draw_rows, f"e_c and P̂_v of {name}{roles.where}", [case], ["e_c", "P_hat_v"]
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
    draw = partial(_draw_rows, f"Filtered tracking errors s{roles.where}", [roles.tnc], ["s"])
    return [
        _planned_figure(roles.group, "s", "Filtered tracking errors s", what, draw, [roles.tnc])
    ]


def _plan_sigma(roles: _GroupRoles) -> PlannedFigure:
    """The sliding surfaces σ and σ̇."""
    what = f"Sliding surfaces σ (26) and their derivatives σ̇ of {roles.controls}."
    rows = ["sigma", "sigma_dot"]
    draw = partial(_draw_rows, f"Sliding surfaces{roles.where}", roles.group.cases, rows)
    return _planned_figure(roles.group, "sigma", "Sliding surfaces σ, σ̇", what, draw)


def _plan_sigma_star(roles: _GroupRoles) -> PlannedFigure:
    """The new sliding surfaces σ* and σ̇*."""
    what = f"New sliding surfaces σ* (46) and their derivatives σ̇* of {roles.controls}."
    rows = ["sigma_star", "sigma_star_dot"]
    draw = partial(_draw_rows, f"New sliding surfaces{roles.where}", roles.group.cases, rows)
    return _planned_figure(roles.group, "sigma-star", "New sliding surfaces σ*, σ̇*", what, draw)


def _plan_disturbances(roles: _GroupRoles) -> PlannedFigure:
    """The disturbances d_v and τ_p, and TNC's P_hat_s against its τ_p."""
    if roles.tnc is not None:
        robust = (
            f"; bottom: the RBFNN output P̂_s(s) (65) of {control_name(roles.tnc)}'s robust "
            "term against its friction τ_p, dashed"
        )
    else:
        robust = "; P̂_s (65) is omitted: no TNC case in this group"
    what = (
        "Top: the kinematic disturbance d_v (80); middle: the Coulomb friction τ_p (81) of "
        f"{roles.controls}{robust}. Both disturbances are zero in the nominal scenario."
    )
    draw = partial(_draw_disturbances, roles.group, roles.tnc)
    return _planned_figure(roles.group, "disturbances", "Disturbances and P̂_s", what, draw)


def _plan_velocities(roles: _GroupRoles) -> PlannedFigure:
    """The velocities v and the KNC commands v_c, each against v_ref."""
    what = (
        f"Measured velocities v (top) and KNC commands v_c (52) (bottom) of {roles.controls}, "
        "with the reference velocities v_ref (21) dashed."
    )
    draw = partial(
        _draw_rows,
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
    draw = partial(_draw_inertia, roles.group, roles.estimators)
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
        model = f"its model H̄₀ = diag({number(m0)}, {number(I0)}) (85)"
        if (m0, I0) == (mass, inertia):
            sentence = f"{model} is the plant's m and I"
        else:
            plant = f"m = {number(mass)} kg, I = {number(inertia)} kg m²"
            sentence = f"{model} is not the plant's {plant}"
        if sentence not in said:
            said.append(sentence)
    if not said:
        return ""
    return f"Control 1 (CTC) estimates nothing and is not drawn: {'; '.join(said)}."


def _omitted(roles: _GroupRoles) -> list[str]:
    """What the group's figures leave out, and why."""
    notes = []
    if roles.tnc is None:
        notes.append("filtered tracking errors s (61) and P̂_s (65): no TNC case")
    if not roles.estimators:
        ctc = ctc_model(roles.group.cases).removesuffix(".")
        notes.append(f"inertia estimates Ĥ: no NNC or TNC case ({ctc})")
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
