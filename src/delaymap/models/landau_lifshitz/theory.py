"""Exact stability theory of the equilibria M = +-m B/|B| of the Landau-Lifshitz equation (2.4).

    dM/dt = gamma M x B + lambda / (|M|^2 cos theta) M x (M~ x B),   M~ = M(t - tau),  B const.

Parameters: gamma [1/(time field)], lam = lambda, B = |B| > 0 [field], m = |M| > 0, tau >= 0
[time], branch = +1 (M parallel to B) or -1 (antiparallel). Everything is vectorised over
numpy-broadcast arrays unless said otherwise. Derivation (docs/theory.md, "Landau-Lifshitz
with delay (2.4)"):

Linearisation and characteristic equation (:mod:`.linearisation`): with g = gamma |B| and
sigma = branch lambda |B| / m (both [1/time]) the tangent plane carries z' = -i g z(t) +
sigma z(t - tau), and the roots on the sphere are those of the scalar equation
mu + i g - sigma e^{-mu tau} = 0 with a complex coefficient, and their conjugates.
With nu = mu + i g: nu = a e^{-nu tau}, a = sigma e^{i g tau}, whose rightmost root is the
principal Lambert branch, nu = W0(a tau) / tau: the spectral abscissa is
Re W0(sigma tau e^{i g tau}) / tau (tau = 0: sigma).

Sign convention and tau = 0. At tau = 0 the roots are sigma -+ i g: the equilibrium is stable
iff sigma < 0, i.e. branch = -sign(lambda). With (2.4)'s + sign and lambda > 0 the damping
drives M ANTIPARALLEL to B (the minimum of the Hamiltonian M . B whose gradient is the B in
the double bracket; the maximum of the Zeeman energy -M . B): the opposite of the usual
Landau-Lifshitz(-Gilbert) relaxation towards B. gamma only sets the sense of precession.

Stability in closed form. In the scaled variables

    u = |gamma| |B| tau,   v = |lambda| |B| tau / m,   phi0 = 0 (sigma < 0) or pi (sigma > 0),

the equilibrium is asymptotically stable iff  v + dist(u + phi0, 2 pi Z) < pi / 2 :
the union of the diamonds |u - j pi| + v < pi/2, j even for the branch stable at tau = 0 and j
odd for the other one (the two families tile the u-axis, touching at u = pi/2 + j pi). In tau,
with G = |gamma| |B|, K = |lambda| |B| / m, diamond j >= 0 gives the interval

    ((j pi - pi/2) / (G - K), (j pi + pi/2) / (G + K))  (j = 0: from tau = 0),

which exists iff G > 2 j K: stability is lost at tau* = pi / (2 (G + K)) and regained
(j = 2, 4, ...) while G > 2 j K; the branch unstable at tau = 0 is stabilised by the delay in
the windows j = 1, 3, ... (first when G > 2 K, around tau = pi / G: the delay is half a
precession period and the delayed damping acts with the opposite sign).

Crossings. mu = i w on the scalar equation means nu = i Omega with |Omega| = |sigma|:
Omega = eps |sigma| (eps = +-1), w = Omega - g and e^{-i w tau} = i eps sign(sigma), so
w tau = -eps sign(sigma) pi/2 + 2 pi n; every such tau > 0 is a crossing of the pair
+-i |w| (simple, for g != 0), with dmu/dtau = w Omega / (1 + i tau Omega): destabilising iff
w Omega > 0.

Hopf: exact rotating waves. (2.4) is equivariant under rotations about B, so the cycles born
at the crossings are uniform precessions on a cone: M = m (sin d (cos(wt) u + sin(wt) v) +
branch cos d b). Substituting gives exactly cos(w tau) = 0 (so cos theta = cos^2 d) and
w = -g - eta sigma / cos d with eta = sin(w tau) = +-1: at delay tau the cone angle is

    cos d = -eta sigma tau / (eta pi/2 + 2 pi n + g tau)   (a cycle where 0 < cos d < 1).

The branch bends towards the side where the equilibrium is stable (d tau / d d^2 =
-tau Omega / (2 w) at the crossing): every Hopf bifurcation of (2.4) is subcritical, the
cycle unstable (first Lyapunov coefficient Re C1 = tau Omega^2 / (m^2 (1 + tau^2 Omega^2))
> 0 in the unit normalisation |q| = 1, x = 2 Re(z q)); near tau* an unstable precession cone
of angle d(tau) separates the basin of the stable equilibrium (tau < tau*) from the motions
that leave it.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from scipy.special import lambertw

from ...errors import bad_value
from ...validation import finite_array
from .linearisation import (  # char_*, tangent_matrices: public here too (__all__)
    char_factor,
    char_function,
    rates,
    stable_branch_at_zero,
    tangent_matrices,
    tau_array,
)

HALF_PI = 0.5 * math.pi
TWO_PI = 2.0 * math.pi


def spectral_abscissa(tau, gamma, lam, B, m, branch=1):
    """max Re mu over the characteristic roots [1/time]: Re W0(sigma tau e^{i g tau}) / tau.

    tau = 0: sigma. Negative: asymptotically stable. Broadcast shape of the inputs.
    """
    tau = tau_array(tau)
    g, sigma = rates(gamma, lam, B, m, branch)
    tau, g, sigma = np.broadcast_arrays(tau, g, sigma)
    out = np.array(sigma, dtype=float, copy=True)
    pos = tau > 0
    t = tau[pos]
    out[pos] = lambertw(sigma[pos] * t * np.exp(1j * g[pos] * t), 0).real / t
    return out


def member_abscissa(members) -> np.ndarray:
    """The spectral abscissa [1/time] of each member's equilibrium m e1 at its delay, shape
    (n,), of a :class:`~delaymap.members.ModelMembers` (contract rule 13): B along e1 in the
    members convention (B = branch |B| e1); NaN for a member whose B is not (no theory here)."""
    from .model import field_vectors, kernel_params

    table = members.table
    field = field_vectors(table)
    size = np.linalg.norm(field, axis=1)
    along = (field[:, 1] == 0) & (field[:, 2] == 0) & (size > 0)
    p = kernel_params(table)
    s = spectral_abscissa(members.tau, p[:, 0], p[:, 1], np.where(along, size, 1.0),
                          members.m, np.where(field[:, 0] < 0, -1.0, 1.0))
    return np.where(along, s, np.nan)


def rightmost_roots(tau, gamma, lam, B, m, branch=1, k: int = 4) -> np.ndarray:
    """The k rightmost roots (scalars in), from Lambert branches W_j, j = -k..k, and their
    conjugates, sorted by decreasing real part; complex (k,). tau > 0."""
    tau = float(tau_array(tau))
    if tau <= 0:
        raise bad_value("tau", tau, "> 0 (tau = 0 has the two roots sigma -+ i g)")
    g, sigma = (float(x) for x in rates(gamma, lam, B, m, branch))
    z = sigma * tau * np.exp(1j * g * tau)
    nu = np.array([lambertw(z, j) for j in range(-k, k + 1)]) / tau
    mu = nu - 1j * g
    allr = np.concatenate([mu, mu.conj()])
    order = np.lexsort((-allr.imag, -np.round(allr.real, 12)))
    return allr[order][:k]


def is_stable(tau, gamma, lam, B, m, branch=1):
    """Asymptotic stability in closed form: v + dist(u + phi0, 2 pi Z) < pi/2 (module docstring).

    Boolean array; lambda = 0 is never asymptotically stable (undamped precession).
    """
    g, sigma = rates(gamma, lam, B, m, branch)
    tau = tau_array(tau)
    tau, g, sigma = np.broadcast_arrays(tau, g, sigma)
    u = np.abs(g) * tau + np.where(sigma > 0, math.pi, 0.0)
    dist = np.abs(np.remainder(u + math.pi, TWO_PI) - math.pi)
    return (sigma != 0) & (np.abs(sigma) * tau + dist < HALF_PI)


def stability_intervals(gamma, lam, B, m, branch=1,
                        tau_max: float = math.inf) -> list[tuple[float, float]]:
    """All intervals (tau_start, tau_end) [time] of asymptotic stability (scalars in) that
    start at or before ``tau_max`` (default: all; there are about G / (4 K) of them, many
    for a weak damping).

    Diamond j (j even for sigma < 0, odd for sigma > 0) gives
    (max(0, (j pi - pi/2) / (G - K)), (j pi + pi/2) / (G + K)), present iff G > 2 j K
    (j = 0 always, for sigma < 0), G = |g|, K = |sigma|; open intervals, endpoints are crossings.
    """
    g, sigma = (float(x) for x in rates(gamma, lam, B, m, branch))
    G, K = abs(g), abs(sigma)
    if K == 0:
        return []
    out = []
    j = 0 if sigma < 0 else 1
    while j == 0 or G > 2 * j * K:
        lo = 0.0 if j == 0 else (j * math.pi - HALF_PI) / (G - K)
        if lo > tau_max:  # lo grows with j
            break
        hi = (j * math.pi + HALF_PI) / (G + K)
        out.append((lo, hi))
        j += 2
    return out


def tau_star(gamma, lam, B, m, branch=None):
    """The first loss of stability pi / (2 |B| (|gamma| + |lambda| / m)) [time] of the branch
    stable at tau = 0 (default: branch = -sign(lambda)); 0 for the other branch; vectorised."""
    lam_a = finite_array(lam, "lambda")
    branch = stable_branch_at_zero(lam_a) if branch is None else branch
    branch = np.where(branch == 0, 1.0, branch)
    g, sigma = rates(gamma, lam, B, m, branch)
    ts = HALF_PI / (np.abs(g) + np.abs(sigma))
    return np.where(sigma < 0, ts, 0.0)


class Crossing(NamedTuple):
    """Roots +-i omega on the imaginary axis at delay tau [time]; omega [1/time] > 0.

    direction +1 (destabilising: a pair enters Re mu > 0 as tau grows) or -1; eps = sign of
    Omega = w + g on the scalar equation (w = +-omega the root of mu + i g - sigma e^{-mu tau});
    n the repeat index; dlambda_dtau: d mu / d tau at mu = +i omega [1/time^2];
    rotation: +1 if the born cycle precesses counter-clockwise about B (w > 0), else -1.
    """

    tau: float
    omega: float
    direction: int
    eps: int
    n: int
    dlambda_dtau: complex
    rotation: int


def crossings(gamma, lam, B, m, branch=1, tau_max: float = 10.0) -> list[Crossing]:
    """Every imaginary-axis crossing with 0 < tau <= tau_max (scalars in), sorted by tau.

    w = eps |sigma| - g, tau = (-eps sign(sigma) pi/2 + 2 pi n) / w > 0 (module docstring).
    """
    g, sigma = (float(x) for x in rates(gamma, lam, B, m, branch))
    tau_max = float(tau_max)
    out = []
    if sigma == 0:
        return out
    for eps in (1, -1):
        Om = eps * abs(sigma)
        w = Om - g
        if w == 0:
            continue
        base = -eps * math.copysign(1.0, sigma) * HALF_PI
        # tau = (base + 2 pi n) / w > 0 and <= tau_max
        lo, hi = sorted((0.0, tau_max * w))
        n0 = math.ceil((lo - base) / TWO_PI - 1e-12)
        n1 = math.floor((hi - base) / TWO_PI + 1e-12)
        for n in range(n0, n1 + 1):
            tau = (base + TWO_PI * n) / w
            if not (0 < tau <= tau_max):
                continue
            dl = w * Om / (1 + 1j * tau * Om)
            if w < 0:
                dl = dl.conjugate()  # the root +i|w| belongs to the conjugate equation
            out.append(Crossing(tau, abs(w), 1 if w * Om > 0 else -1, eps, n, complex(dl),
                                1 if w > 0 else -1))
    return sorted(out, key=lambda c: c.tau)


class RotatingWave(NamedTuple):
    """An exact periodic solution of (2.4): uniform precession on a cone about branch * b.

    delta [rad]: cone half-angle from the equilibrium; w [1/time]: angular velocity about B
    (M_perp = m sin(delta) e^{i w t} in the frame (u, v)); period = 2 pi / |w| [time];
    cos_theta = cos^2(delta) (the angle between M and M~); eta = sin(w tau), n as in the module.
    """

    delta: float
    w: float
    period: float
    cos_theta: float
    eta: int
    n: int


def rotating_waves(tau, gamma, lam, B, m, branch=1, n_max: int = 3) -> list[RotatingWave]:
    """All rotating waves at delay tau > 0 with repeat index |n| <= n_max (scalars in).

    cos d = -eta sigma tau / (eta pi/2 + 2 pi n + g tau), kept where 0 < cos d < 1.
    """
    tau = float(tau_array(tau))
    g, sigma = (float(x) for x in rates(gamma, lam, B, m, branch))
    out = []
    if tau <= 0 or sigma == 0:
        return out
    for eta in (1, -1):
        for n in range(-n_max, n_max + 1):
            theta = eta * HALF_PI + TWO_PI * n
            c = -eta * sigma * tau / (theta + g * tau)
            if 0 < c < 1:
                w = theta / tau
                out.append(RotatingWave(math.acos(c), w, TWO_PI / abs(w), c * c, eta, n))
    return sorted(out, key=lambda r: r.delta)


def rotating_wave_state(t, wave: RotatingWave, B_vec, m, branch=1) -> np.ndarray:
    """M(t) on the rotating wave, shape (len(t), 3), for a field vector B_vec (3,)."""
    from .model import unit_frame

    b, u, v = unit_frame(B_vec)
    t = np.asarray(t, dtype=float)[..., None]
    sd, cd = math.sin(wave.delta), math.cos(wave.delta)
    return m * (sd * (np.cos(wave.w * t) * u + np.sin(wave.w * t) * v) + branch * cd * b)


class LLHopf(NamedTuple):
    """Hopf quantities at a crossing (unit normalisation |q| = 1, x = 2 Re(z q)).

    tau_c [time], omega [1/time], dlambda_dtau [1/time^2], c1_real [1/(time M^2)] (the first
    Lyapunov coefficient's real part), mu2 = -Re c1 / Re dlambda/dtau [time / M^2] (cycles
    where (tau - tau_c) / mu2 > 0), T2 (period = (2 pi / omega)(1 + T2 |z|^2)) [1/M^2],
    direction "subcritical" (always, for (2.4)), ddelta2_dtau = d(delta^2)/d tau at the
    crossing along the exact branch [1/time].
    """

    tau_c: float
    omega: float
    dlambda_dtau: complex
    c1_real: float
    mu2: float
    T2: float
    direction: str
    ddelta2_dtau: float


def hopf(gamma, lam, B, m, branch=None, crossing: Crossing | None = None) -> LLHopf:
    """Hopf quantities at ``crossing`` (default: tau* of the branch stable at tau = 0).

    From the exact rotating-wave branch: w(d) = -g - eta sigma / cos d, tau(d) = theta / w(d),
    so d tau / d d^2 = -tau Omega / (2 w); with |z|^2 = m^2 d^2 / 2: mu2 = -tau Omega / (m^2 w),
    Re c1 = -mu2 Re(dlambda/dtau) = tau Omega^2 / (m^2 (1 + tau^2 Omega^2)), T2 = -Omega/(m^2 w).
    """
    if branch is None:
        branch = float(stable_branch_at_zero(lam))
        if branch == 0:
            raise bad_value("lambda", lam, "non-zero (lambda = 0 has no crossings)")
    if crossing is None:
        g, sigma = (float(x) for x in rates(gamma, lam, B, m, branch))
        if sigma >= 0:
            raise bad_value("branch", branch, "the branch stable at tau = 0 (or pass crossing)")
        ts = float(tau_star(gamma, lam, B, m, branch))
        xs = [c for c in crossings(gamma, lam, B, m, branch, 1.5 * ts)
              if abs(c.tau - ts) <= 1e-12 * ts]
        crossing = xs[0]
    g, sigma = (float(x) for x in rates(gamma, lam, B, m, branch))
    m = float(m)
    Om = crossing.eps * abs(sigma)
    w = Om - g
    tau = crossing.tau
    mu2 = -tau * Om / (m * m * w)
    dl = crossing.dlambda_dtau
    c1r = -mu2 * dl.real
    return LLHopf(tau, abs(w), dl, c1r, mu2, -Om / (m * m * w),
                  "subcritical" if c1r > 0 else "supercritical", -2 * w / (tau * Om))


def predicted_cycle(tau, gamma, lam, B, m, branch=None, crossing: Crossing | None = None):
    """The exact rotating wave born at ``crossing`` (default tau*) at delay tau, or None.

    The wave of the crossing's family (eta = -eps sign(sigma), same n) if it exists at tau;
    compare :func:`hopf` for its leading order.
    """
    if branch is None:
        branch = float(stable_branch_at_zero(lam))
    h = hopf(gamma, lam, B, m, branch, crossing)
    if crossing is None:
        ts = h.tau_c
        crossing = [c for c in crossings(gamma, lam, B, m, branch, 1.5 * ts)
                    if abs(c.tau - ts) <= 1e-12 * ts][0]
    _, sigma = (float(x) for x in rates(gamma, lam, B, m, branch))
    eta = -crossing.eps * int(math.copysign(1, sigma))
    for wave in rotating_waves(tau, gamma, lam, B, m, branch, n_max=abs(crossing.n) + 1):
        if wave.eta == eta and wave.n == crossing.n:
            return wave
    return None


__all__ = [
    "Crossing",
    "LLHopf",
    "RotatingWave",
    "char_factor",
    "char_function",
    "crossings",
    "hopf",
    "is_stable",
    "member_abscissa",
    "predicted_cycle",
    "rates",
    "rightmost_roots",
    "rotating_wave_state",
    "rotating_waves",
    "spectral_abscissa",
    "stability_intervals",
    "stable_branch_at_zero",
    "tangent_matrices",
    "tau_star",
]
