"""A run's undo journal (docs/results.md): the bytes a change overwrites, kept on disk
before they are overwritten, so that a run killed in the middle of a change leaves a file
that can be put back as its last flush left it.

A change appends to existing datasets, and HDF5 rewrites their metadata in place: a kill
between two of its writes would leave a mix of both states. So, from the first write of
a change that lands below the committed size, `<file>.journal` holds that size and each
overwritten range's old bytes, written before the range is; the flush that ends the
change empties it. A journal that is not empty when nobody is writing belongs to a
killed change: a resume puts its bytes back (`restore`), a reader reads the file through
them (`Restored`).
"""

from __future__ import annotations

import io
import os
import struct
from pathlib import Path

SUFFIX = ".journal"
# The file's inode (a journal left beside another file of the name is not its) and its
# committed size.
_HEADER = struct.Struct("<QQ")
_RECORD = struct.Struct("<QQ")  # a range's offset and length, its bytes after it

Records = list[tuple[int, bytes]]


def path_of(results: Path) -> Path:
    """The journal of the results file `results`."""
    return results.with_name(results.name + SUFFIX)


class Journal:
    """The journal a writer keeps for its file: `keep` before an overwrite, `clear` once
    the change is flushed."""

    def __init__(self, path: Path, inode: int) -> None:
        self.path, self.inode = path, inode
        self.fd = -1
        self.end = 0  # bytes written since the last clear

    def keep(self, committed: int, offset: int, old: bytes) -> None:
        """Record that the file's bytes at `offset` were `old` at its commit (of size
        `committed`), before they are overwritten."""
        if self.fd < 0:
            self.fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        if self.end == 0:
            self._put(_HEADER.pack(self.inode, committed))
        self._put(_RECORD.pack(offset, len(old)) + old)

    def clear(self) -> None:
        if self.end:
            os.ftruncate(self.fd, 0)
            self.end = 0

    def close(self) -> None:
        """Close it, and remove it if it holds nothing to undo."""
        if self.fd >= 0:
            os.close(self.fd)
            self.fd = -1
        if self.end == 0 and self.path.exists():
            self.path.unlink()

    def _put(self, data: bytes) -> None:
        view = memoryview(data)
        while view:
            done = os.pwrite(self.fd, view, self.end)
            view, self.end = view[done:], self.end + done


def read(results: Path) -> tuple[int, Records] | None:
    """The committed size and the kept ranges of `results`' journal, or None if it has
    none to undo (none, an empty one, or one left beside another file of its name). A
    record cut short by the kill is dropped: its range was not overwritten yet, since a
    range is kept before it is written."""
    try:
        data = path_of(results).read_bytes()
        inode = os.stat(results).st_ino
    except FileNotFoundError:
        return None
    if len(data) < _HEADER.size:
        return None
    kept_inode, committed = _HEADER.unpack_from(data)
    if kept_inode != inode:
        return None
    records: Records = []
    at = _HEADER.size
    while at + _RECORD.size <= len(data):
        offset, length = _RECORD.unpack_from(data, at)
        start = at + _RECORD.size
        if start + length > len(data):
            break
        records.append((offset, data[start : start + length]))
        at = start + length
    return committed, records


def restore(results: Path, fd: int) -> None:
    """Put back what `results`' journal kept (the latest first, so the oldest bytes of a
    range win), cut the file to its committed size, and empty the journal. `fd`: the
    file, open for writing."""
    found = read(results)
    if found is None:
        path_of(results).unlink(missing_ok=True)
        return
    committed, records = found
    for offset, old in reversed(records):
        view = memoryview(old)
        while view:
            done = os.pwrite(fd, view, offset)
            view, offset = view[done:], offset + done
    os.ftruncate(fd, committed)
    os.truncate(path_of(results), 0)


class Restored(io.RawIOBase):
    """A results file read as its journal would restore it, for a reader of a file whose
    writer was killed in a change (HDF5 reads it through h5py's file-object driver)."""

    def __init__(self, results: Path, committed: int, records: Records) -> None:
        self.fd = os.open(results, os.O_RDONLY)
        self.size = committed
        self.records = records
        self.position = 0

    def seekable(self) -> bool:
        return True

    def readable(self) -> bool:
        return True

    def seek(self, offset: int, whence: int = os.SEEK_SET) -> int:
        base = {os.SEEK_SET: 0, os.SEEK_CUR: self.position, os.SEEK_END: self.size}[whence]
        self.position = base + offset
        return self.position

    def tell(self) -> int:
        return self.position

    def readinto(self, buffer: memoryview) -> int:  # type: ignore[override]
        view = memoryview(buffer).cast("B")
        start, end = self.position, min(self.position + len(view), self.size)
        if end <= start:
            return 0
        data = bytearray(os.pread(self.fd, end - start, start).ljust(end - start, b"\0"))
        for offset, old in reversed(self.records):
            low, high = max(start, offset), min(end, offset + len(old))
            if low < high:
                data[low - start : high - start] = old[low - offset : high - offset]
        view[: end - start] = data
        self.position = end
        return end - start

    def close(self) -> None:
        if self.fd >= 0:
            os.close(self.fd)
            self.fd = -1
        super().close()
