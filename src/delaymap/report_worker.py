"""The survey's report drawn in a second process while the continuation stage runs.

On 2 cores the continuation stage leaves one core idle most of the time (its classifier and
bookkeeping are Python between short launches) and the report is Python and matplotlib from
start to end. The survey therefore starts ``python -m delaymap.report_worker DIR FD`` as its
grid starts (:meth:`BackgroundReport.start`): the worker prepares what depends on the spec
alone (:mod:`delaymap.report_warm`: imports and the grid's theory) on the
core the survey's Python leaves idle, then waits. :func:`report_beside` sends "begin" on the
worker's stdin before the stage: the worker reads the grid, writes members_theory.parquet, the
tables and the figures that need no continuation, then waits again; when the stage's tables
are written this process sends "go" and the worker writes the rest and report.md (the same
files, byte for byte, as :func:`delaymap.report.write_report` after the stage).

The worker takes no lock and writes no manifest: this process holds the store lock
throughout, sets the manifest's report "pending" before the worker starts and "written" after
its result. The worker ignores SIGINT (a Ctrl-C reaches the whole process group; this process
answers it) and ends at once, writing nothing more, when its stdin closes: when this process
cancels it or dies, however it dies. Its result comes back as one JSON object on the pipe FD:
the report's path, or the error (an input error, a refused write or anything else, raised
here as the same kind) and the warnings it raised (warned again here).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import traceback
import warnings
from collections.abc import Callable
from pathlib import Path

from .errors import DelaymapInputError

BEGIN = b"begin\n"
GO = b"go\n"


def report_beside(out: str | Path, stage: Callable[[], object],
                  worker: BackgroundReport | None = None) -> Path:
    """Run ``stage()`` here while a second process draws the report of the survey in ``out``
    (see the module docstring); the caller holds the store lock. ``worker``: one started
    earlier for ``out`` (:meth:`BackgroundReport.start`), else one is started now.

    Returns:
        The report's path.

    Raises:
        Whatever ``stage()`` raises (the worker is then stopped, the report stays "pending");
        the worker's error as its own kind; ReportInterrupted: a signal while waiting for it.
        Where the worker cannot start (no interpreter to run), the report is written here
        after the stage, with a warning.
    """
    from .report import report_interrupted, set_report_state, write_report
    from .signals import raise_on_signals
    from .store import SurveyStore

    root = Path(out)
    store = SurveyStore(root)
    set_report_state(store, "pending")
    try:
        worker = worker or BackgroundReport(root).start()
    except OSError as exc:  # no interpreter to start (an embedded Python): one after the other
        warnings.warn(f"the report is written after the continuation stage, not beside it "
                      f"(its process could not start: {exc})", stacklevel=2)
        stage()
        return write_report(root, locked=True)
    with worker:
        worker.begin()
        stage()
        try:
            with raise_on_signals():
                path = worker.finish()
        except KeyboardInterrupt:
            raise report_interrupted(root) from None
    set_report_state(store, "written")
    return path


class EarlyReport:
    """The report's worker started as the survey's grid starts, where the report will be drawn
    beside the continuation stage: ``with EarlyReport(out) as early:``, :meth:`start` once the
    store's manifest holds the spec, then ``report_beside(out, stage, early.worker)``.
    Leaving the block stops a worker that has not finished (a survey that failed or was
    interrupted); where none could start, :func:`report_beside` tries again."""

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)
        self.worker: BackgroundReport | None = None

    def start(self) -> None:
        """Start the worker (once)."""
        if self.worker is None:
            try:
                self.worker = BackgroundReport(self.root).start()
            except OSError:
                self.worker = None

    def __enter__(self) -> EarlyReport:
        return self

    def __exit__(self, *exc) -> None:
        if self.worker is not None:
            self.worker.__exit__(*exc)


class BackgroundReport:
    """The worker process of one report: ``with BackgroundReport(root).start() as worker``
    (leaving the block stops a worker that has not finished)."""

    def __init__(self, root: Path) -> None:
        self.root = Path(root)
        self._proc: subprocess.Popen | None = None
        self._result = None

    def start(self) -> BackgroundReport:
        """Start the worker (raises OSError where no interpreter can be started); it prepares
        (:mod:`delaymap.report_warm`) and waits for :meth:`begin` before it reads the store."""
        read_fd, write_fd = os.pipe()
        package_parent = str(Path(__file__).resolve().parents[1])
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join(
            p for p in (package_parent, env.get("PYTHONPATH")) if p)
        try:
            self._proc = subprocess.Popen(
                [sys.executable, "-m", "delaymap.report_worker", str(self.root),
                 str(write_fd)], stdin=subprocess.PIPE, pass_fds=(write_fd,), env=env)
        except BaseException:
            os.close(read_fd)
            raise
        finally:
            os.close(write_fd)
        self._result = os.fdopen(read_fd, "rb")
        return self

    def __enter__(self) -> BackgroundReport:
        return self

    def begin(self) -> None:
        """Let the worker read the store and draw the report up to the continuation's part
        (the store's grid and levels must be complete)."""
        self._send(BEGIN)

    def finish(self) -> Path:
        """Let the worker go on past its wait for the continuation and wait for its result."""
        self._send(BEGIN + GO)
        text = self._result.read()
        status = self._proc.wait()
        return _outcome(text, status)

    def _send(self, lines: bytes) -> None:
        try:
            self._proc.stdin.write(lines)
            self._proc.stdin.flush()
        except BrokenPipeError:  # it has ended already: its result says why
            pass

    def __exit__(self, *exc) -> None:
        proc, self._proc = self._proc, None
        if proc is None:
            return
        if proc.poll() is None:
            proc.kill()
        proc.wait()
        if proc.stdin is not None:
            try:
                proc.stdin.close()
            except BrokenPipeError:
                pass
        self._result.close()


def _outcome(text: bytes, status: int) -> Path:
    """The report's path from the worker's JSON result; its error raised as its own kind."""
    try:
        result = json.loads(text.decode())
    except (UnicodeDecodeError, ValueError):
        raise RuntimeError(f"the report's worker process ended with status {status} and no "
                           f"result (the report was not written)") from None
    from .figure_helper import warn_again

    for category, message in result.get("warnings", []):
        warn_again(category, message, stacklevel=3)
    if "path" in result:
        return Path(result["path"])
    kind, message = result.get("error"), result.get("message", "")
    if kind == "input":
        raise DelaymapInputError(message)
    if kind == "os":
        raise OSError(result.get("errno"), message, result.get("filename"))
    raise RuntimeError(f"the report's worker process failed:\n{message}")


def _watch_stdin(begin: threading.Event, go: threading.Event) -> None:
    """Set ``begin`` and ``go`` on the parent's lines; end the process at once when stdin
    closes (the parent closed it or died)."""
    for line in iter(sys.stdin.buffer.readline, b""):
        if line == BEGIN:
            begin.set()
        elif line == GO:
            go.set()
    os._exit(3)


def main(argv: list[str]) -> None:
    """The worker: ``python -m delaymap.report_worker DIR FD``; ends the process (Taichi's
    kernel cache written, without the interpreter's teardown, as the CLI does)."""
    root, result_fd = argv[0], int(argv[1])
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    begin, go = threading.Event(), threading.Event()
    threading.Thread(target=_watch_stdin, args=(begin, go), daemon=True).start()
    from .cli_exit import finalise_taichi
    from .host_memory import no_hugepage_advice
    from .report import write_report_files

    no_hugepage_advice()

    with warnings.catch_warnings(record=True) as caught:
        try:
            preparing = _prepare(root)
            begin.wait()
            preparing.join()
            result = {"path": str(write_report_files(root, go.wait))}
        except DelaymapInputError as exc:
            result = {"error": "input", "message": str(exc)}
        except OSError as exc:
            result = {"error": "os", "message": exc.strerror or str(exc),
                      "errno": exc.errno, "filename": exc.filename}
        except Exception:
            result = {"error": "other", "message": traceback.format_exc()}
    result["warnings"] = [[type(w.message).__name__, str(w.message)] for w in caught]
    finalise_taichi()  # the example trajectories' kernels into Taichi's offline cache
    with os.fdopen(result_fd, "w") as f:
        json.dump(result, f, default=str)
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)


def _prepare(root: str) -> threading.Thread:
    """Start :func:`delaymap.report_warm.warm_report` in a thread of the lowest CPU priority
    (Linux's SCHED_IDLE, inherited by the threads it starts): it runs only on CPU time that
    the survey's kernels and Python leave idle. Join it before reading the store (by then the
    grid is done and there is idle time)."""
    thread = threading.Thread(target=_warm_quietly, args=(root,), daemon=True)
    thread.start()
    return thread


def _warm_quietly(root: str) -> None:
    """warm_report where it can: it only saves time, so a failure there is left to the report
    itself to meet (and raise) after "begin"; its warnings are the report's to give."""
    from .report_warm import warm_report

    try:
        os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))  # this thread only
    except (AttributeError, OSError):  # not Linux, or refused: an ordinary thread
        pass
    with warnings.catch_warnings():  # the main thread waits for "begin" meanwhile
        warnings.simplefilter("ignore")
        try:
            warm_report(root)
        except Exception:  # noqa: BLE001  (see the docstring)
            pass


if __name__ == "__main__":
    main(sys.argv[1:])
