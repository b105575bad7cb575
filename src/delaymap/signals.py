"""Signals during long work: a survey stops after the current block (:class:`stop_on_signals`);
a phase that cannot stop cleanly (the report) ends at once with a message
(:func:`raise_on_signals`). Handlers are installed in the main thread only and restored."""

from __future__ import annotations

import contextlib
import signal
import sys
import threading
from collections.abc import Callable


@contextlib.contextmanager
def raise_on_signals():
    """Context: SIGINT and SIGTERM raise KeyboardInterrupt (main thread only), so a signal
    during a phase that cannot stop cleanly (the report) still ends it with a message."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handle(signum, frame):
        raise KeyboardInterrupt

    saved = {sig: signal.signal(sig, handle) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for sig, handler in saved.items():
            signal.signal(sig, handler)


class stop_on_signals:
    """Context: SIGINT/SIGTERM set ``stop`` (a second one raises KeyboardInterrupt).

    Handlers are installed only in the main thread and restored on exit.
    """

    def __init__(self, stop: threading.Event) -> None:
        self.stop = stop
        self.saved: dict[int, Callable | int | None] = {}

    def _handle(self, signum, frame) -> None:
        if self.stop.is_set():
            raise KeyboardInterrupt
        self.stop.set()
        print(f"\ndelaymap: {signal.Signals(signum).name} received, stopping after the "
              f"current block (send it again to stop at once)", file=sys.stderr)

    def __enter__(self) -> stop_on_signals:
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self.saved[sig] = signal.signal(sig, self._handle)
        return self

    def __exit__(self, *exc) -> None:
        for sig, handler in self.saved.items():
            signal.signal(sig, handler)
