"""delaymap: stability maps of the free rigid body with delayed dissipation (eq. 6.6).

Public API:

- :func:`make_members`, :class:`Members`: validated ensemble members.
- :func:`integrate_ensemble`, :class:`EnsembleResult`: the Taichi ensemble integrator.
- :class:`Status`: per-member run status (ok, non-finite, blow-up).
- :func:`simulate_member`: one member integrated and classified (``delaymap simulate``).
- :data:`RIGID_BODY`: the model seam's definition of eq. (6.6) (``delaymap.models``).

Elsewhere: ``delaymap.classify.classify``, ``delaymap.theory``, ``delaymap.reference``
(the independent numpy / scipy integrators), ``delaymap.survey``, ``delaymap.bench``.
"""

from .errors import BackendUnavailableError, DelaymapInputError
from .integrate import integrate_ensemble
from .layouts import BlockProgress
from .members import MEMBER_COLUMNS, Members, make_members
from .models import RIGID_BODY
from .result import EnsembleResult
from .simulate import simulate_member
from .status import Status

__version__ = "0.1.0"

__all__ = [
    "MEMBER_COLUMNS",
    "BackendUnavailableError",
    "BlockProgress",
    "DelaymapInputError",
    "EnsembleResult",
    "Members",
    "RIGID_BODY",
    "Status",
    "integrate_ensemble",
    "make_members",
    "simulate_member",
]
