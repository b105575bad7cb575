"""delaymap: stability maps of the free rigid body with delayed dissipation (eq. 6.6).

Public API:

- :func:`make_members`, :class:`Members`: validated ensemble members.
- :func:`integrate_ensemble`, :class:`EnsembleResult`: the Taichi ensemble integrator.
- :class:`Status`: per-member run status (ok, non-finite, blow-up).
- :func:`simulate_member`: one member integrated and classified (``delaymap simulate``).
- :data:`RIGID_BODY`: the model seam's definition of eq. (6.6) (``delaymap.models``).

Elsewhere: ``delaymap.classify.classify``, ``delaymap.theory``, ``delaymap.reference``
(the independent numpy / scipy integrators), ``delaymap.survey``, ``delaymap.bench``.

The names are imported when first used (PEP 562), so ``import delaymap.cli`` (the command
line) does not pay for numpy, pandas, scipy and Taichi before it needs them.
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

# Public name -> the module that defines it.
_EXPORTS = {
    "BackendUnavailableError": "errors",
    "DelaymapInputError": "errors",
    "integrate_ensemble": "integrate",
    "BlockProgress": "layouts",
    "MEMBER_COLUMNS": "members",
    "Members": "members",
    "make_members": "members",
    "RIGID_BODY": "models",
    "EnsembleResult": "result",
    "simulate_member": "simulate",
    "Status": "status",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name in _EXPORTS:
        value = getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
        globals()[name] = value  # later lookups skip this function
        return value
    raise AttributeError(f"module 'delaymap' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *_EXPORTS})
