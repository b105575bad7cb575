"""The linearisation of the Landau-Lifshitz equation (2.4) at its equilibria M = +-m B/|B|.

The validated parameters (:func:`tau_array`, :func:`rates`: the rates g and sigma), the scaled
variables, the equilibrium stable at tau = 0, the tangent-plane matrices and the
characteristic function, for :mod:`delaymap.models.landau_lifshitz.theory` (parameters and units as
there). Derivation
(docs/theory.md, "Landau-Lifshitz with delay (2.4)"):

Linearisation. Take the right-handed orthonormal frame (u, v, b), b = B/|B|, and
M = branch m b + x1 u + x2 v. At the equilibrium M~ x B = 0, so only the derivative of
M~ x B counts and the coefficient is taken at cos theta = 1: lambda / m^2. With
g = gamma |B| and sigma = branch lambda |B| / m (both [1/time]) the tangent-plane system is

    x' = A0 x(t) + A1 x(t - tau),   A0 = [[0, g], [-g, 0]],   A1 = sigma I,

i.e. for z = x1 + i x2:  z' = -i g z(t) + sigma z(t - tau).

Characteristic equation (on the sphere; the radial root 0 of the 3-D problem left out):

    (mu - sigma e^{-mu tau})^2 + g^2 = 0   <=>   mu + i g - sigma e^{-mu tau} = 0 or its conjugate,

so the roots are those of :func:`char_factor` and their conjugates.
"""

from __future__ import annotations

import numpy as np

from ...errors import bad_value
from ...validation import finite_array


def _params(gamma, lam, B, m, branch):
    """Validated float64 arrays (gamma, lam, |B|, m, branch), broadcast to one shape."""
    gamma, lam, B, m, branch = (finite_array(v, n) for n, v in (
        ("gamma", gamma), ("lambda", lam), ("B", B), ("m", m), ("branch", branch)))
    if (B <= 0).any():
        raise bad_value("B", float(B[B <= 0].flat[0]), "> 0 (the field magnitude |B|)")
    if (m <= 0).any():
        raise bad_value("m", float(m[m <= 0].flat[0]), "> 0 (the magnetisation |M|)")
    if not np.isin(branch, (-1.0, 1.0)).all():
        raise bad_value("branch", float(branch[~np.isin(branch, (-1.0, 1.0))].flat[0]),
                        "+1 (M parallel to B) or -1 (antiparallel)")
    try:
        return np.broadcast_arrays(gamma, lam, B, m, branch)
    except ValueError:
        raise bad_value("gamma, lambda, B, m, branch", None, "broadcastable shapes") from None


def tau_array(tau):
    """``tau`` as a validated float64 array (finite, >= 0) [time]."""
    t = finite_array(tau, "tau")
    if (t < 0).any():
        raise bad_value("tau", float(t[t < 0].flat[0]), ">= 0")
    return t


def rates(gamma, lam, B, m, branch=1):
    """(g, sigma) [1/time]: g = gamma |B| (precession), sigma = branch lambda |B| / m."""
    gamma, lam, B, m, branch = _params(gamma, lam, B, m, branch)
    return gamma * B, branch * lam * B / m


def scaled(tau, gamma, lam, B, m):
    """The two variables every stability question depends on: (u, v) = (|gamma| |B| tau,
    |lambda| |B| tau / m), dimensionless."""
    gamma, lam, B, m, _ = _params(gamma, lam, B, m, 1)
    tau = tau_array(tau)
    return np.abs(gamma) * B * tau, np.abs(lam) * B * tau / m


def stable_branch_at_zero(lam):
    """The equilibrium asymptotically stable at tau = 0: -sign(lambda) (+1 parallel, -1
    antiparallel); 0 for lambda = 0 (neutral: both precess undamped)."""
    return -np.sign(finite_array(lam, "lambda"))


def tangent_matrices(gamma, lam, B, m, branch=1):
    """A0, A1 of x' = A0 x + A1 x(t - tau) in the frame (u, v) (u x v = B/|B|): shape S+(2, 2).

    A0 = [[0, g], [-g, 0]], A1 = sigma I (see the module docstring) [1/time].
    """
    g, sigma = rates(gamma, lam, B, m, branch)
    A0 = np.zeros(g.shape + (2, 2))
    A1 = np.zeros(g.shape + (2, 2))
    A0[..., 0, 1] = g
    A0[..., 1, 0] = -g
    A1[..., 0, 0] = sigma
    A1[..., 1, 1] = sigma
    return A0, A1


def char_function(mu, tau, g, sigma):
    """(mu - sigma e^{-mu tau})^2 + g^2, the characteristic function on the sphere (broadcast)."""
    e = np.exp(-mu * tau)
    return (mu - sigma * e) ** 2 + g * g


def char_factor(mu, tau, g, sigma):
    """mu + i g - sigma e^{-mu tau}: its roots and their conjugates are all the roots."""
    return mu + 1j * g - sigma * np.exp(-mu * tau)
