"""One writer per survey store: an exclusive ``fcntl.flock`` on ``DIR/.delaymap.lock``.

The lock belongs to the open file, so the kernel releases it when the holder exits however it
exits (SIGKILL and power cuts included): a stale lock file never blocks a resume. The holder
writes its pid into the file, so a second writer is refused with the holder's pid.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
from pathlib import Path

from .errors import bad_value

LOCK_FILE = ".delaymap.lock"


def holder_pid(root: str | Path) -> int | None:
    """The pid written into the lock file of ``root`` (None when absent or unreadable).

    Only meaningful while :func:`is_locked` is True.
    """
    try:
        text = (Path(root) / LOCK_FILE).read_text(errors="replace").strip()
        return int(text)
    except (OSError, ValueError):
        return None


def is_locked(root: str | Path) -> bool:
    """True when a process holds the lock of ``root`` now (read-only check)."""
    try:
        fd = os.open(Path(root) / LOCK_FILE, os.O_RDONLY | os.O_NOFOLLOW)
    except OSError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except BlockingIOError:
        return True
    finally:
        os.close(fd)
    return False


class StoreLock:
    """Context manager holding the exclusive lock of a survey directory (created if needed).

    Raises:
        DelaymapInputError: another process holds the lock (the message names its pid), or
            the directory cannot be created or written.
    """

    def __init__(self, root: str | Path, name: str = "out") -> None:
        self.root = Path(root)
        self.name = name
        self.fd: int | None = None
        self.created = False

    def __enter__(self) -> StoreLock:
        try:
            try:  # (a check for existence first would race with a second survey's mkdir)
                self.root.mkdir(parents=True)
                self.created = True
            except FileExistsError:
                pass
            fd = os.open(self.root / LOCK_FILE, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o644)
        except OSError as exc:
            raise bad_value(self.name, str(self.root), f"a writable directory ({exc.strerror})")\
                from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            pid = holder_pid(self.root)
            raise bad_value(self.name, str(self.root),
                            f"a survey directory no other process is writing: it is locked by "
                            f"pid {pid if pid is not None else 'unknown'} (wait for it to end, "
                            f"or choose another --out)") from None
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        self.fd = fd
        return self

    def __exit__(self, *exc) -> None:
        self.release()

    def release(self) -> None:
        if self.fd is not None:
            with contextlib.suppress(OSError):
                fcntl.flock(self.fd, fcntl.LOCK_UN)
                os.close(self.fd)
            self.fd = None

    def discard_if_created(self) -> None:
        """Release, and remove the directory again if this lock created it and it is empty
        but for the lock file (a refusal leaves nothing behind)."""
        self.release()
        if self.created:
            with contextlib.suppress(OSError):
                (self.root / LOCK_FILE).unlink()
                self.root.rmdir()
