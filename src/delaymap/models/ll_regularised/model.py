"""The regularised Landau-Lifshitz equation with delay, constant B, as a kernel model.

    dM/dt = gamma M x B + lambda / |M|^2 M x (M~ x B),   M~ = M(t - tau).

This is NOT the seed paper's equation (2.4), which has lambda / (|M|^2 cos theta), theta the
angle between M and M~ (:mod:`delaymap.models.landau_lifshitz.model`). It is a variant, clearly
labelled as such, that exists for two reasons:

* no finite-time singularity: (2.4) is undefined at cos theta = 0 (M perpendicular to M~,
  met on large excursions); here the coefficient lambda / |M|^2 is finite wherever M != 0,
  and |M| is conserved (M . f = 0 identically), so every solution exists for all time;
* the same linear stability map: at the equilibria M = +-m B/|B| the two right-hand sides and
  their Jacobians in M and in M~ coincide (cos theta = 1 + O(|dM|^2), so the factor only
  changes terms of second order), hence the same characteristic equation
  mu + i g - sigma e^{-mu tau} = 0, g = gamma |B|, sigma = branch lambda |B| / m, and the
  same tau* = pi / (2 |B| (|gamma| + |lambda| / m)). Past the first Hopf point, where (2.4) has
  only subcritical branches, this equation has attracting precession cones about B whose
  angle and frequency are known in closed form (:mod:`.theory`).

Units as in (2.4): M an angular-momentum-like magnetisation, B [field], gamma
[1/(time field)], lambda [M / (time field)] (so lambda |B| / |M| is a rate [1/time]), tau
[time].

Kernel parameters per member: ``p = (gamma, lambda, B1, B2, B3)``, read from a members table
by :func:`delaymap.models.landau_lifshitz.model.kernel_params` (columns gamma, lambda, B or
B1..B3, branch; B = branch |B| e1, so the equilibrium under study is m e1). The prepared
delayed term is D = lambda M~ x B (n_prepared = 3), so f = gamma M x B + M x D / |M|^2; no
square root.
There is no singular observable. Geometry: the sphere |M| = m, deviation measured from e1
(:data:`delaymap.models.sphere.SPHERE`).
"""

from __future__ import annotations

from ..base import Model
from ..landau_lifshitz.model import kernel_params
from ..sphere import SPHERE
from ..vectors import cross, dot


def prepare(yd, p):
    """D = lambda M~ x B: 3 components, from the delayed state only."""
    lam = p[1]
    w = cross(yd, (p[2], p[3], p[4]))
    return (lam * w[0], lam * w[1], lam * w[2])


def rate(y, d, p):
    """f = gamma M x B + M x D / |M|^2 = gamma M x B + lambda / |M|^2 M x (M~ x B)."""
    g = p[0]
    P = dot(y, y)
    a = cross(y, (p[2], p[3], p[4]))
    b = cross(y, d)
    return (g * a[0] + b[0] / P, g * a[1] + b[1] / P, g * a[2] + b[2] / P)


def tangent(y, yd, dy, dyd, p):
    """J0 dy + J1 dyd: the derivative of f along (dy, dyd), exactly.

    With P = |M|^2, W = lambda M~ x B, dW = lambda dM~ x B and s = M . dM / P:
    df = gamma dM x B + (dM x W + M x dW) / P - 2 s (M x W) / P.
    """
    g, lam = p[0], p[1]
    B = (p[2], p[3], p[4])
    W = prepare(yd, p)
    P = dot(y, y)
    s = dot(y, dy) / P
    dW = cross(dyd, B)
    t1 = cross(dy, B)
    t2 = cross(y, W)
    t3 = cross(dy, W)
    t4 = cross(y, dW)
    return tuple(g * t1[k] + (t3[k] + lam * t4[k] - (s + s) * t2[k]) / P for k in range(3))


LL_REGULARISED = Model(
    name="landau_lifshitz_regularised",
    params=("gamma", "lambda", "B1", "B2", "B3"),
    n_prepared=3,
    prepare=prepare,
    rate=rate,
    tangent=tangent,
    kernel_params=kernel_params,
    geometry=SPHERE,
)
