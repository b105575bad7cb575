"""Per-member run status, shared by the kernels, the orchestration, the classifier and the CLI.

The kernels write one int32 per member (diffrax's RESULTS idea); Python reads it as a
:class:`Status`. A member whose status is not ``OK`` stopped integrating at that step: its state
and features are those of the last good step.
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np


class Status(IntEnum):
    """Why a member stopped (or did not).

    OK: integrated to T. NONFINITE: the new state had a NaN or an infinity. BLOWUP: the new
    state was finite but |M|^2 / m^2 exceeded ``BLOWUP_NORM2`` (|M| is conserved by the model, so
    this is a numerical instability, typically a step outside the scheme's stability region).
    SINGULAR: the model's right-hand side is undefined at the new node (its ``singular``
    observable <= 0): for Landau-Lifshitz with delay (2.4), M perpendicular to M(t - tau), where
    the 1 / cos theta factor diverges; the solution cannot be continued past it.
    """

    OK = 0
    NONFINITE = 1
    BLOWUP = 2
    SINGULAR = 3

    @property
    def label(self) -> str:
        """The name users read: "ok", "non-finite", "blow-up", "singular"."""
        return {Status.OK: "ok", Status.NONFINITE: "non-finite", Status.BLOWUP: "blow-up",
                Status.SINGULAR: "singular"}[self]


# |M|^2 / m^2 above this counts as a blow-up (|M| is conserved, so it is never physical).
BLOWUP_NORM2 = 1.0e6


# The labels by code (Status values are 0, 1, 2, ...).
_LABELS = np.array([s.label for s in sorted(Status)], dtype=object)


def status_labels(codes) -> list[str]:
    """Status codes (ints, shape (n,)) to their user-facing labels."""
    codes = np.asarray(codes, dtype=np.int64)
    if codes.size and (codes.min() < 0 or codes.max() >= len(_LABELS)):
        raise ValueError(f"status codes must be 0 to {len(_LABELS) - 1}, got {codes.min()} "
                         f"to {codes.max()}")
    return _LABELS[codes].tolist()
