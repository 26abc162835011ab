"""Format 2's layout (docs/results.md): the case table's columns, the time grids that
hold the signals, how datasets are chunked, and text as checksummed bytes.

Every dataset of a format-2 file is chunked with a Fletcher-32 checksum per chunk, text
included: a text column is fixed-width UTF-8 (NUL-padded, with `_Encoding`, which
xarray decodes), not variable-length strings, whose bytes HDF5 keeps outside the
checksummed chunks. A number is never an attribute.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np

from panc_cli.metrics import METRIC_NAMES

CASES = "cases"  # the case table: one row per finished case
CONFIGS = "configs"  # the distinct resolved case configurations
GRIDS = "grids"  # /grids/<index>: the signals of the cases of one time grid
CONFIG_TEXT, CONFIG_END, CONFIG_SHA = "json", "end", "sha256"
CASE_SCALE, TIME_SCALE = "case", "time"
# The column written last in each change: a row is finished when it has its case id.
LAST_COLUMN = "case_id"

TEXT, INT, FLOAT, BOOL = np.dtype("S1"), np.dtype("i8"), np.dtype("f8"), np.dtype("?")

# A case's attributes (docs/results.md) as the case table's columns, by type; a case of
# no study has none of the `study_` and `claim_` ones.
ATTRIBUTE_COLUMNS: dict[str, np.dtype] = {
    "case_id": TEXT,
    "scenario": TEXT,
    "knc_neural": BOOL,
    "torque": TEXT,
    "label": TEXT,
    "status": TEXT,
    "message": TEXT,
    "steps": INT,
    "steps_completed": INT,
    "dt": FLOAT,
    "record_every": INT,
    "wall_time_s": FLOAT,
    "study_case": TEXT,
    "study_world": INT,
    "study_point": INT,
    "study_sample": INT,
    "study_values": TEXT,
    "claim_quantities": TEXT,
    "claim_options": TEXT,
}
# Where a case's configuration and signals are: its row of /configs, the number of rows
# it recorded, the time of the last (the step it stopped at, for a case that stopped
# between two recorded steps), its grid (-1: none kept) and its row there.
STORAGE_COLUMNS: dict[str, np.dtype] = {
    "config": INT,
    "rows": INT,
    "last_time": FLOAT,
    "grid": INT,
    "grid_row": INT,
}
# Attributes read from /configs rather than the case table.
CONFIG_ATTRIBUTES = ("config_json", "config_sha256")

TABLE_CHUNK = 4096  # rows of a table column's chunk, at most
TIME_CHUNK = 256  # time rows of a signal's chunk, at most
SIGNAL_CHUNK_BYTES = 1 << 17  # a signal chunk's size, about: cases x time x components
CONFIG_CHUNK = 1 << 16  # bytes of the configurations' text per chunk
GZIP_LEVEL = 4  # h5py's default, the level of every compressed file written so far


def case_columns(study: bool) -> dict[str, np.dtype]:
    """The case table's columns, in order: attributes, storage, then every metric."""
    attributes = {
        name: kind
        for name, kind in ATTRIBUTE_COLUMNS.items()
        if study or not name.startswith(("study_", "claim_"))
    }
    return {**attributes, **STORAGE_COLUMNS, **dict.fromkeys(METRIC_NAMES, FLOAT)}


class Grid(NamedTuple):
    """What the cases of one signal group share: their torque law (a signal's equation
    depends on it), dt (s), planned steps n and recording interval, and kept signals."""

    torque: str
    dt: float
    steps: int
    record_every: int
    signals: tuple[str, ...]

    def recorded_steps(self) -> np.ndarray:
        """The steps recorded: every `record_every`-th, and always the last, n. (rows,)"""
        kept = np.arange(0, self.steps + 1, self.record_every, dtype=np.int64)
        return kept if kept[-1] == self.steps else np.append(kept, self.steps)

    def time(self) -> np.ndarray:
        """The recorded times k dt, s, as the kernel computes them. (rows,)"""
        return self.recorded_steps().astype(np.float64) * self.dt


def storage(
    chunks: tuple[int, ...], gzip: bool = False, fill: float | None = None
) -> dict[str, Any]:
    """How a dataset is stored (h5py's `create_dataset` options): in `chunks`, shuffled
    and deflated if `gzip`, a Fletcher-32 checksum per chunk (so a damaged file is
    refused rather than read wrong), `fill` where nothing was written, and no
    timestamps (equal runs, equal bytes)."""
    options: dict[str, Any] = {
        "chunks": tuple(max(1, size) for size in chunks),
        "fletcher32": True,
        "track_times": False,
    }
    if gzip:
        options.update(compression="gzip", compression_opts=GZIP_LEVEL, shuffle=True)
    if fill is not None:
        options["fillvalue"] = fill
    return options


def signal_chunks(cases: int, rows: int, components: int) -> tuple[int, int, int]:
    """A signal's chunk over (cases, time, components): one case's signal and one time
    of every case both read a few chunks of about SIGNAL_CHUNK_BYTES."""
    time = _even(rows, TIME_CHUNK)
    return _even(cases, SIGNAL_CHUNK_BYTES // (time * components * 8)), time, components


def _even(size: int, most: int) -> int:
    """The length of the fewest equal parts of `size`, each at most `most`, so that the
    last chunk is padded by little."""
    size, most = max(1, size), max(1, most)
    return math.ceil(size / math.ceil(size / most))


def table_chunk(rows: int) -> int:
    return max(1, min(rows, TABLE_CHUNK))


def encode(texts: Sequence[str], width: int = 1) -> np.ndarray:
    """Text as fixed-width UTF-8 bytes, at least `width` wide. (len(texts),)"""
    raw = [text.encode() for text in texts]
    size = max([width, *map(len, raw)])
    return np.array(raw, dtype=f"S{size}")


def decode(values: np.ndarray) -> np.ndarray:
    """Fixed-width UTF-8 bytes as an array of str (dtype object)."""
    return np.array([value.decode() for value in values.tolist()], dtype=object)


def wider(width: int, needed: int) -> int:
    """The width a text column grows to: half as wide again, so a run of longer texts
    copies it a few times, not once a batch."""
    return max(needed, math.ceil(width * 1.5))
