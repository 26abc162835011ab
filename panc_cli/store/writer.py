"""Writing a run's file safely: its first bytes, `_UndoFile` under HDF5, and `RunWriter`."""

from __future__ import annotations

import datetime as dt
import fcntl
import functools
import hashlib
import importlib.metadata
import io
import json
import math
import os
import platform
import subprocess
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager, suppress
from pathlib import Path
from typing import Any, Protocol

import h5py
import numpy as np

from panc_cli import __version__
from panc_cli.errors import ResultsError
from panc_cli.record import CaseData
from panc_cli.signals import BY_NAME, equation
from panc_cli.status import RunStatus
from panc_cli.store.format import (
    COMPONENT_AXES,
    PARTIAL,
    SCHEMA,
    WriteFault,
    _attributes,
    _text,
)
from panc_cli.store.locks import _STATE_BYTE, _WRITER_BYTE, _lock
from panc_cli.store.runs import reserve_run_id, selection_suffix

CHUNK_ROWS = 4096
STRING = h5py.string_dtype()


# HDF5 types and dataspace of what RunWriter.write_case writes, made once.
_STRING_TYPE = h5py.h5t.py_create(STRING, logical=True)  # variable-length UTF-8
_FLOAT64_TYPE = h5py.h5t.py_create(np.dtype("f8"), logical=True)
_SCALAR = h5py.h5s.create(h5py.h5s.SCALAR)
GZIP_LEVEL = 4  # h5py's default, the level of every compressed file written so far


@functools.lru_cache(maxsize=64)
def _dataset_properties(
    chunks: tuple[int, ...] | None = None, gzip: bool = False
) -> h5py.h5p.PropDCID:
    """A dataset's creation properties (no timestamps): contiguous, or in `chunks`,
    shuffled and deflated if `gzip`, and with a Fletcher-32 checksum per chunk, so that a
    damaged file is refused rather than read wrong. HDF5 copies them at each use, so one
    serves every dataset alike."""
    dcpl = h5py.h5p.create(h5py.h5p.DATASET_CREATE)
    dcpl.set_obj_track_times(False)
    if chunks is not None:
        dcpl.set_chunk(chunks)
        if gzip:
            dcpl.set_shuffle()
            dcpl.set_deflate(GZIP_LEVEL)
        dcpl.set_fletcher32()
    return dcpl


def _write_dataset(
    parent: h5py.h5g.GroupID,
    name: str,
    values: np.ndarray,
    file_type: h5py.h5t.TypeID,
    dcpl: h5py.h5p.PropDCID,
) -> h5py.h5d.DatasetID:
    """Create dataset `name` of `parent` holding `values` (C-contiguous), as `file_type`."""
    space = h5py.h5s.create_simple(values.shape)
    dataset = h5py.h5d.create(parent, name.encode(), file_type, space, dcpl=dcpl)
    dataset.write(h5py.h5s.ALL, h5py.h5s.ALL, values)
    return dataset


def _write_attribute(owner: h5py.h5g.GroupID | h5py.h5d.DatasetID, name: str, value: Any) -> None:
    """Create attribute `name` of an object that has none of that name, as h5py's
    `attrs[name] = value` would: a str, or a tuple of them, as variable-length UTF-8
    strings; a number or bool as the numpy scalar it makes (bool as h5py's enum)."""
    if isinstance(value, (str, tuple)):
        data, file_type = np.array(value, dtype=STRING), _STRING_TYPE
    else:
        data = np.asarray(value)
        file_type = h5py.h5t.py_create(data.dtype, logical=True)
    space = _SCALAR if data.ndim == 0 else h5py.h5s.create_simple(data.shape)
    attribute = h5py.h5a.create(owner, name.encode(), file_type, space)
    attribute.write(data)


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


def sha256_hex(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()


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
        file.create_group("cases")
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

    def __init__(self, fd: int) -> None:
        self.fd = fd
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
            self.undo.append((start, os.pread(self.fd, end - start, start)))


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
        try:
            self._open()
        except OSError as error:
            os.close(self._fd)
            raise ResultsError(
                f"{path}: not a panc results file (not readable as HDF5: {error}); "
                "it cannot be resumed: start a new run"
            ) from None
        if self.file.attrs.get("schema") != SCHEMA or "cases" not in self.file:
            self._let_go()
            raise ResultsError(
                f"{path}: not a panc results file (no {SCHEMA!r} schema or `cases` group); "
                "it cannot be resumed"
            )
        self.run_id = str(self.file.attrs["run_id"])
        # Files written before the choice existed were compressed.
        self.gzip = _text(self.file.attrs.get("compression", "gzip")) == "gzip"

    def _open(self) -> None:
        self._io = _UndoFile(self._fd)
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

    def finished_cases(self) -> dict[str, str]:
        """case_id -> config_sha256 of every case group that has its status."""
        cases = self.file["cases"]
        return {
            name: str(cases[name].attrs["config_sha256"])
            for name in cases
            if "status" in cases[name].attrs
        }

    def case_status(self, case_id: str) -> tuple[str, str]:
        """The status and message of a finished case group."""
        attrs = self.file["cases"][case_id].attrs
        return str(attrs["status"]), str(attrs["message"])

    def case_summary(self, case_id: str) -> tuple[dict[str, Any], dict[str, float]]:
        """The attributes and metrics of a finished case group."""
        group = self.file["cases"][case_id]
        metrics = group["metrics"].attrs if "metrics" in group else {}
        return (
            _attributes(group),
            {key: float(value) for key, value in metrics.items()},
        )

    def write_table(
        self, name: str, columns: Mapping[str, np.ndarray], attrs: Mapping[str, Any]
    ) -> None:
        """Write the group `/<name>` (replacing one written before): one 1-D dataset of
        equal length per column, text as UTF-8 strings, `attrs` as its attributes, and the
        column order in its attribute `columns`, written last; flush to disk."""
        with self._change():
            if name in self.file:
                del self.file[name]
            group = self.file.create_group(name)
            for column, values in columns.items():
                text = values.dtype == object
                group.create_dataset(column, data=values, dtype=STRING if text else values.dtype)
            for key, value in attrs.items():
                group.attrs[key] = value
            group.attrs["columns"] = list(columns)  # last: the table is whole from here

    def write_case(self, case: CaseData, metrics: Mapping[str, float]) -> None:
        """Write one case group: its attributes (`case.attrs`, docs/results.md), signals and
        metrics, then its status; flush to disk.

        Datasets, attributes and dimension scales are made with h5py's low-level API: the
        high-level one (type guessing, existence checks, lookups) costs more than HDF5's own
        work here, for the same file.
        """
        with self._change():
            self._write_case(case, metrics)

    def _write_case(self, case: CaseData, metrics: Mapping[str, float]) -> None:
        if case.case_id in self.file["cases"]:  # unfinished: a kill left it without status
            del self.file["cases"][case.case_id]
        case_group = self.file["cases"].create_group(case.case_id)
        group = case_group.id
        for key, value in case.attrs.items():
            if key != "status":
                _write_attribute(group, key, value)
        torque = str(case.attrs["torque"])

        rows = len(case.time)
        # Chunks of at most CHUNK_ROWS and of equal size, so the last is padded by little.
        chunk_rows = math.ceil(rows / math.ceil(rows / CHUNK_ROWS)) if rows else 0
        time_values = np.asarray(case.time, order="C")
        time = _write_dataset(
            group,
            "time",
            time_values,
            h5py.h5t.py_create(time_values.dtype, logical=True),
            self._layout((chunk_rows,)),
        )
        _write_attribute(time, "long_name", "time")
        _write_attribute(time, "units", "s")
        h5py.h5ds.set_scale(time, b"time")
        axes = {}
        for components, axis_name in COMPONENT_AXES.items():
            labels = np.array(components, dtype=STRING)
            axis = _write_dataset(group, axis_name, labels, _STRING_TYPE, _dataset_properties())
            _write_attribute(axis, "long_name", f"{axis_name} component")
            h5py.h5ds.set_scale(axis, axis_name.encode())
            axes[components] = axis
        for name, values in case.signals.items():
            signal = BY_NAME[name]
            values = np.asarray(values, order="C")
            layout = self._layout((chunk_rows, values.shape[1]))
            data = _write_dataset(group, name, values, _FLOAT64_TYPE, layout)
            _write_attribute(data, "long_name", signal.long_name)
            _write_attribute(data, "units", signal.units)
            _write_attribute(data, "components", signal.components)
            _write_attribute(data, "equation", equation(name, torque))
            h5py.h5ds.attach_scale(data, time, 0)
            h5py.h5ds.attach_scale(data, axes[signal.components], 1)

        metrics_group = case_group.create_group("metrics").id
        for key, value in metrics.items():
            _write_attribute(metrics_group, key, value)
        _write_attribute(group, "status", case.status)  # last: the group is complete from here

    def _layout(self, chunks: tuple[int, ...]) -> h5py.h5p.PropDCID:
        """How a dataset of time rows is stored: in `chunks`, compressed if the run says so;
        a case that failed before its first step has no rows, and HDF5 chunks no empty
        dataset."""
        return _dataset_properties(chunks, self.gzip) if chunks[0] else _dataset_properties()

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
            os.close(self._fd)
            self._fd = -1
