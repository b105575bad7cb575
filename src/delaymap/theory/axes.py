"""Major and minor axes: one characteristic equation, its stability windows in closed form.

Reduction. At m e_k, with (k, i, j) cyclic, put d_i = 1/I_k - 1/I_i, d_j = 1/I_k - 1/I_j
(``_model.tangent_matrices``: A1 = alpha m^2 diag(d_i, d_j), A0 off-diagonal with
-A0_12 A0_21 = d_i d_j m^2). Then a = -alpha m^2 (d_i + d_j), b = alpha^2 m^4 d_i d_j,
c = m^2 d_i d_j. On the major axis (d_i, d_j < 0) and the minor axis (d_i, d_j > 0),
d_i d_j > 0 and with

    omega0 = |m| sqrt(d_i d_j)            (the free precession frequency, alpha = 0),
    rho = |d_i + d_j| / (2 sqrt(d_i d_j)) >= 1   (arithmetic over geometric mean),
    sigma = +alpha |m| (major axis),  sigma = -alpha |m| (minor axis),
    lambda = omega0 mu,  s = omega0 tau,

the characteristic equation becomes

    mu^2 + 2 rho sigma mu e^{-mu s} + sigma^2 e^{-2 mu s} + 1 = 0.

So stability of either axis is one map over (s, sigma) for each rho, and the minor axis with
alpha is the major axis with -alpha. (The intermediate axis has d_i d_j < 0: b + c < 0, a
positive real root for every tau, never stable.)

Crossings. The "sin" family of ``crossings`` needs a^2 (b + c) <= 4 b^2, i.e.
(d_i + d_j)^2 (1 + sigma^2) <= 4 sigma^2 d_i d_j, impossible since (d_i + d_j)^2 >= 4 d_i d_j:
it never occurs for (6.6). The cos(mu s) = 0 families give mu^2 -+ 2 rho sigma mu + sigma^2 - 1
= 0, with positive roots

    mu_big = R + rho |sigma|,   mu_small = R - rho |sigma| (> 0 iff |sigma| < 1),
    R = sqrt(1 + (rho^2 - 1) sigma^2),

mu_big destabilising and mu_small stabilising, at phases mu s = pi/2 (the family with sin = +1)
or 3 pi/2 (mod 2 pi): for sigma > 0 (stable at tau = 0) mu_big at pi/2 + 2 n pi and mu_small at
3 pi/2 + 2 n pi; for sigma < 0 (unstable at tau = 0, two roots on the right) mu_small at
pi/2 + 2 n pi and mu_big at 3 pi/2 + 2 n pi. Counting roots on the right (+-2 per crossing;
mu_big > mu_small, so destabilising crossings come more often) gives the stable set:

- sigma > 0:  [0, (pi/2) / mu_big) and the windows ((4n - 1)(pi/2) / mu_small,
  (4n + 1)(pi/2) / mu_big), n = 1, 2, ..., while non-empty: n = 1 exists iff
  sigma^2 (15 rho^2 + 1) < 1;
- sigma < 0:  the windows ((4n + 1)(pi/2) / mu_small, (4n + 3)(pi/2) / mu_big), n = 0, 1, ...,
  while non-empty: n = 0 exists iff sigma^2 (3 rho^2 + 1) < 1;
- sigma = 0: neutral (roots +-i for every s), never asymptotically stable.

A window that is empty stays empty for every larger n (the ratio condition tightens with n).
Solving mu_big / mu_small = (4n + 3) / (4n + 1) (resp. (4n + 1) / (4n - 1)) gives the window
heights: window n of sigma < 0 exists iff sigma^2 (rho^2 ((4n + 2)^2 - 1) + 1) < 1, window
n >= 1 of sigma > 0 iff sigma^2 (rho^2 (16 n^2 - 1) + 1) < 1.
For small |sigma| the windows of sigma < 0 tend to s in (pi/2, 3 pi/2) mod 2 pi: a delay of a
quarter to three quarters of a precession period (mod a period) turns the delayed dissipation's
sign. ``tests/test_theory_axes.py`` checks these intervals against :func:`stability_intervals`
(which knows nothing of this reduction) and the latter against the seam's collocation.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from ..errors import bad_value
from ._model import CYCLIC, check_axis, check_inertia, check_scalar


class PrecessionForm(NamedTuple):
    """The reduction of the rotation about e_axis (see the module docstring).

    kind: "major", "minor" or "intermediate"; omega0_per_m: omega0 / |m| = sqrt(|d_i d_j|)
    [1/moment of inertia]; rho >= 1 (nan on the intermediate axis); sign: +1 (major: sigma =
    alpha |m|), -1 (minor: sigma = -alpha |m|), 0 (intermediate).
    """

    kind: str
    omega0_per_m: float
    rho: float
    sign: int


def precession_form(inertia, axis: int = 1) -> PrecessionForm:
    """(kind, omega0 / |m|, rho, sign) of the rotation about e_axis; raises on equal moments."""
    inertia = check_inertia(inertia)
    axis = check_axis(axis)
    k, i, j = CYCLIC[axis]
    di = 1 / inertia[k] - 1 / inertia[i]
    dj = 1 / inertia[k] - 1 / inertia[j]
    if di == 0 or dj == 0:
        raise bad_value("inertia", inertia, f"I{axis} different from the other two moments")
    p = di * dj
    if p < 0:
        return PrecessionForm("intermediate", math.sqrt(-p), math.nan, 0)
    w = math.sqrt(p)
    return PrecessionForm("major" if di < 0 else "minor", w, abs(di + dj) / (2 * w),
                          1 if di < 0 else -1)


def delay_stabilisation_bound(rho: float) -> float:
    """1 / sqrt(3 rho^2 + 1): for 0 < -sigma below it some delay stabilises (sigma < 0 only).

    On the minor axis sigma = -alpha |m|: the rotation, unstable at tau = 0 for alpha > 0, is
    stabilised by some tau > 0 exactly when 0 < alpha |m| < this bound (= 1/2 for rho = 1).
    """
    rho = check_scalar(rho, "rho", "finite and >= 1", lower=1.0)
    return 1 / math.sqrt(3 * rho * rho + 1)


def windows_scaled(sigma: float, rho: float, s_max: float) -> list[tuple[float, float]]:
    """The stable set in s = omega0 tau (dimensionless) up to s_max, as [lo, hi) intervals.

    Closed form of the module docstring; intervals starting beyond s_max are dropped, the
    last one is cut at s_max.
    """
    sigma = check_scalar(sigma, "sigma")
    rho = check_scalar(rho, "rho", "finite and >= 1", lower=1.0)
    s_max = check_scalar(s_max, "s_max", "finite and > 0", lower=0.0, strict=True)
    if sigma == 0:
        return []
    R = math.sqrt(1 + (rho * rho - 1) * sigma * sigma)
    big, small = R + rho * abs(sigma), R - rho * abs(sigma)
    h = math.pi / 2
    out: list[tuple[float, float]] = []
    if sigma > 0:
        out.append((0.0, h / big))
        n = 1
        while small > 0 and (4 * n - 1) / small < (4 * n + 1) / big:
            out.append(((4 * n - 1) * h / small, (4 * n + 1) * h / big))
            n += 1
            if out[-1][0] > s_max:
                break
    else:
        n = 0
        while small > 0 and (4 * n + 1) / small < (4 * n + 3) / big:
            out.append(((4 * n + 1) * h / small, (4 * n + 3) * h / big))
            n += 1
            if out[-1][0] > s_max:
                break
    return [(lo, min(hi, s_max)) for lo, hi in out if lo < s_max]


def closed_form_intervals(alpha, m, inertia, tau_max, *, axis: int = 1):
    """The stability intervals in tau [time] of m e_axis from the reduction (closed form).

    Same conventions as :func:`delaymap.theory.stability_intervals` (which computes them from
    the crossings directly): [lo, hi) up to tau_max, the last cut at tau_max; [] on the
    intermediate axis and for alpha = 0.
    """
    f = precession_form(inertia, axis)
    alpha = check_scalar(alpha, "alpha")
    m = check_scalar(m, "m")
    if m == 0:
        raise bad_value("m", m, "non-zero (the equilibrium m e_k, m in R*)")
    tau_max = check_scalar(tau_max, "tau_max", "finite and > 0", lower=0.0, strict=True)
    if f.sign == 0:
        return []
    w0 = f.omega0_per_m * abs(m)
    sigma = f.sign * alpha * abs(m)
    return [(lo / w0, hi / w0) for lo, hi in windows_scaled(sigma, f.rho, tau_max * w0)]


__all__ = ["PrecessionForm", "closed_form_intervals", "delay_stabilisation_bound",
           "precession_form", "windows_scaled"]
