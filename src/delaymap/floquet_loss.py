"""The delay where a symmetric cycle of (6.6) loses stability, by Floquet multipliers.

The second route to the primary cycle's loss (beside the continuation of
:mod:`delaymap.continuation`): the cycle is followed in tau by :func:`delaymap.floquet.floquet`
(its own integrator and variational equation) and the delay where the dominant eigenvalue mu
of the half-period map crosses the unit circle is bisected (:func:`loss_delay`).
"""

from __future__ import annotations

import numpy as np

from .floquet import DEFAULT_K, floquet

# Free run [periods] in the bisection (past the loss the cycle is left at its growth rate).
SHORT_SETTLE_PERIODS = 6
# Relative period offset that says an orbit left the followed branch.
BRANCH_RTOL = 0.005
# Near the loss |mu| rises towards 1: a drop by more than this is another branch.
BRANCH_MU_DROP = 0.1
def loss_delay(alpha: float, m: float, inertia, *, tau_from: float, tau_lo: float,
               tau_hi: float, follow_step: float = 0.02, tol: float = 2e-4, K: int = DEFAULT_K):
    """Where the symmetric cycle followed from ``tau_from`` (fresh there) loses stability.

    Followed in steps of at most ``follow_step`` [time] to tau_lo (|mu| < 1 there), then
    bisected in [tau_lo, tau_hi] to a bracket narrower than tol [time], each delay from the
    cycle at the bracket's stable end (SHORT_SETTLE_PERIODS free periods, then held
    symmetric): a delay is past the loss where |mu| > 1, or where the orbit left the branch
    (period off the branch's, extrapolated linearly from the two last stable delays, by more
    than BRANCH_RTOL, or |mu| below the stable end's by more than BRANCH_MU_DROP). The
    crossing: |mu| interpolated linearly between the bracket's ends, or extrapolated from
    the two last stable delays where the unstable end is off the branch. Returns (tau_loss
    [time], the :class:`~delaymap.floquet.FloquetResult` at the stable end, the one at the
    unstable end, which may be on another branch, and the one at tau_lo)."""
    taus = np.linspace(tau_from, tau_lo, max(2, int(np.ceil((tau_lo - tau_from) / follow_step))
                       + 1))
    stable = older = None
    for t in taus:
        older, stable = stable, floquet(float(t), alpha, m, inertia, K=K,
                                        history=None if stable is None else stable.history)
    at_lo = stable
    if abs(stable.mu) >= 1:
        raise RuntimeError(f"the cycle is not stable at tau_lo = {tau_lo:g} (|mu| = "
                           f"{abs(stable.mu):.4g})")

    def on_branch(r):  # the period where the branch's, extrapolated linearly, would be
        rate = (stable.period - older.period) / (stable.tau - older.tau)
        return (abs(r.period / (stable.period + rate * (r.tau - stable.tau)) - 1)
                <= BRANCH_RTOL and abs(r.mu) > abs(stable.mu) - BRANCH_MU_DROP)

    lo, hi = tau_lo, tau_hi
    unstable = floquet(hi, alpha, m, inertia, K=K, history=stable.history,
                       t_settle=SHORT_SETTLE_PERIODS * stable.period)
    if on_branch(unstable) and abs(unstable.mu) < 1:
        raise RuntimeError(f"the cycle is still stable at tau_hi = {tau_hi:g}")
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        r = floquet(mid, alpha, m, inertia, K=K, history=stable.history,
                    t_settle=SHORT_SETTLE_PERIODS * stable.period)
        if on_branch(r) and abs(r.mu) < 1:
            lo, older, stable = mid, stable, r
        else:
            hi, unstable = mid, r
    a = abs(stable.mu) - 1
    if on_branch(unstable):
        b = abs(unstable.mu) - 1
        return lo + (hi - lo) * (-a) / (b - a), stable, unstable, at_lo
    slope = (abs(stable.mu) - abs(older.mu)) / (stable.tau - older.tau)
    return float(np.clip(lo - a / slope, lo, hi)), stable, unstable, at_lo
