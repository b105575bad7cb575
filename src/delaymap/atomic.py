"""Safe file writes, the project's one way of replacing a file.

:func:`atomic_open` creates a temporary file with :func:`tempfile.mkstemp` in the target's own
directory (``O_CREAT | O_EXCL``, a fresh random name, so a planted file or symlink is never
opened or followed), hands it out for writing, then flushes and fsyncs it, renames it over the
target with :func:`os.replace` (atomic on POSIX) and fsyncs the directory so the rename itself
survives a power cut. On any error the temporary file is removed and the target is untouched.

Temporary names are ``.<target name>.<random>.tmp``: hidden (pyarrow's dataset reader skips
names starting with "."), and recognised by :func:`remove_orphans`, which a writer holding the
store lock calls to clear what a killed run left behind.
"""

from __future__ import annotations

import contextlib
import os
import re
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import BinaryIO

TMP_SUFFIX = ".tmp"
_TMP_RE = re.compile(r"^\..+\.[A-Za-z0-9_]+\.tmp$")


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def fsync_dir(directory: str | Path) -> None:
    """fsync a directory (makes a rename or a new entry in it durable)."""
    fd = os.open(directory, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_open(path: str | Path) -> Iterator[BinaryIO]:
    """Context manager: a binary file that replaces ``path`` atomically when the block ends.

    The parent directory must exist. Raises whatever the block or the file system raises
    (OSError on a read-only location, a full disk, ...), with ``path`` unchanged.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=TMP_SUFFIX, dir=path.parent)
    try:
        os.fchmod(fd, 0o666 & ~_umask())  # mkstemp makes 0600; a result file is 0666 - umask
        with os.fdopen(fd, "wb") as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    fsync_dir(path.parent)


def atomic_write(path: str | Path, data: bytes | str) -> Path:
    """Replace ``path`` with ``data`` (str is written as UTF-8) atomically; returns ``path``."""
    if isinstance(data, str):
        data = data.encode("utf-8")
    with atomic_open(path) as f:
        f.write(data)
    return Path(path)


def is_temp_name(name: str) -> bool:
    """True for the names :func:`atomic_open` gives its temporary files."""
    return bool(_TMP_RE.match(name))


def remove_orphans(directory: str | Path) -> list[Path]:
    """Remove the temporary files of :func:`atomic_open` in ``directory`` (not recursive).

    Call it only while no other writer can be active there (the store lock is held).
    Returns the paths removed; a missing directory is no error.
    """
    directory = Path(directory)
    removed = []
    try:
        entries = list(directory.iterdir())
    except (FileNotFoundError, NotADirectoryError):
        return removed
    for p in entries:
        if is_temp_name(p.name) and (p.is_symlink() or p.is_file()):
            with contextlib.suppress(FileNotFoundError):
                p.unlink()
                removed.append(p)
    return removed
