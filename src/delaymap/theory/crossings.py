"""Exact crossings of characteristic roots through the imaginary axis, stability switches, tau*.

lambda = i w (w > 0) solves (6.10) iff (real and imaginary parts, cf. (6.12))

    -w^2 + a w sin(w tau) + b cos(2 w tau) + c = 0,
    cos(w tau) (a w - 2 b sin(w tau)) = 0,

which gives three root families, each repeating with tau + 2 k pi / w:

- "cos0+": cos(w tau) = 0, sin(w tau) = +1:  w^2 - a w + (b - c) = 0,  w tau = pi/2 (mod 2 pi);
- "cos0-": cos(w tau) = 0, sin(w tau) = -1:  w^2 + a w + (b - c) = 0,  w tau = 3 pi/2 (mod 2 pi);
- "sin":   sin(w tau) = a w / (2 b), w^2 = b + c (needs |a w / (2 b)| <= 1), w tau = arcsin or
  pi - arcsin of it (mod 2 pi).

The crossing direction is the sign of Re d lambda / d tau from implicit differentiation (6.16).
The number of roots in Re lambda > 0 is N(0+) = N(0) (the equation is retarded: the roots that
appear for tau > 0 come from Re lambda = -inf) and changes by 2 * direction at each crossing;
the equilibrium is asymptotically stable exactly where that count is 0.

Every function takes ``axis`` (keyword, default 1): the steady rotation m e_axis, whose a, b, c
are those of axis 1 with the moments permuted cyclically (``coefficients``); the families,
directions and counts above hold for any a, b, c.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..errors import bad_value
from ._model import check_axis, check_inertia, check_scalar
from .coefficients import characteristic_coefficients

# |Re dlambda/dtau| below this (relative to |dlambda/dtau|) counts as a tangency (direction 0).
TANGENCY_RTOL = 1e-12
# Two crossings closer than this in tau and w (relative) are one (coinciding root families).
DUPLICATE_RTOL = 1e-12
# The most crossings one call lists (a tau_max beyond that is refused: the list, and the time
# to build it, grow with tau_max).
MAX_CROSSINGS = 100_000


class Crossing(NamedTuple):
    """One crossing of a pair of roots +-i omega through the imaginary axis at delay tau.

    tau [time], omega [1/time] > 0, direction +1 (destabilising, Re dlambda/dtau > 0), -1
    (stabilising) or 0 (tangency); family "cos0+", "cos0-" or "sin"; k the repeat index
    (tau = tau_0 + 2 k pi / omega); dlambda_dtau (6.16) at (i omega, tau) [1/time^2].
    """

    tau: float
    omega: float
    direction: int
    family: str = ""
    k: int = 0
    dlambda_dtau: complex = 0j


def char_function(lam, tau, a, b, c):
    """P(lambda) = lambda^2 + a lambda e^{-lambda tau} + b e^{-2 lambda tau} + c (broadcast)."""
    e = np.exp(-lam * tau)
    return lam * lam + a * lam * e + b * e * e + c


def dlambda_dtau(lam, tau, a, b):
    """d lambda / d tau on a root of (6.10), eq. (6.16) (checked against -P_tau / P_lambda)."""
    e = np.exp(-lam * tau)
    num = a * lam * lam * e + 2 * b * lam * e * e
    den = 2 * lam + a * (1 - tau * lam) * e - 2 * b * tau * e * e
    return num / den


def paper_re_dlambda_dtau(omega, tau, a, b):
    """Re d lambda / d tau at lambda = i omega exactly as printed in (6.17) (for the errata)."""
    return omega * (omega + a) * (a - 2 * b) / (tau * (a * omega - 2 * b) ** 2 + (omega + a) ** 2)


def _families(a: float, b: float, c: float) -> list[tuple[float, float, str]]:
    """(w, theta0, family): frequencies w > 0 and first phases theta0 = w tau_0 in (0, 2 pi]."""
    out = []
    disc = a * a - 4 * (b - c)
    if disc >= 0:
        r = math.sqrt(disc)
        for w in {(a + r) / 2, (a - r) / 2}:
            if w > 0:
                out.append((w, math.pi / 2, "cos0+"))
        for w in {(-a + r) / 2, (-a - r) / 2}:
            if w > 0:
                out.append((w, 3 * math.pi / 2, "cos0-"))
    if b != 0 and b + c > 0:
        w = math.sqrt(b + c)
        s = a * w / (2 * b)
        if abs(s) <= 1:
            t1 = math.asin(s)
            for th in {t1 % (2 * math.pi), (math.pi - t1) % (2 * math.pi)}:
                out.append((w, th if th > 0 else 2 * math.pi, "sin"))
    return out


def _unstable_count_at_zero(a: float, b: float, c: float) -> int:
    """Roots of lambda^2 + a lambda + b + c with Re > 0; -1 if a root lies on Re = 0."""
    roots = np.roots([1.0, a, b + c])
    if np.any(np.abs(roots.real) <= 1e-14 * max(1.0, abs(a), math.sqrt(abs(b + c)))):
        return -1
    return int(np.sum(roots.real > 0))


def _scalar_setup(alpha, m, inertia, axis=1):
    I1, I2, I3 = check_inertia(inertia)
    axis = check_axis(axis)
    alpha = check_scalar(alpha, "alpha")
    m = check_scalar(m, "m")
    a, b, c = (float(x) for x in characteristic_coefficients(alpha, m, I1, I2, I3, axis=axis))
    if c == 0:
        raise bad_value(
            "inertia", (I1, I2, I3),
            f"I{axis} different from the other two moments (else lambda = 0 is a root for "
            f"every tau: the rotation about e{axis} is not isolated on the sphere)",
        )
    return a, b, c


def crossings(alpha, m, inertia, tau_max: float, *, axis: int = 1) -> list[Crossing]:
    """Every crossing (tau, omega) of roots through the imaginary axis for 0 < tau <= tau_max.

    Args:
        alpha [1/angular momentum], m [angular momentum] != 0: scalars.
        inertia: (I1, I2, I3) > 0, I_axis different from the other two.
        tau_max [time] > 0.
        axis: 1, 2 or 3, the steady rotation m e_axis.

    Returns:
        Crossings sorted by tau, from all three families and their 2 k pi / omega repeats.
        alpha = 0 gives [] (roots +-i sqrt(c) for every tau: nothing crosses).
    """
    a, b, c = _scalar_setup(alpha, m, inertia, axis)
    tau_max = check_scalar(tau_max, "tau_max", "finite and > 0", lower=0.0, strict=True)
    if a == 0 and b == 0:
        return []
    families = list(_families(a, b, c))
    count = sum(max(0.0, (tau_max - th0 / w) * w / (2 * math.pi)) + 1 for w, th0, _ in families)
    if count > MAX_CROSSINGS:
        per = sum(w / (2 * math.pi) for w, _, _ in families)
        raise bad_value("tau_max", tau_max, f"<= {MAX_CROSSINGS / per:.4g} here (at most "
                        f"{MAX_CROSSINGS} crossings are listed; this tau_max would give about "
                        f"{count:.3g})")
    out: list[Crossing] = []
    for w, th0, fam in families:
        period = 2 * math.pi / w
        k = 0
        while True:
            tau = th0 / w + k * period
            if tau > tau_max:
                break
            lam = 1j * w
            dl = complex(dlambda_dtau(lam, tau, a, b))
            if abs(dl.real) <= TANGENCY_RTOL * abs(dl):
                d = 0
            else:
                d = 1 if dl.real > 0 else -1
            out.append(Crossing(tau, w, d, fam, k, dl))
            k += 1
    out.sort(key=lambda x: (x.tau, x.omega))
    dedup: list[Crossing] = []
    for x in out:
        if dedup and (abs(x.tau - dedup[-1].tau) <= DUPLICATE_RTOL * max(1.0, x.tau)
                      and abs(x.omega - dedup[-1].omega) <= DUPLICATE_RTOL * x.omega):
            continue
        dedup.append(x)
    return dedup


def unstable_count(alpha, m, inertia, tau: float, *, axis: int = 1) -> int:
    """Number of characteristic roots in Re lambda > 0 at delay tau (from the crossings).

    -1 where a root lies on the imaginary axis at tau = 0 (alpha = 0, a = 0): undefined.
    """
    a, b, c = _scalar_setup(alpha, m, inertia, axis)
    n0 = _unstable_count_at_zero(a, b, c)
    if n0 < 0:
        return -1
    tau = check_scalar(tau, "tau", "finite and >= 0", lower=0.0)
    if tau == 0:
        return n0
    return n0 + 2 * sum(x.direction for x in crossings(alpha, m, inertia, tau, axis=axis)
                        if x.tau < tau)


def stability_intervals(alpha, m, inertia, tau_max: float, *,
                        axis: int = 1) -> list[tuple[float, float | None]]:
    """Intervals [lo, hi) of delay [time] in [0, tau_max] where m e_axis is asymptotically stable.

    hi is None where the interval is unbounded: stable at tau_max and no root family exists at
    all (so nothing ever crosses again). When crossings exist beyond tau_max the last interval
    is cut at hi = tau_max. alpha = 0 (all roots on the imaginary axis, neutral) and a = 0
    give [] (never asymptotically stable); so does the intermediate axis (b + c < 0: a
    positive real root for every tau).
    """
    a, b, c = _scalar_setup(alpha, m, inertia, axis)
    tau_max = check_scalar(tau_max, "tau_max", "finite and > 0", lower=0.0, strict=True)
    n = _unstable_count_at_zero(a, b, c)
    if n < 0:
        return []
    xs = crossings(alpha, m, inertia, tau_max, axis=axis)
    unbounded = not _families(a, b, c)
    out: list[tuple[float, float | None]] = []
    lo = 0.0 if n == 0 else None
    for x in xs:
        before = n
        n += 2 * x.direction
        if before == 0 and n > 0:
            out.append((lo, x.tau))
            lo = None
        elif before > 0 and n == 0:
            lo = x.tau
    if lo is not None:
        out.append((lo, None if unbounded else tau_max))
    return out


def tau_star(alpha, m, I1, I2, I3, *, axis: int = 1):
    """tau* [time], the first delay at which m e_axis loses asymptotic stability, omega* [1/time].

    Vectorised over the broadcast inputs (closed forms of the three families, k = 0). Values:
    tau* = 0 (omega* nan) where unstable already at tau = 0 (e.g. alpha < 0 on the major
    axis, alpha > 0 on the minor axis, the intermediate axis always: a delay may still
    stabilise later, see :func:`stability_intervals`); inf (omega* nan) where stable at
    tau = 0 and no family exists; nan where never asymptotically stable nor unstable at 0
    (alpha = 0: roots +-i sqrt(c) for every tau; I_axis equal to another moment: a zero root).
    """
    a, b, c = characteristic_coefficients(alpha, m, I1, I2, I3, axis=axis)
    a, b, c = np.broadcast_arrays(a, b, c)
    shape = a.shape
    a, b, c = (np.atleast_1d(x).astype(float).reshape(-1) for x in (a, b, c))
    best_t = np.full(a.shape, np.inf)
    best_w = np.full(a.shape, np.nan)

    def offer(w, phase, ok):
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(ok & (w > 0), phase / np.where(w > 0, w, 1.0), np.inf)
        better = t < best_t
        best_t[better] = t[better]
        best_w[better] = w[better]

    disc = a * a - 4 * (b - c)
    r = np.sqrt(np.where(disc >= 0, disc, 0.0))
    ok = disc >= 0
    for w in ((a + r) / 2, (a - r) / 2):
        offer(w, np.pi / 2, ok)
    for w in ((-a + r) / 2, (-a - r) / 2):
        offer(w, 3 * np.pi / 2, ok)
    bc = b + c
    w2 = np.sqrt(np.where(bc > 0, bc, 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(b != 0, a * w2 / np.where(b != 0, 2 * b, 1.0), np.inf)
    ok2 = (bc > 0) & (b != 0) & (np.abs(s) <= 1)
    t1 = np.arcsin(np.clip(s, -1, 1))
    for th in (np.mod(t1, 2 * np.pi), np.mod(np.pi - t1, 2 * np.pi)):
        offer(w2, np.where(th > 0, th, 2 * np.pi), ok2)

    stable0 = (a > 0) & (bc > 0)
    unstable0 = (a < 0) | (bc < 0)
    best_t = np.where(stable0, best_t, np.where(unstable0, 0.0, np.nan))
    best_w = np.where(stable0, best_w, np.nan)
    degenerate = c == 0
    best_t = np.where(degenerate, np.nan, best_t)
    best_w = np.where(degenerate, np.nan, best_w)
    return best_t.reshape(shape), best_w.reshape(shape)
