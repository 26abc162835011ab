"""A table of plain values and its text: csv and json, both exact, and cells for people.

csv and json carry every digit (floats as their shortest round-trip text, so a reader
gets the file's numbers back bit for bit; NaN as null in json); `human` gives a cell to
4 significant digits for the terminal, where `panc_cli.query.layout` draws the tables
(docs/cli.md, "Formats").
"""

from __future__ import annotations

import csv
import io
import json
import math
import numbers
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from panc_cli.number import number

# The API (numpy, h5py) is imported where a value is turned into text: the command line
# reads FORMATS to declare its options before anything is read (`panc --help`).

FORMATS = ("table", "csv", "json")
DATA_FORMATS = ("csv", "json")


@dataclass
class Table:
    """Rows of plain values (str, int, float, bool, None, lists) under named columns."""

    columns: list[str]
    rows: list[list[Any]] = field(default_factory=list)
    title: str = ""
    key_columns: int = 1  # the first columns name a row: repeated when a table is split
    note: str = ""  # said under the rich table (csv and json leave it out)
    units: dict[str, str] = field(default_factory=dict)  # column -> unit, under its header
    # in the rich table (csv and json leave them out: docs/results.md gives them)

    def records(self) -> list[dict[str, Any]]:
        return [dict(zip(self.columns, row)) for row in self.rows]


def check_format(fmt: str, allowed: Sequence[str] = FORMATS) -> str:
    """`fmt` if it is one of `allowed`, else a `QueryError` naming them closest first."""
    if fmt not in allowed:
        from panc_cli.api import unknown

        raise unknown("format", fmt, allowed)
    return fmt


def json_value(value: Any) -> Any:
    """NaN and infinities as null, since json has no such numbers."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, list):
        return [json_value(v) for v in value]
    if isinstance(value, dict):
        return {k: json_value(v) for k, v in value.items()}
    return value


def _csv_value(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)  # the shortest text that reads back to the same float
    if isinstance(value, (list, dict)):
        return json.dumps(value)
    from panc_cli.api import attribute_text

    return attribute_text(value)


def is_number(value: Any) -> bool:
    """Whether `value` is a real number (a bool is not)."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def human(value: Any) -> str:
    """`value` for people; csv and json carry every digit."""
    if value is None:
        return "-"
    if is_number(value):
        return number(value)
    if isinstance(value, (list, dict)):
        return json.dumps(value)
    from panc_cli.api import attribute_text

    return attribute_text(value)


def to_csv(table: Table) -> str:
    """`table` as csv: its header, then its rows, every float exact."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(table.columns)
    # a float, most of a table, without a call: thousands of rows of metrics
    writer.writerows(
        [repr(v) if type(v) is float else _csv_value(v) for v in row] for row in table.rows
    )
    return buffer.getvalue()


def to_json(value: Any) -> str:
    """`value` (a Table becomes its records) as json; NaN as null."""
    records = value.records() if isinstance(value, Table) else value
    return json.dumps(json_value(records), allow_nan=False) + "\n"
