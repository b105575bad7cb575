"""Where a survey may write: an empty or missing directory, or its own store, nothing else.

A survey directory is recognised as a delaymap store by its marker file :data:`MARKER`
(written first, before anything else, and committed with published results) or, for stores
written before the marker existed, by its delaymap ``manifest.json``. Any other
directory with content is refused before anything is written, naming the first entry that is
not the tool's (:func:`check_out_dir`). Inside its own store the tool writes only the names of
:data:`OWN_ENTRIES`; a user's other files there are never read, changed or removed, and the
subdirectories it writes into must be real directories, not symbolic links (a link would put
chunks or figures somewhere else, silently).

Store files the tool reads (manifest, run record, spec) must be regular files: a FIFO or a
device there would block a read forever, so :func:`regular_or_absent` refuses it first.
"""

from __future__ import annotations

import json
import os
import stat
import tempfile
from pathlib import Path

from .errors import bad_value

# The marker of a delaymap store (constant content: no times, hosts or paths, so a committed
# copy never changes).
MARKER = ".delaymap-store"
MARKER_TEXT = "delaymap survey store: delaymap writes here; see manifest.json and report.md\n"
# What a store holds at its top level (files and directories the tool writes or reads).
OWN_ENTRIES = frozenset({
    MARKER, ".delaymap.lock", "manifest.json", "run.json", "survey.toml", "report.md",
    "members_theory.parquet", "members", "refined", "tables", "figures", "quarantine",
    "journal.jsonl", "continuation",
})
# The subdirectories a store writes into: real directories only.
OWN_DIRS = ("members", "refined", "tables", "figures", "quarantine", "continuation")
# Where atomic writes leave temporary files when killed (the store's top level and its data
# directories; a new session or report removes them: this tool's temporary names only).
TEMP_DIRS = ("", "members", "refined", "tables", "figures", "continuation")


def is_store(path: str | Path) -> bool:
    """True when ``path`` is a directory that holds a delaymap store: its marker, or (a store
    written before the marker) a ``manifest.json`` that is a delaymap manifest (JSON with
    this tool's format number and config hash; a user's own manifest.json is not)."""
    path = Path(path)
    if (path / MARKER).is_file():
        return True
    if not regular_or_absent(path / "manifest.json", "manifest"):
        return False
    try:
        manifest = json.loads((path / "manifest.json").read_bytes())
    except (OSError, UnicodeDecodeError, ValueError):
        return False
    return (isinstance(manifest, dict) and manifest.get("format") in (1, 2)
            and isinstance(manifest.get("config_hash"), str))


def check_out_dir(out: str | Path, name: str = "out") -> None:
    """Refuse ``out`` unless it is missing, empty, or a delaymap store; refuse a store whose
    own subdirectories are symbolic links or not directories.

    Raises:
        DelaymapInputError: naming the first foreign entry (or the offending subdirectory).
    """
    out = Path(out)
    if not out.exists() and not out.is_symlink():
        return
    if not out.is_dir():
        raise bad_value(name, str(out), "a directory (or a path that does not exist yet)")
    try:
        # the lock file alone is this tool's (it is taken before anything else is written)
        entries = sorted(set(os.listdir(out)) - {".delaymap.lock"})
    except OSError as exc:
        raise bad_value(name, str(out), f"a readable directory ({exc.strerror})") from None
    if entries and not is_store(out):
        first = entries[0]
        raise bad_value(name, str(out), f"an empty directory or a delaymap survey store; it "
                        f"holds {first!r}, which delaymap did not write (choose another "
                        f"--out)")
    for sub in OWN_DIRS:
        p = out / sub
        if p.is_symlink() or (p.exists() and not p.is_dir()):
            raise bad_value(name, str(out), f"a store whose {sub}/ is a real directory (it is "
                            f"{'a symbolic link' if p.is_symlink() else 'not a directory'}; "
                            f"delaymap does not write through links)")


def write_marker(out: str | Path) -> None:
    """Write the store's marker (if absent), before anything else goes into ``out``."""
    from .atomic import atomic_write

    path = Path(out) / MARKER
    if not path.is_file():
        atomic_write(path, MARKER_TEXT)


def regular_or_absent(path: str | Path, name: str) -> bool:
    """True when ``path`` is a regular file, False when it does not exist.

    Raises:
        DelaymapInputError: it exists but is a FIFO, a device, a socket or a directory (a
            read could block forever or make no sense), or a symbolic link.
    """
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return False
    except OSError as exc:
        raise bad_value(name, str(path), f"a readable file ({exc.strerror})") from None
    if stat.S_ISLNK(st.st_mode):
        raise bad_value(name, str(path), "a regular file, not a symbolic link")
    if not stat.S_ISREG(st.st_mode):
        raise bad_value(name, str(path), "a regular file (it is a FIFO, device, socket or "
                        "directory)")
    return True


def probe_writable(out: Path, name: str = "out") -> None:
    """Create and remove a temporary file in ``out`` (DelaymapInputError if that fails)."""
    try:
        fd, tmp = tempfile.mkstemp(prefix=".probe.", suffix=".tmp", dir=out)
        os.close(fd)
        os.unlink(tmp)
    except OSError as exc:
        raise bad_value(name, str(out), f"a writable directory ({exc.strerror})") from None
