"""The diff of two runs, case by case: the parameters that differ, each metric's change.

A differing parameter is listed once, with the cases it differs in (its values exact);
a metric's change is `b - a` and, relative to `|a|`, in percent (`change_percent`).
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from panc_cli.api import Case, Run
from panc_cli.keypaths import flat
from panc_cli.query.formats import Table, json_value
from panc_cli.query.select import select_cases, select_metrics


def _config_paths(case: Case) -> dict[str, Any]:
    """A case's resolved config by key path: its parameters (`controllers.tnc.Ks`, a list
    and `robot.q0` compared whole), then its own keys (`label`, ...) by name."""
    config = case.config
    own = {key: value for key, value in config.items() if key != "parameters"}
    return {**flat(config.get("parameters", {})), **own}


def _same(a: Any, b: Any) -> bool:
    both_nan = isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b)
    return both_nan or a == b


METRIC_COLUMNS = ("case_id", "metric", "a", "b", "change", "change_percent")


@dataclass
class RunDiff:
    """Two runs compared case by case (cases matched by id)."""

    run_a: str
    run_b: str
    only_a: list[str]
    only_b: list[str]
    parameters: Table  # parameter, a, b, cases (the ids it differs in, a list)
    metrics: Table  # METRIC_COLUMNS
    unchanged_metrics: int
    cases: int  # the cases of both runs, compared

    @property
    def same(self) -> bool:
        """Whether nothing differs: no parameter, no metric, no case of one run only."""
        changed = any(not _same(row[2], row[3]) for row in self.metrics.rows)
        return not (self.parameters.rows or changed or self.only_a or self.only_b)


def _sort_key(column: int) -> Any:
    """The key of metric rows sorted by `column`: numbers by size (largest first, a
    change by its absolute value), none last; text in order."""

    def key(row: list[Any]) -> tuple[int, Any]:
        value = row[column]
        if isinstance(value, str):
            return (0, value)
        if value is None or (isinstance(value, float) and math.isnan(value)):
            return (1, 0.0)
        return (0, -abs(value) if column >= METRIC_COLUMNS.index("change") else -value)

    return key


def diff_runs(
    run_a: Run,
    run_b: Run,
    where: Sequence[str] = (),
    everything: bool = False,
    metric_globs: Sequence[str] = (),
    sort: str = "case_id",
) -> RunDiff:
    """The parameters that differ between matching cases' resolved configs, each once
    with the cases it differs in, and each metric (those of `metric_globs`, default all
    of run a's) of the matching cases with its change `b - a` and `100 (b - a) / |a|` %.

    Metric rows whose value is the same in both runs are left out unless `everything`;
    they are sorted by the column `sort` of METRIC_COLUMNS (`_sort_key`; `case_id`:
    the runs' order). ValueError for another `sort`.
    """
    if sort not in METRIC_COLUMNS:
        raise ValueError(f"sort by one of {METRIC_COLUMNS}, not {sort!r}")
    cases_a = {case.id: case for case in select_cases(run_a, where)}
    cases_b = {case.id: case for case in select_cases(run_b, where)}
    both = [case_id for case_id in cases_a if case_id in cases_b]
    parameters = Table(["parameter", "a", "b", "cases"], title="parameters that differ")
    metrics = Table(list(METRIC_COLUMNS), title="metrics (b - a)", key_columns=2)
    names = select_metrics(run_a, metric_globs)
    unchanged = 0
    differing: dict[str, list[Any]] = {}  # (key path, a, b) as json -> its row
    for case_id in both:
        a, b = _config_paths(cases_a[case_id]), _config_paths(cases_b[case_id])
        for key in [*a, *(k for k in b if k not in a)]:
            if not _same(a.get(key), b.get(key)):
                seen = json.dumps([key, a.get(key), b.get(key)], sort_keys=True)
                row = differing.setdefault(seen, [key, a.get(key), b.get(key), []])
                row[3].append(case_id)
        for name in names:
            value_a = cases_a[case_id].metrics.get(name)
            value_b = cases_b[case_id].metrics.get(name)
            if _same(value_a, value_b):
                unchanged += 1
                if not everything:
                    continue
            change = percent = None
            if value_a is not None and value_b is not None:
                change = value_b - value_a
                percent = 100 * change / abs(value_a) if value_a != 0 else None
            metrics.rows.append([case_id, name, value_a, value_b, change, percent])
    parameters.rows = list(differing.values())
    if sort != "case_id":
        metrics.rows.sort(key=_sort_key(METRIC_COLUMNS.index(sort)))
    return RunDiff(
        run_a.id,
        run_b.id,
        [i for i in cases_a if i not in cases_b],
        [i for i in cases_b if i not in cases_a],
        parameters,
        metrics,
        unchanged,
        len(both),
    )


def exact(value: Any) -> str:
    """A parameter's value as text with every digit (Python's shortest repr of floats)."""
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, list):
        return "[" + ", ".join(exact(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k}: {exact(v)}" for k, v in value.items()) + "}"
    return "null" if value is None else str(value)


def parameters_shown(diff: RunDiff) -> Table:
    """The parameters for a terminal: values exact (`exact`), the cases as `all N` when
    it is every case compared, else their ids."""
    table = Table(diff.parameters.columns, title=diff.parameters.title)
    for key, a, b, cases in diff.parameters.rows:
        named = f"all {diff.cases}" if len(cases) == diff.cases else ", ".join(cases)
        table.rows.append([key, exact(a), exact(b), named])
    return table


def diff_table(diff: RunDiff) -> Table:
    """The diff as one flat table (for csv), a row per case and name: `kind` is
    `parameter`, `metric`, `only_in_a` or `only_in_b`."""
    table = Table(["kind", "case_id", "name", "a", "b", "change", "change_percent"])
    table.rows += [
        ["parameter", case_id, key, a, b, None, None]
        for key, a, b, cases in diff.parameters.rows
        for case_id in cases
    ]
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
        "parameters": json_value(diff.parameters.records()),
        "metrics": json_value(diff.metrics.records()),
        "unchanged_metrics": diff.unchanged_metrics,
    }
