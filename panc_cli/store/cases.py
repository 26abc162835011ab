"""A results file's cases as both formats hold them (docs/results.md): format 2's case
table, configurations and grids (`Table`), and format 1's case groups (`Groups`), read
the same way: each case's attributes (format 1's names), metrics and signals.

Nothing read is trusted: a dataset that fails its checksum, or holds what the layout
cannot, raises `Damaged` naming it.
"""

from __future__ import annotations

import json
from collections.abc import Iterator, Mapping, Sequence
from typing import Any

import h5py
import numpy as np

from panc_cli.metrics import METRIC_NAMES
from panc_cli.signals import BY_NAME, SIGNALS
from panc_cli.store.format import COMPONENT_AXES, _attributes, _text, sha256_hex
from panc_cli.store.layout import (
    ATTRIBUTE_COLUMNS,
    CASE_SCALE,
    CASES,
    CONFIG_END,
    CONFIG_SHA,
    CONFIG_TEXT,
    CONFIGS,
    GRIDS,
    LAST_COLUMN,
    TIME_SCALE,
    decode,
)

# A case's signal: (time (N,) s, values (N, components), component names).
SignalValues = tuple[np.ndarray, np.ndarray, list[str]]
# One signal of several cases recorded alike: the case id of each row of values (None
# for a row no finished case holds), time (rows,) s and values (cases, rows,
# components), NaN after each case's last row.
Across = tuple[list[str | None], np.ndarray, np.ndarray]


class Damaged(Exception):
    """What of a file cannot be read as written: `what` names the dataset and why."""

    def __init__(self, what: str) -> None:
        super().__init__(what)
        self.what = what


def read(dataset: h5py.Dataset, selection: Any = ()) -> np.ndarray:
    """`dataset[selection]`; Damaged naming the dataset if a chunk fails its checksum."""
    try:
        return dataset[selection]
    except (OSError, ValueError, RuntimeError) as error:
        raise Damaged(f"{dataset.name} fails its checksum ({error})") from None


def _step(rows: int, at_most: int | None) -> int:
    """Every how many of `rows` recorded rows to read, for at most `at_most` (None: all)."""
    return 1 if at_most is None else max(1, -(-rows // at_most))


def column(group: h5py.Group, name: str, rows: int | None = None) -> np.ndarray:
    """A table column's first `rows` values (all if None), text as str (dtype object)."""
    values = raw_column(group, name, rows)
    return as_text(group[name], values)


def raw_column(group: h5py.Group, name: str, rows: int | None = None) -> np.ndarray:
    """A table column's first `rows` values (all if None) as stored: text as bytes."""
    if name not in group:
        raise Damaged(f"{group.name} has no column {name!r}")
    dataset = group[name]
    values = read(dataset, np.s_[:rows] if rows is not None else ())
    if rows is not None and len(values) < rows:
        raise Damaged(f"{dataset.name} has {len(values)} rows, not {rows}")
    return values


def as_text(dataset: h5py.Dataset, values: np.ndarray) -> np.ndarray:
    """Values read from `dataset`, its text (fixed-width UTF-8) as str (dtype object)."""
    if values.dtype.kind != "S":
        return values
    try:
        return decode(values)
    except UnicodeDecodeError:
        raise Damaged(f"{dataset.name} is not UTF-8 text") from None


class Columns(Mapping[str, np.ndarray]):
    """A table's columns, each read (and so checked) at once, its text decoded when
    first asked for: a study's JSON columns are long, and most readers need none."""

    def __init__(self, group: h5py.Group, names: Sequence[str], rows: int) -> None:
        self.group = group
        self.raw = {name: raw_column(group, name, rows) for name in names}
        self.decoded: dict[str, np.ndarray] = {}

    def __getitem__(self, name: str) -> np.ndarray:
        if name not in self.decoded:
            self.decoded[name] = as_text(self.group[name], self.raw[name])
        return self.decoded[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self.raw)

    def __len__(self) -> int:
        return len(self.raw)


class Table:
    """Format 2's cases: the rows of /cases that have their case id (written last), each
    case's configuration from /configs and its signals from its grid (/grids/<index>)."""

    def __init__(self, file: h5py.File) -> None:
        self.file = file
        table = file[CASES]
        self.rows = len(table[LAST_COLUMN]) if LAST_COLUMN in table else 0
        names = json.loads(_text(table.attrs.get("columns", "[]"))) if self.rows else []
        self.columns = Columns(table, names, self.rows)
        ids = self.columns.get(LAST_COLUMN, np.zeros(0, dtype=object)).tolist()
        self.index = {case_id: row for row, case_id in enumerate(ids)}
        if len(self.index) != len(ids):
            raise Damaged(f"{table.name}/{LAST_COLUMN} repeats a case id")
        self._configs: tuple[np.ndarray, np.ndarray] | None = None
        self._grids_checked: set[int] = set()

    def case_ids(self) -> list[str]:
        return list(self.index)

    def attrs(self, case_id: str, config: bool = True) -> dict[str, Any]:
        """The case's attributes under format 1's names (docs/results.md); with `config`,
        its `config_json` and `config_sha256` too, checked against each other."""
        row = self.index[case_id]
        found = {
            name: _python(values[row])
            for name, values in self.columns.items()
            if name in ATTRIBUTE_COLUMNS
        }
        if config:
            found["config_json"], found["config_sha256"] = self.config(
                int(self.columns["config"][row])
            )
        return found

    def all_attrs(self) -> dict[str, dict[str, Any]]:
        """Every case's attributes but its configuration, by case id, in table order."""
        lists = {
            name: values.tolist()
            for name, values in self.columns.items()
            if name in ATTRIBUTE_COLUMNS
        }
        return {
            case_id: {name: values[row] for name, values in lists.items()}
            for case_id, row in self.index.items()
        }

    def _metric_names(self) -> list[str]:
        """The metrics the table has columns for: a file of an earlier version lacks the
        metrics added since."""
        return [name for name in METRIC_NAMES if name in self.columns]

    def metrics(self, case_id: str) -> dict[str, float]:
        """The case's metrics; none for a case that recorded no sample (docs/results.md)."""
        row = self.index[case_id]
        if self.columns["rows"][row] == 0:
            return {}
        return {name: float(self.columns[name][row]) for name in self._metric_names()}

    def all_metrics(self) -> dict[str, dict[str, float]]:
        if not self.rows:
            return {}
        lists = {name: self.columns[name].tolist() for name in self._metric_names()}
        rows = self.columns["rows"].tolist()
        return {
            case_id: {name: values[row] for name, values in lists.items()} if rows[row] else {}
            for case_id, row in self.index.items()
        }

    def config_sha256(self, case_id: str) -> str:
        """The SHA-256 of the case's configuration, as /configs keeps it (its text not
        read: what a resume compares)."""
        index = int(self.columns["config"][self.index[case_id]])
        return str(self._config_columns(index)[1][index])

    def config(self, index: int) -> tuple[str, str]:
        """Configuration `index`: its canonical JSON and SHA-256 (checked)."""
        ends, shas = self._config_columns(index)
        start = int(ends[index - 1]) if index else 0
        raw = read(self.file[CONFIGS][CONFIG_TEXT], np.s_[start : int(ends[index])])
        text = raw.tobytes().decode(errors="replace")
        if sha256_hex(text) != shas[index]:
            raise Damaged(f"/{CONFIGS}/{CONFIG_TEXT}: configuration {index} fails its SHA-256")
        return text, str(shas[index])

    def _config_columns(self, index: int) -> tuple[np.ndarray, np.ndarray]:
        """/configs' `end` and `sha256` columns, read once, which hold row `index`."""
        if self._configs is None:
            group = self.file[CONFIGS]
            self._configs = column(group, CONFIG_END), column(group, CONFIG_SHA)
        if not 0 <= index < len(self._configs[0]):
            raise Damaged(f"/{CONFIGS} has no configuration {index}")
        return self._configs

    def _grid(self, case_id: str) -> tuple[h5py.Group | None, int, int]:
        """The case's grid group (None: no signal kept), its row there and its rows."""
        row = self.index[case_id]
        grid = int(self.columns["grid"][row])
        rows = int(self.columns["rows"][row])
        if grid < 0:
            return None, 0, rows
        name = f"{GRIDS}/{grid}"
        if name not in self.file:
            raise Damaged(f"/{name}, named by case {case_id}, does not exist")
        return self._checked(grid), int(self.columns["grid_row"][row]), rows

    def _checked(self, number: int) -> h5py.Group:
        """Grid `number`'s group, its scales checked once against the case table and the
        signals' declared components: what xarray reads beside the values is right."""
        group = self.file[f"{GRIDS}/{number}"]
        if number in self._grids_checked:
            return group
        held = {
            int(row): case_id
            for case_id, grid, row in zip(
                self.index, self.columns["grid"].tolist(), self.columns["grid_row"].tolist()
            )
            if grid == number
        }
        ids = column(group, CASE_SCALE)
        if any(row >= len(ids) or ids[row] != case_id for row, case_id in held.items()):
            raise Damaged(f"{group.name}/{CASE_SCALE} does not hold the case table's ids")
        for components, axis in COMPONENT_AXES.items():
            if axis in group and tuple(column(group, axis).tolist()) != components:
                raise Damaged(f"{group.name}/{axis} is not {', '.join(components)}")
        self._grids_checked.add(number)
        return group

    def signal_names(self, case_id: str) -> list[str]:
        group = self._grid(case_id)[0]
        return [] if group is None else [s.name for s in SIGNALS if s.name in group]

    def signal(self, case_id: str, name: str) -> SignalValues:
        return self.signals(case_id, [name])[name]

    def signals(self, case_id: str, names: Sequence[str]) -> dict[str, SignalValues]:
        """Signals `names` of one case (each in signal_names), its valid rows only."""
        group, at, rows = self._grid(case_id)
        assert group is not None
        row = self.index[case_id]
        time = read(group[TIME_SCALE], np.s_[:rows]).copy()
        if len(time) != rows:
            raise Damaged(f"{group.name}/{TIME_SCALE} has fewer than {rows} rows")
        if rows:
            time[-1] = self.columns["last_time"][row]
        out = {}
        for name in names:
            dataset = group[name]
            if not at < dataset.shape[0] or dataset.shape[1] < rows:
                raise Damaged(f"{dataset.name} has no row {at} of {rows} samples")
            values = read(dataset, np.s_[at, :rows, :])
            out[name] = time, values, list(BY_NAME[name].components)
        return out

    def across(self, name: str, at_most: int | None = None) -> list[Across]:
        """Signal `name` of every case that kept it, one grid at a time; with `at_most`,
        every k-th recorded row, at most that many (`_step`)."""
        found = []
        grids = self.columns["grid"].tolist() if self.rows else []
        rows = self.columns["grid_row"].tolist() if self.rows else []
        ids = self.case_ids()
        for number in sorted(set(grids) - {-1}):
            group = self._checked(number)
            if name not in group:
                continue
            step = _step(len(group[TIME_SCALE]), at_most)
            values = read(group[name], np.s_[:, ::step])
            held: list[str | None] = [None] * len(values)  # a stopped change's: None
            for i, grid in enumerate(grids):
                if grid == number:
                    if rows[i] >= len(values):
                        raise Damaged(f"{group[name].name} has no row {rows[i]}")
                    held[rows[i]] = ids[i]
            found.append((held, read(group[TIME_SCALE], np.s_[::step]), values))
        return found


class Groups:
    """Format 1's cases: one group each, /cases/<case_id>, finished once it has its
    `status` (written last); attributes and metrics as HDF5 attributes."""

    def __init__(self, file: h5py.File) -> None:
        self.file = file
        cases = file[CASES]
        self.index = {name: cases[name] for name in cases if "status" in cases[name].attrs}

    def case_ids(self) -> list[str]:
        return list(self.index)

    def attrs(self, case_id: str, config: bool = True) -> dict[str, Any]:
        return _attributes(self.index[case_id])

    def all_attrs(self) -> dict[str, dict[str, Any]]:
        return {case_id: _attributes(group) for case_id, group in self.index.items()}

    def metrics(self, case_id: str) -> dict[str, float]:
        group = self.index[case_id]
        if "metrics" not in group:
            return {}
        return {k: float(v) for k, v in group["metrics"].attrs.items()}

    def all_metrics(self) -> dict[str, dict[str, float]]:
        return {case_id: self.metrics(case_id) for case_id in self.index}

    def signal_names(self, case_id: str) -> list[str]:
        group = self.index[case_id]
        return [s.name for s in SIGNALS if s.name in group]

    def signal(self, case_id: str, name: str) -> SignalValues:
        return self.signals(case_id, [name])[name]

    def signals(self, case_id: str, names: Sequence[str]) -> dict[str, SignalValues]:
        group = self.index[case_id]
        time = read(group["time"])
        return {
            name: (time, read(group[name]), _text(group[name].attrs["components"]))
            for name in names
        }

    def across(self, name: str, at_most: int | None = None) -> list[Across]:
        """Signal `name` of every case that kept it, one case at a time; with `at_most`,
        every k-th recorded row, at most that many (`_step`)."""
        found = []
        for case_id in self.index:
            if name in self.signal_names(case_id):
                time, values, _ = self.signal(case_id, name)
                step = _step(len(time), at_most)
                found.append(([case_id], time[::step], values[np.newaxis, ::step]))
        return found


def _python(value: Any) -> Any:
    """A table value as format 1's attributes gave it: str, int, float or bool."""
    return value.item() if isinstance(value, np.generic) else value
