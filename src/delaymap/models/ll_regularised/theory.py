"""Theory of the regularised Landau-Lifshitz equation with delay (NOT the paper's (2.4)):

    dM/dt = gamma M x B + lambda / |M|^2 M x (M~ x B),   M~ = M(t - tau),  B const.

Parameters (scalars): tau > 0 [time], gamma [1/(time field)], lam = lambda, B = |B| > 0
[field], m = |M| > 0, branch = +1 / -1; members convention B = branch |B| e1, so the
equilibrium under study is m e1 and cone angles are measured from e1.

Linear stability. At M = m e1 the right-hand side and both Jacobians equal those of (2.4)
(cos theta = 1 + O(|dM|^2)), so the characteristic equation is (2.4)'s,
mu + i g - sigma e^{-mu tau} = 0 with g = gamma |B|, sigma = branch lambda |B| / m: the map,
tau* and the crossings are :mod:`delaymap.models.landau_lifshitz.theory`'s (re-exported here as
:func:`spectral_abscissa`, :func:`tau_star`), and so are the hooks the engine reads: the
members' abscissae (:func:`member_abscissa`, contract rule 13) and the step bound
(:func:`max_step`, rule 12: the same precession and damping rates, here on the whole sphere,
since the damping has no 1 / cos theta).

Rotating waves, route 1 (by hand). Put b = branch |B| (B = b e1) and substitute

    M(t) = m (cos a, sin a cos(w t), sin a sin(w t)) = R(w t) N0,  N0 = m (cos a, sin a, 0),

R(phi) the rotation by phi about e1; then M' = w e1 x M and M~ = R(-w tau) M. With
M x (M~ x B) = M~ (M . B) - B (M . M~), M . B = b m cos a, M . M~ = m^2 (cos^2 a +
sin^2 a cos(w tau)), the equation splits into

    e1:          0 = -lambda b sin^2 a cos(w tau)           => cos(w tau) = 0,
    transverse:  w = -b (gamma + s lambda cos a / m),       s = sin(w tau) = +-1

(M~'s transverse part is -s e1 x M when cos(w tau) = 0). So w tau = pi/2 + k pi, s = (-1)^k,
and

    cos a = -s m (w / b + gamma) / lambda,   w = (pi/2 + k pi) / tau,   k integer,

one cone for every k with |cos a| < 1 (finitely many: |w / b + gamma| < |lambda| / m). For
(2.4) the same substitution gives w = -b (gamma + s lambda / (m cos a)): the factor cos a
moves from the denominator to the numerator. At the first Hopf point this turns (2.4)'s
subcritical branch into a supercritical one: for the branch stable at tau = 0 (sigma < 0,
gamma > 0), k = 0 gives cos a = m (pi / (2 tau |B|) - gamma) / |lambda| < 1 exactly when
tau > tau* = pi / (2 |B| (gamma + |lambda| / m)), so the cone opens from a = 0 at tau* on the
unstable side (and is found stable there, below).

Stability of a rotating wave. The equation is equivariant under rotations about e1, so in the
frame rotating with the wave, N(t) = R(-w t) M(t), the wave is an equilibrium N0 of the
autonomous delay equation N' = f(N, R(-w tau) N~) - w e1 x N. Its linearisation has the
matrices G0 = J0 - w [e1 x], G1 = J1 R(-w tau) (J0, J1 the model's Jacobians at (N0, M~0));
N0 is a left null vector of both (|M| is conserved), so on the tangent plane at N0 the
characteristic equation is det(mu I - A0 - A1 e^{-mu tau}) = 0 (A = the 2 x 2 restrictions),
with a simple root mu = 0 from the phase symmetry. The wave is orbitally asymptotically stable
iff every other root has Re mu < 0; the roots are found by a Chebyshev collocation of the
solution operator's generator and refined by Newton (:func:`wave_roots`): an exact criterion,
evaluated numerically.

Route 2 (:func:`settled_orbit`) is independent: it integrates the model with scipy's DOP853 by
the method of steps (:func:`delaymap.method_of_steps.solve_model`) from a constant history
near the equilibrium until the motion settles and measures the angle of M from e1 and the
period of M2 (upward zero crossings), assuming nothing of the wave's form.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ...errors import bad_value
from ...method_of_steps import solve_model
from ..landau_lifshitz import step as paper_step
from ..landau_lifshitz import theory as paper_theory
from ..landau_lifshitz.linearisation import stable_branch_at_zero
from ..landau_lifshitz.model import initial_state
from ..landau_lifshitz.theory import spectral_abscissa, tau_star
from .model import LL_REGULARISED

# Chebyshev collocation nodes on [-tau, 0] for the wave's roots (spectral accuracy: the
# rightmost roots to ~1e-12 before Newton refinement).
N_COLLOCATION = 48
# A refined root with |mu| below this [1/time] is the phase symmetry's zero.
ZERO_ROOT = 1e-7
# Re mu within this of 0 [1/time]: stability undecided (None).
MARGIN = 1e-9


class RotatingWave(NamedTuple):
    """A precession cone M = m (cos a, sin a cos(w t), sin a sin(w t)) about e1.

    angle: a [rad] in (0, pi), from e1; frequency: w [rad/time], signed (about +e1; the period
    is 2 pi / |w|); stable: orbital asymptotic stability, None where undecided; k: w tau =
    pi/2 + k pi.
    """

    angle: float
    frequency: float
    stable: bool | None
    k: int


def member_abscissa(members) -> np.ndarray:
    """The members' spectral abscissae [1/time], shape (n,): (2.4)'s (the same linear map)."""
    return paper_theory.member_abscissa(members)


def max_step(members) -> np.ndarray:
    """The members' largest steps [time], shape (n,): (2.4)'s (the same rates)."""
    return paper_step.max_step(members)


def _check(tau, gamma, lam, B, m, branch):
    if not (np.isfinite(tau) and tau > 0):
        raise bad_value("tau", tau, "> 0, finite")
    if not (np.isfinite(B) and B > 0 and np.isfinite(m) and m > 0):
        raise bad_value("B, m", (B, m), "> 0, finite")
    if not (np.isfinite(gamma) and np.isfinite(lam) and lam != 0):
        raise bad_value("gamma, lambda", (gamma, lam), "finite, lambda != 0")
    if branch not in (-1, 1):
        raise bad_value("branch", branch, "+1 or -1")


def params(gamma, lam, B, branch) -> np.ndarray:
    """The kernel parameters (gamma, lambda, B1, B2, B3) with B = branch |B| e1, shape (5,)."""
    return np.array([gamma, lam, branch * B, 0.0, 0.0], dtype=float)


def rotation(phi) -> np.ndarray:
    """R(phi), the rotation by phi [rad] about e1, shape (3, 3)."""
    c, s = math.cos(phi), math.sin(phi)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def cone_solutions(tau, gamma, lam, B, m, branch) -> list[tuple[float, float, int]]:
    """Route 1: every (a [rad], w [rad/time], k) with cos a = -s m (w / b + gamma) / lambda,
    w = (pi/2 + k pi) / tau, s = (-1)^k, b = branch |B| and |cos a| < 1 (module docstring)."""
    _check(tau, gamma, lam, B, m, branch)
    tau, gamma, lam, B, m = (float(x) for x in (tau, gamma, lam, B, m))
    b = branch * B
    # |w / b + gamma| < |lambda| / m bounds w, hence k
    lo, hi = sorted((b * (-gamma - abs(lam) / m), b * (-gamma + abs(lam) / m)))
    out = []
    for k in range(math.floor(lo * tau / math.pi - 0.5) - 1, math.ceil(hi * tau / math.pi) + 1):
        w = (0.5 + k) * math.pi / tau
        s = -1.0 if k % 2 else 1.0
        c = -s * m * (w / b + gamma) / lam
        if abs(c) < 1.0:
            out.append((math.acos(c), w, k))
    return out


def wave_matrices(a, w, tau, gamma, lam, B, m, branch):
    """(A0, A1), each (2, 2): the linearisation of the co-rotating frame's equation at the wave's
    N0 = m (cos a, sin a, 0), restricted to the tangent plane (basis (-sin a, cos a, 0), e3)."""
    p = params(gamma, lam, B, branch)
    n0 = m * np.array([math.cos(a), math.sin(a), 0.0])
    rot = rotation(-w * tau)
    J0, J1 = LL_REGULARISED.jacobians(n0[None], (rot @ n0)[None], p[None])
    e1x = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
    G0, G1 = J0[0] - w * e1x, J1[0] @ rot
    T = np.array([[-math.sin(a), 0.0], [math.cos(a), 0.0], [0.0, 1.0]])
    return T.T @ G0 @ T, T.T @ G1 @ T


def _char_det(mu, tau, A0, A1):
    return np.linalg.det(mu * np.eye(2) - A0 - A1 * np.exp(-mu * tau))


def delay_roots(tau, A0, A1, n: int = N_COLLOCATION, keep: int = 8) -> np.ndarray:
    """The ``keep`` rightmost roots of det(mu I - A0 - A1 e^{-mu tau}) = 0, complex, sorted
    by decreasing real part: eigenvalues of the Chebyshev collocation (n + 1 nodes on
    [-tau, 0]) of x' = A0 x + A1 x(t - tau), each refined by Newton on the determinant."""
    d = A0.shape[0]
    x = np.cos(np.pi * np.arange(n + 1) / n)  # x_0 = 1 (theta = 0) ... x_n = -1 (theta = -tau)
    c = np.ones(n + 1)
    c[0] = c[-1] = 2.0
    c *= (-1.0) ** np.arange(n + 1)
    X = x[:, None] - x[None, :]
    D = np.outer(c, 1.0 / c) / (X + np.eye(n + 1))
    D -= np.diag(D.sum(axis=1))
    D *= 2.0 / tau  # d/dtheta, theta = tau (x - 1) / 2
    L = np.kron(D, np.eye(d))
    L[:d, :] = 0.0
    L[:d, :d] = A0
    L[:d, -d:] = A1
    ev = np.linalg.eigvals(L)
    ev = ev[np.argsort(-ev.real)][: 3 * keep]
    roots = []
    for mu in ev:
        for _ in range(30):
            f = _char_det(mu, tau, A0, A1)
            step = 1e-7 * (1.0 + abs(mu))
            df = (_char_det(mu + step, tau, A0, A1)
                  - _char_det(mu - step, tau, A0, A1)) / (2 * step)
            delta = f / df
            mu = mu - delta
            if abs(delta) < 1e-14 * (1.0 + abs(mu)):
                break
        if abs(_char_det(mu, tau, A0, A1)) < 1e-9 * (1.0 + abs(mu)) ** 2 and not any(
                abs(mu - r) < 1e-8 * (1.0 + abs(mu)) for r in roots):
            roots.append(mu)
    roots = np.array(roots)
    return roots[np.argsort(-roots.real)][:keep]


def wave_roots(a, w, tau, gamma, lam, B, m, branch) -> np.ndarray:
    """The rightmost characteristic roots [1/time] of the rotating wave (a, w) in its co-rotating
    frame, without the phase symmetry's zero: complex, sorted by decreasing real part."""
    A0, A1 = wave_matrices(a, w, tau, gamma, lam, B, m, branch)
    r = delay_roots(tau, A0, A1)
    return r[np.abs(r) > ZERO_ROOT]


def rotating_waves(tau, gamma, lam, B, m, branch) -> list[RotatingWave]:
    """Every precession cone about e1 at delay tau [time] (scalars in; module docstring).

    Returns a list of :class:`RotatingWave` (angle a [rad] from e1, signed angular frequency w
    [rad/time] about e1, stable: bool, or None within MARGIN of the stability boundary, k),
    sorted by angle.
    """
    out = []
    for a, w, k in cone_solutions(tau, gamma, lam, B, m, branch):
        top = float(wave_roots(a, w, tau, gamma, lam, B, m, branch)[0].real)
        stable = None if abs(top) < MARGIN else bool(top < 0)
        out.append(RotatingWave(a, w, stable, k))
    return sorted(out, key=lambda r: r.angle)


def predicted_cone(tau, gamma, lam, B, m, branch=None) -> RotatingWave | None:
    """The attracting precession cone at delay tau [time]: the stable rotating wave of smallest
    angle (branch default -sign(lambda), the equilibrium stable at tau = 0), or None."""
    branch = int(stable_branch_at_zero(lam)) if branch is None else branch
    stable = [r for r in rotating_waves(tau, gamma, lam, B, m, branch) if r.stable]
    return stable[0] if stable else None


class SettledOrbit(NamedTuple):
    """Route 2's measurement over the last window of a long run.

    angle: mean angle of M from e1 [rad]; spread: its max - min over the window [rad] (0 on a
    cone); period: mean spacing of M2's upward zero crossings [time]; period_spread: their
    max - min [time]; frequency: signed 2 pi / period [rad/time] (the sign of the rotation
    about e1).
    """

    angle: float
    spread: float
    period: float
    period_spread: float
    frequency: float


def settled_orbit(tau, gamma, lam, B, m, branch, *, T: float = 400.0, window: float = 40.0,
                  eps: float = 0.05, psi: float = 0.3, rtol: float = 1e-11,
                  atol: float = 1e-13) -> SettledOrbit:
    """Route 2: integrate from the constant history eps [rad] from m e1 to T [time] (DOP853,
    method of steps) and measure the last ``window`` [time] (:class:`SettledOrbit`)."""
    _check(tau, gamma, lam, B, m, branch)
    p = params(gamma, lam, B, branch)
    y0 = initial_state(m, p[2:], eps, psi, branch)
    t = np.linspace(T - window, T, int(window * 200) + 1)
    t, y = solve_model(LL_REGULARISED, p, y0, tau, T, t_eval=t, rtol=rtol, atol=atol)
    ang = np.arccos(np.clip(y[:, 0] / np.linalg.norm(y, axis=1), -1.0, 1.0))
    up = np.flatnonzero((y[:-1, 1] < 0) & (y[1:, 1] >= 0))
    if up.size < 3:
        raise RuntimeError("fewer than three crossings of M2 = 0 in the window: not settled")
    tc = t[up] - y[up, 1] * (t[up + 1] - t[up]) / (y[up + 1, 1] - y[up, 1])
    dt = np.diff(tc)
    # the sense of rotation about e1: M2 rises through 0 where M3 < 0 for w > 0
    sense = float(np.sign(-np.mean(y[up, 2])))
    period = float(dt.mean())
    return SettledOrbit(float(ang.mean()), float(ang.max() - ang.min()), period,
                        float(dt.max() - dt.min()), sense * 2 * math.pi / period)


__all__ = ["RotatingWave", "SettledOrbit", "cone_solutions", "delay_roots", "params",
           "predicted_cone", "rotating_waves", "rotation", "settled_orbit", "spectral_abscissa",
           "tau_star", "wave_matrices", "wave_roots"]
