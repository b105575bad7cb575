"""A second process that draws a report's maps over the grid while this one draws the rest.

A survey's report is Python and matplotlib from start to end, on one core, with the other
idle where the report is written on its own (``delaymap report``, or after a survey without a
continuation stage; beside the stage, :mod:`delaymap.report_worker`, both cores are busy and
no helper is started). :func:`figure_helper` starts one more process (``spawn``: a fresh
interpreter, nothing of this one's state shared) as the report begins: it imports the figure
modules while this process digests the chunks, then draws the maps
(:func:`delaymap.figures.survey_maps`) from the pickled members while this process draws the
member, row and basin figures. Both processes run the same code on the same data, so the
files are those one process would write, byte for byte.

:func:`draw` runs a figure function in the helper and relays the warnings it raised there
(warned again here, where the report's caller collects them). A Ctrl-C reaches the helper
with its process group; however its parent ends, the helper ends within 0.2 s.
"""

from __future__ import annotations

import contextlib
import warnings
from collections.abc import Iterator

FIGURE_HELPER_MAX_MEMBERS = 250_000
"""Surveys of more members draw every figure in the report's own process: the maps' members
(161 bytes each in the default survey's frame, at most 40 MB here) would be held in both,
and such a report is bounded in memory (docs/survey.md, the report's memory)."""


def _end_with(parent: int) -> None:
    """In the helper: end this process as soon as its parent ``parent`` has (a parent killed,
    or ended by os._exit, shuts no executor down; the helper would hold its pipes open)."""
    import os
    import threading
    import time

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(0.2)
        os._exit(0)

    threading.Thread(target=watch, daemon=True).start()


def _ready() -> None:
    """Import the figure modules (the helper's first task, while the chunks are digested)."""
    from . import figures  # noqa: F401


def _capturing(fn, *args):
    """fn(*args) and the (category name, message) of every warning it raised."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        out = fn(*args)
    return out, [(type(w.message).__name__, str(w.message)) for w in caught]


@contextlib.contextmanager
def figure_helper() -> Iterator[object | None]:
    """A one-process executor for :func:`draw`, started now; None where no process can start
    (the figures are then all drawn here)."""
    import multiprocessing
    import os
    from concurrent.futures import ProcessPoolExecutor

    try:
        pool = ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn"),
                                   initializer=_end_with, initargs=(os.getpid(),))
        pool.submit(_ready)
    except OSError as exc:
        warnings.warn(f"the report's maps are drawn in this process (no second one could "
                      f"start: {exc})", stacklevel=3)
        yield None
        return
    done = False
    try:
        yield pool
        done = True
    finally:  # on an error or a signal: not waiting for the helper's figure in progress
        pool.shutdown(wait=done, cancel_futures=True)


class Drawing:
    """A figure function running in the helper: :meth:`result` waits for its return value and
    warns again what it warned there. Without a helper, or where it broke (its process ended,
    or could not import its parent's main module: an interactive session), the function runs
    here, at :meth:`result`."""

    def __init__(self, future, fn, args) -> None:
        self._future, self._fn, self._args = future, fn, args

    def result(self):
        from concurrent.futures.process import BrokenProcessPool

        if self._future is None:
            return self._fn(*self._args)
        try:
            out, caught = self._future.result()
        except BrokenProcessPool:
            return self._fn(*self._args)
        for category, message in caught:
            warn_again(category, message, stacklevel=3)
        return out


def warn_again(category: str, message: str, stacklevel: int = 2) -> None:
    """Warn ``message`` as the built-in warning class named ``category`` (UserWarning for any
    other name): a warning another process raised, relayed."""
    import builtins

    kind = getattr(builtins, category, None)
    if not (isinstance(kind, type) and issubclass(kind, Warning)):
        kind = UserWarning
    warnings.warn(message, kind, stacklevel=stacklevel + 1)


def draw(helper, fn, *args) -> Drawing:
    """``fn(*args)`` in ``helper`` (from :func:`figure_helper`), its arguments pickled there;
    with ``helper`` None, or broken, here at :meth:`Drawing.result`."""
    from concurrent.futures.process import BrokenProcessPool

    future = None
    if helper is not None:
        try:
            future = helper.submit(_capturing, fn, *args)
        except BrokenProcessPool:
            pass
    return Drawing(future, fn, args)
