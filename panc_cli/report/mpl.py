"""How matplotlib draws a figure: its style, axes and layout, lines, zoomed rows, text.

The figures' drawing functions (`draw_xy`, `draw_rows`, ...) take a group of cases and
what to show of them (`panc_cli.report.figures` plans which); `draw_signal` draws one
signal for `panc plot`. Lines are thinned for drawing only (`envelope`, `thin`); the
stored data never changes.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from typing import NamedTuple

import matplotlib
import numpy as np
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.text import Text
from matplotlib.transforms import offset_copy

from panc_cli.laws import LAW
from panc_cli.metrics import true_inertia
from panc_cli.record import CaseData
from panc_cli.report.groups import Group, control_name
from panc_cli.report.textcache import shared_text
from panc_cli.signals import BY_NAME
from panc_cli.status import Status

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


def plain(text: str) -> str:
    """`text` drawn by matplotlib as it is, never parsed as mathtext: each `$` as `\\$`.

    For every string read from a results file (case ids, labels, statuses, names, drawn
    values) wherever a figure draws it, and for whole titles, which carry such strings;
    panc's own labels (SYMBOL, D_V_LABEL) stay mathtext. A `$` parsed would be an error
    (exit 3) or a string silently set as math.
    """
    return text.replace("$", r"\$")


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


def draw_xy(group: Group) -> Figure:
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


def draw_rows(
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


def draw_torques(group: Group) -> Figure:
    """Torques over the whole run, and again without the start, whose peak hides the rest."""
    figure = draw_rows(f"Control torques: {group.title}", group.cases, ["tau", "tau"])
    shown = [c for c in group.cases if c.status == Status.OK] or list(group.cases)
    start = min(float(c.time[0]) for c in shown)
    after = start + ZOOM_AFTER * (max(float(c.time[-1]) for c in shown) - start)
    for k, ax in enumerate(figure.axes[2:]):
        _set_range(ax, np.concatenate([c.signals["tau"][c.time >= after, k] for c in shown]))
        # A legend of no entries is a note that matplotlib places where it hides least.
        ax.legend(handles=[], title=f"t ≥ {after:.3g} s, y zoomed", loc="best", fontsize=8)
    return figure


def draw_errors(group: Group) -> Figure:
    """e_x, e_y, e_theta: one signal of three components, drawn as three rows."""
    figure, axes = _new_figure(f"Posture errors: {group.title}", 3, 1)
    for k in range(3):
        ax = axes[k, 0]
        ax.set_ylabel(axis_label("e", k))
        ax.axhline(0.0, **{**REFERENCE, "zorder": 1.0})
        _draw_cases(ax, group.cases, "e", k)
    _finish(figure, axes)
    return figure


def draw_disturbances(group: Group, tnc: CaseData | None) -> Figure:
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
            label = rf"$\tau_p$ of {LAW[tnc.attrs['torque']].label} (81)"
            _series(ax, tnc, friction, label=label, **REFERENCE)
            _draw_cases(ax, [tnc], "P_hat_s", k)
    _finish(figure, axes)
    return figure


def draw_inertia(group: Group, estimators: Sequence[CaseData]) -> Figure:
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
