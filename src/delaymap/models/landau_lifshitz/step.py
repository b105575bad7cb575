"""The step bound of the Landau-Lifshitz equation (2.4) (contract rule 12, declared as ``STEP``).

The fastest linear rate of a member is the size of its tangent system at the equilibrium
under study (:func:`.linearisation.tangent_matrices`): x' = A0 x(t) + A1 x(t - tau) with
A0 = [[0, g], [-g, 0]] and A1 = sigma I, g = gamma |B|, sigma = branch lambda |B| / m, so in
spectral norms exactly

    rho_i = |A0| + |A1| = |gamma| |B| + |lambda| |B| / m           [1/time].

Every characteristic root with Re mu >= 0 has |mu| <= rho_i (|e^{-mu tau}| <= 1), and at
tau = 0 the roots sigma -+ i g have modulus <= rho_i. rho_i is also the sum of the two time
scales the member meets anywhere on the sphere where the delayed damping is regular: the
precession gamma |B| and the damping |lambda| |B| / m (the factor 1 / cos theta of (2.4)
grows past it only on the way to the singularity cos theta = 0, which the kernels locate at
their stages). The bound is

    h_i <= MAX_RATE_STEP / rho_i,   MAX_RATE_STEP = 0.5                 [time]:

h |mu| <= 0.5 keeps RK4 accurate on those roots (its local error factor (h |mu|)^5 / 120 is
below 3e-4 per step), not only stable (the stability limit is h |mu| <= 2.785 on the real
axis, 2.83 on the imaginary one). It is the rate and the bound the survey spec required of h
before the step control (so every spec accepted then runs with the same steps, bit for bit).
"""

from __future__ import annotations

import numpy as np

from .model import field_vectors, kernel_params

# h times the fastest linear rate at most this (accuracy, not only stability; module docstring).
MAX_RATE_STEP = 0.5


def fastest_rate(members) -> np.ndarray:
    """rho_i = |gamma| |B| + |lambda| |B| / m [1/time], shape (n,), of a
    :class:`~delaymap.members.ModelMembers` (its table: gamma, lambda, B and branch or
    B1, B2, B3)."""
    table = members.table
    field = np.linalg.norm(field_vectors(table), axis=1)
    p = kernel_params(table)
    return np.abs(p[:, 0]) * field + np.abs(p[:, 1]) * field / np.asarray(members.m, float)


def max_step(members) -> np.ndarray:
    """The largest step of each member [time], shape (n,): MAX_RATE_STEP / rho_i (inf where
    rho_i = 0)."""
    rho = fastest_rate(members)
    with np.errstate(divide="ignore"):
        return np.where(rho > 0, MAX_RATE_STEP / rho, np.inf)
