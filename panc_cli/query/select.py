"""Which cases and metrics a query reads: `--where`, `-m` globs and `--sort` (docs/cli.md)."""

from __future__ import annotations

import fnmatch
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass

from panc_cli.api import Case, QueryError, Run, unknown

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
