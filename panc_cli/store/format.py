"""The results file's format (docs/results.md): its names, its errors, and how it is read."""

from __future__ import annotations

import errno
import hashlib
import re
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from panc_cli.store import journal

SCHEMA = "panc-results/2"  # what this panc writes
FORMAT_1 = "panc-results/1"  # what earlier versions wrote, still read
PARTIAL = ".partial"
# Root attributes (text) and the attribute holding each one's SHA-256, checked on reading.
CHECKED_ATTRIBUTES = (
    ("experiment_yaml", "experiment_sha256"),
    ("experiment_resolved", "experiment_resolved_sha256"),
)
TABLE_SHA = "attrs_sha256"  # a format-2 table's attribute: the SHA-256 of the others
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


# Bytes of chunks a reader keeps per dataset: a grid's chunk holds several cases, read
# one after another (HDF5's default, 1 MiB, holds a few chunks).
READ_CACHE = 32 << 20


def _open_for_reading(path: Path) -> h5py.File:
    """Open with HDF5's default file locking, as h5py and xarray do elsewhere in the same
    process; a file that a run holds for writing is opened without a lock instead (only
    its finished cases are read). A file whose writer was killed in a change is read as
    its journal restores it (`journal.Restored`)."""
    found = journal.read(path)
    if found is not None:
        return h5py.File(journal.Restored(path, *found), "r", rdcc_nbytes=READ_CACHE)
    try:
        return h5py.File(path, "r", rdcc_nbytes=READ_CACHE)
    except BlockingIOError:
        return h5py.File(path, "r", locking=False, rdcc_nbytes=READ_CACHE)
    except OSError as error:
        if "lock" not in str(error).lower():
            raise
        return h5py.File(path, "r", locking=False, rdcc_nbytes=READ_CACHE)


def _current(path: Path) -> Path:
    """The file `path` names now: a `.partial` whose run has ended since is its `.h5`."""
    if path.name.endswith(PARTIAL) and not path.exists():
        final = path.with_name(path.name[: -len(PARTIAL)])
        if final.exists():
            return final
    return path


def sha256_hex(text: str) -> str:
    """The SHA-256 of `text` (UTF-8), hex."""
    return hashlib.sha256(text.encode()).hexdigest()
