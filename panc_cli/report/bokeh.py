"""How Bokeh draws a figure spec (`spec.FigureSpec`) for the HTML page.

A figure is one Bokeh document whose roots are its panels (`render`): BokehJS, written
into the page (`bokeh_js`), draws each panel in its own place of the page's grid, so
that the page reflows them (panels stacked on a narrow screen). Panels of one time axis
share one x range: zooming or panning one moves all. The pointer's place is read into
the figure's readout line (`READ_SCRIPT`): the time and every shown series' value
there. The page's legend buttons hide and show the series tagged with their entry
(`legend_tag`).

The documents are written as BokehJS reads them (Bokeh's JSON protocol, the version of
the installed `bokeh` package, whose BokehJS the page carries), directly: Bokeh's
Python models take about 0.1 s a panel to make and serialize, some 15 s for the paper
run's 168 panels, where this takes a fraction of a second.

Lines are thinned for drawing (`spec.envelope`): the minimum and maximum of each of
BUCKETS equal runs of samples are kept, so that a series of up to 2 x BUCKETS recorded
samples is drawn as recorded, and a longer one keeps every run's extremes, several
runs to each pixel column of a panel as wide as the page's: zooming in by a few times
still shows each column's extremes. Data go to the page as float32.
"""

from __future__ import annotations

import base64
import gzip
from importlib.metadata import version
from importlib.resources import files
from typing import Any, NamedTuple

import numpy as np

from panc_cli.report.spec import (
    TIME_LABEL,
    FigureSpec,
    Kind,
    Marker,
    Panel,
    Series,
    envelope,
    fit_range,
    thin,
)

BUCKETS = 2000  # a time series is drawn from at most this many (min, max) pairs
PATH_POINTS = 4000  # a path in the plane from at most this many points
# Panel heights in CSS pixels by the rows of panels of a figure; more rows: the last.
PANEL_HEIGHT = (360, 230, 190, 170)
MIN_WIDTH = 240  # CSS pixels: the narrowest a panel is drawn
POINT = 96 / 72  # CSS pixels per point: the spec's widths and sizes are in points
SCATTER_SIZE = 3.0  # CSS pixels: a scatter's markers
GZIP_LEVEL = 1  # BokehJS reads arrays gzipped; float data gains little from more
LABEL_FONT, TICK_FONT, TITLE_FONT = "11px", "10px", "12px"
# Viridis, as matplotlib's `viridis` (the PDF's), in 16 steps BokehJS interpolates.
VIRIDIS = (
    "#440154", "#481a6c", "#472f7d", "#414487", "#39568c", "#31688e", "#2a788e", "#23888e",
    "#1f988b", "#22a884", "#35b779", "#54c568", "#7ad151", "#a5db36", "#d2e21b", "#fde725",
)  # fmt: skip


def legend_tag(fig_id: str, entry: int) -> str:
    """The tag of the series of legend entry `entry` of figure `fig_id`."""
    return f"{fig_id}/{entry}"


def bokeh_js() -> str:
    """BokehJS, as the installed `bokeh` package ships it (one file, minified)."""
    return (files("bokeh") / "server" / "static" / "js" / "bokeh.min.js").read_text("utf-8")


class DrawnFigure(NamedTuple):
    """A figure as Bokeh document JSON: `doc`, the ids of its roots (one a panel) and
    each panel's height in CSS pixels."""

    doc: dict[str, Any]
    roots: list[str]
    height: int


class _Models:
    """Makes the models of one document, ids `<prefix>-<n>` in order of making."""

    def __init__(self, prefix: str) -> None:
        self.prefix = prefix
        self.made = 0
        self.mapper: dict[str, Any] | None = None  # the colour mapper, once made

    def __call__(self, model: str, /, **attributes: Any) -> dict[str, Any]:
        """A definition of a `model` with `attributes` (the others: BokehJS's defaults)."""
        self.made += 1
        made: dict[str, Any] = {
            "type": "object",
            "name": model,
            "id": f"{self.prefix}-{self.made}",
        }
        if attributes:
            made["attributes"] = attributes
        return made


def _ref(model: dict[str, Any]) -> dict[str, str]:
    """A reference to a model defined before it in the document."""
    return {"id": model["id"]}


def _value(value: Any) -> dict[str, Any]:
    return {"type": "value", "value": value}


def _field(name: str) -> dict[str, str]:
    return {"type": "field", "field": name}


def _map(mapping: dict[Any, Any]) -> dict[str, Any]:
    return {"type": "map", "entries": [[k, v] for k, v in mapping.items()]}


def _array(values: Any) -> dict[str, Any]:
    """An array as float32, gzipped and base64-encoded, as BokehJS reads it."""
    array = np.ascontiguousarray(values, dtype=np.float32)
    data = gzip.compress(array.tobytes(), compresslevel=GZIP_LEVEL, mtime=1)
    return {
        "type": "ndarray",
        "array": {"type": "bytes", "data": base64.b64encode(data).decode("ascii")},
        "shape": list(array.shape),
        "dtype": "float32",
        "order": "little",
    }


def _source(models: _Models, columns: dict[str, Any]) -> dict[str, Any]:
    return models("ColumnDataSource", data=_map({k: _array(v) for k, v in columns.items()}))


def _xy(series: Series) -> dict[str, np.ndarray]:
    """x, y of a line, a path, markers as drawn: thinned."""
    if series.kind == Kind.LINE:
        x, y = envelope(series.x, series.y, BUCKETS)
        return {"x": x, "y": y}
    if series.kind == Kind.PATH:
        path = thin(np.column_stack([series.x, series.y]), PATH_POINTS)
        return {"x": path[:, 0], "y": path[:, 1]}
    return {"x": series.x, "y": series.y}


def _time_extent(panel: Panel) -> tuple[float, float]:
    """The first and last time of a panel's time series."""
    times = [s.x for s in panel.series if s.kind in (Kind.LINE, Kind.BAND) and len(s.x)]
    if not times:
        return 0.0, 1.0
    low, high = min(float(t[0]) for t in times), max(float(t[-1]) for t in times)
    return (low, high) if high > low else (low - 0.5, high + 0.5)


def _y_extent(panel: Panel) -> tuple[float, float]:
    """The y range first shown of a time-series panel: the spec's, else its data's."""
    if panel.y_range is not None:
        return panel.y_range
    return fit_range(np.concatenate([np.ravel(s.y) for s in panel.series])) or (-1.0, 1.0)


def _glyph(
    models: _Models, series: Series, extent: tuple[float, float], spec: FigureSpec
) -> tuple[str, dict[str, Any], dict[str, Any]]:
    """(glyph name, its attributes, its source's columns) of one series."""
    line = {
        "line_color": series.colour,
        "line_width": series.width * POINT,
        "line_dash": series.dash.value,  # the spec's names are Bokeh's
    }
    if series.kind == Kind.HLINE:
        columns = {"x": np.array(extent), "y": np.full(2, float(series.y))}
        return "Line", {"x": _field("x"), "y": _field("y"), **line}, columns
    if series.kind in (Kind.LINE, Kind.PATH):
        return "Line", {"x": _field("x"), "y": _field("y"), **line}, _xy(series)
    if series.kind in (Kind.MARKER, Kind.SCATTER):
        marker = series.kind == Kind.MARKER
        attributes = {
            "x": _field("x"),
            "y": _field("y"),
            "marker": _value(series.marker.value if marker else Marker.CIRCLE.value),
            "size": _value(series.size * POINT if marker else SCATTER_SIZE),
            "line_color": _value(series.colour),
            "line_width": _value(series.width if marker else 0.0),
            "fill_color": _value(series.colour),
            "fill_alpha": _value(series.alpha),
            "line_alpha": _value(series.alpha),
        }
        return "Scatter", attributes, _xy(series)
    if series.kind == Kind.RANGE:
        attributes = {
            "x0": _field("x"),
            "y0": _field("y0"),
            "x1": _field("x"),
            "y1": _field("y1"),
            "line_color": _value(series.colour),
            "line_width": _value(series.width * POINT),
        }
        return "Segment", attributes, {"x": series.x, "y0": series.y[:, 0], "y1": series.y[:, 1]}
    if series.kind == Kind.BAND:
        attributes = {
            "x": _field("x"),
            "y1": _field("y1"),
            "y2": _field("y2"),
            "fill_color": _value(series.colour),
            "fill_alpha": _value(series.alpha),
        }
        return "VArea", attributes, {"x": series.x, "y1": series.y[:, 0], "y2": series.y[:, 1]}
    rows, cols = series.y.shape
    attributes = {
        "image": _field("image"),
        "x": _value(-0.5),
        "y": _value(-0.5),
        "dw": _value(cols),
        "dh": _value(rows),
        "color_mapper": _colour_mapper(models, spec),
    }
    return "Image", attributes, {}


def _colour_mapper(models: _Models, spec: FigureSpec) -> dict[str, Any]:
    """The figure's logarithmic colour mapper, made once and referred to after."""
    scale = spec.colour_scale
    low, high = (scale.low, scale.high) if scale is not None else (1.0, 10.0)
    if models.mapper is None:
        models.mapper = models(
            "LogColorMapper",
            palette=list(VIRIDIS),
            low=low,
            high=high,
            nan_color="rgba(0,0,0,0)",
        )
        return models.mapper
    return _ref(models.mapper)


def _axis(models: _Models, label: str, log: bool, ticks: tuple[str, ...]) -> dict[str, Any]:
    """An axis labelled `label`: logarithmic, or with category ticks at 0, 1, ..."""
    if ticks:
        ticker = models("FixedTicker", ticks=list(range(len(ticks))))
    else:
        ticker = models("LogTicker" if log else "BasicTicker")
    attributes: dict[str, Any] = {
        "ticker": ticker,
        "formatter": models("LogTickFormatter" if log else "BasicTickFormatter"),
        "axis_label": label,
        "axis_label_text_font_size": LABEL_FONT,
        "axis_label_text_font_style": "normal",
        "major_label_text_font_size": TICK_FONT,
    }
    if ticks:
        attributes["major_label_overrides"] = _map(dict(enumerate(ticks)))
    return models("LogAxis" if log else "LinearAxis", **attributes)


def _tools(models: _Models, time: bool) -> dict[str, Any]:
    """The toolbar: pan, box zoom, Ctrl + wheel zoom (in time only, for a time axis) and
    reset."""
    wheel = models(
        "WheelZoomTool",
        dimensions="width" if time else "both",
        modifiers=_map({"ctrl": True}),
    )
    tools = [models("PanTool"), models("BoxZoomTool"), wheel, models("ResetTool")]
    return models("Toolbar", tools=tools, active_scroll=_ref(wheel), autohide=True)


# What a panel's pointer reads, into the figure's readout line (`readout_id`): with a
# time axis, the time and each shown series' drawn sample nearest to it; else x and y.
# (Bokeh's hover tool keeps a tooltip per series that follows every scroll of the page:
# hundreds of them made the page slow to draw and to scroll.)
READ_SCRIPT = """
const plot = cb_obj.origin, x = cb_obj.x;
const out = document.getElementById(readout);
if (out === null || x === undefined) return;
if (!time) {
  const y = cb_obj.y.toPrecision(5);
  out.textContent = x_label + " " + x.toPrecision(5) + ", " + y_label + " " + y;
  return;
}
const parts = ["t = " + x.toPrecision(6) + " s"];
for (const r of plot.renderers) {
  const xs = r.data_source.data.x, ys = r.data_source.data.y;
  if (!r.visible || !r.name || !xs || xs.length === 0) continue;
  if (x < xs[0] || x > xs[xs.length - 1]) continue;
  let lo = 0, hi = xs.length - 1;
  while (hi - lo > 1) { const mid = (lo + hi) >> 1; if (xs[mid] <= x) lo = mid; else hi = mid; }
  const k = x - xs[lo] <= xs[hi] - x ? lo : hi;
  parts.push(r.name + ": " + y_label + " = " + ys[k].toPrecision(4));
}
out.textContent = parts.join("; ");
"""


def readout_id(fig_id: str) -> str:
    """The id of the page's element where a figure's pointer readings are written."""
    return f"{fig_id}-readout"


def _reader(models: _Models, fig_id: str, panel: Panel, time: bool) -> dict[str, Any]:
    """The callback of a panel's pointer moves (READ_SCRIPT)."""
    args = {
        "readout": readout_id(fig_id),
        "time": time,
        "x_label": panel.x_label.text if panel.x_label else "x",
        "y_label": panel.y_label.text,
    }
    return models("CustomJS", code=READ_SCRIPT, args=_map(args))


def _entry_of(spec: FigureSpec) -> dict[str, int]:
    """Legend label text (for a legend of the spec's own, colour) -> the entry's index."""
    if spec.legend:
        return {entry.colour: n for n, entry in enumerate(spec.legend)}
    return {entry.label.text: n for n, entry in enumerate(spec.legend_entries())}


def _ranges(
    models: _Models,
    panel: Panel,
    extent: tuple[float, float] | None,
    shared_x: dict[str, Any] | None,
) -> tuple[dict[str, Any], dict[str, Any]]:
    """A panel's x and y ranges: on a time axis (`extent`, its first and last time;
    None: not one), the figure's one x range (`shared_x`, None for the first panel) and
    the y range first shown; of a heat map, its cells'; else the spec's x range or the
    data's."""
    image = next((s for s in panel.series if s.kind == Kind.IMAGE), None)
    if image is not None:
        rows, cols = image.y.shape
        x = models("Range1d", start=-0.5, end=cols - 0.5)
        return x, models("Range1d", start=-0.5, end=rows - 0.5)
    if extent is not None:
        start, end = extent
        x = _ref(shared_x) if shared_x is not None else models("Range1d", start=start, end=end)
        low, high = _y_extent(panel)
        return x, models("Range1d", start=low, end=high)
    if panel.x_range is not None:
        x = models("Range1d", start=panel.x_range[0], end=panel.x_range[1])
    else:
        x = models("DataRange1d")
    return x, models("DataRange1d")


def _renderer(
    models: _Models, series: Series, spec: FigureSpec, extent: tuple[float, float], tags: list
) -> dict[str, Any]:
    """The glyph renderer of one series, named by its legend label (the readout's)."""
    name, glyph, columns = _glyph(models, series, extent, spec)
    if series.kind == Kind.IMAGE:
        source = models("ColumnDataSource", data=_map({"image": [_array(series.y)]}))
    else:
        source = _source(models, columns)
    return models(
        "GlyphRenderer",
        name=series.label.text if series.label is not None else "",
        tags=tags,
        data_source=source,
        glyph=models(name, **glyph),
    )


def render(spec: FigureSpec, fig_id: str) -> DrawnFigure:
    """The Bokeh document of `spec`, its roots its panels in order; model ids
    `<fig_id>-<n>`, so that the page is the same whoever draws it."""
    models = _Models(fig_id)
    entry_of = _entry_of(spec)
    time = spec.shared_time
    height = PANEL_HEIGHT[min(spec.rows, len(PANEL_HEIGHT)) - 1]
    shared_x: dict[str, Any] | None = None
    roots = []
    for panel in spec.panels:
        extent = _time_extent(panel)
        x_range, y_range = _ranges(models, panel, extent if time else None, shared_x)
        if time:
            shared_x = shared_x or x_range
        renderers = []
        # References last: drawn over the cases' lines.
        for series in sorted(panel.series, key=lambda s: s.on_top):
            key = series.colour if spec.legend else (series.label.text if series.label else None)
            tags = [legend_tag(fig_id, entry_of[key])] if key in entry_of else []
            renderers.append(_renderer(models, series, spec, extent, tags))
        x_label = TIME_LABEL if time else (panel.x_label.text if panel.x_label else "")
        x_axis = _axis(models, x_label, False, panel.x_ticks)
        y_axis = _axis(models, panel.y_label.text, panel.y_log, panel.y_ticks)
        attributes: dict[str, Any] = {
            "height": height,
            "sizing_mode": "stretch_width",
            "min_width": MIN_WIDTH,
            "x_range": x_range,
            "y_range": y_range,
            "x_scale": models("LinearScale"),
            "y_scale": models("LogScale" if panel.y_log else "LinearScale"),
            # a panel's note (what its range leaves out) where a title would be
            "title": models(
                "Title",
                text=panel.title or panel.note,
                text_font_size=TITLE_FONT,
                text_font_style="bold" if panel.title else "italic",
            ),
            "renderers": renderers,
            "toolbar": _tools(models, time),
            "js_event_callbacks": _map({"mousemove": [_reader(models, fig_id, panel, time)]}),
            "toolbar_location": "right",
            "match_aspect": panel.equal_aspect,
            "left": [y_axis],
            "below": [x_axis],
            "center": [
                models("Grid", dimension=0, ticker=_ref(x_axis["attributes"]["ticker"])),
                models("Grid", dimension=1, ticker=_ref(y_axis["attributes"]["ticker"])),
            ],
        }
        if models.mapper is not None and any(s.kind == Kind.IMAGE for s in panel.series):
            scale = spec.colour_scale
            attributes["right"] = [
                models(
                    "ColorBar",
                    color_mapper=_ref(models.mapper),
                    title=scale.label.text if scale is not None else "",
                    title_text_font_size=TICK_FONT,
                )
            ]
        roots.append(models("Plot", **attributes))
    doc = {"version": version("bokeh"), "title": "", "roots": roots}
    return DrawnFigure(doc, [root["id"] for root in roots], height)
