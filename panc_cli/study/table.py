"""A study's table (docs/studies.md): one row per case, its world and its metrics.

The runner makes a row of each case it writes (`row`); the results file keeps the rows as
the columnar `/study` group (`columns`), which `panc query`, the API and the claims read
instead of opening thousands of case groups. Nothing here simulates or reads config.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from panc_cli.claims import (
    OPTIONS_ATTRIBUTE,
    QUANTITIES,
    QUANTITIES_ATTRIBUTE,
    ClaimCase,
    World,
)
from panc_cli.keypaths import flat
from panc_cli.metrics import METRIC_NAMES
from panc_cli.study.world import split_world_case_id

# The case attributes (docs/results.md) a row keeps, under their column names.
ROW_ATTRIBUTES = {
    "case_id": "case_id",
    "study_case": "case",
    "study_world": "world",
    "study_point": "point",
    "study_sample": "sample",
    "scenario": "scenario",
    "knc_neural": "knc_neural",
    "torque": "torque",
    "label": "label",
    "status": "status",
    "message": "message",
    "steps_completed": "steps_completed",
    "dt": "dt",
    "record_every": "record_every",
    "wall_time_s": "wall_time_s",
}
# The row's columns, in order, that name a case and its world.
WORLD_COLUMNS = ("case", "world", "point", "sample")
# The columns of the claim quantities are their names after this.
CLAIM_PREFIX = "claim_"
QUANTITY_COLUMNS = frozenset(f"{CLAIM_PREFIX}{name}" for name in QUANTITIES)


def row(attrs: Mapping[str, Any], metrics: Mapping[str, float]) -> dict[str, Any]:
    """One case's row as the file keeps it: its identity and world (`world` the index
    point × samples + sample, `as_read` gives its id), then its swept and drawn values (from
    `study_values`, JSON), then every metric, then its claim quantities (`claim_<name>`,
    every one of claims.QUANTITIES, None where the case has none) and options
    (`claim_options`, JSON) when its group keeps them."""
    out = {column: attrs[key] for key, column in ROW_ATTRIBUTES.items() if key in attrs}
    # the values by key path as scalar columns: `robot.q0[2]`, `robot.q0.relative[0]`
    out.update(flat(json.loads(attrs.get("study_values", "{}")), components=True))
    known = [name for name in METRIC_NAMES if name in metrics]  # a group's are alphabetical
    ordered = known + sorted(set(metrics) - set(known))
    out.update({f"metric:{name}": metrics[name] for name in ordered})
    if QUANTITIES_ATTRIBUTE in attrs:
        quantities = json.loads(attrs[QUANTITIES_ATTRIBUTE])
        out.update({f"{CLAIM_PREFIX}{name}": quantities.get(name) for name in QUANTITIES})
        out[OPTIONS_ATTRIBUTE] = attrs[OPTIONS_ATTRIBUTE]
    return out


def as_read(table: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """A study table as readers give it: the file's `world` column (the index
    point × samples + sample) replaced by each row's world id (`p0.s017`, read from its
    case id), the same in every frame, dataset and command. ValueError for a case id
    that is not a world case's."""
    ids = [split_world_case_id(case_id)[1] for case_id in table["case_id"].tolist()]
    return {**table, "world": np.array(ids, dtype=object)}


def columns(rows: Sequence[Mapping[str, Any]]) -> tuple[dict[str, np.ndarray], list[str]]:
    """Rows as columns (one array of len(rows) each), and which of them are metrics.

    A metric or claim quantity column is a float; a value a case lacks is NaN (a `failed`
    case has no metrics, a CTC case no P_hat_s), in every row if no case has it. Text
    columns hold str, the others numbers or booleans as numpy makes them.
    """
    names: dict[str, None] = {}
    for item in rows:
        names.update(dict.fromkeys(item))
    out: dict[str, np.ndarray] = {}
    metrics = []
    for name in names:
        values = [item.get(name) for item in rows]
        column = name.removeprefix("metric:")
        if column != name or name in QUANTITY_COLUMNS:
            if column != name:
                metrics.append(column)
            out[column] = np.array(
                [math.nan if v is None else v for v in values], dtype=np.float64
            )
        elif all(isinstance(v, str) for v in values if v is not None):
            # "" where a row has no such value: a swept `robot.v0` is [v, w] in some
            # points (columns robot.v0[0], robot.v0[1]) and `reference` in others
            out[name] = np.array(["" if v is None else v for v in values], dtype=object)
        elif all(isinstance(v, (bool, np.bool_)) for v in values):
            out[name] = np.array(values, dtype=bool)
        elif all(isinstance(v, (int, np.integer)) for v in values):
            out[name] = np.array(values, dtype=np.int64)
        elif all(isinstance(v, (int, float, np.number)) for v in values if v is not None):
            out[name] = np.array([math.nan if v is None else v for v in values], dtype=float)
        else:
            out[name] = np.array([json.dumps(v) for v in values], dtype=object)
    return out, metrics


def quantile_summary(
    table: Mapping[str, np.ndarray], metric: str, keys: Iterable[str] = ("point", "case")
) -> list[dict[str, Any]]:
    """Per distinct `keys` (by default sweep point and case): the worlds counted, the
    median, the 5 % and 95 % quantiles and the largest value of `metric` over the worlds
    where it is a number, and the world of that largest value.

    NaN values (a case that failed, or a metric undefined for it) are left out and
    counted in `missing`.
    """
    keys = list(keys)
    values = np.asarray(table[metric], dtype=float)
    groups: dict[tuple[Any, ...], list[int]] = {}
    for index, key in enumerate(zip(*(table[k].tolist() for k in keys))):
        groups.setdefault(key, []).append(index)
    out = []
    for key, indices in groups.items():
        chosen = values[indices]
        finite = ~np.isnan(chosen)
        here = dict(zip(keys, key))
        here.update(worlds=len(indices), missing=int((~finite).sum()))
        if finite.any():
            kept = chosen[finite]
            worst = int(np.array(indices)[finite][np.argmax(kept)])
            here.update(
                median=float(np.median(kept)),
                q05=float(np.quantile(kept, 0.05)),
                q95=float(np.quantile(kept, 0.95)),
                worst=float(kept.max()),
                worst_world=str(table["world"][worst]),
            )
        else:
            here.update(
                median=math.nan,
                q05=math.nan,
                q95=math.nan,
                worst=math.nan,
                worst_world=None,
            )
        out.append(here)
    return out


def claim_worlds(table: Mapping[str, np.ndarray]) -> list[World]:
    """The worlds of a study's table (`as_read`), in its order, each with its cases as the
    claims read them: status and kind from their columns, the claim quantities from the
    `claim_<name>` columns (NaN where a case has none; absent, `ClaimCase.unrecorded`, for
    a quantity a table written before it was added has no column of) and the options from
    `claim_options` (a table written by a runner that kept them: KeyError otherwise)."""
    lists = {name: values.tolist() for name, values in table.items()}
    named = {name: f"{CLAIM_PREFIX}{name}" for name in QUANTITIES}
    quantities = {name: lists[column] for name, column in named.items() if column in lists}
    unrecorded = frozenset(QUANTITIES) - set(quantities)
    timed = "steps_completed" in lists and "dt" in lists
    absent = [math.nan] * len(lists["case_id"])
    worlds: dict[str, World] = {}
    for index, world_id in enumerate(lists["world"]):
        case = lists["case"][index]
        if world_id not in worlds:
            point, sample = lists["point"][index], lists["sample"][index]
            worlds[world_id] = World(world_id, point, sample, {})
        worlds[world_id].cases[case] = ClaimCase(
            lists["status"][index],
            lists["scenario"][index],
            lists["knc_neural"][index],
            lists["torque"][index],
            {name: values[index] for name, values in quantities.items()},
            tuple(json.loads(lists[OPTIONS_ATTRIBUTE][index])),
            unrecorded,
            # the last step's time, and the metric the claims' context reads (NaN where
            # the table has none)
            lists["steps_completed"][index] * lists["dt"][index] if timed else math.nan,
            lists.get("settling_time_e_pos", absent)[index],
        )
    return list(worlds.values())
