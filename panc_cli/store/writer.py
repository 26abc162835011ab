"""Writing a run's file safely: its first bytes, `_UndoFile` under HDF5, and `RunWriter`."""

from __future__ import annotations

import dataclasses
import datetime as dt
import fcntl
import importlib.metadata
import io
import json
import math
import os
import platform
import subprocess
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager, suppress
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import h5py
import numpy as np

from panc_cli import __version__
from panc_cli.errors import ResultsError
from panc_cli.metrics import METRIC_NAMES
from panc_cli.record import CaseData
from panc_cli.signals import BY_NAME, SIGNALS, equation
from panc_cli.status import RunStatus
from panc_cli.store import journal
from panc_cli.store.cases import Table, column
from panc_cli.store.format import (
    COMPONENT_AXES,
    FORMAT_1,
    PARTIAL,
    SCHEMA,
    TABLE_SHA,
    WriteFault,
    _text,
    sha256_hex,
)
from panc_cli.store.journal import Journal
from panc_cli.store.layout import (
    CASE_SCALE,
    CASES,
    CONFIG_ATTRIBUTES,
    CONFIG_CHUNK,
    CONFIG_END,
    CONFIG_SHA,
    CONFIG_TEXT,
    CONFIGS,
    GRIDS,
    LAST_COLUMN,
    TEXT,
    TIME_SCALE,
    Grid,
    case_columns,
    encode,
    signal_chunks,
    storage,
    table_chunk,
    wider,
)
from panc_cli.store.locks import _STATE_BYTE, _WRITER_BYTE, _lock
from panc_cli.store.runs import reserve_run_id, selection_suffix

STRING = h5py.string_dtype()
# A grid's datasets over cases are appended to: their first axis has no limit.
_GROWS = None


@dataclass
class _Written:
    """What the file's finished cases hold, which each batch extends: kept in memory so
    that a batch costs what it writes, not what the file holds."""

    rows: int  # of the case table
    grids: dict[Grid, tuple[int, int]]  # grid -> its number, the rows its cases hold
    configs: dict[str, int]  # SHA-256 -> row of /configs
    config_end: int  # bytes of /configs/json

    @classmethod
    def of(cls, file: h5py.File, table: Table) -> _Written:
        configs = {}
        end = 0
        if table.rows:
            group = file[CONFIGS]
            count = int(np.max(table.columns["config"])) + 1
            configs = {sha: i for i, sha in enumerate(column(group, CONFIG_SHA, count))}
            end = int(column(group, CONFIG_END, count)[-1])
        return cls(table.rows, _grids(file, table), configs, end)

    def copy(self) -> _Written:
        return dataclasses.replace(self, grids=dict(self.grids), configs=dict(self.configs))


class RunSource(Protocol):
    """What a results file records of the experiment it was run from."""

    name: str  # the experiment's name, part of the run id
    source: str  # the experiment file's path, as given to `panc run`
    text: str  # the experiment file, verbatim
    resolved_json: str  # the experiment document after every `--set`, canonical JSON
    compression: str  # "none" or "gzip"
    sets: Sequence[str]  # `--set PATH=VALUE` changes applied over `text`

    def sha256(self) -> str:
        """The SHA-256 of `text`, hex."""
        ...


def git_commit() -> str:
    """The commit of the panc source when it runs from a git checkout, else ''."""
    here = Path(__file__).resolve().parent
    try:
        done = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            cwd=here,
            capture_output=True,
            text=True,
            timeout=5,
            check=False,
        )
    except (OSError, subprocess.SubprocessError):
        return ""
    return done.stdout.strip() if done.returncode == 0 else ""


def _installed(package: str) -> str:
    """The installed version of `package` (read from its metadata, not imported), or ''."""
    try:
        return importlib.metadata.version(package)
    except importlib.metadata.PackageNotFoundError:
        return ""


def skeleton(
    run_id: str,
    experiment: RunSource,
    created: dt.datetime,
    run_name: str,
    selection: Sequence[str] = (),
) -> bytes:
    """The bytes of a new run's file: its root attributes and an empty `cases` group."""
    buffer = io.BytesIO()
    with h5py.File(buffer, "w") as file:
        attrs = file.attrs
        attrs["schema"] = SCHEMA
        attrs["run_id"] = run_id
        attrs["experiment_name"] = experiment.name
        attrs["run_name"] = run_name
        attrs["selection"] = " ".join(selection)
        attrs["created_utc"] = created.isoformat().replace("+00:00", "Z")
        attrs["status"] = RunStatus.RUNNING.value
        attrs["experiment_yaml"] = experiment.text
        attrs["experiment_sha256"] = experiment.sha256()
        attrs["experiment_resolved"] = experiment.resolved_json
        attrs["experiment_resolved_sha256"] = sha256_hex(experiment.resolved_json)
        attrs["experiment_path"] = experiment.source
        attrs["panc_version"] = __version__
        attrs["python_version"] = platform.python_version()
        attrs["numpy_version"] = np.__version__
        attrs["h5py_version"] = h5py.__version__
        attrs["numba_version"] = _installed("numba")
        attrs["platform"] = platform.platform()
        attrs["git_commit"] = git_commit()
        attrs["compression"] = experiment.compression
        attrs["set"] = json.dumps(list(experiment.sets))
        file.create_group(CASES)
    return buffer.getvalue()


class _UndoFile:
    """The file of a run as HDF5 writes it, through h5py's file-object driver (`seek`,
    `tell`, `read`, `readinto`, `write`, `truncate`, `flush`), able to go back to its last
    commit.

    HDF5 updates its metadata in place, so a write that fails halfway through a flush can
    damage what earlier flushes wrote. Here the bytes that a write overwrites below the
    committed size are kept first; when a write fails (or an interrupt lands in it), they
    are put back and what was appended is cut, so the file is again as the last commit
    left it, and from then on nothing more reaches the disk: HDF5 can let go of the file
    without writing into it. The failure is kept in `failure`, not raised: an exception
    that leaves a callback of HDF5's may land where h5py cannot pass it on (an object's
    deallocation), and leave the interpreter in a broken state.
    """

    def __init__(self, fd: int, journal: Journal) -> None:
        self.fd = fd
        self.journal = journal
        self.position = 0
        self.committed = os.fstat(fd).st_size
        self.undo: list[tuple[int, bytes]] = []  # (offset, the bytes there at the commit)
        self.failure: BaseException | None = None  # what stopped a write, if anything did
        self.restore_failure: OSError | None = None  # when even going back failed
        self.frozen = False  # writes and truncations are dropped

    def seek(self, offset: int, whence: int = os.SEEK_SET) -> int:
        if whence == os.SEEK_END:
            offset += os.fstat(self.fd).st_size
        elif whence == os.SEEK_CUR:
            offset += self.position
        self.position = offset
        return offset

    def tell(self) -> int:
        return self.position

    def read(self, size: int) -> bytes:
        data = bytearray(size)
        self.readinto(memoryview(data))
        return bytes(data)

    def readinto(self, buffer: memoryview) -> int:
        """Read at the position; past the end of the file, zeros (as HDF5's own driver)."""
        view = memoryview(buffer).cast("B")
        done = self._guarded(lambda: os.preadv(self.fd, [view], self.position)) or 0
        view[done:] = bytes(len(view) - done)
        self.position += len(view)
        return len(view)

    def write(self, data: bytes | memoryview) -> int:
        view = memoryview(data).cast("B")
        if not self.frozen:
            self._guarded(lambda: self._write(view, self.position))
        self.position += len(view)
        return len(view)

    def truncate(self, size: int | None = None) -> int:
        size = self.position if size is None else size
        if not self.frozen:
            self._guarded(lambda: (self._keep(size, self.committed), os.ftruncate(self.fd, size)))
        return size

    def flush(self) -> None:
        """Nothing: every write went to the operating system at once."""

    def commit(self) -> None:
        """Make the file as it is now the state a failure goes back to."""
        self.committed = os.fstat(self.fd).st_size
        self.undo.clear()
        self.journal.clear()

    def freeze(self) -> None:
        """Let nothing more reach the disk."""
        self.frozen = True

    def _guarded(self, step: Callable[[], Any]) -> Any:
        """`step()`; if it fails, or an interrupt lands in it, go back to the commit, keep
        why in `failure` and freeze (None is returned then)."""
        try:
            return step()
        except BaseException as error:
            if self.failure is None:
                self.failure = error
            if not self.frozen:
                self.frozen = True
                try:
                    for offset, kept in reversed(self.undo):
                        self._put(memoryview(kept), offset)
                    os.ftruncate(self.fd, self.committed)
                    self.journal.clear()
                except OSError as again:
                    self.restore_failure = again
            return None

    def _write(self, view: memoryview, offset: int) -> None:
        self._keep(offset, offset + len(view))
        self._put(view, offset)

    def _put(self, view: memoryview, offset: int) -> None:
        while view:
            done = os.pwrite(self.fd, view, offset)
            view, offset = view[done:], offset + done

    def _keep(self, start: int, end: int) -> None:
        """Keep the committed bytes of [start, end) before they change."""
        end = min(end, self.committed)
        if start < end:
            old = os.pread(self.fd, end - start, start)
            self.undo.append((start, old))
            self.journal.keep(self.committed, start, old)  # on disk before the write


class RunWriter:
    """Writes one run: root attributes first, then case groups as batches finish.

    Only one process writes a file: a second writer is refused (a lock held while the
    file is open). Each change is made under the state lock, which readers of the file
    share, and ends with a flush (`_change`).
    """

    def __init__(self, path: Path) -> None:
        """Open the `.partial` file of a run for writing: a new one (`create`), or one to
        finish (`panc run --resume`). Opening writes nothing."""
        self.path = path
        if path.stat().st_size == 0:
            raise ResultsError(
                f"{path}: this run was stopped before it wrote anything, so there is nothing "
                "to resume; delete the file and start a new run"
            )
        try:
            self._fd = os.open(path, os.O_RDWR)
        except OSError as error:
            raise ResultsError(
                f"{path}: cannot open it for writing ({error.strerror or error})"
            ) from None
        if not _lock(self._fd, fcntl.F_WRLCK, _WRITER_BYTE, wait=False):
            os.close(self._fd)
            raise ResultsError(
                f"{path}: another panc run is writing this file; wait for it to end"
            )
        self._journal = Journal(journal.path_of(path), os.fstat(self._fd).st_ino)
        try:
            _lock(self._fd, fcntl.F_WRLCK, _STATE_BYTE)
            try:  # a change its run was killed in, undone
                journal.restore(path, self._fd)
            finally:
                _lock(self._fd, fcntl.F_UNLCK, _STATE_BYTE)
            self._open()
        except OSError as error:
            os.close(self._fd)
            raise ResultsError(
                f"{path}: not a panc results file (not readable as HDF5: {error}); "
                "it cannot be resumed: start a new run"
            ) from None
        schema = _text(self.file.attrs.get("schema"))
        if schema == FORMAT_1:
            self._let_go()
            raise ResultsError(
                f"{path}: this run was written by an earlier panc, in format 1 "
                f"({FORMAT_1!r}); this panc reads it but writes format 2 only: finish it "
                "with the version that started it, or start a new run"
            )
        if schema != SCHEMA or CASES not in self.file:
            self._let_go()
            raise ResultsError(
                f"{path}: not a panc results file (no {SCHEMA!r} schema or `cases` group); "
                "it cannot be resumed"
            )
        self.run_id = str(self.file.attrs["run_id"])
        # Files written before the choice existed were compressed.
        self.gzip = _text(self.file.attrs.get("compression", "gzip")) == "gzip"
        self.expect(())
        self._written: _Written | None = None  # read from the file when first needed
        self._read_table: Table | None = None

    def _open(self) -> None:
        self._known: Known = {}  # the columns' datasets of this opening of the file
        self._io = _UndoFile(self._fd, self._journal)
        self.file = h5py.File(self._io, "r+")

    @classmethod
    def create(
        cls,
        results_dir: Path,
        experiment: RunSource,
        created: dt.datetime,
        selection: Sequence[str] = (),
        run_name: str | None = None,
    ) -> RunWriter:
        """Reserve a new run id in `results_dir` and open its `.partial` file.

        selection: the `--only` globs of a run of some of the experiment's cases; the run
        id then names them. run_name: the name in the run id (`--name`), by default the
        experiment's, and for a selection the experiment's followed by `-only-...`.
        """
        name = run_name or experiment.name + (selection_suffix(selection) if selection else "")
        _, partial = reserve_run_id(
            results_dir,
            name,
            created,
            lambda run_id: skeleton(run_id, experiment, created, name, selection),
        )
        return cls(partial)

    @contextmanager
    def _change(self, closing: bool = False) -> Iterator[None]:
        """Change the file under the exclusive state lock, and flush it (or, `closing`,
        close it): readers see the file before or after the change, never during it. A
        failed write leaves the file as the last change left it and raises WriteFault (an
        interrupt that landed in a write is raised as it came)."""
        _lock(self._fd, fcntl.F_WRLCK, _STATE_BYTE)
        try:
            try:
                yield
                if closing:
                    self.file.close()
                else:
                    self.file.flush()
            except Exception:
                if self._io.failure is None:
                    raise
            failure = self._io.failure
            if isinstance(failure, OSError):
                raise WriteFault(self.path, self._io.restore_failure or failure) from None
            if failure is not None:
                raise failure
            self._io.commit()
        finally:
            _lock(self._fd, fcntl.F_UNLCK, _STATE_BYTE)

    def record_experiment(self, experiment: RunSource) -> None:
        """Make the file's experiment the one a resume finishes it with (the same resolved
        experiment, which `panc run --resume` checked, perhaps written otherwise)."""
        with self._change():
            attrs = self.file.attrs
            attrs["experiment_yaml"] = experiment.text
            attrs["experiment_sha256"] = experiment.sha256()
            attrs["experiment_resolved"] = experiment.resolved_json
            attrs["experiment_resolved_sha256"] = sha256_hex(experiment.resolved_json)
            attrs["experiment_path"] = experiment.source
            attrs["set"] = json.dumps(list(experiment.sets))
            attrs["status"] = RunStatus.RUNNING.value

    def identity(self) -> dict[str, Any]:
        """The root attributes that say what the run is: its experiment and selection."""
        keys = (
            "experiment_name",
            "experiment_path",
            "experiment_sha256",
            "experiment_resolved",
            "experiment_resolved_sha256",
            "selection",
            "set",
        )
        return {key: _text(self.file.attrs[key]) for key in keys if key in self.file.attrs}

    def expect(self, case_ids: Sequence[str]) -> None:
        """Say which cases the run writes (those a resume kept included): a table's
        chunks span as many cases as the run has, at most, and a grid's case scale is as
        wide as the longest id."""
        self._planned = max(1, len(case_ids))
        self._id_width = max([1, *(len(case_id.encode()) for case_id in case_ids)])

    def _table(self) -> Table:
        """The file's case table as its last change left it, read once a change."""
        if self._read_table is None:
            self._read_table = Table(self.file)
        return self._read_table

    def finished_cases(self) -> dict[str, str]:
        """case_id -> config_sha256 of every finished case."""
        table = self._table()
        return {case_id: table.config_sha256(case_id) for case_id in table.case_ids()}

    def case_status(self, case_id: str) -> tuple[str, str]:
        """The status and message of a finished case."""
        attrs = self._table().attrs(case_id, config=False)
        return str(attrs["status"]), str(attrs["message"])

    def case_summary(self, case_id: str) -> tuple[dict[str, Any], dict[str, float]]:
        """The attributes (but its configuration) and metrics of a finished case: its row
        of the study table."""
        table = self._table()
        return table.attrs(case_id, config=False), table.metrics(case_id)

    def write_table(
        self, name: str, columns: Mapping[str, np.ndarray], attrs: Mapping[str, Any]
    ) -> None:
        """Write the group `/<name>` (replacing one written before): one 1-D dataset of
        equal length per column, checksummed, text as fixed-width UTF-8; `attrs` as its
        attributes (text: a number is kept inside a JSON text), with their SHA-256 in
        `attrs_sha256`, and the column order in `columns`, written last; flush to disk."""
        self._read_table = None
        with self._change():
            if name in self.file:
                del self.file[name]
            group = self.file.create_group(name, track_order=True)
            for key, values in columns.items():
                _column(group, key, values, len(values), table_chunk(len(values)))
            written = {key: _attribute(value) for key, value in attrs.items()}
            for key, value in written.items():
                group.attrs[key] = value
            group.attrs[TABLE_SHA] = sha256_hex(json.dumps(written, sort_keys=True))
            group.attrs["columns"] = json.dumps(list(columns))  # last: the table is whole

    def write_batch(self, cases: Sequence[CaseData]) -> None:
        """Write finished cases (a batch's): their signals into their grids, their
        configurations, then their rows of the case table, each row's case id last; flush
        to disk. `case.attrs` are docs/results.md's, `case.metrics` its metrics."""
        if not cases:
            return
        written, self._written = self._written, None  # unknown until the change is made
        if written is None:
            written = _Written.of(self.file, self._table())
        self._read_table = None
        with self._change():
            after = self._write_batch(cases, written.copy())
        self._written = after

    def _write_batch(self, cases: Sequence[CaseData], written: _Written) -> _Written:
        at = written.rows
        # Several cases of one grid are written together: a block of a chunk's cases.
        placed = dict.fromkeys(range(len(cases)), (-1, -1))  # index -> grid, its row
        grids: dict[Grid, list[int]] = {}
        for index, case in enumerate(cases):
            if case.signals:  # none kept: a failed case, a study's `store: []`
                grids.setdefault(self._grid_of(case), []).append(index)
        for grid, indices in grids.items():
            number, first = self._grid_group(grid, written.grids, len(indices))
            self._write_signals(number, first, grid, [cases[i] for i in indices])
            placed.update({index: (number, first + i) for i, index in enumerate(indices)})
            written.grids[grid] = number, first + len(indices)
        configs = self._write_configs(cases, written)
        kinds = case_columns(study="study_case" in cases[0].attrs)
        values: dict[str, list[Any]] = {name: [] for name in kinds}
        for index, case in enumerate(cases):
            rows = len(case.time)
            found = {**case.attrs, **case.metrics, "config": configs[index], "rows": rows}
            last = float(case.time[-1]) if rows else 0.0
            found.update(last_time=last, grid=placed[index][0], grid_row=placed[index][1])
            unknown = set(found) - set(values) - set(CONFIG_ATTRIBUTES)
            if unknown:
                raise ValueError(f"case {case.case_id}: no column for {sorted(unknown)}")
            for name, kept in values.items():
                kept.append(found.get(name, math.nan))
        group = self.file[CASES]
        if not at:
            group.attrs["columns"] = json.dumps(list(values))
            group.attrs["metrics"] = json.dumps(list(METRIC_NAMES))
        for name in [*(n for n in values if n != LAST_COLUMN), LAST_COLUMN]:
            data = np.array(values[name], dtype=object if kinds[name] == TEXT else kinds[name])
            rows = table_chunk(self._planned)
            _column(group, name, data, at + len(cases), rows, at, known=self._known)
        written.rows = at + len(cases)
        return written

    def _grid_of(self, case: CaseData) -> Grid:
        attrs = case.attrs
        return Grid(
            str(attrs["torque"]),
            float(attrs["dt"]),
            int(attrs["steps"]),
            int(attrs["record_every"]),
            tuple(signal.name for signal in SIGNALS if signal.name in case.signals),
        )

    def _grid_group(
        self, grid: Grid, known: dict[Grid, tuple[int, int]], cases: int
    ) -> tuple[int, int]:
        """The number of `grid`'s group among the `known` ones, and its first row not
        held by a finished case (rows past it are a stopped change's, written over). A
        new group, added to `known`, has chunks of at most `cases`, the cases of the
        batch that makes it."""
        if grid in known:
            return known[grid]
        taken = {number for number, _ in known.values()}
        number = min(set(range(len(taken) + 1)) - taken)
        known[grid] = number, 0
        grids = self.file.require_group(GRIDS)
        if str(number) in grids:  # made by a change that did not finish
            del grids[str(number)]
        group = grids.create_group(str(number), track_order=True)
        group.attrs["torque"] = grid.torque
        time = grid.time()
        rows = len(time)
        scale = _create(group, TIME_SCALE, time)
        scale.attrs["long_name"], scale.attrs["units"] = "time", "s"
        scale.make_scale(TIME_SCALE)
        ids = group.create_dataset(
            CASE_SCALE,
            shape=(0,),
            maxshape=(_GROWS,),
            dtype=f"S{self._id_width}",
            **storage((cases,)),
        )
        ids.attrs["long_name"], ids.attrs["_Encoding"] = "case id", "utf-8"
        ids.make_scale(CASE_SCALE)
        axes = {}
        for name in grid.signals:
            components = BY_NAME[name].components
            if components not in axes:
                axis = _create(group, COMPONENT_AXES[components], encode(components))
                axis.attrs["long_name"] = f"{COMPONENT_AXES[components]} component"
                axis.make_scale(COMPONENT_AXES[components])
                axes[components] = axis
            signal = BY_NAME[name]
            chunks = signal_chunks(cases, rows, len(components))
            data = group.create_dataset(
                name,
                shape=(0, rows, len(components)),
                maxshape=(_GROWS, rows, len(components)),
                dtype=np.float64,
                **storage(chunks, self.gzip, fill=math.nan),
            )
            data.attrs["long_name"] = signal.long_name
            data.attrs["units"] = list(signal.units)
            data.attrs["components"] = list(components)
            data.attrs["equation"] = equation(name, grid.torque)
            data.dims[0].attach_scale(ids)
            data.dims[1].attach_scale(scale)
            data.dims[2].attach_scale(axes[components])
        return number, 0

    def _write_signals(
        self, number: int, first: int, grid: Grid, cases: Sequence[CaseData]
    ) -> None:
        """Write `cases` into grid `number`'s datasets from row `first`, NaN after a
        case's last row, a chunk's worth of cases at a time (a batch is not copied
        whole)."""
        group = self.file[GRIDS][str(number)]
        time = grid.time()
        for case in cases:  # the grid's times are the case's: all but a stop's are k dt
            if not np.array_equal(case.time[:-1], time[: len(case.time) - 1]):
                raise ValueError(f"case {case.case_id}: its times are not its grid's, k dt")
        ids = group[CASE_SCALE]
        end = first + len(cases)
        names = encode([case.case_id for case in cases], ids.dtype.itemsize)
        if names.dtype.itemsize > ids.dtype.itemsize:
            raise ValueError("a case id is longer than RunWriter.expect was told")
        ids.resize((end,))
        ids[first:end] = names
        for name in grid.signals:
            data = group[name]
            data.resize((end, *data.shape[1:]))
            across = data.chunks[0]
            start = first
            while start < end:
                stop = min(end, (start // across + 1) * across)
                block = np.full((stop - start, *data.shape[1:]), math.nan)
                for offset, case in enumerate(cases[start - first : stop - first]):
                    values = case.signals[name]
                    block[offset, : len(values)] = values
                data[start:stop] = block
                start = stop

    def _write_configs(self, cases: Sequence[CaseData], written: _Written) -> list[int]:
        """Each case's row of /configs, a configuration written once however many cases
        share it (`written` is told of those added)."""
        count, start = len(written.configs), written.config_end
        shas: list[str] = []
        ends: list[int] = []
        added: list[bytes] = []
        out = []
        for case in cases:
            sha = str(case.attrs["config_sha256"])
            if sha not in written.configs:
                raw = str(case.attrs["config_json"]).encode()
                written.configs[sha] = count + len(shas)
                written.config_end += len(raw)
                shas.append(sha)
                ends.append(written.config_end)
                added.append(raw)
            out.append(written.configs[sha])
        if added:
            group = self.file.require_group(CONFIGS)
            blob = np.frombuffer(b"".join(added), dtype=np.uint8)
            size = written.config_end
            chunk = min(CONFIG_CHUNK, len(blob))  # of a new /configs: its first batch's
            _column(group, CONFIG_TEXT, blob, size, chunk, start, self.gzip, self._known)
            rows = table_chunk(self._planned)
            ends_added = np.array(ends)
            _column(
                group, CONFIG_END, ends_added, count + len(ends), rows, known=self._known, at=count
            )
            sha_column = np.array(shas, dtype=object)
            _column(
                group, CONFIG_SHA, sha_column, count + len(shas), rows, count, known=self._known
            )
        return out

    def close(self, status: RunStatus | str) -> Path:
        """Set the run's status (a RunStatus or its word); a complete run is renamed from
        `.partial` to `.h5`.

        After a failed write the file is opened again, as the last change left it, to
        record `status`; WriteFault if that fails too (the file keeps that last state)."""
        status = RunStatus(status)
        try:
            if self._io.frozen:
                self._let_go(keep_lock=True)
                try:
                    self._open()
                except OSError as error:
                    raise WriteFault(self.path, error) from None
            with self._change(closing=True):
                self.file.attrs["status"] = status.value
            self._journal.close()  # empty once the change is made
            if status == RunStatus.COMPLETE and self.path.name.endswith(PARTIAL):
                final = self.path.with_name(self.path.name[: -len(PARTIAL)])
                try:
                    os.replace(self.path, final)
                except OSError as error:
                    raise WriteFault(self.path, error) from None
                self.path = final
        finally:
            self._let_go()
        return self.path

    def abandon(self) -> None:
        """Close without writing anything (the file stays as it was, resumable)."""
        self._let_go()

    def _let_go(self, keep_lock: bool = False) -> None:
        """Close the HDF5 file without letting it write (it may be in any state after a
        failed write), and with it the descriptor and its lock, unless `keep_lock`."""
        self._io.freeze()
        with suppress(OSError, RuntimeError, ValueError):  # what HDF5 fails to do is moot
            self.file.close()
        if not keep_lock and self._fd >= 0:
            self._journal.close()
            os.close(self._fd)
            self._fd = -1


def _attribute(value: Any) -> str | list[str]:
    """A table's attribute as written: text, or a list of texts; a number would escape
    the checksums, so it is refused (it belongs in a JSON text)."""
    if isinstance(value, str):
        return value
    if isinstance(value, (list, tuple)) and all(isinstance(item, str) for item in value):
        return list(value)
    raise TypeError(f"a table attribute is text or a list of texts, not {value!r}")


def _grids(file: h5py.File, table: Table) -> dict[Grid, tuple[int, int]]:
    """The grids the finished cases use: each one's number and the rows they hold."""
    found: dict[Grid, tuple[int, int]] = {}
    if not table.rows:
        return found
    columns = table.columns
    for row in range(table.rows):
        number = int(columns["grid"][row])
        if number < 0:
            continue
        group = file[GRIDS][str(number)]
        grid = Grid(
            str(columns["torque"][row]),
            float(columns["dt"][row]),
            int(columns["steps"][row]),
            int(columns["record_every"][row]),
            tuple(signal.name for signal in SIGNALS if signal.name in group),
        )
        used = found.get(grid, (number, 0))[1]
        found[grid] = number, max(used, int(columns["grid_row"][row]) + 1)
    return found


def _create(group: h5py.Group, name: str, values: np.ndarray) -> h5py.Dataset:
    """A checksummed dataset of fixed size holding `values` (text: fixed-width UTF-8)."""
    if values.dtype.kind == "S":
        dataset = group.create_dataset(name, data=values, **storage((len(values),)))
        dataset.attrs["_Encoding"] = "utf-8"
        return dataset
    chunks = (max(1, len(values)), *values.shape[1:])
    return group.create_dataset(name, data=values, **storage(chunks))


# The datasets of the columns a writer appends to, by path: HDF5's dataset and its
# dtype, looked up once (a batch of one case appends to some 60 columns).
Known = dict[str, tuple[h5py.h5d.DatasetID, np.dtype]]


def _column(
    group: h5py.Group,
    name: str,
    values: np.ndarray,
    length: int,
    chunk: int,
    at: int = 0,
    gzip: bool = False,
    known: Known | None = None,
) -> None:
    """Make column `name` of `group` `length` long with `values` from row `at` (what
    was there before `at` kept; text, dtype object, as fixed-width UTF-8, the column
    made wider when a value needs it). A new column is resizable, in chunks of `chunk`
    rows, checksummed. `known`: the writer's datasets already looked up."""
    known = {} if known is None else known
    path = f"{group.name}/{name}"
    if values.dtype == object:
        values = encode(values.tolist())
    if path not in known and name in group:
        dataset = group[name]
        known[path] = dataset.id, dataset.dtype
    if path in known and known[path][1].kind == "S":
        width = known[path][1].itemsize
        if values.dtype.itemsize > width:
            kept = group[name][:at]
            chunk = group[name].chunks[0]
            del group[name], known[path]
            widened = kept.astype(f"S{wider(width, values.dtype.itemsize)}")
            _column(group, name, widened, at, chunk, known=known)
        values = values.astype(known[path][1])
    if path not in known:
        dataset = group.create_dataset(
            name,
            shape=(0,),
            maxshape=(_GROWS,),
            dtype=values.dtype,
            **storage((chunk,), gzip),
        )
        if values.dtype.kind == "S":
            dataset.attrs["_Encoding"] = "utf-8"
        known[path] = dataset.id, dataset.dtype
    dataset_id = known[path][0]
    dataset_id.set_extent((length,))
    if len(values):
        space = dataset_id.get_space()
        space.select_hyperslab((at,), (len(values),))
        memory = h5py.h5s.create_simple((len(values),))
        dataset_id.write(memory, space, np.ascontiguousarray(values, dtype=known[path][1]))
