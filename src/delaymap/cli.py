"""The ``delaymap`` command: a thin layer over the library, one module per subcommand.

Each subcommand module exposes ``register(subparsers)``, which adds its parser and sets
``func(args) -> int``. Errors on user input (:class:`DelaymapInputError`) and unavailable
backends are printed as one line on stderr with exit status 2, never as a traceback; so are
file-system errors (OSError: a read-only or full disk met mid-run).
"""

from __future__ import annotations

import argparse
import importlib
import sys
import warnings

from .errors import BackendUnavailableError, DelaymapInputError

SUBCOMMAND_MODULES = (
    "delaymap.cli_simulate",
    "delaymap.cli_theory",
    "delaymap.cli_survey",
    "delaymap.cli_bench",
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


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    saved, warnings.formatwarning = warnings.formatwarning, _one_line_warning
    try:
        return int(args.func(args) or 0)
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


if __name__ == "__main__":
    sys.exit(main())
