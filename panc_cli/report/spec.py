"""A figure as data: its panels, each panel's series and labels, drawn by two renderers.

A `FigureSpec` is what one figure shows, planned once (`figures`, `worlds`): its panels
(`Panel`) in rows of `cols`, each panel's series (`Series`: the recorded data, its
legend label, colour and dash) and axis labels with their units (`Text`: mathtext for
matplotlib, plain Unicode for the page). `mpl.render` draws it for the PDF and `panc
plot`, `bokeh.render` for the HTML page. The series hold the data as recorded; each
renderer thins it for drawing (`envelope`, `thin`), never the stored data.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
from typing import NamedTuple

import numpy as np

from panc_cli.signals import BY_NAME

# References dashed black, over the controls' lines so that they stay visible.
REFERENCE_COLOUR = "black"
LINE_WIDTH = 1.1
REFERENCE_WIDTH = 1.0
TIME_LABEL = "t (s)"


class Text(NamedTuple):
    """A label in both forms: `math` as matplotlib sets it (mathtext), `text` in Unicode."""

    math: str
    text: str

    @classmethod
    def plain(cls, text: str) -> Text:
        """A text drawn as it is, never parsed as mathtext (`plain`)."""
        return cls(plain(text), text)


def plain(text: str) -> str:
    """`text` drawn by matplotlib as it is, never parsed as mathtext: each `$` as `\\$`.

    For every string read from a results file (case ids, labels, statuses, names, drawn
    values) wherever a figure draws it, and for whole titles, which carry such strings;
    panc's own labels (SYMBOL) stay mathtext. A `$` parsed would be an error (exit 3) or
    a string silently set as math.
    """
    return text.replace("$", r"\$")


# The symbols of each signal's components, as the paper writes them.
SYMBOL: dict[str, tuple[Text, ...]] = {
    "q": (Text(r"$x$", "x"), Text(r"$y$", "y"), Text(r"$\theta$", "θ")),
    "q_r": (Text(r"$x_r$", "x_r"), Text(r"$y_r$", "y_r"), Text(r"$\theta_r$", "θ_r")),
    "e": (Text(r"$e_x$", "e_x"), Text(r"$e_y$", "e_y"), Text(r"$e_\theta$", "e_θ")),
    "v_ref": (Text(r"$v_{l_r}$", "v_lr"), Text(r"$\omega_{a_r}$", "ω_ar")),
    "v": (Text(r"$v_l$", "v_l"), Text(r"$\omega_a$", "ω_a")),
    "v_c": (Text(r"$v_{c_1}$", "v_c1"), Text(r"$v_{c_2}$", "v_c2")),
    "sigma": (Text(r"$\sigma_1$", "σ₁"), Text(r"$\sigma_2$", "σ₂")),
    "sigma_dot": (Text(r"$\dot\sigma_1$", "σ̇₁"), Text(r"$\dot\sigma_2$", "σ̇₂")),
    "sigma_star": (Text(r"$\sigma^*_1$", "σ*₁"), Text(r"$\sigma^*_2$", "σ*₂")),
    "sigma_star_dot": (Text(r"$\dot\sigma^*_1$", "σ̇*₁"), Text(r"$\dot\sigma^*_2$", "σ̇*₂")),
    "e_c": (Text(r"$e_{c_1}$", "e_c1"), Text(r"$e_{c_2}$", "e_c2")),
    "tau": (Text(r"$\bar\tau_1$", "τ̄₁"), Text(r"$\bar\tau_2$", "τ̄₂")),
    "H_hat": (Text(r"$\hat H_{11}$", "Ĥ₁₁"), Text(r"$\hat H_{22}$", "Ĥ₂₂")),
    "P_hat_v": (Text(r"$\hat P_{v_1}$", "P̂_v1"), Text(r"$\hat P_{v_2}$", "P̂_v2")),
    "d_v": (Text(r"$\delta_{v_l}$", "δ_vl"), Text(r"$\delta_{\omega_a}$", "δ_ωa")),
    "tau_p": (Text(r"$\tau_{p_1}$", "τ_p1"), Text(r"$\tau_{p_2}$", "τ_p2")),
    "s": (Text(r"$s_1$", "s₁"), Text(r"$s_2$", "s₂")),
    "P_hat_s": (Text(r"$\hat P_{s_1}$", "P̂_s1"), Text(r"$\hat P_{s_2}$", "P̂_s2")),
}


def symbol(name: str, k: int) -> Text:
    """The symbol of component k of signal `name`: `e_x`, or `<name> <component>`."""
    known = SYMBOL.get(name)
    if known is not None:
        return known[k]
    return Text.plain(f"{name} {BY_NAME[name].components[k]}")


def axis_label(name: str, k: int) -> Text:
    """The label of component k of signal `name`, with its units: `e_x (m)`."""
    units = BY_NAME[name].units[k]
    sym = symbol(name, k)
    return Text(f"{sym.math} ({units.replace('^2', '$^2$')})", f"{sym.text} ({units})")


class Kind(str, Enum):
    """How a series is drawn."""

    LINE = "line"  # y (N,) against x (N,), a time series: thinned by its extremes
    PATH = "path"  # a path in the plane, x (N,) against y (N,): every k-th point kept
    MARKER = "marker"  # markers at x (N,), y (N,) (a start, a median)
    SCATTER = "scatter"  # many small markers, x (N,), y (N,), translucent
    HLINE = "hline"  # a horizontal line at y, a scalar, across the panel
    RANGE = "range"  # vertical bars at x (N,) from y[:, 0] to y[:, 1]
    BAND = "band"  # the area between y[:, 0] and y[:, 1] over x (N,), translucent
    IMAGE = "image"  # a heat map: y (rows, cols), cell (i, j) centred at (j, i)


class Marker(str, Enum):
    """The markers of MARKER series."""

    CIRCLE = "circle"
    SQUARE = "square"
    DASH = "dash"  # a short horizontal tick


class Dash(str, Enum):
    """A line's dash pattern."""

    SOLID = "solid"
    DASHED = "dashed"
    DOTTED = "dotted"
    DASHDOT = "dashdot"


@dataclass(frozen=True)
class Series:
    """One thing drawn in a panel.

    x, y: the data, as `kind` says (units those of the panel's axes). label: its
    legend entry (`Text.plain` for a string from a results file); None: not in the
    legend. width: of a line or bar, in points; size: of a marker, in points.
    on_top: drawn above the cases' lines (a reference).
    """

    kind: Kind
    x: np.ndarray | None
    y: np.ndarray
    colour: str
    label: Text | None = None
    dash: Dash = Dash.SOLID
    width: float = LINE_WIDTH
    marker: Marker = Marker.CIRCLE
    size: float = 3.0
    alpha: float = 1.0
    on_top: bool = False


@dataclass(frozen=True)
class ColourScale:
    """The colours of IMAGE series: viridis from `low` to `high`, logarithmic."""

    label: Text
    low: float
    high: float


@dataclass(frozen=True)
class Panel:
    """One set of axes.

    x_label: None in a figure of shared time, whose bottom panels are labelled TIME_LABEL.
    y_range: the y range shown at first, None: the data's. x_ticks, y_ticks: labels of
    categories at 0, 1, ...; () for numbers. note: a short text in a corner.
    """

    series: tuple[Series, ...]
    y_label: Text
    x_label: Text | None = None
    title: str = ""
    y_range: tuple[float, float] | None = None
    x_range: tuple[float, float] | None = None
    y_log: bool = False
    equal_aspect: bool = False
    x_ticks: tuple[str, ...] = ()
    y_ticks: tuple[str, ...] = ()
    note: str = ""


@dataclass(frozen=True)
class LegendEntry:
    """An entry of a figure's legend: a label and how its series look."""

    label: Text
    colour: str
    dash: Dash = Dash.SOLID
    width: float = LINE_WIDTH


@dataclass(frozen=True)
class FigureSpec:
    """A figure: its title (plain text) and panels, in rows of `cols`.

    shared_time: the panels share one time axis (zooming one zooms all). legend: the
    figure's legend when it is not its series' labels (in their order, each once).
    legend_columns: the legend's entries in a row, None: the renderer's own (labels
    too long for it would run off the figure). colour_scale: that of its IMAGE series.
    """

    title: str
    panels: tuple[Panel, ...]
    cols: int = 1
    shared_time: bool = True
    legend: tuple[LegendEntry, ...] = ()
    colour_scale: ColourScale | None = None
    legend_columns: int | None = None

    @property
    def rows(self) -> int:
        """The rows of panels."""
        return -(-len(self.panels) // self.cols)

    def legend_entries(self) -> list[LegendEntry]:
        """The legend: `legend` if given, else each labelled series' look, once per
        label, in the order planned (panel by panel)."""
        if self.legend:
            return list(self.legend)
        found: dict[str, LegendEntry] = {}
        for panel in self.panels:
            for series in panel.series:
                if series.label is not None and series.label.text not in found:
                    entry = LegendEntry(series.label, series.colour, series.dash, series.width)
                    found[series.label.text] = entry
        return list(found.values())


def fit_range(values: np.ndarray) -> tuple[float, float] | None:
    """A y range that just holds the finite `values` (any shape), 5 % padded; None if none."""
    values = values[np.isfinite(values)]
    if not len(values):
        return None
    low, high = float(values.min()), float(values.max())
    pad = 0.05 * (high - low) or 0.05 * (abs(high) or 1.0)  # one value: 5 % of it, or of 1
    return low - pad, high + pad


def envelope(time: np.ndarray, values: np.ndarray, buckets: int) -> tuple[np.ndarray, np.ndarray]:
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
    low, high = starts + blocks.argmin(axis=1), starts + blocks.argmax(axis=1)
    # Each run's two picks in time order, the runs in turn: sorted already, so that
    # repeats (a run's min and max at one sample, picks in the padding: the last) are
    # dropped without a sort.
    picks = np.column_stack([np.minimum(low, high), np.maximum(low, high)]).ravel()
    index = np.concatenate([[0], np.minimum(picks, n - 1), [n - 1]])
    index = index[np.concatenate([[True], np.diff(index) > 0])]
    return time[index], values[index]


def thin(values: np.ndarray, points: int) -> np.ndarray:
    """Every k-th row of values (N, ...) and the last, at most about `points` rows."""
    step = max(1, int(np.ceil(len(values) / points)))
    index = np.unique(np.append(np.arange(0, len(values), step), len(values) - 1))
    return values[index] if len(values) else values
