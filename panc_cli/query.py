"""The library behind `panc query` and `panc claims` (docs/cli.md): tables of runs,
cases, metrics, signals and claims, the diff of two runs, and their formats.

A `Table` is columns and rows of plain values. `render` writes it as csv or json, both
exact (floats as their shortest round-trip text, so a reader gets the file's numbers
back bit for bit), or as a rich table for people.
"""

from __future__ import annotations

import csv
import fnmatch
import io
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from rich.table import Table as RichTable
from rich.text import Text

from panc_cli.api import Case, QueryError, Run, SignalData, attribute_text, unknown
from panc_cli.claims import NOT_REPRODUCED, REPRODUCED, ClaimResult

FORMATS = ("table", "csv", "json")
DATA_FORMATS = ("csv", "json")
_OUTCOME_STYLE = {REPRODUCED: "green", NOT_REPRODUCED: "red"}


@dataclass
class Table:
    """Rows of plain values (str, int, float, bool, None, lists) under named columns."""

    columns: list[str]
    rows: list[list[Any]] = field(default_factory=list)
    title: str = ""

    def records(self) -> list[dict[str, Any]]:
        return [dict(zip(self.columns, row)) for row in self.rows]


def check_format(fmt: str, allowed: Sequence[str] = FORMATS) -> str:
    """`fmt` if it is one of `allowed`, else a `QueryError` naming them closest first."""
    if fmt not in allowed:
        raise unknown("format", fmt, allowed)
    return fmt


def parse_where(items: Sequence[str]) -> dict[str, str]:
    """`KEY=GLOB` items (from `--where`) as {key: glob}; all of them must match."""
    globs: dict[str, str] = {}
    for item in items:
        key, sep, glob = item.partition("=")
        if not sep or not key:
            raise QueryError(
                f"--where {item!r}: expected KEY=GLOB, e.g. --where torque=tnc "
                "--where 'scenario=dist*'"
            )
        globs[key.strip()] = glob
    return globs


def select_cases(run: Run, where: Sequence[str] = ()) -> list[Case]:
    """The cases of `run` whose attributes match every `--where KEY=GLOB`."""
    return run.cases(**parse_where(where))


def select_metrics(run: Run, patterns: Sequence[str] = ()) -> list[str]:
    """The run's metric names matching any of the glob `patterns` (all when none)."""
    names = run.metric_names()
    if not patterns:
        return names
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


def runs_table(runs: Sequence[Run]) -> Table:
    """One row per run: id, creation time, status, finished and `ok` cases, path."""
    table = Table(["run_id", "created_utc", "status", "cases", "ok", "path"], title="runs")
    for run in runs:
        statuses = [case.attrs.get("status") for case in run.cases()]
        table.rows.append(
            [
                run.id,
                run.attrs.get("created_utc"),
                run.attrs.get("status"),
                len(statuses),
                statuses.count("ok"),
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
    run: Run, cases: Sequence[Case], metrics: Sequence[str], brief: bool = False
) -> Table:
    """One row per case: case_id, scenario, knc, torque, status, then each metric.

    `brief` leaves out scenario, knc and torque (for people: the case id has them).
    """
    identity = (
        ["case_id", "status"] if brief else ["case_id", "scenario", "knc", "torque", "status"]
    )
    table = Table([*identity, *metrics], title=f"metrics of {run.id}")
    for case in cases:
        attrs = _with_knc(case)
        table.rows.append(
            [attrs.get(c) for c in identity] + [case.metrics.get(m, math.nan) for m in metrics]
        )
    return table


def _with_knc(case: Case) -> dict[str, Any]:
    """The case's attributes and its `knc` (`plain` or `neural`)."""
    return {**case.attrs, "knc": case.knc}


def signal_table(signal: SignalData, every: int = 1) -> Table:
    """Columns `time` and the signal's components; every `every`-th recorded sample."""
    if every < 1:
        raise QueryError(f"--every {every}: give a whole number of samples, 1 or more")
    rows = [
        [t, *values]
        for t, values in zip(signal.time[::every].tolist(), signal.values[::every].tolist())
    ]
    return Table(["time", *signal.components], rows, title=signal.name)


CLAIM_CHECK_COLUMNS = ["id", "kind", "outcome", "check", "measured", "op", "threshold", "holds"]


def claims_table(results: Sequence[ClaimResult]) -> Table:
    """One row per check of every claim (a claim without checks: one row, no check)."""
    table = Table([*CLAIM_CHECK_COLUMNS, "note"], title="paper claims")
    for claim in results:
        head = [claim.id, claim.kind, claim.outcome]
        for check in claim.checks or [None]:
            if check is None:
                table.rows.append([*head, None, None, None, None, None, claim.note])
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


def claims_rich(results: Sequence[ClaimResult]) -> RichTable:
    """The claims table for a terminal: one row per claim, its checks one a line."""
    table = RichTable(title="paper claims (docs/claims.md)", show_lines=True)
    for column in ("id", "kind", "outcome", "measured vs threshold", "note"):
        table.add_column(column)
    for claim in results:
        checks = "\n".join(
            f"{'✓' if c.holds else '✗'} {c.what}: {_human(c.measured)} {c.op} {c.threshold:g}"
            for c in claim.checks
        )
        style = _OUTCOME_STYLE.get(claim.outcome, "yellow")
        table.add_row(
            claim.id,
            claim.kind,
            Text(claim.outcome, style=style),
            Text(checks or "-"),
            Text(claim.note),
        )
    return table


def flatten_config(config: dict[str, Any]) -> dict[str, Any]:
    """A resolved case config as {dotted path: value}: `controllers.tnc.Ks` for the
    parameters (lists are values), and the case's own keys (`label`, ...) by name."""
    flat: dict[str, Any] = {}

    def walk(prefix: str, value: Any) -> None:
        if isinstance(value, dict):
            for key, item in value.items():
                walk(f"{prefix}.{key}" if prefix else key, item)
        else:
            flat[prefix] = value

    walk("", config.get("parameters", {}))
    flat.update({key: value for key, value in config.items() if key != "parameters"})
    return flat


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
    parameters = Table(["case_id", "parameter", "a", "b"], title="parameters that differ")
    metrics = Table(
        ["case_id", "metric", "a", "b", "change", "relative_change"], title="metrics (b - a)"
    )
    names = select_metrics(run_a, metric_globs)
    unchanged = 0
    for case_id in both:
        a, b = flatten_config(cases_a[case_id].config), flatten_config(cases_b[case_id].config)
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


def _human(value: Any) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.4g}"  # for people; csv and json carry every digit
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


def to_rich(table: Table) -> RichTable:
    rich = RichTable(title=table.title or None)
    numeric = {
        i
        for i in range(len(table.columns))
        if table.rows and all(isinstance(row[i], (int, float)) for row in table.rows)
    }
    for i, column in enumerate(table.columns):
        # fold, not ellipsis: a narrow terminal wraps a cell rather than hiding part of it;
        # the first column, the row's id, is kept whole while there is room.
        rich.add_column(
            column, justify="right" if i in numeric else "left", overflow="fold", no_wrap=i == 0
        )
    for row in table.rows:
        rich.add_row(*(Text(_human(v)) for v in row))
    return rich


def render(table: Table, fmt: str) -> str | RichTable:
    """`table` as csv or json text, or as a rich table (`fmt` = table)."""
    if fmt == "csv":
        return to_csv(table)
    if fmt == "json":
        return to_json(table)
    return to_rich(table)
