"""The ``delaymap`` command: a thin layer over the library, one module per subcommand.

Each subcommand module exposes ``register(subparsers)``, which adds its parser and sets
``func(args) -> int``. Errors on user input (:class:`DelaymapInputError`) and unavailable
backends are printed as one line on stderr with exit status 2, never as a traceback; so are
file-system errors (OSError: a read-only or full disk met mid-run).
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import warnings

from .errors import BackendUnavailableError, DelaymapInputError

SUBCOMMAND_MODULES = (
    "delaymap.cli_simulate",
    "delaymap.cli_theory",
    "delaymap.cli_survey",
    "delaymap.cli_bench",
    "delaymap.cli_continue",
    "delaymap.cli_basins",
)


class _Parser(argparse.ArgumentParser):
    """argparse that exits 2 with one line (no usage dump) on bad arguments."""

    def error(self, message: str) -> None:  # noqa: D401
        self.exit(2, f"delaymap: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="delaymap", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name in SUBCOMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name != name:
                raise
            continue
        module.register(sub)
    return parser


def _one_line_warning(message, category, filename, lineno, line=None) -> str:
    """Warnings (a recomputed chunk, an ignored file) as one line, without the source line."""
    return f"delaymap: warning: {message}\n"


class _GuardedStdout:
    """sys.stdout for a command: a write that fails (stdout closed, as by ``| head``, or full,
    as /dev/full) is noted instead of raised, so a command whose work is done (a survey
    written) still ends with its own status; the failure is said once on stderr."""

    def __init__(self, stream) -> None:
        self._stream = stream
        self.failed: OSError | None = None

    def write(self, text: str) -> int:
        if self.failed is None:
            try:
                self._stream.write(text)
                self._stream.flush()
            except OSError as exc:
                self._fail(exc)
        return len(text)

    def flush(self) -> None:
        if self.failed is None:
            try:
                self._stream.flush()
            except OSError as exc:
                self._fail(exc)

    def _fail(self, exc: OSError) -> None:
        self.failed = exc
        try:  # nothing more reaches the broken stream, not even the flush at exit
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, self._stream.fileno())
            os.close(devnull)
        except (OSError, ValueError, AttributeError):
            pass

    def __getattr__(self, name):
        return getattr(self._stream, name)


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    from .host_memory import no_hugepage_advice

    no_hugepage_advice()  # this process is ours: fresh huge pages fault slowly (see there)
    saved, warnings.formatwarning = warnings.formatwarning, _one_line_warning
    # Taichi would take the guarded stdout for a notebook's and announce it (it checks
    # sys.stdout against sys.__stdout__ when imported); its kernels print nothing of ours.
    os.environ.setdefault("TI_ENABLE_PYBUF", "0")
    guard = _GuardedStdout(sys.stdout)
    sys.stdout = guard
    try:
        code = int(args.func(args) or 0)
        if guard.failed is not None:
            print(f"delaymap: note: the output could not be written to stdout "
                  f"({guard.failed.strerror or guard.failed}); the command itself completed",
                  file=sys.stderr)
        return code
    except (DelaymapInputError, BackendUnavailableError) as exc:
        print(f"delaymap: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("delaymap: interrupted", file=sys.stderr)
        return 130
    except OSError as exc:
        # the file system refused (read-only, full, gone): one line, no traceback
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"delaymap: error: {where}{exc.strerror or exc} (the file system refused a "
              f"write; files are replaced atomically, so none is half-written)", file=sys.stderr)
        return 2
    finally:
        warnings.formatwarning = saved
        sys.stdout = guard._stream


def entry() -> None:
    """The ``delaymap`` console script: :func:`main`, then
    :func:`delaymap.cli_exit.quick_exit` with its status."""
    from .cli_exit import quick_exit

    quick_exit(main())


if __name__ == "__main__":
    entry()
