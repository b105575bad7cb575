"""delaymap: stability maps of the free rigid body with delayed dissipation (eq. 6.6).

Public API:

- :func:`make_members`, :class:`Members`: validated ensemble members.
- :func:`integrate_ensemble`, :class:`EnsembleResult`: the Taichi ensemble integrator.
- :func:`integrate_reference`: the independent numpy reference integrator.
"""

from .errors import BackendUnavailableError, DelaymapInputError
from .integrate import BlockProgress, EnsembleResult, integrate_ensemble
from .members import MEMBER_COLUMNS, Members, make_members

__version__ = "0.1.0"

__all__ = [
    "MEMBER_COLUMNS",
    "BackendUnavailableError",
    "BlockProgress",
    "DelaymapInputError",
    "EnsembleResult",
    "Members",
    "integrate_ensemble",
    "make_members",
]
