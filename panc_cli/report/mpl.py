"""How matplotlib draws a figure spec (`spec.FigureSpec`): style, axes, layout, series.

`render` draws any planned figure for the PDF and `panc plot`. Time series are thinned
for drawing only (`spec.envelope`, DRAW_BUCKETS; paths `spec.thin`, XY_POINTS); the
stored data never changes.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import NamedTuple

import matplotlib
import numpy as np
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import LogNorm
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.text import Text as MplText
from matplotlib.transforms import offset_copy

from panc_cli.report.spec import (
    TIME_LABEL,
    Dash,
    FigureSpec,
    Kind,
    Marker,
    Panel,
    Series,
    envelope,
    plain,
    thin,
)
from panc_cli.report.textcache import shared_text

DRAW_BUCKETS = 600  # a time series is drawn from at most this many (min, max) pairs
XY_POINTS = 4000  # a trajectory is drawn from at most this many points
FIG_SIZE = (8.0, 5.0)  # in, as `panc plot` draws it (the PDF sets its page's size)
# Layout, in inches: margins around the axes, gaps between them, the title and legend.
MARGIN_LEFT, MARGIN_RIGHT, MARGIN_BOTTOM = 0.8, 0.15, 0.5
GAP_WIDTH, GAP_HEIGHT = 0.85, 0.18
TITLE_Y = 0.08  # from the top edge to the top of the title
LEGEND_ROW = 0.22
LEGEND_COLUMNS = 5
# Panels with axes of their own: room under each for its tick labels, its x label, and
# over it for its title.
TICKS_HEIGHT, X_LABEL_HEIGHT, PANEL_TITLE_HEIGHT = 0.22, 0.2, 0.22
COLOUR_BAR_STRIP, COLOUR_BAR_WIDTH = 1.2, 0.15  # a colour bar's strip on the right, its bar
Y_LABEL_AT, X_LABEL_AT = 0.6, 0.32  # inches from the axes to the middle of a y, x label
LINE_STYLE = {Dash.SOLID: "-", Dash.DASHED: "--", Dash.DOTTED: ":", Dash.DASHDOT: "-."}
MARKER = {Marker.CIRCLE: "o", Marker.SQUARE: "s", Marker.DASH: "_"}
START_MARKER_SIZE = 6.0  # matplotlib's default, the size of a start's marker
ON_TOP, BELOW = 2.5, 1.0  # z orders: a reference over the lines (2), a zero line under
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


class _Shape(NamedTuple):
    """A figure of some (rows, cols) of axes, kept to be emptied and drawn again."""

    figure: Figure
    axes: np.ndarray  # (rows, cols) of Axes
    title: MplText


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


def _own_axes_figure(title: str, count: int, cols: int) -> tuple[Figure, np.ndarray]:
    """A new FIG_SIZE figure of `count` axes in rows of `cols`, each its own x axis; the
    places of the last row left over are hidden."""
    figure = Figure(figsize=FIG_SIZE)
    FigureCanvasAgg(figure)
    axes = figure.subplots(-(-count // cols), cols, squeeze=False)
    for ax in axes.ravel()[count:]:
        ax.set_visible(False)
    figure_title(figure, title)
    return figure, axes


def figure_title(figure: Figure, title: str) -> MplText:
    """The figure's title, TITLE_Y in below its top edge, as plain text (`plain`)."""
    below_top = offset_copy(figure.transFigure, fig=figure, y=-TITLE_Y, units="inches")
    return figure.suptitle(plain(title), x=0.5, y=1.0, va="top", transform=below_top)


def figure_legend(
    figure: Figure, handles: dict[str, Artist], columns: int = LEGEND_COLUMNS
) -> None:
    """One legend for the figure (label -> handle), in rows of `columns` under its title."""
    figure.legend(
        list(handles.values()),
        list(handles),
        loc="upper center",
        bbox_to_anchor=(0.5, 1.0),
        bbox_transform=offset_copy(
            figure.transFigure, fig=figure, y=-TITLE_Y - 0.25, units="inches"
        ),
        ncols=min(len(handles), columns),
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
        ax.set_title("")
        ax.set_visible(True)
        ax.xaxis.set_tick_params(labelbottom=ax.get_subplotspec().is_last_row())
        ax.set_aspect("auto", adjustable="box")
        ax.relim()
        ax.set_xlim(0.0, 1.0, auto=True)
        ax.set_ylim(0.0, 1.0, auto=True)


def _row_gap(grid: list[Axes]) -> float:
    """Inches between rows of axes: of one shared time axis, or room for what each has
    of its own under it (ticks, an x label) and over it (a title)."""
    first = grid[0]
    titles = PANEL_TITLE_HEIGHT if any(ax.get_title() for ax in grid) else 0.0
    if all(first.get_shared_x_axes().joined(first, ax) for ax in grid):
        return GAP_HEIGHT + titles
    gap = TICKS_HEIGHT + titles
    if any(ax.get_xlabel() for ax in grid):
        gap += X_LABEL_HEIGHT
    return gap


def place(figure: Figure, caption: float = 0.0, legend_columns: int = LEGEND_COLUMNS) -> None:
    """Lay the axes out with margins fixed in inches, for the figure's current size.

    caption: inches kept free under the axes; legend_columns: the legend's entries in a
    row, as `figure_legend` set them. The gap between rows is `_row_gap`'s; a
    colour bar (an axes outside the grid) is set in a strip on the right. Fixed margins
    are much faster than matplotlib's constrained layout, which would take most of the
    report's time.
    """
    width, height = figure.get_size_inches()
    grid = [ax for ax in figure.axes if ax.get_subplotspec() is not None]
    bars = [ax for ax in figure.axes if ax.get_subplotspec() is None]
    rows, cols = grid[0].get_subplotspec().get_gridspec().get_geometry()
    entries = len(figure.legends[0].legend_handles) if figure.legends else 0
    top = TITLE_Y + 0.3 + LEGEND_ROW * -(-entries // legend_columns)
    if grid[0].get_title():
        top += PANEL_TITLE_HEIGHT
    bottom = MARGIN_BOTTOM + caption
    right = MARGIN_RIGHT + (COLOUR_BAR_STRIP if bars else 0.0)
    row_gap = _row_gap(grid)
    axis_width = (width - MARGIN_LEFT - right - (cols - 1) * GAP_WIDTH) / cols
    axis_height = (height - top - bottom - (rows - 1) * row_gap) / rows
    figure.subplots_adjust(
        left=MARGIN_LEFT / width,
        right=1 - right / width,
        bottom=bottom / height,
        top=1 - top / height,
        wspace=GAP_WIDTH / axis_width,
        hspace=row_gap / axis_height,
    )
    for bar in bars:
        bar.set_position(
            [
                1 - (right - 0.25) / width,
                bottom / height,
                COLOUR_BAR_WIDTH / width,
                1 - (top + bottom) / height,
            ]
        )


def _style(series: Series) -> dict[str, object]:
    """matplotlib's keywords for a series' look and legend label."""
    style: dict[str, object] = {"color": series.colour}
    if series.label is not None:
        style["label"] = series.label.math
    if series.kind in (Kind.LINE, Kind.PATH, Kind.HLINE):
        style["linewidth"] = series.width
        if series.dash != Dash.SOLID:
            style["linestyle"] = LINE_STYLE[series.dash]
    if series.on_top:
        style["zorder"] = ON_TOP
    elif series.kind == Kind.HLINE:
        style["zorder"] = BELOW
    return style


def _draw(ax: Axes, series: Series, norm: LogNorm | None) -> Artist | None:
    """Draw one series on `ax`; returns the image of an IMAGE series, else None."""
    style = _style(series)
    if series.kind == Kind.LINE:
        time, shown = envelope(series.x, series.y, DRAW_BUCKETS)
        marker = "o" if len(shown) < 3 else None  # a case that stopped at once is a dot
        ax.plot(time, shown, marker=marker, markersize=3, **style)
    elif series.kind == Kind.PATH:
        path = thin(np.column_stack([series.x, series.y]), XY_POINTS)
        ax.plot(path[:, 0], path[:, 1], **style)
    elif series.kind == Kind.MARKER:
        ax.plot(
            series.x,
            series.y,
            MARKER[series.marker],
            markersize=series.size,
            markeredgewidth=series.width,
            **style,
        )
    elif series.kind == Kind.HLINE:
        ax.axhline(float(series.y), **style)
    elif series.kind == Kind.RANGE:
        ax.vlines(series.x, series.y[:, 0], series.y[:, 1], linewidth=series.width, **style)
    elif series.kind == Kind.BAND:
        ax.fill_between(
            series.x, series.y[:, 0], series.y[:, 1], alpha=series.alpha, linewidth=0, **style
        )
    elif series.kind == Kind.SCATTER:
        ax.scatter(
            series.x,
            series.y,
            s=series.size,
            alpha=series.alpha,
            linewidths=0,
            rasterized=True,
            **style,
        )
    elif series.kind == Kind.IMAGE:
        return ax.imshow(series.y, norm=norm, cmap="viridis", aspect="auto", origin="lower")
    return None


def _draw_panel(ax: Axes, panel: Panel, norm: LogNorm | None, y_label: bool) -> Artist | None:
    """Draw a panel's series, labels, ticks and ranges on `ax`; y_label: whether to set
    its y label (a row of panels of one y label sets it once, on the left)."""
    if y_label:
        ax.set_ylabel(panel.y_label.math)
    image = None
    for series in panel.series:
        image = _draw(ax, series, norm) or image
    if panel.title:
        ax.set_title(plain(panel.title), fontsize=8, pad=3)
    if panel.x_label is not None:
        ax.set_xlabel(panel.x_label.math)
    small = {"fontsize": 7} if image is not None else {}
    if panel.x_ticks:
        ax.set_xticks(range(len(panel.x_ticks)), [plain(t) for t in panel.x_ticks], **small)
    if panel.y_ticks:
        ax.set_yticks(range(len(panel.y_ticks)), [plain(t) for t in panel.y_ticks], **small)
    if image is not None:
        ax.grid(False)
    if panel.x_range is not None:
        ax.set_xlim(*panel.x_range)
    if panel.equal_aspect:
        ax.set_aspect("equal", adjustable="datalim")
    if panel.y_log:
        ax.set_yscale("log")
    if panel.y_range is not None:
        ax.set_ylim(*panel.y_range)
    if panel.note:
        # A legend of no entries is a note that matplotlib places where it hides least.
        ax.legend(handles=[], title=panel.note, loc="best", fontsize=8)
    return image


def _fix_labels(figure: Figure, ax: Axes) -> None:
    """The axis labels at fixed distances from the axes (Y_LABEL_AT, X_LABEL_AT): those of
    one column aligned, and placed without measuring the tick labels of every axis,
    which took a tenth of a report's time."""
    ax.yaxis.set_label_coords(
        0.0, 0.5, transform=offset_copy(ax.transAxes, fig=figure, x=-Y_LABEL_AT, units="inches")
    )
    ax.xaxis.set_label_coords(
        0.5, 0.0, transform=offset_copy(ax.transAxes, fig=figure, y=-X_LABEL_AT, units="inches")
    )


def _legend(figure: Figure, spec: FigureSpec, axes: np.ndarray) -> None:
    """One legend for the figure: the series' own lines, once per label, or the spec's."""
    handles: dict[str, Artist] = {}
    if spec.legend:
        for entry in spec.legend:
            handles[entry.label.math] = Line2D([], [], color=entry.colour, linewidth=3)
    else:
        for ax in axes.ravel():
            for handle, label in zip(*ax.get_legend_handles_labels()):
                handles.setdefault(label, handle)
    if handles:
        figure_legend(figure, handles, spec.legend_columns or LEGEND_COLUMNS)


def render(spec: FigureSpec) -> Figure:
    """The figure of `spec`, FIG_SIZE, laid out (`place`).

    A figure of shared time is drawn on the kept figure of its shape (`_new_figure`),
    good until the next one of that shape is drawn; any other on a figure of its own.
    """
    if spec.shared_time:
        figure, axes = _new_figure(spec.title, spec.rows, spec.cols)
        for ax in axes.ravel()[len(spec.panels) :]:
            ax.set_visible(False)
    else:
        figure, axes = _own_axes_figure(spec.title, len(spec.panels), spec.cols)
    scale = spec.colour_scale
    norm = LogNorm(scale.low, scale.high) if scale is not None else None
    flat = axes.ravel()
    image = None
    for n, (ax, panel) in enumerate(zip(flat, spec.panels)):
        # One y label a row when the panels of the row share it, so none runs into the next.
        left = spec.panels[n - 1] if n % spec.cols else None
        y_label = spec.shared_time or left is None or left.y_label != panel.y_label
        image = _draw_panel(ax, panel, norm, y_label) or image
        if not spec.shared_time and spec.cols > 1 and not panel.x_ticks:
            ax.locator_params(axis="x", nbins=4)  # an axis of its own, half as wide or less
    if spec.shared_time:
        for ax in axes[-1]:
            ax.set_xlabel(TIME_LABEL)
        if len(spec.panels) % spec.cols:  # the row above the hidden places shows its time
            for ax in axes[-2, len(spec.panels) % spec.cols :]:
                ax.set_xlabel(TIME_LABEL)
                ax.xaxis.set_tick_params(labelbottom=True)
    _legend(figure, spec, axes)
    shown = flat[: len(spec.panels)]
    for ax in shown:
        _fix_labels(figure, ax)
    if image is not None and scale is not None:
        figure.colorbar(image, cax=figure.add_axes((0, 0, 1, 1)), label=scale.label.math)
    place(figure, legend_columns=spec.legend_columns or LEGEND_COLUMNS)
    return figure
