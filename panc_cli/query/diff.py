"""The diff of two runs, case by case: the parameters that differ, each metric's change."""

from __future__ import annotations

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
        "parameters": json_value(diff.parameters.records()),
        "metrics": json_value(diff.metrics.records()),
        "unchanged_metrics": diff.unchanged_metrics,
    }
