"""The free rigid body with delayed dissipation, eq. (6.6) of the seed paper:

    dM/dt = M x Omega + alpha M x (M~ x Omega~),   Omega = I^-1 M,   M~ = M(t - tau).

Kernel parameters per member: ``p = (alpha, 1/I1, 1/I2, 1/I3)``. The prepared delayed term is
D = M~ x Omega~, so f = M x (Omega + alpha D). Equilibria: M along a principal axis,
+-m e_k (k = 1, 2, 3). Observables: |M|^2 (conserved) and the energy sum M_k^2 / (2 I_k).
"""

from __future__ import annotations

import numpy as np

from .base import Model
from .sphere import SPHERE
from .vectors import cross


def prepare(yd, p):
    """D = M~ x Omega~ (depends on the delayed state only)."""
    return cross(yd, (yd[0] * p[1], yd[1] * p[2], yd[2] * p[3]))


def rate(y, d, p):
    """f = M x (Omega + alpha D) = M x Omega + alpha M x (M~ x Omega~)."""
    alpha = p[0]
    return cross(y, (y[0] * p[1] + alpha * d[0], y[1] * p[2] + alpha * d[1],
                     y[2] * p[3] + alpha * d[2]))


def tangent(y, yd, dy, dyd, p):
    """J0 dy + J1 dyd: the derivative of f along (dy, dyd).

    d f = dy x (Omega + alpha D) + y x (I^-1 dy + alpha dD),
    dD = dyd x Omega~ + M~ x I^-1 dyd.
    """
    alpha = p[0]
    d = prepare(yd, p)
    w = (y[0] * p[1] + alpha * d[0], y[1] * p[2] + alpha * d[1], y[2] * p[3] + alpha * d[2])
    dd1 = cross(dyd, (yd[0] * p[1], yd[1] * p[2], yd[2] * p[3]))
    dd2 = cross(yd, (dyd[0] * p[1], dyd[1] * p[2], dyd[2] * p[3]))
    dw = (dy[0] * p[1] + alpha * (dd1[0] + dd2[0]), dy[1] * p[2] + alpha * (dd1[1] + dd2[1]),
          dy[2] * p[3] + alpha * (dd1[2] + dd2[2]))
    a, b = cross(dy, w), cross(y, dw)
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def tangent_shared(y, yd, d, p):
    """The part of the tangent map that depends on the point only: Omega + alpha D, Omega~."""
    alpha = p[0]
    return (y[0] * p[1] + alpha * d[0], y[1] * p[2] + alpha * d[1], y[2] * p[3] + alpha * d[2],
            yd[0] * p[1], yd[1] * p[2], yd[2] * p[3])


def tangent_apply(y, yd, s, dy, dyd, p):
    """:func:`tangent` from the shared part s = :func:`tangent_shared` (same value)."""
    alpha = p[0]
    dd1 = cross(dyd, (s[3], s[4], s[5]))
    dd2 = cross(yd, (dyd[0] * p[1], dyd[1] * p[2], dyd[2] * p[3]))
    dw = (dy[0] * p[1] + alpha * (dd1[0] + dd2[0]), dy[1] * p[2] + alpha * (dd1[1] + dd2[1]),
          dy[2] * p[3] + alpha * (dd1[2] + dd2[2]))
    a, b = cross(dy, (s[0], s[1], s[2])), cross(y, dw)
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def kernel_params(members) -> np.ndarray:
    """(alpha, 1/I1, 1/I2, 1/I3) per member, shape (n, 4)."""
    return np.column_stack([members.alpha, 1.0 / members.inertia])


def energy(y: np.ndarray, inertia: np.ndarray) -> np.ndarray:
    """Kinetic energy sum M_k^2 / (2 I_k); y, inertia of shape (..., 3)."""
    return 0.5 * np.sum(y * y / inertia, axis=-1)


def equilibria(m: float) -> dict[str, np.ndarray]:
    """The relative equilibria (steady rotations) of |M| = m: +-m e_k, by name."""
    out = {}
    for k in range(3):
        for sign, s in (("+", 1.0), ("-", -1.0)):
            e = np.zeros(3)
            e[k] = s * m
            out[f"{sign}e{k + 1}"] = e
    return out


RIGID_BODY = Model(
    name="rigid_body",
    params=("alpha", "inv_I1", "inv_I2", "inv_I3"),
    n_prepared=3,
    prepare=prepare,
    rate=rate,
    tangent=tangent,
    kernel_params=kernel_params,
    geometry=SPHERE,
    tangent_shared=tangent_shared,
    tangent_apply=tangent_apply,
)
