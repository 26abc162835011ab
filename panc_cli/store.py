"""The HDF5 results files (docs/results.md): writing a run safely, and reading it back.

The store knows files, arrays and attributes, not what computed them: it imports
neither the engine nor the config. A run is written to `<run_id>.h5.partial` and renamed
to `<run_id>.h5` when it ends. Each case group is flushed as soon as it is written; its
`status` attribute is written last, so a group without one is unfinished.

Each change (a case, the study table, the closing status) is made under an exclusive
lock and ends with a flush; readers of a `.partial` hold a shared lock while they read,
so they only see the file as a flush left it. A failed write puts the file back as the
last flush left it (`_UndoFile`), and the run ends with a `WriteFault`.
"""

from __future__ import annotations

import datetime as dt
import errno
import fcntl
import functools
import hashlib
import importlib.metadata
import io
import json
import math
import os
import platform
import re
import shlex
import struct
import subprocess
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager, suppress
from pathlib import Path
from typing import Any, Protocol

import h5py
import numpy as np

from panc_cli import __version__
from panc_cli.record import CaseData
from panc_cli.signals import BY_NAME, SIGNALS, equation
from panc_cli.status import RunStatus
from panc_cli.vocabulary import closest, closest_first

SCHEMA = "panc-results/1"
PARTIAL = ".partial"
# A run id (docs/results.md), `<start time>-<run name>`: one file name, never a path, since
# reports and plots are written under it; `<run id>.h5.partial` fits a name of 255 bytes.
RUN_ID_LENGTH = 240
RUN_ID = re.compile(rf"(\d{{8}}T\d{{6}}Z)-[A-Za-z0-9_.-]{{1,{RUN_ID_LENGTH - 17}}}")
# Component axes shared by several signals: one dimension scale each per case group.
COMPONENT_AXES = {
    ("x", "y", "theta"): "pose",
    ("v", "omega"): "velocity",
    ("1", "2"): "channel",
    ("11", "22"): "diagonal",
}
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


class ResultsError(Exception):
    """A results file or run that cannot be used; the message says why."""


class WriteFault(Exception):
    """Writing a run's file failed (a full disk, a file-size limit, an I/O error).

    path: the file, which holds what its last flush wrote (its finished cases), unless
    `kept` is False: it could not be created and is gone; cause: the failed write's error.
    """

    def __init__(self, path: Path, cause: OSError, kept: bool = True) -> None:
        self.path, self.cause, self.kept = path, cause, kept
        name = errno.errorcode.get(cause.errno or 0, "")
        super().__init__(
            f"could not write {path}: {cause.strerror or cause}" + (f" ({name})" if name else "")
        )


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


def resume_command(
    experiment: str,
    selection: Sequence[str],
    sets: Sequence[str],
    path: Path | str,
    options: Sequence[str] = (),
) -> str:
    """The `panc run ... --resume PATH` that finishes a run of `experiment` (a path) with
    these `--only` globs and `--set` changes; `options` (where it runs: `--jobs 2`, ...)
    come before `--resume`."""
    words = ["panc run", shlex.quote(experiment)]
    words += [f"--only {shlex.quote(glob)}" for glob in selection]
    words += [f"--set {shlex.quote(given)}" for given in sets]
    return " ".join([*words, *options, "--resume", shlex.quote(str(path))])


def recorded_resume_command(attrs: Mapping[str, Any], path: Path) -> str:
    """The resume command of a run as its file's root attributes record it (the file is
    not trusted: what is not text is left out)."""
    experiment = attrs.get("experiment_path")
    selection = attrs.get("selection")
    try:
        sets = json.loads(attrs.get("set", "[]"))
    except (TypeError, ValueError):
        sets = []
    return resume_command(
        experiment if isinstance(experiment, str) and experiment else "EXPERIMENTS.yaml",
        selection.split() if isinstance(selection, str) else [],
        [given for given in sets if isinstance(given, str)] if isinstance(sets, list) else [],
        path,
    )


# Open-file-description locks (fcntl), on bytes no data reaches: neither HDF5's own flock
# nor the close of another descriptor of the file releases them.
_WRITER_BYTE = 1 << 62  # held by the one run that writes the file, from open to close
_STATE_BYTE = _WRITER_BYTE + 1  # the writer's while it changes the file, readers' while they read


def _lock(fd: int, kind: int, byte: int, wait: bool = True) -> bool:
    """Take the lock `kind` (fcntl.F_RDLCK, F_WRLCK, or F_UNLCK to release it) of one byte
    of `fd`'s file, waiting for it if `wait`; False if another holds it and not `wait`.
    A filesystem without locks, or a system without open-file-description locks (they
    are Linux's), is written and read without them."""
    command = getattr(fcntl, "F_OFD_SETLKW" if wait else "F_OFD_SETLK", None)
    if command is None:
        return True
    request = struct.pack("hhqqi4x", kind, os.SEEK_SET, byte, 1, 0)
    try:
        fcntl.fcntl(fd, command, request)
    except OSError as error:
        if error.errno in (errno.EAGAIN, errno.EACCES):
            return False
        if error.errno not in (errno.ENOLCK, errno.EOPNOTSUPP, errno.ENOSYS, errno.EINVAL):
            raise
    return True


def utc_now() -> dt.datetime:
    return dt.datetime.now(dt.timezone.utc).replace(microsecond=0)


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


def make_folder(folder: Path) -> None:
    """Create `folder` (and its parents); a path that cannot be one is the user's to fix."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise ResultsError(
            f"{folder}: cannot be used as a folder ({error.strerror or error}); "
            "give a directory path"
        ) from None


def reserve_run_id(
    results_dir: Path,
    name: str,
    now: dt.datetime,
    content: Callable[[str], bytes] = lambda run_id: b"",
) -> tuple[str, Path]:
    """Create the `.partial` file of a new run atomically; returns its id and path.

    `O_EXCL` makes two runs started at once in one directory take different ids.
    `content(run_id)` is written at once, so a kill leaves the file empty or whole.
    """
    base = f"{now.strftime('%Y%m%dT%H%M%SZ')}-{name}"
    if not RUN_ID.fullmatch(f"{base}-9999"):  # the id with the longest suffix it may take
        raise ResultsError(
            f"run name {name[:60]}...: too long for a run id ({RUN_ID_LENGTH} characters at "
            "most, its start time and a `-N` suffix included); give a shorter --name"
        )
    make_folder(results_dir)
    for n in range(1, 10_000):
        run_id = base if n == 1 else f"{base}-{n}"
        final = results_dir / f"{run_id}.h5"
        partial = results_dir / f"{run_id}.h5{PARTIAL}"
        if final.exists():
            continue
        data = content(run_id)
        try:
            fd = os.open(partial, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            continue
        except OSError as error:
            raise ResultsError(f"{partial}: cannot create the results file ({error})") from None
        try:
            view = memoryview(data)
            while view:
                view = view[os.write(fd, view) :]
        except OSError as error:
            partial.unlink()
            raise WriteFault(partial, error, kept=False) from None
        finally:
            os.close(fd)
        if final.exists():  # a run of this id was renamed between our check and our create
            partial.unlink()
            continue
        return run_id, partial
    raise ResultsError(f"{results_dir}: no free run id for {base}")


def selection_suffix(globs: Sequence[str]) -> str:
    """`-only-disturbed-neural-tnc`: what a run id says of the `--only` globs of its run."""
    parts = [re.sub(r"[^A-Za-z0-9_.-]+", "", glob).strip("-_.") or "x" for glob in globs]
    return "-only-" + "_".join(parts)[:60]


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


def _attributes(node: h5py.HLObject) -> dict[str, Any]:
    """The attributes of a file, group or dataset as Python values (text as str), the
    one way every reader here reads them."""
    return {key: _text(value) for key, value in node.attrs.items()}


def _text(value: Any) -> Any:
    if isinstance(value, bytes):
        return value.decode()
    if isinstance(value, np.ndarray) and value.dtype.kind in "OS":
        return [_text(v) for v in value.tolist()]
    if isinstance(value, np.generic):
        return value.item()
    return value


def _open_for_reading(path: Path) -> h5py.File:
    """Open with HDF5's default file locking, as h5py and xarray do elsewhere in the same
    process; a file that a run holds for writing is opened without a lock instead (only
    its finished case groups, whose status is set, are read)."""
    try:
        return h5py.File(path, "r")
    except BlockingIOError:
        return h5py.File(path, "r", locking=False)
    except OSError as error:
        if "lock" not in str(error).lower():
            raise
        return h5py.File(path, "r", locking=False)


def _current(path: Path) -> Path:
    """The file `path` names now: a `.partial` whose run has ended since is its `.h5`."""
    if path.name.endswith(PARTIAL) and not path.exists():
        final = path.with_name(path.name[: -len(PARTIAL)])
        if final.exists():
            return final
    return path


def _read_lock(path: Path) -> int | None:
    """For a `.partial`, a descriptor that holds the shared state lock: its writer's next
    change waits until this reader lets go, and this reader waits for a change under way
    (RunWriter._change). None for a complete file, which nothing writes."""
    if not path.name.endswith(PARTIAL):
        return None
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return None  # opening the file says what is wrong with it
    try:
        _lock(fd, fcntl.F_RDLCK, _STATE_BYTE)
    except BaseException:
        os.close(fd)
        raise
    return fd


class ResultsFile:
    """Read access to one results file. Use as a context manager or call `close`.

    A `.partial` is read as its last flush left it: its writer waits while it is open."""

    def __init__(self, path: str | Path) -> None:
        self.path = _current(Path(path))
        if not self.path.exists():
            raise ResultsError(f"{self.path}: no such results file")
        self._lock = _read_lock(self.path)
        try:
            self.file = _open_for_reading(self.path)
        except OSError as error:
            self._unlock()
            if _current(self.path) != self.path:  # its run ended and renamed it meanwhile
                self.__init__(self.path)
                return
            raise ResultsError(
                f"{self.path}: not a panc results file (not readable as HDF5: {error})"
            ) from None
        schema = _text(self.file.attrs.get("schema"))
        if schema is None or "cases" not in self.file:
            self.close()
            raise ResultsError(
                f"{self.path}: not a panc results file (no `schema` attribute or `cases` group)"
            )
        if schema != SCHEMA:
            self.close()
            raise ResultsError(
                f"{self.path}: results schema {schema!r} is not one this panc reads "
                f"({SCHEMA!r}); use the panc version that wrote it"
            )
        run_id = str(_text(self.file.attrs.get("run_id", "")))
        if not RUN_ID.fullmatch(run_id):
            self.file.close()
            shown = repr(run_id[:60]) + ("..." if len(run_id) > 60 else "")
            raise ResultsError(
                f"{self.path}: refused: its run id {shown} is not <YYYYmmddTHHMMSSZ>-<name> "
                f"(name: letters, digits, _ . -; {RUN_ID_LENGTH} characters in all), and "
                "reports and plots are named by it"
            )

    def __enter__(self) -> ResultsFile:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        self.file.close()
        self._unlock()

    def _unlock(self) -> None:
        if self._lock is not None:
            os.close(self._lock)
            self._lock = None

    @contextmanager
    def _intact(self) -> Iterator[None]:
        """Turn h5py's errors on damaged data into one ResultsError that says so."""
        try:
            yield
        except (OSError, KeyError, RuntimeError, ValueError) as error:
            raise ResultsError(
                f"{self.path}: the results file is damaged and cannot be read ({error}); "
                "run the experiment again"
            ) from None

    @property
    def attrs(self) -> dict[str, Any]:
        with self._intact():
            return _attributes(self.file)

    def table(self, name: str) -> tuple[dict[str, np.ndarray], dict[str, Any]] | None:
        """The columns (text as str) and attributes of the table group `/<name>`
        (`RunWriter.write_table`), or None if the file has none.

        A table without its `columns` attribute (written last) is unfinished: in a run
        that did not complete, ResultsError says so with the command that finishes it."""
        with self._intact():
            if name not in self.file:
                return None
        try:
            with self._intact():
                group = self.file[name]
                attrs = _attributes(group)
                columns = {}
                for column in attrs["columns"]:
                    data = group[column]
                    text = h5py.check_string_dtype(data.dtype) is not None
                    columns[column] = data.asstr()[()] if text else data[()]
                if len({len(values) for values in columns.values()}) > 1:
                    raise ValueError(f"the columns of /{name} differ in length")
                return columns, attrs
        except ResultsError:
            root = self.attrs
            if root.get("status") == RunStatus.COMPLETE:
                raise
            raise ResultsError(
                f"{self.path}: this run is incomplete: it was stopped while it wrote its "
                f"/{name} table (status {root.get('status')}); its finished cases are kept. "
                f"Finish it with: {recorded_resume_command(root, self.path)}"
            ) from None

    def case_ids(self) -> list[str]:
        """Ids of the finished cases (those whose status is set), in file order."""
        with self._intact():
            cases = self.file["cases"]
            return [name for name in cases if "status" in cases[name].attrs]

    def case_attrs(self, case_id: str) -> dict[str, Any]:
        group = self._group(case_id)
        with self._intact():
            return _attributes(group)

    def signal_names(self, case_id: str) -> list[str]:
        group = self._group(case_id)
        with self._intact():
            return [s.name for s in SIGNALS if s.name in group]

    def signal(self, case_id: str, name: str) -> tuple[np.ndarray, np.ndarray, list[str]]:
        """time (N,), values (N, components) and the component names of one signal.

        KeyError for a case or signal the file does not have.
        """
        if name not in self.signal_names(case_id):
            raise KeyError(name)
        group = self._group(case_id)
        with self._intact():
            data = group[name]
            return group["time"][()], data[()], _text(data.attrs["components"])

    def metrics(self, case_id: str) -> dict[str, float]:
        group = self._group(case_id)
        with self._intact():
            if "metrics" not in group:
                return {}
            return {k: float(v) for k, v in group["metrics"].attrs.items()}

    def case_data(self, case_id: str) -> CaseData:
        """Everything of one case, signals loaded, for metrics and claims."""
        attrs = self.case_attrs(case_id)
        names = self.signal_names(case_id)
        group = self._group(case_id)
        with self._intact():
            return CaseData(
                case_id=case_id,
                status=attrs["status"],
                time=group["time"][()],
                signals={name: group[name][()] for name in names},
                config=json.loads(attrs["config_json"]),
                attrs=attrs,
                metrics=self.metrics(case_id),
            )

    def cases(self) -> Iterator[CaseData]:
        for case_id in self.case_ids():
            yield self.case_data(case_id)

    def _group(self, case_id: str) -> h5py.Group:
        """The group of one case; KeyError for a case the file does not have."""
        with self._intact():
            cases = self.file["cases"]
            group = cases.get(case_id)
        if group is None:
            raise KeyError(case_id)
        return group


def _latest(folder: Path, name: str | None) -> Path:
    """The newest complete run of `folder`: named `name`, or else the newest of every case
    of its experiment (then the newest of any)."""
    runs = [path for path in list_runs(folder) if RUN_ID.fullmatch(run_id_of(path))]
    if not runs:
        raise ResultsError(f"{folder}: no runs yet; {_first_run(folder)}")
    described = []
    for path in reversed(runs):
        try:
            with _open_for_reading(path) as file:
                attrs = {k: _text(file.attrs.get(k, "")) for k in ("run_name", "selection")}
                experiment = _text(file.attrs.get("experiment_name", ""))
        except OSError:
            continue
        run_name = attrs["run_name"] or experiment
        if name is None and not attrs["selection"]:
            return path
        if name is not None and run_name == name:
            return path
        described.append(run_name)
    if name is None:
        return runs[-1]
    names = ", ".join(closest_first(name, dict.fromkeys(described)))
    raise ResultsError(f"latest:{name}: no complete run of that name in {folder}; names: {names}")


def _first_run(folder: Path) -> str:
    """The advice for a folder with no run: the command that writes one there."""
    command = f"panc run experiments.yaml --results-dir {shlex.quote(str(folder))}"
    return f"write one there with `{command}`"


def results_folder(results_dir: str | Path) -> Path:
    """`results_dir` as a folder to read runs from; `ResultsError` if it is none, naming
    the existing folder beside it whose name is closest, if one is close (a misspelling
    must not read as an empty store)."""
    folder = Path(results_dir)
    if folder.is_dir():
        return folder
    if folder.exists():
        raise ResultsError(f"{folder}: not a folder; give the folder of the results files")
    try:
        beside = [path.name for path in folder.parent.iterdir() if path.is_dir()]
    except OSError:  # the parent is missing too, or unreadable
        beside = []
    guess = closest(folder.name, beside)
    advice = _first_run(folder)
    if guess:
        advice = f"did you mean {folder.parent / guess}? Or {advice}"
    raise ResultsError(f"{folder}: no such folder, so no runs yet; {advice}")


def run_id_of(path: Path) -> str:
    """The run id a results file's name carries (its name less `.h5` or `.h5.partial`)."""
    name = path.name
    return name.removesuffix(PARTIAL).removesuffix(".h5")


def list_runs(results_dir: str | Path, partial: bool = False) -> list[Path]:
    """The results files of a directory, oldest first; with `partial`, unfinished ones too;
    `ResultsError` for a directory that does not exist (`results_folder`).

    Ordered by the UTC time their run id starts with, then by modification time (runs
    started in the same second); files whose name is not a run id come first.
    """
    folder = results_folder(results_dir)
    patterns = ("*.h5", f"*.h5{PARTIAL}") if partial else ("*.h5",)
    files = [path for pattern in patterns for path in folder.glob(pattern)]

    def order(path: Path) -> tuple[bool, str, float]:
        match = RUN_ID.fullmatch(run_id_of(path))
        return (match is not None, match.group(1) if match else "", path.stat().st_mtime)

    return sorted(files, key=order)


def run_form(run: str | None) -> str:
    """Which form of RUN `run` is: `latest` (None too), `latest:NAME`, `path` (it ends in
    `.h5` or `.partial`, or names a file) or `id` (`resolve_run`)."""
    if run is None or run == "latest":
        return "latest"
    if run.startswith("latest:"):
        return "latest:NAME"
    candidate = _current(Path(run))
    return "path" if candidate.suffix in (".h5", PARTIAL) or candidate.exists() else "id"


def resolve_run(run: str | None, results_dir: str | Path) -> Path:
    """RUN of the command line (`run_form`): a path (of a `.partial` renamed since: its
    `.h5`), a run id, `latest` (the default) or `latest:NAME`.

    `latest` is the newest complete run of every case of its experiment (not one made with
    `--only`), or if there is none the newest complete run; `latest:NAME` the newest
    complete run named NAME (`panc run --name`, by default the experiment's name).
    """
    folder = Path(results_dir)
    if run == "latest:":
        raise ResultsError("latest:: give a run name after the colon, e.g. latest:paper")
    run, form = run or "latest", run_form(run)
    if form == "latest":
        return _latest(folder, None)
    if form == "latest:NAME":
        return _latest(folder, run.split(":", 1)[1])
    if form == "path":
        candidate = _current(Path(run))
        if not candidate.exists():
            raise ResultsError(f"{candidate}: no such results file")
        return candidate
    for path in (folder / f"{run}.h5", folder / f"{run}.h5{PARTIAL}"):
        if path.exists():
            return path
    ids = [run_id_of(path) for path in list_runs(folder, partial=True)]
    if not ids:
        raise ResultsError(f"{run}: no such run; {folder} has no runs yet; {_first_run(folder)}")
    ids = closest_first(run, ids)
    shown = ", ".join(ids[:20]) + (f", ... ({len(ids)} in all)" if len(ids) > 20 else "")
    raise ResultsError(f"{run}: no such run in {folder}; the runs, closest first: {shown}")
