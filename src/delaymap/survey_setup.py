"""The checks and defaults of a survey's run options: the memory budget and the output directory.

:func:`parse_memory` reads ``max_memory`` ("4GB", bytes), :func:`default_max_memory` is the
budget without one; :func:`resolve_out` gives the survey directory and
:func:`is_writable_location` says whether it can be created and written, before any write.
"""

from __future__ import annotations

import os
from pathlib import Path

from .errors import bad_value
from .spec import SurveySpec

# Default memory budget: this fraction of the RAM available at start, shared by the chunks
# running at once (the rest for the OS, Python, Taichi and other work on the machine).
SAFE_MEMORY_FRACTION = 0.5
# Largest accepted --max-memory: 1 PiB (beyond any machine; keeps the sums in int64).
MAX_MEMORY = 2**50
DEFAULT_OUT = "results/survey"


def default_max_memory(concurrency: int = 1) -> int:
    """:data:`SAFE_MEMORY_FRACTION` of the available RAM, split over ``concurrency`` chunks."""
    try:
        import psutil

        avail = psutil.virtual_memory().available
    except ModuleNotFoundError:  # pragma: no cover - psutil comes with distributed
        avail = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    return int(SAFE_MEMORY_FRACTION * avail / max(concurrency, 1))


def parse_memory(value: int | str) -> int:
    """Bytes from an int or a string such as "4GB", "512 MiB" (1 ... 2**50)."""
    from dask.utils import parse_bytes

    allowed = f"bytes (an integer) or a size such as '4GB', at most {MAX_MEMORY} (1 PiB)"
    if isinstance(value, bool):
        raise bad_value("max_memory", value, allowed)
    try:
        n = int(value) if isinstance(value, int) else parse_bytes(str(value))
    except (ValueError, TypeError, OverflowError):
        raise bad_value("max_memory", value, allowed) from None
    if n <= 0:
        raise bad_value("max_memory", value, "a positive size")
    if n > MAX_MEMORY:
        raise bad_value("max_memory", value, allowed)
    return int(n)


def resolve_out(out_dir: str | Path | None, spec: SurveySpec) -> Path:
    """The survey directory, absolute: ``out_dir``, else the spec's run.out, else
    :data:`DEFAULT_OUT` (relative paths against the working directory).

    Raises:
        DelaymapInputError: an empty path or one with a NUL byte.
    """
    out = out_dir if out_dir is not None else spec.out or DEFAULT_OUT
    text = os.fspath(out)
    if not str(text).strip() or "\0" in str(text):
        raise bad_value("out", str(text), "a directory path (non-empty, no NUL byte)")
    return Path(os.path.abspath(text))


def is_writable_location(path: Path) -> str | None:
    """None if ``path`` (a directory, existing or not) can be created and written here, else
    the reason. Creates nothing: probes the directory (or its nearest existing ancestor) with
    :func:`os.access` and refuses a path with a non-directory component."""
    p = Path(os.path.abspath(path))
    probe = p
    while not probe.exists():
        if probe.is_symlink():
            return f"{probe} is a dangling symbolic link"
        probe = probe.parent
    if not probe.is_dir():
        return f"{probe} is not a directory"
    if not os.access(probe, os.W_OK | os.X_OK):
        return f"{probe} is not writable"
    return None
