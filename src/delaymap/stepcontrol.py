"""Step control against stiffness: the largest RK4 step each member's linearisation allows.

RK4 is stable for h lambda in a region that reaches -2.785 on the real axis and +-2.83 i on the
imaginary axis. The fastest time scale of a member is bounded by the size of the Jacobians of
(6.6) at its steady rotations: at M = m e_k the tangent system is x' = A0 x(t) + A1 x(t - tau)
(:func:`delaymap.theory._model.tangent_matrices`), and every characteristic root with
Re lambda >= 0 satisfies |lambda| <= |A0| + |A1| (spectral norms), while at tau = 0 the roots are
the eigenvalues of A0 + A1, of modulus <= |A0 + A1| <= |A0| + |A1|. We take

    rho_i = max over the three axes k of ( |A0_k| + |A1_k| )          [1/time]
    h_bound_i = SAFETY * RK4_REAL_LIMIT / rho_i                         [time]

(the maximum over the axes covers a member that leaves the axis it started on; the right-hand
side is quadratic in M, so its Jacobian anywhere on the sphere |M| = m is of the same size).
The cost is a few 2x2 norms per member. :func:`delaymap.plan.plan_steps` then steps member i with
h_i = tau_i / ceil(tau_i / min(h, h_bound_i)).
"""

from __future__ import annotations

import numpy as np

from .members import Members
from .theory._model import tangent_matrices

# RK4's stability region on the negative real axis: |R(z)| <= 1 for z in [-2.785, 0].
RK4_REAL_LIMIT = 2.785
# Fraction of the limit used: h rho <= 1.39 keeps h lambda well inside the region for every
# root (and the slow root's rate accurate to better than 1% at h |lambda| = 0.5).
SAFETY = 0.5
# The bound never shrinks a step below h / MAX_SHRINK (a member that needs more, e.g. alpha
# = 1e300, is hopeless at any step: it keeps h / MAX_SHRINK and fails visibly, blow-up or
# non-finite, instead of asking for billions of steps).
MAX_SHRINK = 100.0


def fastest_rate(members: Members) -> np.ndarray:
    """rho_i [1/time], shape (n,): max over the axes of |A0| + |A1| (spectral norms)."""
    I = np.asarray(members.inertia, dtype=float)
    rho = np.zeros(len(members))
    for axis in (1, 2, 3):
        A0, A1 = tangent_matrices(members.alpha, members.m, I[:, 0], I[:, 1], I[:, 2],
                                  axis=axis)
        rho = np.maximum(rho, np.linalg.norm(A0, ord=2, axis=(-2, -1))
                         + np.linalg.norm(A1, ord=2, axis=(-2, -1)))
    return rho


def stability_step_bound(members: Members, safety: float = SAFETY,
                         h: float | None = None) -> np.ndarray:
    """Largest stable RK4 step per member [time], shape (n,): safety * 2.785 / rho_i (inf
    where rho_i = 0, e.g. a sphere-symmetric body with alpha = 0); with ``h`` [time] given,
    never below h / MAX_SHRINK."""
    rho = fastest_rate(members)
    with np.errstate(divide="ignore", over="ignore"):
        bound = np.where(rho > 0, safety * RK4_REAL_LIMIT / rho, np.inf)
    return bound if h is None else np.maximum(bound, h / MAX_SHRINK)


def describe_limited(members: Members, limited: np.ndarray, h: float,
                     h_member: np.ndarray) -> str:
    """One line naming how many members had their step shrunk and the first one's parameters."""
    idx = np.flatnonzero(limited)
    i = int(idx[0])
    inertia = tuple(float(x) for x in np.asarray(members.inertia)[i])
    return (f"{idx.size} member(s) had their step shrunk below h = {h:g} for RK4 stability "
            f"(first: member {i}, tau = {members.tau[i]:g}, alpha = {members.alpha[i]:g}, "
            f"m = {members.m[i]:g}, inertia = {inertia}, h_i = {h_member[i]:.3g})")
