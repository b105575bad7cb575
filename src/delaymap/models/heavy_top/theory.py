"""Linear stability of the sleeping top under delayed dissipation, by two routes.

The equilibrium: M = m e3, Gamma = e3, chi = e3 (:func:`equations.sleeping_top`); c = M g l
may have either sign (c < 0 is the hanging top: Gamma -> -Gamma maps one onto the other with
c -> -c, see the equations). Perturbations split into the axial pair (dM3, dGamma3), which
changes the Casimirs and the energy level only and has the double root 0 (neutral, as the
radial direction of the rigid body), and the transverse x = (dM1, dM2, dGamma1, dGamma2) with

    x' = L0 x(t) + L1 x(t - tau),   L0 = K,   L1 = alpha P K,

derived by hand from the equations at the equilibrium (omega3 = m / I3; the delayed terms are
eta1 = alpha (A~), eta2 = alpha (B~), with (A, B) = K x the first-order part of ad*_xi mu):

    K = [[0, omega3 - m/I2, 0, c], [-(omega3 - m/I1), 0, -c, 0],
         [0, -1/I2, 0, omega3],     [1/I1, 0, -omega3, 0]],
    P = [[0, -m, 0, -1], [m, 0, 1, 0], [0, -1, 0, 0], [1, 0, 0, 0]]    (P: e3 x (m A + B), e3 x A).

Route 1, the characteristic equation (:func:`crossings`, :func:`stability_intervals`): on the
imaginary axis lambda = i w, E = exp(-i w tau) solves det(i w I - K - E alpha P K) = 0, so E is
an eigenvalue of the pencil (i w I - K, alpha P K); a crossing is a w where one such E has
|E| = 1 (found by bracketing on w in (0, |L0| + |L1|], where every imaginary root lies), and the
delays are tau = (-arg E + 2 pi k) / w. The direction of each crossing is the sign of
Re dlambda/dtau = -Re(d_tau Delta / d_lambda Delta), with the characteristic function
Delta = det(lambda I - L0 - L1 e^{-lambda tau}); the unstable count at tau = 0 is that of the
ODE matrix L0 + L1. For the Lagrange top (I1 = I2 = I) the complex coordinates
x+ = dM1 + i dM2, y+ = dGamma1 + i dGamma2 reduce Delta to the scalar quadratic
:func:`lagrange_characteristic` (its roots and their conjugates are the spectrum); at
alpha = 0 it gives the classical sleeping-top (Maxwell-Klein) condition m^2 > 4 c I1 (tested).

Route 2, the generator (:func:`rightmost_roots`, :func:`spectral_abscissa`): Chebyshev
collocation of the infinitesimal generator (Breda, Maset, Vermiglio 2005) with L0, L1 taken from
the model's own Jacobians (:func:`equations.jacobians`, central differences of the right-hand
side), not from K and P.

The step bound (contract rule 12, :func:`max_step`) and the members' spectral abscissae
(rule 13, :func:`member_abscissa`) are the hooks the engine reads (declared in the package).

Units: tau [time], c [energy], m [angular momentum], I [mass length^2]; roots [1/time].
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from scipy.linalg import eigvals
from scipy.optimize import brentq

from ...theory.spectrum import chebyshev_differentiation
from . import equations
from .model import HEAVY_TOP

# The transverse components of the state (dM1, dM2, dGamma1, dGamma2).
TRANSVERSE = [0, 1, 3, 4]
# Frequency samples when bracketing the crossings (then refined to rounding by brentq).
FREQUENCY_SAMPLES = 4000
# Chebyshev nodes of the collocation: at least this many, and more for large |lambda| tau.
NODE_MIN = 24
# Finite-difference step of the crossing direction (relative).
DIRECTION_STEP = 1e-7
# h times the fastest rate at most this in the step bound (:func:`max_step`): RK4 accurate on
# the fastest time scale, not only stable (h |lambda| <= 0.5, local error factor below 3e-4).
MAX_RATE_STEP = 0.5
# Scalings s of the Gamma components tried in the norm bound of :func:`linear_rate` (powers
# of sqrt(2) about sqrt(|c| I_min), which balances the pendulum's two couplings c and 1 / I).
GAMMA_SCALINGS = 2.0 ** (np.arange(-8, 9) / 2.0)


class Crossing(NamedTuple):
    """A pair of roots +-i w on the imaginary axis at delay tau; direction +1: they move to the
    right half plane as tau grows (stability lost), -1: to the left (regained)."""

    tau: float
    w: float
    direction: int


def transverse_matrices(alpha: float, inertia, m: float, c: float):
    """L0 = K and L1 = alpha P K (4 x 4) of the transverse linearisation, in closed form."""
    I1, I2, I3 = (float(v) for v in inertia)
    w3 = m / I3
    K = np.array([[0.0, w3 - m / I2, 0.0, c], [-(w3 - m / I1), 0.0, -c, 0.0],
                  [0.0, -1.0 / I2, 0.0, w3], [1.0 / I1, 0.0, -w3, 0.0]])
    P = np.array([[0.0, -m, 0.0, -1.0], [m, 0.0, 1.0, 0.0], [0.0, -1.0, 0.0, 0.0],
                  [1.0, 0.0, 0.0, 0.0]])
    return K, alpha * P @ K


def model_transverse_matrices(alpha: float, inertia, m: float, c: float):
    """L0, L1 from the model's Jacobians at the sleeping top (the transverse block)."""
    p = equations.params(alpha, np.asarray(inertia, float), c)
    y0 = equations.sleeping_top(m)
    J0, J1 = equations.jacobians(y0, y0, p)
    return J0[np.ix_(TRANSVERSE, TRANSVERSE)], J1[np.ix_(TRANSVERSE, TRANSVERSE)]


def characteristic(lam: complex, tau: float, L0: np.ndarray, L1: np.ndarray) -> complex:
    """Delta(lambda) = det(lambda I - L0 - L1 exp(-lambda tau))."""
    return complex(np.linalg.det(lam * np.eye(len(L0)) - L0 - L1 * np.exp(-lam * tau)))


def lagrange_characteristic(lam, tau, alpha, I, I3, m, c):
    """The Lagrange top's (I1 = I2 = I) scalar characteristic function chi+(lambda):

    chi+ = lambda^2 + [i (a + w3) + alpha E (1/I - a m - c)] lambda
           - (a w3 + c / I)(1 + i alpha m E + alpha^2 E^2),
    a = m (1/I3 - 1/I), w3 = m / I3, E = exp(-lambda tau).

    The spectrum of the transverse system is the roots of chi+ and their complex conjugates.
    """
    a, w3 = m * (1.0 / I3 - 1.0 / I), m / I3
    E = np.exp(-lam * tau)
    kappa = a * w3 + c / I
    return (lam**2 + (1j * (a + w3) + alpha * E * (1.0 / I - a * m - c)) * lam
            - kappa * (1.0 + 1j * alpha * m * E + alpha**2 * E**2))


def _unit_gap(w: float, L0: np.ndarray, L1: np.ndarray) -> tuple[float, np.ndarray]:
    """prod_j (|E_j|^2 - 1) over the pencil's eigenvalues E_j at frequency w, and the E_j."""
    E = eigvals(1j * w * np.eye(len(L0)) - L0, L1)
    E = E[np.isfinite(E)]
    return float(np.prod(np.abs(E) ** 2 - 1.0)), E


def _direction(tau: float, w: float, L0: np.ndarray, L1: np.ndarray) -> int:
    lam = 1j * w
    d = DIRECTION_STEP * max(1.0, abs(w))
    d_lam = (characteristic(lam + d, tau, L0, L1) - characteristic(lam - d, tau, L0, L1)) / (2 * d)
    dt = DIRECTION_STEP * max(1.0, tau)
    d_tau = (characteristic(lam, tau + dt, L0, L1)
             - characteristic(lam, tau - dt, L0, L1)) / (2 * dt)
    return 1 if (-d_tau / d_lam).real > 0 else -1


def crossings(alpha: float, inertia, m: float, c: float, tau_max: float) -> list[Crossing]:
    """Every crossing of the imaginary axis by a root pair for 0 < tau <= tau_max, in tau
    order (route 1)."""
    L0, L1 = transverse_matrices(alpha, inertia, m, c)
    w_max = np.linalg.norm(L0, 2) + np.linalg.norm(L1, 2)
    ws = np.linspace(w_max * 1e-6, w_max, FREQUENCY_SAMPLES)
    gaps = np.array([_unit_gap(w, L0, L1)[0] for w in ws])
    out = []
    for k in np.nonzero(np.sign(gaps[:-1]) != np.sign(gaps[1:]))[0]:
        w = brentq(lambda v: _unit_gap(v, L0, L1)[0], ws[k], ws[k + 1], xtol=1e-15, rtol=1e-15)
        E = _unit_gap(w, L0, L1)[1]
        e = E[np.argmin(np.abs(np.abs(E) - 1.0))]
        tau = (-np.angle(e)) % (2 * math.pi) / w
        while tau <= tau_max:
            if tau > 0:
                out.append(Crossing(float(tau), float(w), _direction(tau, w, L0, L1)))
            tau += 2 * math.pi / w
    return sorted(out)


def unstable_count_at_zero(alpha: float, inertia, m: float, c: float) -> int:
    """Roots with Re > 0 of the transverse system without delay (the ODE L0 + L1)."""
    L0, L1 = transverse_matrices(alpha, inertia, m, c)
    return int(np.sum(np.linalg.eigvals(L0 + L1).real > 0))


def stability_intervals(alpha: float, inertia, m: float, c: float, tau_max: float):
    """The delay intervals [lo, hi] within [0, tau_max] where the sleeping top is linearly
    asymptotically stable (route 1: the count at tau = 0 and the crossings' directions)."""
    count = unstable_count_at_zero(alpha, inertia, m, c)
    out, start = [], 0.0 if count == 0 else None
    for x in crossings(alpha, inertia, m, c, tau_max):
        count += 2 * x.direction
        if count == 0 and start is None:
            start = x.tau
        elif count > 0 and start is not None:
            out.append((start, x.tau))
            start = None
    if start is not None:
        out.append((start, tau_max))
    return out


def tau_star(alpha: float, inertia, m: float, c: float, tau_max: float) -> float:
    """The first delay where a top stable without delay loses stability (nan: it is unstable
    at tau = 0, or stays stable up to tau_max)."""
    intervals = stability_intervals(alpha, inertia, m, c, tau_max)
    if not intervals or intervals[0][0] != 0.0 or intervals[0][1] >= tau_max:
        return math.nan
    return intervals[0][1]


def rightmost_roots(tau: float, alpha: float, inertia, m: float, c: float,
                    n_nodes: int | None = None, k: int = 4) -> np.ndarray:
    """The k rightmost roots (route 2), from the collocated generator with the model's own
    Jacobians; n_nodes Chebyshev intervals (default: enough for |lambda| tau)."""
    L0, L1 = model_transverse_matrices(alpha, inertia, m, c)
    n = len(L0)
    if tau == 0:
        roots = np.linalg.eigvals(L0 + L1)
    else:
        if n_nodes is None:
            bound = np.linalg.norm(L0, 2) + np.linalg.norm(L1, 2)
            n_nodes = max(NODE_MIN, int(math.ceil(NODE_MIN + bound * tau)))
        D = chebyshev_differentiation(n_nodes)
        A = np.zeros(((n_nodes + 1) * n, (n_nodes + 1) * n))
        A[:n, :n] = L0
        A[:n, n_nodes * n:] = L1
        A[n:, :] = np.kron((2.0 / tau) * D[1:, :], np.eye(n))
        roots = np.linalg.eigvals(A)
    return roots[np.argsort(-roots.real)][:k]


def spectral_abscissa(tau: float, alpha: float, inertia, m: float, c: float,
                      n_nodes: int | None = None) -> float:
    """max Re lambda of the transverse system at delay tau (route 2) [1/time]."""
    return float(rightmost_roots(tau, alpha, inertia, m, c, n_nodes, k=1)[0].real)


def _rows(members) -> np.ndarray:
    """(alpha, I1, I2, I3, c, m) per member, shape (n, 6), of a members table."""
    table = members.table
    cols = [np.asarray(table[k], dtype=float) for k in ("alpha", "I1", "I2", "I3", "c")]
    return np.column_stack([*cols, np.asarray(members.m, dtype=float)])


def linear_rate(rows: np.ndarray) -> np.ndarray:
    """min over s of |S J0 S^-1| + |S J1 S^-1| [1/time] per row (alpha, I1, I2, I3, c, m) of
    ``rows`` (k, 6): J0, J1 the model's Jacobians (6 x 6) at the sleeping top M = m e3,
    Gamma = e3, S = diag(1, 1, 1, s, s, s) (Gamma in units of 1 / s: the bound holds in every
    such norm), s from :data:`GAMMA_SCALINGS`. Every characteristic root with Re lambda >= 0,
    and every root at tau = 0, has |lambda| at most this."""
    alpha, inertia, c, m = rows[:, 0], rows[:, 1:4], rows[:, 4], rows[:, 5]
    p = equations.params(alpha, inertia, c)
    y0 = np.zeros((len(rows), 6))
    y0[:, 2], y0[:, 5] = m, 1.0
    J0, J1 = HEAVY_TOP.jacobians(y0, y0, p)
    s0 = np.sqrt(np.abs(c) * inertia.min(axis=1))
    s0 = np.where(s0 > 0, s0, 1.0)
    best = np.full(len(rows), np.inf)
    for f in GAMMA_SCALINGS:
        d = np.ones((len(rows), 6))
        d[:, 3:] = (f * s0)[:, None]
        scale = d[:, :, None] / d[:, None, :]  # S J S^-1 elementwise
        bound = (np.linalg.norm(J0 * scale, ord=2, axis=(1, 2))
                 + np.linalg.norm(J1 * scale, ord=2, axis=(1, 2)))
        best = np.minimum(best, bound)
    return best


def fastest_rate(members) -> np.ndarray:
    """rho_i [1/time] per member, shape (n,), of a :class:`~delaymap.members.ModelMembers`:
    the larger of two bounds,

    - the time scales the member meets away from the equilibrium as well, (m / I_min +
      sqrt(|c| / I_min)) (1 + alpha m): the spin about any body axis and the pendulum, each
      sped up by the delayed dissipation (relative strength alpha m); and
    - the linear bound :func:`linear_rate` at the sleeping top, which the first can miss
      where alpha is large against m (the delayed term's alpha Gamma x (Gamma~ x Omega~) has
      rate alpha / I, not alpha m^2 / I: at alpha = 8.5, m = 0.016 a root of the ODE at
      tau = 0 is 65 times the first bound).

    The linear part is computed once per distinct (alpha, inertia, c, m).
    """
    rows = _rows(members)
    unique, inverse = np.unique(rows, axis=0, return_inverse=True)
    i_min = unique[:, 1:4].min(axis=1)
    alpha, c, m = unique[:, 0], unique[:, 4], unique[:, 5]
    scales = (m / i_min + np.sqrt(np.abs(c) / i_min)) * (1.0 + alpha * m)
    return np.maximum(scales, linear_rate(unique))[np.ravel(inverse)]


def max_step(members) -> np.ndarray:
    """The largest step of each member [time], shape (n,): MAX_RATE_STEP / rho_i (the step
    hook, contract rule 12; rho_i of :func:`fastest_rate`)."""
    return MAX_RATE_STEP / fastest_rate(members)


def member_abscissa(members) -> np.ndarray:
    """The spectral abscissa [1/time] of each member's sleeping top at its delay, shape (n,)
    (route 2; contract rule 13)."""
    rows = _rows(members)
    return np.array([spectral_abscissa(t, a, (i1, i2, i3), m, c) for t, (a, i1, i2, i3, c, m)
                     in zip(np.asarray(members.tau, dtype=float), rows, strict=True)])
