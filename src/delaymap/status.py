"""Per-member run status, shared by the kernels, the orchestration, the classifier and the CLI.

The kernels write one int32 per member (diffrax's RESULTS idea); Python reads it as a
:class:`Status`. A member whose status is not ``OK`` stopped integrating at that step: its state
and features are those of the last good step.
"""

from __future__ import annotations

from enum import IntEnum


class Status(IntEnum):
    """Why a member stopped (or did not).

    OK: integrated to T. NONFINITE: the new state had a NaN or an infinity. BLOWUP: the new
    state was finite but |M|^2 / m^2 exceeded ``BLOWUP_NORM2`` (|M| is conserved by the model, so
    this is a numerical instability, typically a step outside the scheme's stability region).
    """

    OK = 0
    NONFINITE = 1
    BLOWUP = 2

    @property
    def label(self) -> str:
        """The name users read: "ok", "non-finite", "blow-up"."""
        return {Status.OK: "ok", Status.NONFINITE: "non-finite", Status.BLOWUP: "blow-up"}[self]


# |M|^2 / m^2 above this counts as a blow-up (|M| is conserved, so it is never physical).
BLOWUP_NORM2 = 1.0e6


def status_labels(codes) -> list[str]:
    """Status codes (ints) to their user-facing labels."""
    return [Status(int(c)).label for c in codes]
