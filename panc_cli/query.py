"""The library behind `panc query` and `panc claims` (docs/cli.md): tables of runs,
cases, metrics, signals and claims, the diff of two runs, and their formats.

A `Table` is columns and rows of plain values. `render` writes it as csv or json, both
exact (floats as their shortest round-trip text, so a reader gets the file's numbers
back bit for bit), or as a rich table for people: drawn to the terminal's width, numbers
to 4 significant digits, and no number or id ever broken across lines or cut silently
(columns that do not fit go on in a further table below, see `FittedTable`).
"""

from __future__ import annotations

import csv
import fnmatch
import io
import json
import math
import numbers
import re
import textwrap
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
from rich import box
from rich.cells import cell_len
from rich.console import Console, ConsoleOptions, Group, RenderableType, RenderResult
from rich.measure import Measurement
from rich.segment import Segment
from rich.table import Table as RichTable
from rich.text import Text

from panc_cli import study
from panc_cli.api import Case, QueryError, Run, SignalData, attribute_text, unknown
from panc_cli.claims import NOT_REPRODUCED, REPRODUCED, ClaimResult, ClaimSummary
from panc_cli.keypaths import flat
from panc_cli.number import number
from panc_cli.status import RunStatus, Status

FORMATS = ("table", "csv", "json")
DATA_FORMATS = ("csv", "json")
_OUTCOME_STYLE = {REPRODUCED: "green", NOT_REPRODUCED: "red"}


@dataclass
class Table:
    """Rows of plain values (str, int, float, bool, None, lists) under named columns."""

    columns: list[str]
    rows: list[list[Any]] = field(default_factory=list)
    title: str = ""
    key_columns: int = 1  # the first columns name a row: repeated when a table is split
    note: str = ""  # said under the rich table (csv and json leave it out)

    def records(self) -> list[dict[str, Any]]:
        return [dict(zip(self.columns, row)) for row in self.rows]


def check_format(fmt: str, allowed: Sequence[str] = FORMATS) -> str:
    """`fmt` if it is one of `allowed`, else a `QueryError` naming them closest first."""
    if fmt not in allowed:
        raise unknown("format", fmt, allowed)
    return fmt


# `--where KEY=GLOB`, or a comparison of numbers: `robot.mass>25`, `sample<10`, `point==3`.
WHERE = re.compile(r"^\s*([^<>=!\s]+)\s*(<=|>=|==|!=|<|>|=)\s*(.*)$")
COMPARE = {
    "<": lambda a, b: a < b,
    "<=": lambda a, b: a <= b,
    ">": lambda a, b: a > b,
    ">=": lambda a, b: a >= b,
    "==": lambda a, b: a == b,
    "!=": lambda a, b: a != b,
}


@dataclass(frozen=True)
class Condition:
    """One `--where`: `KEY=GLOB` on an attribute's text, or `KEY<op>NUMBER` on a number
    (an attribute, a study column or a metric)."""

    key: str
    op: str
    operand: str

    def holds(self, case: Case) -> bool:
        """Whether the case meets this comparison (a glob is matched by `Run.cases`). A
        case without a number under the key (NaN, text, none) meets only `!=`."""
        value = case.value(self.key)
        try:
            number = float(value) if not isinstance(value, bool) else math.nan
        except (TypeError, ValueError):
            number = math.nan
        if math.isnan(number):
            return self.op == "!="
        return COMPARE[self.op](number, float(self.operand))


def parse_where(items: Sequence[str]) -> list[Condition]:
    """`--where` items as conditions, all of which must hold."""
    conditions = []
    for item in items:
        match = WHERE.match(item)
        if not match:
            raise QueryError(
                f"--where {item!r}: expected KEY=GLOB or KEY<op>NUMBER (op: < <= > >= == !=), "
                "e.g. --where torque=tnc --where 'robot.mass>25'"
            )
        key, op, operand = match.groups()
        if op != "=":
            try:
                float(operand)
            except ValueError:
                raise QueryError(
                    f"--where {item!r}: {op} compares numbers; give one after it, e.g. "
                    f"--where '{key}{op}0.5', or KEY=GLOB to match text"
                ) from None
        conditions.append(Condition(key, op, operand))
    return conditions


def select_cases(run: Run, where: Sequence[str] = ()) -> list[Case]:
    """The cases of `run` that meet every `--where` (KEY=GLOB or KEY<op>NUMBER)."""
    conditions = parse_where(where)
    cases = run.cases()
    for glob in (c for c in conditions if c.op == "="):  # one key may be given twice: AND
        matched = {case.id for case in run.cases(**{glob.key: glob.operand})}
        cases = [case for case in cases if case.id in matched]
    compared = [c for c in conditions if c.op != "="]
    keys = [*run.filter_keys(), *run.metric_names()] if compared else []
    for condition in compared:
        if condition.key not in keys:
            raise unknown("case attribute or metric", condition.key, keys, f"run {run.id}")
    return [case for case in cases if all(c.holds(case) for c in compared)]


# What `panc query metrics` shows in a terminal when no `-m` chose metrics.
DEFAULT_METRICS = (
    "rms_e_pos_tail",
    "mean_e_c_tail_1",
    "mean_e_c_tail_2",
    "effort",
    "tv_tau_1",
    "tv_tau_2",
)


class AllMetrics(list[str]):
    """Every metric name of a run, as `select_metrics` gives them when no glob chose
    any: csv and json write them all, the `table` format of `metrics_table` shows the
    `DEFAULT_METRICS` and says how to get the others."""


def select_metrics(run: Run, patterns: Sequence[str] = ()) -> list[str]:
    """The run's metric names matching any of the glob `patterns` (all, as an
    `AllMetrics`, when none)."""
    names = run.metric_names()
    if not patterns:
        return AllMetrics(names)
    chosen = []
    for pattern in patterns:
        matched = [n for n in names if fnmatch.fnmatchcase(n, pattern)]
        if not matched:
            raise unknown("metric", pattern, names, f"run {run.id}")
        chosen += [n for n in matched if n not in chosen]
    return chosen


def sort_cases(cases: Sequence[Case], sort: str | None, metric_names: Sequence[str]) -> list[Case]:
    """Cases by the metric `sort` ascending, or descending as `-METRIC`; NaN last."""
    if not sort:
        return list(cases)
    descending = sort.startswith("-")
    metric = sort[1:] if descending else sort
    if metric not in metric_names:
        raise unknown("metric", metric, metric_names)

    def key(case: Case) -> tuple[bool, float]:
        value = case.metrics.get(metric, math.nan)
        missing = math.isnan(value)
        return (missing, 0.0 if missing else (-value if descending else value))

    return sorted(cases, key=key)


def runs_table(runs: Sequence[Run], latest: Mapping[Path, Sequence[str]] | None = None) -> Table:
    """One row per run: id, name (`latest:NAME`), status, finished and `ok` cases, its
    `--only` globs (`selection`) and `--set` changes (`set`), which of `latest` and
    `latest:NAME` resolve to it (`latest`: path -> those forms, `Store.latest_forms`),
    creation time and path. Several globs or changes are joined by a space (the globs)
    and by `; ` (the changes)."""
    columns = ["run_id", "name", "status", "cases", "ok", "selection", "set", "latest"]
    table = Table([*columns, "created_utc", "path"], title="runs")
    for run in runs:
        statuses = [case.attrs.get("status") for case in run.cases()]
        table.rows.append(
            [
                run.id,
                run.name,
                run.attrs.get("status"),
                len(statuses),
                statuses.count(Status.OK),
                " ".join(run.selection),
                "; ".join(run.sets),
                " ".join((latest or {}).get(run.path, ())),
                run.attrs.get("created_utc"),
                str(run.path),
            ]
        )
    return table


CASE_COLUMNS = ["case_id", "label", "scenario", "knc", "torque", "status", "message"]


def cases_table(run: Run, cases: Sequence[Case], brief: bool = False) -> Table:
    """One row per case: its kind, label, status and message, steps and wall time.

    `brief` keeps case_id, label, status, steps_completed and message (for people).
    """
    columns = (
        ["case_id", "label", "status", "steps_completed", "message"]
        if brief
        else [*CASE_COLUMNS, "steps_completed", "wall_time_s"]
    )
    table = Table(columns, title=f"cases of {run.id}")
    for case in cases:
        attrs = _with_knc(case)
        table.rows.append([attrs.get(column) for column in columns])
    return table


def metrics_table(
    run: Run,
    cases: Sequence[Case],
    metrics: Sequence[str],
    brief: bool = False,
    sort: str | None = None,
) -> Table:
    """One row per case: case_id, scenario, knc, torque, status, then each metric.

    `brief` (for people) leaves out scenario, knc and torque, which the case id has, and,
    when `metrics` is the `AllMetrics` of no `-m`, shows only the `DEFAULT_METRICS` of
    them (and the `sort` metric, `--sort`, if it is another), with a note naming the
    others and how to get them.
    """
    identity = (
        ["case_id", "status"] if brief else ["case_id", "scenario", "knc", "torque", "status"]
    )
    note = ""
    if brief and isinstance(metrics, AllMetrics):
        shown = [m for m in DEFAULT_METRICS if m in metrics] or metrics[: len(DEFAULT_METRICS)]
        sorted_by = (sort or "").removeprefix("-")
        shown += [sorted_by] if sorted_by in metrics and sorted_by not in shown else []
        hidden = [m for m in metrics if m not in shown]
        metrics = shown
        if hidden:
            note = (
                f"{len(hidden)} more metrics (-m GLOB picks metrics, e.g. -m 'rms_*'; "
                f"--format csv or json gives them all): {', '.join(hidden)}"
            )
    table = Table([*identity, *metrics], title=f"metrics of {run.id}", note=note)
    for case in cases:
        attrs = _with_knc(case)
        table.rows.append(
            [attrs.get(c) for c in identity] + [case.metrics.get(m, math.nan) for m in metrics]
        )
    return table


def _with_knc(case: Case) -> dict[str, Any]:
    """The case's attributes and its `knc` (`plain` or `neural`)."""
    return {**case.attrs.known, "knc": case.knc}


STUDY_COLUMNS = ["metric", "point", "case", "worlds", "missing", "median", "q05", "q95"]


def study_summary_table(run: Run, cases: Sequence[Case], metrics: Sequence[str]) -> Table:
    """Per metric, sweep point and case of a study: the worlds counted, those without a
    number (`missing`), the median, the 5 % and 95 % quantiles, and the largest value
    (`worst`) with the world it came from (`worst_world`, e.g. `p1.s017`)."""
    if not run.is_study:
        raise QueryError(
            f"run {run.id} is not a study (its experiment has no `study`); "
            "`panc query metrics` gives its cases' metrics"
        )
    table = Table(
        [*STUDY_COLUMNS, "worst", "worst_world"], title=f"study of {run.id}", key_columns=3
    )
    columns = {
        key: np.array([case.value(key) for case in cases], dtype=object)
        for key in ("case", "point", "world")
    }
    for metric in metrics:
        values = np.array([case.metrics.get(metric, math.nan) for case in cases], dtype=float)
        for here in study.quantile_summary({**columns, metric: values}, metric):
            table.rows.append(
                [metric, *(here[c] for c in STUDY_COLUMNS[1:]), here["worst"], here["worst_world"]]
            )
    if run.attrs.get("status") == RunStatus.COMPLETE:
        points = run.study_definition()["points"]
        table.note = "; ".join(
            f"point {index}: " + ", ".join(f"{path} = {json.dumps(v)}" for path, v in p.items())
            for index, p in enumerate(points)
            if p
        )
    return table


def signal_table(signal: SignalData, every: int = 1) -> Table:
    """Columns of the time and the signal's components, units in their names (`time_s`,
    `e_c_v_m/s`, ...); every `every`-th recorded sample."""
    if every < 1:
        raise QueryError(f"--every {every}: give a whole number of samples, 1 or more")
    rows = [
        [t, *values]
        for t, values in zip(signal.time[::every].tolist(), signal.values[::every].tolist())
    ]
    return Table(signal.column_names(), rows, title=signal.name)


CLAIM_CHECK_COLUMNS = ["id", "kind", "outcome", "check", "measured", "op", "threshold", "holds"]


def claims_table(results: Sequence[ClaimResult]) -> Table:
    """One row per check of every claim (a claim without checks: one row, no check)."""
    table = Table([*CLAIM_CHECK_COLUMNS, "note", "context"], title="paper claims")
    for claim in results:
        head = [claim.id, claim.kind, claim.outcome]
        for check in claim.checks or [None]:
            if check is None:
                table.rows.append([*head, None, None, None, None, None, claim.note, claim.context])
            else:
                table.rows.append(
                    [
                        *head,
                        check.what,
                        check.measured,
                        check.op,
                        check.threshold,
                        check.holds,
                        claim.note,
                        claim.context,
                    ]
                )
    return table


def claims_records(results: Sequence[ClaimResult]) -> list[dict[str, Any]]:
    """Every claim with its checks nested, for json."""
    return [
        {
            "id": claim.id,
            "paper": claim.paper,
            "test": claim.test,
            "kind": claim.kind,
            "outcome": claim.outcome,
            "note": claim.note,
            "context": claim.context,
            "checks": [
                {
                    "check": check.what,
                    "measured": _json_value(check.measured),
                    "op": check.op,
                    "threshold": check.threshold,
                    "holds": check.holds,
                }
                for check in claim.checks
            ],
        }
        for claim in results
    ]


def claims_rich(results: Sequence[ClaimResult]) -> ClaimsView:
    """The claims for a terminal: one block per claim, its checks one a line."""
    return ClaimsView(list(results))


STUDY_CLAIM_COLUMNS = [
    "point",
    "id",
    "kind",
    "reproduced",
    "worlds",
    "not_applicable",
    "share",
    "wilson_low",
    "wilson_high",
    "worst_world",
    "check",
    "measured",
    "op",
    "threshold",
    "holds",
    "note",
    "context",
]


def study_claims_table(
    summaries: Sequence[ClaimSummary], points: Sequence[dict[str, Any]] = ()
) -> Table:
    """One row per sweep point and claim (`ClaimSummary`): k (`reproduced`) of N
    (`worlds`), the worlds not applicable, k / N and its 95 % Wilson interval, the worst
    world with its check of least margin, then the point's swept values (`points`, one
    column per key path; JSON text for a list or a mapping)."""
    swept = list(points[0]) if points else []
    table = Table(
        [*STUDY_CLAIM_COLUMNS, *swept], title="paper claims over the worlds", key_columns=2
    )
    for item in summaries:
        values = points[item.point] if points else {}
        check = item.worst_check
        table.rows.append(
            [
                item.point,
                item.id,
                item.kind,
                item.reproduced,
                item.worlds,
                item.not_applicable,
                item.share,
                item.low,
                item.high,
                item.worst_world,
                *(
                    (check.what, check.measured, check.op, check.threshold, check.holds)
                    if check
                    else (None,) * 5
                ),
                item.note,
                item.context,
                *(_json_text(values[path]) for path in swept),
            ]
        )
    return table


def _json_text(value: Any) -> Any:
    """A swept value for a csv cell: numbers, booleans and text as they are, a list or a
    mapping as JSON text."""
    if isinstance(value, (bool, int, float, str)):
        return value
    return json.dumps(value)


def study_claims_records(
    summaries: Sequence[ClaimSummary], points: Sequence[dict[str, Any]] = ()
) -> list[dict[str, Any]]:
    """Every sweep point's claims with the worst world nested (None when no world could
    be evaluated) and the point's swept values (`sweep`, from `points`), for json."""
    out = []
    for item in summaries:
        check = item.worst_check
        worst = None
        if check is not None:
            worst = {
                "world": item.worst_world,
                "check": check.what,
                "measured": _json_value(check.measured),
                "op": check.op,
                "threshold": check.threshold,
                "holds": check.holds,
                "margin": _json_value(check.margin),
            }
        out.append(
            {
                "point": item.point,
                "sweep": points[item.point] if points else {},
                "id": item.id,
                "kind": item.kind,
                "reproduced": item.reproduced,
                "worlds": item.worlds,
                "not_applicable": item.not_applicable,
                "share": _json_value(item.share),
                "wilson_95": [_json_value(item.low), _json_value(item.high)],
                "worst": worst,
                "note": item.note,
                "context": item.context,
            }
        )
    return out


def study_claims_rich(
    summaries: Sequence[ClaimSummary], points: Sequence[dict[str, Any]] = ()
) -> StudyClaimsView:
    """The claims over a study's worlds for a terminal: per sweep point (named by its
    swept values, `points`), a line a claim, and its worst world's check below it."""
    return StudyClaimsView(list(summaries), list(points))


def _config_paths(case: Case) -> dict[str, Any]:
    """A case's resolved config by key path: its parameters (`controllers.tnc.Ks`, a list
    and `robot.q0` compared whole), then its own keys (`label`, ...) by name."""
    config = case.config
    own = {key: value for key, value in config.items() if key != "parameters"}
    return {**flat(config.get("parameters", {})), **own}


def _same(a: Any, b: Any) -> bool:
    both_nan = isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b)
    return both_nan or a == b


@dataclass
class RunDiff:
    """Two runs compared case by case (cases matched by id)."""

    run_a: str
    run_b: str
    only_a: list[str]
    only_b: list[str]
    parameters: Table  # case_id, parameter, a, b
    metrics: Table  # case_id, metric, a, b, change, relative_change
    unchanged_metrics: int


def diff_runs(
    run_a: Run,
    run_b: Run,
    where: Sequence[str] = (),
    everything: bool = False,
    metric_globs: Sequence[str] = (),
) -> RunDiff:
    """The parameters that differ between matching cases' resolved configs, and each
    metric (those of `metric_globs`, default all of run a's) of the matching cases with
    its change `b - a` (and `(b - a) / |a|`).

    Metric rows whose value is the same in both runs are left out unless `everything`.
    """
    cases_a = {case.id: case for case in select_cases(run_a, where)}
    cases_b = {case.id: case for case in select_cases(run_b, where)}
    both = [case_id for case_id in cases_a if case_id in cases_b]
    parameters = Table(
        ["case_id", "parameter", "a", "b"], title="parameters that differ", key_columns=2
    )
    metrics = Table(
        ["case_id", "metric", "a", "b", "change", "relative_change"],
        title="metrics (b - a)",
        key_columns=2,
    )
    names = select_metrics(run_a, metric_globs)
    unchanged = 0
    for case_id in both:
        a, b = _config_paths(cases_a[case_id]), _config_paths(cases_b[case_id])
        for key in [*a, *(k for k in b if k not in a)]:
            if not _same(a.get(key), b.get(key)):
                parameters.rows.append([case_id, key, a.get(key), b.get(key)])
        for name in names:
            value_a = cases_a[case_id].metrics.get(name)
            value_b = cases_b[case_id].metrics.get(name)
            if _same(value_a, value_b):
                unchanged += 1
                if not everything:
                    continue
            change = relative = None
            if value_a is not None and value_b is not None:
                change = value_b - value_a
                relative = change / abs(value_a) if value_a != 0 else None
            metrics.rows.append([case_id, name, value_a, value_b, change, relative])
    return RunDiff(
        run_a.id,
        run_b.id,
        [i for i in cases_a if i not in cases_b],
        [i for i in cases_b if i not in cases_a],
        parameters,
        metrics,
        unchanged,
    )


def diff_table(diff: RunDiff) -> Table:
    """The diff as one flat table (for csv): `kind` is `parameter` or `metric`."""
    table = Table(["kind", "case_id", "name", "a", "b", "change", "relative_change"])
    table.rows += [["parameter", *row, None, None] for row in diff.parameters.rows]
    table.rows += [["metric", *row] for row in diff.metrics.rows]
    table.rows += [["only_in_a", case_id, None, None, None, None, None] for case_id in diff.only_a]
    table.rows += [["only_in_b", case_id, None, None, None, None, None] for case_id in diff.only_b]
    return table


def diff_record(diff: RunDiff) -> dict[str, Any]:
    """The diff as one json object."""
    return {
        "run_a": diff.run_a,
        "run_b": diff.run_b,
        "only_in_a": diff.only_a,
        "only_in_b": diff.only_b,
        "parameters": _json_value(diff.parameters.records()),
        "metrics": _json_value(diff.metrics.records()),
        "unchanged_metrics": diff.unchanged_metrics,
    }


def _json_value(value: Any) -> Any:
    """NaN and infinities as null, since json has no such numbers."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, list):
        return [_json_value(v) for v in value]
    if isinstance(value, dict):
        return {k: _json_value(v) for k, v in value.items()}
    return value


def _csv_value(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)  # the shortest text that reads back to the same float
    if isinstance(value, (list, dict)):
        return json.dumps(value)
    return attribute_text(value)


def _is_number(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def _human(value: Any) -> str:
    """`value` for people; csv and json carry every digit."""
    if value is None:
        return "-"
    if _is_number(value):
        return number(value)
    if isinstance(value, (list, dict)):
        return json.dumps(value)
    return attribute_text(value)


def to_csv(table: Table) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(table.columns)
    writer.writerows([_csv_value(v) for v in row] for row in table.rows)
    return buffer.getvalue()


def to_json(value: Any) -> str:
    """`value` (a Table becomes its records) as json; NaN as null."""
    records = value.records() if isinstance(value, Table) else value
    return json.dumps(_json_value(records), allow_nan=False) + "\n"


def to_rich(table: Table) -> FittedTable:
    """`table` for a terminal, laid out for its width when printed (`FittedTable`)."""
    return FittedTable(table)


# A rule under the header, broken between columns; no other lines. Columns are one space
# apart (the box's vertical is a space, cells have no padding).
_HEADER_RULE = box.Box("    \n    \n ─  \n    \n    \n    \n    \n    \n")
_GAP = 1


@dataclass
class _Column:
    """A column as drawn: its header, its cells as text, and what they are.

    `kind`: `number` (right-aligned, never wrapped), `word` (ids, names, paths: never
    wrapped) or `prose` (cells with spaces, wrapped between words).
    """

    header: str
    cells: list[str]
    kind: str
    _lines: dict[int, int] = field(default_factory=dict, repr=False)

    @cached_property
    def widest(self) -> int:
        return max((cell_len(c) for c in self.cells), default=0)

    @cached_property
    def natural(self) -> int:
        """The width that shows the header and every cell on one line."""
        return max(cell_len(self.header), self.widest)

    @cached_property
    def least(self) -> int:
        """The narrowest width that shortens no number or word, headers in two lines
        (only a word of prose over 24 characters may end in an ellipsis)."""
        if self.kind == "prose":
            longest_word = max((cell_len(w) for c in self.cells for w in c.split()), default=0)
            cells = min(self.widest, max(10, min(longest_word, 24)))
        else:
            cells = self.widest
        return max(1, _header_least(self.header), cells)

    def lines(self, width: int) -> int:
        """The most lines a cell takes at `width` (prose wraps between words)."""
        if self.kind != "prose":
            return 1
        if width not in self._lines:
            wrapped = (textwrap.wrap(c, width, break_long_words=False) for c in self.cells)
            self._lines[width] = max((len(lines) for lines in wrapped), default=1)
        return self._lines[width]


def _header_lines(header: str, width: int) -> list[str]:
    """`header` in lines of at most `width`, broken before an underscore or after a
    space (`mean_e_c_tail_1` at 8: `mean_e_c`, `_tail_1`); a piece wider stays whole."""
    if cell_len(header) <= width:
        return [header]
    pieces = [p for p in re.split(r"(?=_)|(?<= )", header) if p]
    lines = [""]
    for piece in pieces:
        if lines[-1] and cell_len(lines[-1] + piece.rstrip()) > width:
            lines[-1] = lines[-1].rstrip()
            lines.append("")
        lines[-1] += piece
    return [line.rstrip() for line in lines]


def _header_least(header: str) -> int:
    """The narrowest width that shows `header` whole in at most two lines."""
    for width in range(1, cell_len(header)):
        lines = _header_lines(header, width)
        if len(lines) <= 2 and max(map(cell_len, lines)) <= width:
            return width
    return cell_len(header)


def _shorten(text: str, width: int) -> str:
    """`text` in `width` cells, an ellipsis showing where it was cut: a path keeps its
    end (the file name), anything else its beginning."""
    if cell_len(text) <= width:
        return text
    if width <= 1:
        return "…"[:width]
    if "/" in text:
        while cell_len(text) > width - 1:
            text = text[1:]
        return "…" + text
    while cell_len(text) > width - 1:
        text = text[:-1]
    return text + "…"


def _columns(table: Table) -> list[_Column]:
    columns = []
    for i, header in enumerate(table.columns):
        values = [row[i] for row in table.rows]
        cells = [_human(v) for v in values]
        present = [v for v in values if v is not None]
        if present and all(_is_number(v) for v in present):
            kind = "number"
        elif any(any(ch.isspace() for ch in c) for c in cells):
            kind = "prose"
        else:
            kind = "word"
        columns.append(_Column(header, cells, kind))
    return columns


def _span(widths: Sequence[int]) -> int:
    return sum(widths) + _GAP * (len(widths) - 1)


def _chunks(columns: Sequence[_Column], keys: int, width: int) -> list[list[int]]:
    """The columns (by index) of each table a too-wide table is split into: every one
    starts with the `keys` columns and takes the next columns while their least widths
    fit in `width`."""
    keys = min(keys, len(columns))
    head = list(range(keys))
    rest = list(range(keys, len(columns)))
    if not rest:
        return [head]
    chunks: list[list[int]] = [[]]
    for i in rest:
        trial = [*head, *chunks[-1], i]
        if chunks[-1] and _span([columns[j].least for j in trial]) > width:
            chunks.append([])
        chunks[-1].append(i)
    return [[*head, *chunk] for chunk in chunks]


def _widths(columns: Sequence[_Column], width: int) -> list[int]:
    """Each column's width for a table at most `width` wide.

    From the least widths, the room left widens prose (the tallest cells first, and no
    wider than their fewest lines need), then headers (on one line, the cheapest first).
    Below the least widths (a very narrow terminal) the widest columns give way, their
    cells ending in an ellipsis.
    """
    widths = [c.least for c in columns]
    room = width - _span(widths)
    if room < 0:
        for _ in range(-room):  # the widest column gives way, a cell at a time
            widest = max(range(len(widths)), key=lambda i: widths[i])
            if widths[widest] == 1:
                break
            widths[widest] -= 1
        return widths
    prose = [i for i, c in enumerate(columns) if c.kind == "prose"]
    while room > 0:
        wanting = [i for i in prose if widths[i] < columns[i].natural]
        if not wanting:
            break
        widths[
            max(
                wanting,
                key=lambda i: (columns[i].lines(widths[i]), columns[i].natural - widths[i]),
            )
        ] += 1
        room -= 1
    for i in prose:  # no wider than the fewest lines need
        lines = columns[i].lines(widths[i])
        while widths[i] > columns[i].least and columns[i].lines(widths[i] - 1) == lines:
            widths[i] -= 1
            room += 1
    for i in sorted(range(len(columns)), key=lambda i: columns[i].natural - widths[i]):
        need = columns[i].natural - widths[i]
        if 0 < need <= room and columns[i].kind != "prose":
            widths[i] += need
            room -= need
    return widths


def _draw(columns: Sequence[_Column], widths: Sequence[int], title: str) -> RichTable:
    """The columns at these widths as a rich table: cells that do not fit end in `…`."""
    rich = RichTable(
        title=title or None,
        title_justify="left",
        box=_HEADER_RULE,
        show_edge=False,
        padding=0,
        pad_edge=False,
        header_style="bold",
    )
    headers = [_header_lines(c.header, w) for c, w in zip(columns, widths)]
    height = max(len(lines) for lines in headers)
    for column, width, lines in zip(columns, widths, headers):
        lines = [_shorten(line, width) for line in lines]
        rich.add_column(
            Text("\n" * (height - len(lines)) + "\n".join(lines)),
            justify="right" if column.kind == "number" else "left",
            width=width,
            no_wrap=column.kind != "prose",
            overflow="ellipsis",
        )
    for r in range(len(columns[0].cells)):
        rich.add_row(
            *(
                Text(c.cells[r] if c.kind == "prose" else _shorten(c.cells[r], w))
                for c, w in zip(columns, widths)
            )
        )
    return rich


def _lines(
    console: Console, options: ConsoleOptions, renderable: RenderableType, indent: int
) -> RenderResult:
    """`renderable` at the width left after `indent` spaces, its lines without trailing
    spaces."""
    width = options.max_width - indent
    for line in console.render_lines(renderable, options.update_width(width), pad=False):
        while line and not line[-1].text.rstrip():
            line.pop()
        if line:
            last = line.pop()
            line.append(Segment(last.text.rstrip(), last.style, last.control))
        yield from [Segment(" " * indent), *line, Segment.line()] if line else [Segment.line()]


class FittedTable:
    """A `Table` drawn for the width it is printed at: columns one space apart, a rule
    under the header, numbers to 4 significant digits, prose wrapped between words.

    No number or word (an id, a name, a path) is broken across lines. Where the columns
    do not fit, long headers take two lines (broken before an underscore), then the
    columns that still do not fit go on in further tables below, each starting with the
    row's key columns (the case id). Only where even one column does not fit beside the
    keys are cells shortened, an ellipsis (…) showing it. The table's note follows.
    """

    def __init__(self, table: Table) -> None:
        self.table = table
        self.columns = _columns(table)

    def __rich_console__(self, console: Console, options: ConsoleOptions) -> RenderResult:
        width = options.max_width
        # One space in from the edge, unless that takes one more table.
        plans = {indent: self._plan(width - indent) for indent in (1, 0)}
        indent = 1 if len(plans[1]) <= len(plans[0]) else 0
        parts: list[RenderableType] = []
        for n, (chunk, widths) in enumerate(plans[indent]):
            if n:
                parts.append(Text(""))
            columns = [self.columns[i] for i in chunk]
            parts.append(_draw(columns, widths, self.table.title if not n else ""))
        if self.table.note:
            parts.append(Text(self.table.note, overflow="ellipsis"))
        yield from _lines(console, options, Group(*parts), indent)

    def _plan(self, width: int) -> list[tuple[list[int], list[int]]]:
        """The tables to draw at `width`: each one's columns (by index) and widths."""
        chunks = _chunks(self.columns, self.table.key_columns, width)
        return [(chunk, _widths([self.columns[i] for i in chunk], width)) for chunk in chunks]

    def __rich_measure__(self, console: Console, options: ConsoleOptions) -> Measurement:
        """From the keys and the widest other column (one table of many) to one table."""
        keys = self.columns[: self.table.key_columns]
        others = self.columns[self.table.key_columns :]
        least = [c.least for c in keys] + ([max(c.least for c in others)] if others else [])
        most = 1 + _span([c.natural for c in self.columns])
        return Measurement(min(_span(least), most), most).clamp(max_width=options.max_width)


class ClaimsView:
    """The claims for a terminal: per claim a line `id  kind  outcome`, then each check
    as `✓|✗ what  measured op threshold` (the numbers in aligned columns, the text
    wrapped between words), then its note; a count of the outcomes last."""

    def __init__(self, results: list[ClaimResult]) -> None:
        self.results = results

    def __rich_console__(self, console: Console, options: ConsoleOptions) -> RenderResult:
        checks = [c for claim in self.results for c in claim.checks]
        widths = {
            "measured": max((cell_len(_human(c.measured)) for c in checks), default=1),
            "op": max((cell_len(c.op) for c in checks), default=1),
            "threshold": max((cell_len(_human(c.threshold)) for c in checks), default=1),
        }
        # after the indent (2) and the mark: what, measured, op and threshold
        what = options.max_width - 2 - 1 - sum(widths.values()) - 4 * _GAP
        what = min(what, max((cell_len(c.what) for c in checks), default=1))
        # the columns only where they cut no word of a check (a case id): else one a line
        longest_word = max((cell_len(w) for c in checks for w in c.what.split()), default=1)
        columns = what >= min(30, longest_word)
        yield Text("paper claims (docs/claims.md)", style="table.title")
        for claim in self.results:
            style = _OUTCOME_STYLE.get(claim.outcome, "yellow")
            yield Text.assemble((claim.id, "bold"), "  ", claim.kind, "  ", (claim.outcome, style))
            if claim.context:
                yield from _lines(
                    console, options, Text(f"read with: {claim.context}", "yellow"), 2
                )
            if claim.checks:
                checks_view = (
                    self._grid(claim.checks, what, widths)
                    if columns
                    else Group(*(self._line(c) for c in claim.checks))
                )
                yield from _lines(console, options, checks_view, 2)
            if claim.note or not claim.checks:
                note = Text(claim.note or "-", style="italic", overflow="ellipsis")
                yield from _lines(console, options, note, 2)
        outcomes: dict[str, int] = {}
        for claim in self.results:
            outcomes[claim.outcome] = outcomes.get(claim.outcome, 0) + 1
        counts = ", ".join(f"{n} {outcome}" for outcome, n in outcomes.items())
        yield Text(f"{len(self.results)} claims: {counts}")

    @staticmethod
    def _mark(check: Any) -> Text:
        return Text("✓", style="green") if check.holds else Text("✗", style="red")

    def _grid(self, checks: Sequence[Any], what: int, widths: dict[str, int]) -> RichTable:
        grid = RichTable.grid(padding=(0, _GAP, 0, 0))
        grid.add_column(width=1, no_wrap=True)
        grid.add_column(width=what, overflow="ellipsis")
        grid.add_column(width=widths["measured"], justify="right", no_wrap=True)
        grid.add_column(width=widths["op"], no_wrap=True)
        grid.add_column(width=widths["threshold"], no_wrap=True)
        for c in checks:
            grid.add_row(self._mark(c), c.what, _human(c.measured), c.op, _human(c.threshold))
        return grid

    def _line(self, check: Any) -> Text:
        return Text.assemble(
            self._mark(check),
            f" {check.what}: {_human(check.measured)} {check.op} {_human(check.threshold)}",
            overflow="ellipsis",
        )


class StudyClaimsView:
    """The claims over a study's worlds: per sweep point a heading, then per claim a line
    `id  kind  k / N  [low, high]  n/a` (k of the N evaluable worlds reproduce it, the
    95 % Wilson interval, the worlds not applicable), then `worst WORLD ✓|✗ check:
    measured op threshold`, then its note; a legend last."""

    def __init__(self, summaries: list[ClaimSummary], points: list[dict[str, Any]]) -> None:
        self.summaries = summaries
        self.points = points

    def __rich_console__(self, console: Console, options: ConsoleOptions) -> RenderResult:
        cells = [
            (
                s.id,
                s.kind,
                f"{s.reproduced} / {s.worlds}",
                f"[{_human(s.low)}, {_human(s.high)}]" if s.worlds else "-",
                str(s.not_applicable),
            )
            for s in self.summaries
        ]
        head = ("id", "kind", "k / N", "95 % interval", "n/a")
        widths = [max(cell_len(row[i]) for row in [head, *cells]) for i in range(len(head))]

        def line(row: Sequence[str], style: str = "") -> Text:
            parts = [
                row[i].rjust(widths[i]) if i in (2, 4) else row[i].ljust(widths[i])
                for i in range(len(row))
            ]
            return Text("  ".join(parts).rstrip(), style=style, overflow="ellipsis")

        yield Text("paper claims over the worlds (docs/claims.md)", style="table.title")
        point = None
        for summary, row in zip(self.summaries, cells):
            if summary.point != point:
                point = summary.point
                values = self.points[point] if point < len(self.points) else {}
                said = ", ".join(f"{path} = {json.dumps(v)}" for path, v in values.items())
                heading = f"point {point}: {said}" if said else f"point {point} (no sweep)"
                yield Text("")
                yield from _lines(console, options, Text(heading), 0)
                yield from _lines(console, options, line(head, "bold"), 1)
            style = "green" if summary.reproduced == summary.worlds else "red"
            style = style if summary.worlds else "yellow"
            yield from _lines(console, options, line(row, style), 1)
            if summary.context:
                said = Text(f"read with: {summary.context}", "yellow")
                yield from _lines(console, options, said, 3)
            check = summary.worst_check
            if check is not None:
                worst = Text.assemble(
                    f"worst {summary.worst_world} ",
                    ClaimsView._mark(check),
                    f" {check.what}: {_human(check.measured)} {check.op} "
                    f"{_human(check.threshold)}",
                )
                yield from _lines(console, options, worst, 3)
            if summary.note:
                note = Text(summary.note, style="italic")
                yield from _lines(console, options, note, 3)
        yield Text("")
        legend = (
            "k / N: the worlds that reproduce the claim, of the N where it could be "
            "evaluated; n/a: the worlds where it could not (a case missing or not ok); "
            "worst: the world whose check is closest to failing, or fails by most "
            "(docs/claims.md)"
        )
        yield from _lines(console, options, Text(legend), 0)
