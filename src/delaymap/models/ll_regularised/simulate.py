"""The one member ``delaymap simulate --model landau_lifshitz_regularised`` integrates, reached
through :data:`delaymap.simulate.MODEL_MEMBERS`: the parameters and table of (2.4)."""

from __future__ import annotations

from ...members import ModelMembers
from ..landau_lifshitz.simulate import member_table
from . import NAME


def one_member(*, tau, m, eps, psi, gamma: float = 1.0, lam: float | None = None,
               B: float | None = None, branch: float | None = None
               ) -> tuple[ModelMembers, dict, str]:
    """The one-member table of the regularised variant, validated as (2.4)'s
    (:func:`delaymap.models.landau_lifshitz.simulate.member_table`)."""
    return member_table(NAME, tau=tau, m=m, eps=eps, psi=psi, gamma=gamma, lam=lam, B=B,
                        branch=branch)
