"""The tables of `panc query` and `panc claims`: runs, cases, metrics, signals, claims.

Each is a `Table` (csv), with json records where a table would flatten them (docs/cli.md).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from panc_cli.api import Case, QueryError, Run, SignalData
from panc_cli.claims import ClaimResult, ClaimSummary
from panc_cli.metrics import METRIC_UNITS
from panc_cli.query.formats import Table, json_value
from panc_cli.query.select import DEFAULT_METRICS, AllMetrics
from panc_cli.status import RunStatus, Status
from panc_cli.study import table as study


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
    units = {m: METRIC_UNITS[m] for m in metrics if m in METRIC_UNITS}
    table = Table([*identity, *metrics], title=f"metrics of {run.id}", note=note, units=units)
    for case in cases:
        known, found = case.attrs.known, case.metrics
        described = [case.knc if c == "knc" else known.get(c) for c in identity]
        table.rows.append(described + [found.get(m, math.nan) for m in metrics])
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
    return table


def study_summary_sections(run: Run, summary: Table) -> tuple[Table, list[tuple[str, int]]]:
    """`summary` (`study_summary_table`) for a terminal: one table, a section per metric
    and sweep point, headed by the metric, its unit and the point's swept values
    (`rms_e_pos_tail (m), point 1: robot.mass = 25.0`), a row per case with the
    statistics. The sections and their rows are in `summary`'s order. The column
    `missing` only where a world lacks a value (a note says so otherwise), so that the
    table fits 80 columns."""
    complete = run.attrs.get("status") == RunStatus.COMPLETE
    points = run.study_definition()["points"] if complete else []
    records = summary.records()
    lacking = any(record["missing"] for record in records)
    columns = [
        c for c in summary.columns if c not in ("metric", "point") and (lacking or c != "missing")
    ]
    note = "" if lacking else "missing: none (every world has a value of each metric)"
    shown = Table(columns, title=summary.title, note=note)
    sections: list[tuple[str, int]] = []
    named = None
    for record in records:
        metric, point = record["metric"], record["point"]
        if (metric, point) != named:
            named = (metric, point)
            unit = f" ({METRIC_UNITS[metric]})" if metric in METRIC_UNITS else ""
            values = points[point] if point < len(points) else {}
            said = ", ".join(f"{path} = {json.dumps(v)}" for path, v in values.items())
            sections.append((f"{metric}{unit}, point {point}" + (f": {said}" if said else ""), 0))
        sections[-1] = (sections[-1][0], sections[-1][1] + 1)
        shown.rows.append([record[c] for c in columns])
    return shown, sections


def signal_table(signal: SignalData, every: int = 1) -> Table:
    """Columns of the time and the signal's components, units in their names (`time_s`,
    `e_c_v_m_per_s`, ...); every `every`-th recorded sample."""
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
                    "measured": json_value(check.measured),
                    "op": check.op,
                    "threshold": check.threshold,
                    "holds": check.holds,
                }
                for check in claim.checks
            ],
        }
        for claim in results
    ]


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
                "measured": json_value(check.measured),
                "op": check.op,
                "threshold": check.threshold,
                "holds": check.holds,
                "margin": json_value(check.margin),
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
                "share": json_value(item.share),
                "wilson_95": [json_value(item.low), json_value(item.high)],
                "worst": worst,
                "note": item.note,
                "context": item.context,
            }
        )
    return out
