"""Step control against stiffness: the largest RK4 step each member's linearisation allows.

Every model gives its members' largest steps through its ``STEP`` hook (contract rule 12 of
:mod:`delaymap.models.base`; :data:`MAX_STEPS`); :func:`controlled_plan` plans the steps with
them, flags the members whose step shrank and warns. The rigid body's hook is built in here:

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

import warnings

import numpy as np

from .members import Members
from .plan import StepPlan, plan_steps
from .registry import declared, resolve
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
# Each model's step hook (contract rule 12) as "module:function": members -> the largest step
# of each member [time], shape (n,); the rigid body's is built in.
MAX_STEPS = {"rigid_body": "delaymap.stepcontrol:stability_step_bound", **declared("STEP")}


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


def model_step_bound(model, members, h: float) -> np.ndarray | None:
    """The largest step of each member [time], shape (n,), from ``model``'s step hook
    (:data:`MAX_STEPS`), never below h / MAX_SHRINK [time]; None for a model without one.

    ``members``: what :func:`delaymap.integrate_ensemble` validated (a :class:`Members` for
    the rigid body, a :class:`~delaymap.members.ModelMembers` for another model).
    """
    ref = MAX_STEPS.get(model.name)
    if ref is None:
        return None
    bound = np.asarray(resolve(ref)(members), dtype=float)
    return np.maximum(bound, h / MAX_SHRINK)


def controlled_plan(model, members, T: float, h: float, step_control: bool = True) -> StepPlan:
    """The members' step plan (:func:`delaymap.plan.plan_steps`) to T [time] with largest step
    h [time], each step bounded by the model's step hook where ``step_control``; a warning
    names the members whose step shrank (``StepPlan.step_limited``), which keep the model's
    bound, aligned to their delay. Members that need no bound keep their step bit for bit."""
    bound = model_step_bound(model, members, h) if step_control else None
    plan = plan_steps(members.tau, T, h, max_step=bound)
    if plan.step_limited.any():
        warnings.warn(describe_limited(members, plan.step_limited, h, plan.h), stacklevel=3)
    return plan


def describe_limited(members, limited: np.ndarray, h: float, h_member: np.ndarray) -> str:
    """One line naming how many members had their step shrunk and the first one's parameters
    (its columns but the initial tilt's)."""
    idx = np.flatnonzero(limited)
    i = int(idx[0])
    row = members.to_frame().iloc[i]
    params = ", ".join(f"{name} = {float(value):g}" for name, value in row.items()
                       if name not in ("member_id", "eps", "psi"))
    return (f"{idx.size} member(s) had their step shrunk below h = {h:g} by the step control "
            f"(first: member {i}, {params}, h_i = {h_member[i]:.3g})")
