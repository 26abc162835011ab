"""Files a user keeps (reports, plots, exports): complete under their final name, or absent.

Each is written to a temporary name beside its final one, flushed to disk and renamed
over it when complete (`os.replace`, atomic within a folder). Interrupted (Ctrl-C,
SIGTERM) or failed (a full disk, a file-size limit), nothing stands under the final
name that was not completed there, and an older file of that name is left as it was.
A process killed outright may leave its temporary file, whose name starts with `.`
and ends with `.tmp`.
"""

from __future__ import annotations

import os
import secrets
from collections.abc import Iterator
from contextlib import contextmanager, suppress
from pathlib import Path

from panc_cli import interrupts


class OutputError(Exception):
    """An output could not be written (exit 1): the message names the file and the cause."""


def temporary_name(path: Path) -> Path:
    """`.<name>.<random>.tmp` in the folder of `path`: hidden, and in no glob of `*.<ext>`."""
    return path.with_name(f".{path.name}.{secrets.token_hex(4)}.tmp")


def _sync(path: Path) -> None:
    """Flush `path` (a file or a folder) to the disk."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


@contextmanager
def atomic_output(path: Path) -> Iterator[Path]:
    """The temporary path to write `path`'s content to; renamed to `path` when the block
    ends without an error.

    The temporary file is created (empty, with the permissions a new file gets) in the
    folder of `path`, which must exist; the block's writer opens and closes it. Any
    exception from the block, a signal received meanwhile (interrupts.py), or an OSError
    while syncing or renaming, removes it; an OSError becomes an `OutputError` naming
    `path` and the cause.
    """
    temporary = temporary_name(path)
    try:
        os.close(os.open(temporary, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o666))
    except OSError as error:
        raise failed(path, error) from None
    try:
        yield temporary
        _sync(temporary)
        # A signal whose KeyboardInterrupt was swallowed where it landed (a weakref's
        # callback, a worker pool's wait) still keeps the older file.
        interrupts.check()
        os.replace(temporary, path)
    except BaseException as error:
        temporary.unlink(missing_ok=True)
        if isinstance(error, OSError):
            raise failed(path, error) from None
        raise
    # The rename itself made durable; the file is complete whatever this says.
    with suppress(OSError):
        _sync(path.parent)


def failed(path: Path, error: OSError) -> OutputError:
    """The error of `path` not written because of `error`, saying what stands there now.

    For a write to `path` made within another output's block (`atomic_output` names the
    file of the innermost block that an OSError leaves)."""
    cause = error.strerror or str(error) or type(error).__name__
    there = (
        f"the {path.name} that was there is unchanged"
        if path.exists()
        else f"no {path.name} was written"
    )
    return OutputError(f"{path}: cannot write it ({cause}); {there}")
