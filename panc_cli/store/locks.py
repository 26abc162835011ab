"""The locks of a results file: one writer at a time; readers see it as a flush left it."""

from __future__ import annotations

import errno
import fcntl
import os
import struct
from pathlib import Path

from panc_cli.store.format import PARTIAL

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
