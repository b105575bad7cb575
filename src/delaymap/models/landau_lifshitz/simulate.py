"""The one member ``delaymap simulate --model landau_lifshitz`` integrates, reached through
:data:`delaymap.simulate.MODEL_MEMBERS` (its table, :func:`member_table`, serves the regularised
variant too)."""

from __future__ import annotations

from ...errors import bad_value
from ...members import ModelMembers, make_model_members
from ...validation import finite_number
from .linearisation import stable_branch_at_zero


def one_member(*, tau, m, eps, psi, gamma: float = 1.0, lam: float | None = None,
               B: float | None = None, branch: float | None = None
               ) -> tuple[ModelMembers, dict, str]:
    """The one-member table of eq. (2.4), validated (:func:`member_table`)."""
    return member_table("landau_lifshitz", tau=tau, m=m, eps=eps, psi=psi, gamma=gamma,
                        lam=lam, B=B, branch=branch)


def member_table(model: str, *, tau, m, eps, psi, gamma, lam, B, branch
                 ) -> tuple[ModelMembers, dict, str]:
    """The one-member table of ``model``, (2.4) or a variant with its parameters: gamma,
    ``lam`` (lambda, != 0), ``B`` (|B| > 0) and ``branch`` (+1: the equilibrium M parallel to
    B, -1: antiparallel; default the branch stable at tau = 0, -sign lambda), validated.

    Returns the members, the parameters ``simulate_member`` reports (gamma, lambda, B, branch)
    and the words a plot's title gives them.
    """
    for name, value in (("lambda", lam), ("B", B)):
        if value is None:
            raise bad_value(name, None, f"given with model = {model!r}")
    lam = finite_number(lam, "lambda")
    if lam == 0:
        raise bad_value("lambda", lam, "non-zero (lambda = 0 leaves no damping)")
    B = finite_number(B, "B", lower=0.0, strict_lower=True, allowed="> 0 (|B|)")
    branch = float(stable_branch_at_zero(lam)) if branch is None else branch
    if branch not in (-1.0, 1.0):
        raise bad_value("branch", branch, "+1 (M parallel to B) or -1 (antiparallel)")
    members = make_model_members({"tau": [tau], "gamma": [gamma], "lambda": [lam], "B": [B],
                                  "branch": [branch], "m": [m], "eps": [eps], "psi": [psi]})
    row = members.table.iloc[0]
    params = {k: float(row[k]) for k in ("gamma", "lambda", "B", "branch")}
    return members, params, f"lambda = {params['lambda']:g}, |B| = {params['B']:g}"
