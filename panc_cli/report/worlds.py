"""The report of a study over all its worlds, from the study table (docs/results.md).

What was swept and drawn (the definition), per sweep point and case the spread of a few
metrics over the worlds, the share of worlds that end `ok` and within WITHIN of the
reference, the tail error against each drawn parameter, a heat map when two parameters
are swept, and the worst worlds with the command that runs one of them again. Read from
`Run.study_table()` only: one row per case, no signal; the command from the run's root
attributes (the experiment file's path and every `--set` it was run with).
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import partial
from typing import Any, NamedTuple

import numpy as np

from panc_cli.api import QueryError, Run, run_selection, run_sets
from panc_cli.claims import ClaimSummary
from panc_cli.laws import LAW, LAWS
from panc_cli.metrics import METRIC_UNITS, e_pos
from panc_cli.report.figures import PlannedFigure
from panc_cli.report.spec import (
    ColourScale,
    FigureSpec,
    Kind,
    LegendEntry,
    Marker,
    Panel,
    Series,
    Text,
)
from panc_cli.signals import SIGNALS
from panc_cli.status import Status
from panc_cli.store import ResultsFile, recorded_experiment_path, run_command
from panc_cli.study.world import point_id, split_world_case_id, world_case_id
from panc_cli.vocabulary import knc_variant

GROUP = "study.worlds"  # the group of the study's figures (no case id has a dot)
TAIL = "rms_e_pos_tail"  # the tail position error, m
WITHIN = 0.02  # m: a world "within" ends with its tail position error at most this
WORST = 10  # worlds in the table of the worst
SHARE_HEAD = ("point", "case", "worlds", "ok", f"ok, ≤ {WITHIN:g} m")  # of `share_rows`
# The metrics whose spread over the worlds is drawn, and what they are in words.
SPREAD = (
    (TAIL, "tail position error (RMS)"),
    ("mean_e_c_tail_1", "mean e_c,1 over the tail"),
    ("mean_e_c_tail_2", "mean e_c,2 over the tail"),
    ("effort", "control effort (the integral of the squared torques)"),
    ("tv_tau_1", "chattering index of torque 1 (total variation per second)"),
    ("tv_tau_2", "chattering index of torque 2 (total variation per second)"),
)
QUANTILES = (0.05, 0.25, 0.5, 0.75, 0.95)
SCATTER_AXES = 12  # drawn parameters shown at most, in the definition's order
LOG_RANGE = 50.0  # a positive metric spread over more than this ratio is drawn on a log scale
BAND_TIMES = 2000  # a band over the worlds is read at about this many times at most
BAND_QUANTILES = (0.05, 0.5, 0.95)
BAND_ALPHA = 0.25


class Band(NamedTuple):
    """e_pos over the worlds of one experiment case: time (T,) s and the BAND_QUANTILES
    of e_pos (3, T) m, over the worlds recorded at those times; worlds: how many."""

    time: np.ndarray
    quantiles: np.ndarray
    worlds: int


@dataclass(frozen=True)
class Study:
    """A study's table and definition, as the report reads them.

    table: column -> (rows,) values (`Run.study_table`); cases: the experiment's case ids
    in table order; points: each sweep point's values by key path; swept, drawn: the
    table's scalar columns of the swept and of the drawn key paths; attrs: the run's
    root attributes, which say how it was run (`rerun_command`).
    """

    run_id: str
    definition: dict[str, Any]
    table: dict[str, np.ndarray]
    cases: list[str]
    points: list[dict[str, Any]]
    swept: list[str]
    drawn: list[str]
    attrs: Mapping[str, Any]
    # Per sweep point and claim, k / N worlds (docs/claims.md); None for a table that an
    # older panc wrote, without claim quantities.
    claims: list[ClaimSummary] | None = None
    # Per experiment case: the position error over time across the worlds (`load_bands`).
    bands: Mapping[str, Band] = field(default_factory=dict)

    @property
    def worlds(self) -> np.ndarray:
        """(rows,) the world id of each row (`p0.s017`)."""
        return self.table["world"]

    def rows(self, case: str, point: int) -> np.ndarray:
        """(rows,) bool: the rows of `case` at sweep point `point`."""
        return (self.table["case"] == case) & (self.table["point"] == point)


def _columns_of(paths: Sequence[str], columns: Sequence[str]) -> list[str]:
    """The table's scalar columns of each key path (`robot.q0` -> `robot.q0[0]`, ...)."""
    return [
        c for path in paths for c in columns if c == path or c.startswith((f"{path}[", f"{path}."))
    ]


def load_study(run: Run) -> Study | None:
    """The study of a study run; None for a run still being written, which has no study
    table with its definition yet."""
    table = run.study_table()
    try:
        definition = run.study_definition()
    except QueryError:
        return None
    columns = list(table)
    try:
        claims = run.claims()
    except QueryError:  # no claim quantities in the table
        claims = None
    return Study(
        run.id,
        definition,
        table,
        list(dict.fromkeys(table["case"].tolist())),
        definition["points"],
        _columns_of(list(definition.get("sweep") or {}), columns),
        _columns_of(list(definition.get("vary") or {}), columns),
        run.attrs,
        claims,  # type: ignore[arg-type]
        load_bands(run),
    )


def load_bands(run: Run) -> dict[str, Band]:
    """Per experiment case whose worlds kept `e`: e_pos (docs/results.md) over time across
    its worlds, read at about BAND_TIMES times at most (every k-th recorded row), from
    the worlds of the time grid that most of them were recorded on (a swept dt or
    duration records others on grids of their own)."""
    rows: dict[str, dict[bytes, tuple[np.ndarray, list[np.ndarray]]]] = {}
    with ResultsFile(run.path) as results:
        for ids, time, values in results.across("e", BAND_TIMES):
            key = time.tobytes()
            for case_id, e in zip(ids, values):
                if case_id is None:
                    continue
                case, _ = split_world_case_id(case_id)
                found = rows.setdefault(case, {}).setdefault(key, (time, []))
                found[1].append(e_pos({"e": e}))
    bands = {}
    for case, grids in rows.items():
        time, worlds = max(grids.values(), key=lambda grid: len(grid[1]))
        quantiles = np.nanquantile(np.array(worlds), BAND_QUANTILES, axis=0)
        bands[case] = Band(time, quantiles, len(worlds))
    return bands


def rerun_command(attrs: Mapping[str, Any], world: str, cases: Sequence[str]) -> str:
    """The command that runs world `world` of a study again alone, with every signal (the
    same draws: docs/studies.md), from its run's root attributes `attrs`: the experiment
    file as `panc run` was given it, every `--set` it was run with (`study.samples`
    among them, which sets how the world ids are padded) and the store of every signal
    last. A run of every case gives the glob of the world's cases (`'*.p0.s3'`); a run of
    some (`--only`), each of `cases` (the experiment's case ids) in that world."""
    every = "study.store=[" + ", ".join(s.name for s in SIGNALS) + "]"
    globs = [world_case_id(case, world) for case in cases] if run_selection(attrs) else []
    return run_command(
        recorded_experiment_path(attrs),
        globs or [world_case_id("*", world)],
        [*run_sets(attrs), every],
    )


def _short(value: Any, digits: int | None = 4) -> str:
    """A parameter's value in few characters: numbers to `digits` significant digits, or
    exactly (Python's shortest repr) for None."""
    if isinstance(value, float):
        return repr(value) if digits is None else f"{value:.{digits}g}"
    if isinstance(value, list):
        return "[" + ", ".join(_short(v, digits) for v in value) + "]"
    return json.dumps(value) if not isinstance(value, str) else value


def value_labels(values: Sequence[Any]) -> list[str]:
    """`_short` labels of a sweep's values: to 4 digits, or exact where two different
    values would read the same (22.96 and 22.9644, not 22.96 twice)."""
    labels = [_short(value) for value in values]
    if len(set(labels)) < len({json.dumps(value) for value in values}):
        return [_short(value, None) for value in values]
    return labels


def _cell(column: np.ndarray, row: int) -> Any:
    """One value of a table column as Python's str, float, int or bool."""
    return column[row : row + 1].tolist()[0]


def point_label(study: Study, point: int) -> str:
    """`p1: controllers.tnc.Ks = [30, 12]`: the point and its swept values."""
    values = study.points[point] if point < len(study.points) else {}
    sweep = study.definition["sweep"]
    said = "; ".join(
        f"{path} = {value_labels(sweep[path])[sweep[path].index(v)]}" for path, v in values.items()
    )
    return f"{point_id(point)}: {said}" if said else point_id(point)


def definition_rows(study: Study) -> list[tuple[str, str, str]]:
    """(what, key path, values) rows: each swept path, each drawn one, then the sizes."""
    rows = [
        ("swept", path, f"[{', '.join(value_labels(values))}]")
        for path, values in study.definition["sweep"].items()
    ]
    rows += [("drawn", path, _short(how)) for path, how in study.definition["vary"].items()]
    samples = int(study.definition["samples"])
    worlds = len(study.points) * samples
    rows += [
        ("worlds", "", f"{len(study.points)} sweep points × {samples} samples = {worlds}"),
        ("cases", "", f"{len(study.cases)} a world: {', '.join(study.cases)}"),
        ("seed", "", str(study.definition["seed"])),
        ("signals kept", "", ", ".join(study.definition.get("store") or []) or "none"),
    ]
    return rows


def share_rows(study: Study) -> list[tuple[str, str, str, str, str]]:
    """(point, case, worlds, share ok, share ok within WITHIN) per sweep point and case."""
    rows = []
    status, tail = study.table["status"], study.table[TAIL]
    for point in range(len(study.points)):
        for case in study.cases:
            rows_here = study.rows(case, point)
            count = int(rows_here.sum())
            ok = rows_here & (status == Status.OK)
            within = ok & (tail <= WITHIN)
            rows.append(
                (
                    point_id(point),
                    case,
                    str(count),
                    _share(ok.sum(), count),
                    _share(within.sum(), count),
                )
            )
    return rows


def _share(part: int, whole: int) -> str:
    return f"{part / whole:.0%} ({part})" if whole else "–"


@dataclass(frozen=True)
class WorstWorld:
    """One of the worst worlds: its id, its worst case, and how to run it again."""

    world: str
    case: str
    tail: float  # m, the worst case's tail position error (NaN: no metric)
    not_ok: int  # cases of the world that did not end ok
    values: str  # the world's drawn values, `path = value; ...`
    command: str


def worst_worlds(study: Study, count: int = WORST) -> list[WorstWorld]:
    """The `count` worlds whose worst case has the largest tail position error, those with
    cases that did not end ok first, each with the command that runs it again."""
    worlds = study.worlds
    tail = np.where(np.isnan(study.table[TAIL]), np.inf, study.table[TAIL])
    found = []
    for world in dict.fromkeys(worlds.tolist()):
        rows = np.flatnonzero(worlds == world)
        worst = rows[np.argmax(tail[rows])]
        not_ok = int(np.sum(study.table["status"][rows] != Status.OK))
        found.append((not_ok, float(tail[worst]), world, worst))
    found.sort(key=lambda f: (-f[0], -f[1]))
    picked = []
    for not_ok, _, world, row in found[:count]:
        values = "; ".join(f"{c} = {_short(_cell(study.table[c], row))}" for c in study.drawn)
        picked.append(
            WorstWorld(
                world, str(study.table["case"][row]), float(study.table[TAIL][row]), not_ok,
                values, rerun_command(study.attrs, world, study.cases),
            )
        )  # fmt: skip
    return picked


def _groups(study: Study) -> list[tuple[str, list[str]]]:
    """(title, cases) of each (scenario, KNC) group of the study's cases, in case order."""
    found: dict[tuple[str, bool], list[str]] = {}
    first = {case: int(np.argmax(study.table["case"] == case)) for case in study.cases}
    for case in study.cases:
        row = first[case]
        key = (str(study.table["scenario"][row]), bool(study.table["knc_neural"][row]))
        found.setdefault(key, []).append(case)
    return [(f"{s}, KNC {knc_variant(n)}", cases) for (s, n), cases in found.items()]


def _torque(study: Study, case: str) -> str:
    return str(study.table["torque"][np.argmax(study.table["case"] == case)])


def _cols(count: int) -> int:
    """Panels a row for `count` panels: one, two up to four, else three."""
    return 1 if count == 1 else 2 if count <= 4 else 3


def _legend(torques: Sequence[str]) -> tuple[LegendEntry, ...]:
    """A legend of the controls' colours."""
    return tuple(LegendEntry(Text.plain(LAW[t].title), LAW[t].colour, width=3.0) for t in torques)


def _spread_spec(study: Study, metric: str, words: str) -> FigureSpec:
    """Per (scenario, KNC) group a panel; per sweep point and case, the metric's quantiles
    over the worlds: 5-95 % thin, 25-75 % thick, the median a tick."""
    groups = _groups(study)
    values = study.table[metric]
    finite = values[np.isfinite(values)]
    log = bool(len(finite)) and finite.min() > 0 and finite.max() > LOG_RANGE * finite.min()
    points = len(study.points)
    torques = []
    panels = []
    for title, cases in groups:
        series = []
        for k, case in enumerate(cases):
            torque = _torque(study, case)
            torques.append(torque)
            x, q = [], []
            for point in range(points):
                here = values[study.rows(case, point)]
                here = here[np.isfinite(here)]
                if len(here):
                    x.append(point + (k + 1) / (len(cases) + 1) - 0.5)
                    q.append(np.quantile(here, QUANTILES))
            if not q:
                continue
            at, quantiles = np.array(x), np.array(q)
            colour = LAW[torque].colour
            series += [
                Series(Kind.RANGE, at, quantiles[:, [0, 4]], colour, width=0.8),
                Series(Kind.RANGE, at, quantiles[:, [1, 3]], colour, width=3.0),
                Series(
                    Kind.MARKER,
                    at,
                    quantiles[:, 2],
                    "black",
                    marker=Marker.DASH,
                    size=5.0,
                    width=1.2,
                ),
            ]
        panels.append(
            Panel(
                tuple(series),
                Text.plain(f"{metric} ({METRIC_UNITS[metric]})"),
                x_label=Text.plain("sweep point"),
                title=title,
                x_range=(-0.6, points - 0.4),
                y_log=log,
                x_ticks=tuple(point_id(p) for p in range(points)),
            )
        )
    return FigureSpec(
        f"{words[0].upper()}{words[1:]} over the worlds: {study.run_id}",
        tuple(panels),
        cols=_cols(len(panels)),
        shared_time=False,
        legend=_legend(list(dict.fromkeys(torques))),
    )


def _scatter_spec(study: Study) -> FigureSpec:
    """The tail position error of every case against each drawn parameter, by control; a
    parameter of text or booleans (`choice: [diagonal, grid]`) as its sorted categories."""
    columns = study.drawn[:SCATTER_AXES]
    tail = study.table[TAIL]
    torques = [law.name for law in LAWS if np.any(study.table["torque"] == law.name)]
    positive = tail[np.isfinite(tail) & (tail > 0)]
    log = bool(len(positive)) and positive.max() > LOG_RANGE * positive.min()
    panels = []
    for column in columns:
        values = study.table[column]
        ticks: tuple[str, ...] = ()
        x_range = None
        if values.dtype.kind in "Ob":
            text = [_short(value) for value in values.tolist()]
            categories, values = np.unique(np.array(text, dtype=object), return_inverse=True)
            ticks = tuple(categories.tolist())
            x_range = (-0.5, len(categories) - 0.5)
        series = []
        for torque in torques:
            rows = (study.table["torque"] == torque) & np.isfinite(tail)
            colour = LAW[torque].colour
            series.append(
                Series(Kind.SCATTER, values[rows].astype(float), tail[rows], colour, alpha=0.5)
            )
        panels.append(
            Panel(
                tuple(series),
                Text.plain(f"{TAIL} (m)"),
                x_label=Text.plain(column),
                x_range=x_range,
                y_log=log,
                x_ticks=ticks,
            )
        )
    return FigureSpec(
        f"Tail position error against the drawn parameters: {study.run_id}",
        tuple(panels),
        cols=_cols(len(panels)),
        shared_time=False,
        legend=_legend(torques),
    )


def _band_spec(study: Study) -> FigureSpec:
    """Per (scenario, KNC) group a panel; per case, e_pos over time across its worlds:
    the 5-95 % band and the median line, in its control's colour."""
    panels = []
    torques = []
    for title, cases in _groups(study):
        series = []
        for case in cases:
            band = study.bands.get(case)
            if band is None:
                continue
            torque = _torque(study, case)
            torques.append(torque)
            colour = LAW[torque].colour
            low, median, high = band.quantiles
            series += [
                Series(
                    Kind.BAND, band.time, np.column_stack([low, high]), colour, alpha=BAND_ALPHA
                ),
                Series(Kind.LINE, band.time, median, colour),
            ]
        if series:
            panels.append(Panel(tuple(series), Text(r"$e_{pos}$ (m)", "e_pos (m)"), title=title))
    return FigureSpec(
        f"Position error over the worlds: {study.run_id}",
        tuple(panels),
        cols=min(len(panels), 2) or 1,
        legend=_legend(list(dict.fromkeys(torques))),
    )


def _heat_map_spec(study: Study) -> FigureSpec:
    """With two swept key paths: the median tail position error over the worlds of each
    pair of their values, a panel per case, on one logarithmic colour scale."""
    first, second = list(study.definition["sweep"])
    rows_of = value_labels(study.definition["sweep"][first])
    cols_of = value_labels(study.definition["sweep"][second])
    tail = study.table[TAIL]
    grids = []
    for case in study.cases:
        grid = np.full((len(rows_of), len(cols_of)), np.nan)
        for point in range(len(study.points)):
            # the points are the sweep's full factorial, its first path slowest
            i, j = divmod(point, len(cols_of))
            here = tail[study.rows(case, point)]
            here = here[np.isfinite(here)]
            grid[i, j] = np.median(here) if len(here) else np.nan
        grids.append(grid)
    finite = np.concatenate([g[np.isfinite(g) & (g > 0)] for g in grids])
    scale = None
    if len(finite):
        scale = ColourScale(Text.plain(f"{TAIL} (m)"), float(finite.min()), float(finite.max()))
    panels = tuple(
        Panel(
            (Series(Kind.IMAGE, None, grid, "viridis"),),
            Text.plain(first),
            x_label=Text.plain(second),
            title=case,
            x_ticks=tuple(cols_of),
            y_ticks=tuple(rows_of),
        )
        for case, grid in zip(study.cases, grids)
    )
    return FigureSpec(
        f"Median {TAIL} (m): {first} (rows) × {second} (columns)",
        panels,
        cols=_cols(len(panels)),
        shared_time=False,
        colour_scale=scale,
    )


def plan_study_figures(study: Study) -> list[PlannedFigure]:
    """The study's figures, group GROUP: the spreads, the scatter, the heat map."""
    figures = [
        PlannedFigure(
            f"fig-study-{metric.replace('_', '-')}",
            GROUP,
            f"{words[0].upper()}{words[1:]} over the worlds",
            f"Per sweep point (p0, p1, ...) and case, in its control's colour: {metric} "
            "over the worlds of the point, its 5-95 % range (thin), 25-75 % (thick) and "
            "median (dot); a case's worlds that did not give the metric are left out.",
            partial(_spread_spec, study, metric, words),
        )
        for metric, words in SPREAD
    ]
    if study.bands:
        worlds = sorted({band.worlds for band in study.bands.values()})
        counted = f"{worlds[0]}" if len(worlds) == 1 else f"{worlds[0]} to {worlds[-1]}"
        figures.append(
            PlannedFigure(
                "fig-study-e-pos-band",
                GROUP,
                "Position error over time across the worlds",
                "Per case, in its control's colour: the position error e_pos = ‖(e_x, e_y)‖ "
                f"over time across its {counted} worlds (every sweep point), the median "
                "(line) and the 5-95 % quantiles (band), read at up to "
                f"{BAND_TIMES} times.",
                partial(_band_spec, study),
            )
        )
    if study.drawn:
        shown = study.drawn[:SCATTER_AXES]
        more = len(study.drawn) - len(shown)
        figures.append(
            PlannedFigure(
                "fig-study-scatter",
                GROUP,
                "Tail position error against the drawn parameters",
                f"{TAIL} of every case of every world against each drawn parameter, in its "
                "control's colour: the parameter that matters shows as a trend."
                + (f" {more} more drawn parameters are not shown." if more else ""),
                partial(_scatter_spec, study),
            )
        )
    if len(study.definition["sweep"]) == 2:
        figures.append(
            PlannedFigure(
                "fig-study-heat-map",
                GROUP,
                "Median tail position error over the two swept parameters",
                f"The median of {TAIL} over the worlds of each sweep point, a panel per case, "
                "on one logarithmic colour scale.",
                partial(_heat_map_spec, study),
            )
        )
    return figures
