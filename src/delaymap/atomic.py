"""Safe file writes, the project's one way of replacing a file.

:func:`atomic_open` creates a temporary file with :func:`tempfile.mkstemp` in the target's own
directory (``O_CREAT | O_EXCL``, a fresh random name, so a planted file or symlink is never
opened or followed), hands it out for writing, then flushes and fsyncs it, renames it over the
target with :func:`os.replace` (atomic on POSIX) and fsyncs the directory so the rename itself
survives a power cut. On any error the temporary file is removed and the target is untouched.

Temporary names are ``.delaymap.<target name>.<random>.tmp``: hidden (pyarrow's dataset reader
skips names starting with "."), marked as this tool's, and recognised by :func:`remove_orphans`,
which a writer holding the store lock calls to clear what a killed run left behind (a user's
own ``.x.y.tmp`` is no name of this tool's and stays).
"""

from __future__ import annotations

import contextlib
import math
import os
import re
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import BinaryIO

TMP_PREFIX = ".delaymap."
TMP_SUFFIX = ".tmp"
_TMP_RE = re.compile(r"^\.delaymap\..+\.[A-Za-z0-9_]+\.tmp$")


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
    fd, tmp = tempfile.mkstemp(prefix=f"{TMP_PREFIX}{path.name}.", suffix=TMP_SUFFIX,
                               dir=path.parent)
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


# Significant digits of the floats in every CSV table a survey or report writes: enough for
# any figure the report quotes, few enough that last-digit round-off of another machine's
# floating point does not change a committed table.
CSV_DIGITS = 8


def atomic_csv(df, path: str | Path, index: bool = False) -> Path:
    """Write the DataFrame ``df`` as CSV to ``path`` atomically, floats to CSV_DIGITS
    significant digits (also floats in columns of mixed type, which pandas' float_format
    leaves at full precision)."""
    fmt = f"%.{CSV_DIGITS}g"

    def cell(v):
        return fmt % v if isinstance(v, float) and math.isfinite(v) else v

    mixed = [c for c in df.columns if df[c].dtype == object]
    if mixed:
        df = df.copy()
        for c in mixed:
            df[c] = df[c].map(cell)
    return atomic_write(path, df.to_csv(index=index, float_format=fmt))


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
