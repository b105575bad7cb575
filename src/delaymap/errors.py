"""The project's own exception types.

Every error raised on bad user input is a :class:`DelaymapInputError`, a subclass of
:class:`ValueError`, whose message names the parameter, the value received and what is allowed.
The CLI turns it into one line on stderr and exit status 2.
"""

from __future__ import annotations

from typing import Any


class DelaymapInputError(ValueError):
    """Bad user input: names the parameter, the value and what is allowed."""


class BackendUnavailableError(RuntimeError):
    """The requested Taichi backend (arch) cannot be started on this machine."""


def bad_value(name: str, value: Any, allowed: str) -> DelaymapInputError:
    """Build the standard error: ``"<name> = <value>: must be <allowed>"``."""
    return DelaymapInputError(f"{name} = {value!r}: must be {allowed}")
