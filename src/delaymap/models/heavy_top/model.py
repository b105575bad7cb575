"""The heavy top with delay as a kernel model: the equations of :mod:`.equations` in component
form, and the geometry of its state on se(3)* (deviation measured from the sleeping top).

State y = (M1, M2, M3, Gamma1, Gamma2, Gamma3); kernel parameters p = (alpha, 1/I1, 1/I2, 1/I3,
c), c = M g l, the centre of mass on the body axis chi = e3. The prepared delayed term is
D = (eta1, eta2) = alpha (M~ x Omega~ + c Gamma~ x e3, Gamma~ x Omega~), so

    M' = M x (Omega + eta1) + Gamma x (c e3 + eta2),   Gamma' = Gamma x (Omega + eta1).

The members table has columns tau, m, eps, psi, alpha, I1, I2, I3, c: the initial history is the
sleeping top (M = m e3, Gamma = e3) turned by eps [rad] about the horizontal body axis
(cos psi, sin psi, 0), so both Casimirs keep their equilibrium values (|Gamma| = 1, M . Gamma = m).
"""

from __future__ import annotations

import numpy as np

from ..base import Model, where
from ..geometry import Geometry
from ..vectors import cross, dot


def parts(y):
    """(M, Gamma) of a state 6-tuple."""
    return (y[0], y[1], y[2]), (y[3], y[4], y[5])


def inv_inertia(v, p):
    """I^-1 v."""
    return (v[0] * p[1], v[1] * p[2], v[2] * p[3])


def prepare(yd, p):
    """D = (eta1, eta2) = alpha (M~ x Omega~ + c Gamma~ x e3, Gamma~ x Omega~)."""
    alpha, c = p[0], p[4]
    md, gd = parts(yd)
    wd = inv_inertia(md, p)
    a = cross(md, wd)
    b = cross(gd, wd)
    return (alpha * (a[0] + c * gd[1]), alpha * (a[1] - c * gd[0]), alpha * a[2],
            alpha * b[0], alpha * b[1], alpha * b[2])


def rate(y, d, p):
    """f = (M x (Omega + eta1) + Gamma x (c e3 + eta2), Gamma x (Omega + eta1))."""
    c = p[4]
    m, g = parts(y)
    w = inv_inertia(m, p)
    v = (w[0] + d[0], w[1] + d[1], w[2] + d[2])
    a = cross(m, v)
    b = cross(g, (d[3], d[4], c + d[5]))
    e = cross(g, v)
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2], e[0], e[1], e[2])


def tangent(y, yd, dy, dyd, p):
    """J0 dy + J1 dyd, the derivative of f along (dy, dyd):

    d eta1 = alpha (dM~ x Omega~ + M~ x I^-1 dM~ + c dGamma~ x e3),
    d eta2 = alpha (dGamma~ x Omega~ + Gamma~ x I^-1 dM~),
    dM' = dM x (Omega + eta1) + M x (I^-1 dM + d eta1) + dGamma x (c e3 + eta2) + Gamma x d eta2,
    dGamma' = dGamma x (Omega + eta1) + Gamma x (I^-1 dM + d eta1).
    """
    alpha, c = p[0], p[4]
    m, g = parts(y)
    md, gd = parts(yd)
    dm, dg = parts(dy)
    dmd, dgd = parts(dyd)
    d = prepare(yd, p)
    w = inv_inertia(m, p)
    v = (w[0] + d[0], w[1] + d[1], w[2] + d[2])
    wd, dwd = inv_inertia(md, p), inv_inertia(dmd, p)
    x1, x2 = cross(dmd, wd), cross(md, dwd)
    de1 = (alpha * (x1[0] + x2[0] + c * dgd[1]), alpha * (x1[1] + x2[1] - c * dgd[0]),
           alpha * (x1[2] + x2[2]))
    z1, z2 = cross(dgd, wd), cross(gd, dwd)
    de2 = (alpha * (z1[0] + z2[0]), alpha * (z1[1] + z2[1]), alpha * (z1[2] + z2[2]))
    dw = inv_inertia(dm, p)
    dv = (dw[0] + de1[0], dw[1] + de1[1], dw[2] + de1[2])
    a1, a2 = cross(dm, v), cross(m, dv)
    a3, a4 = cross(dg, (d[3], d[4], c + d[5])), cross(g, de2)
    b1, b2 = cross(dg, v), cross(g, dv)
    return tuple(a1[k] + a2[k] + a3[k] + a4[k] for k in range(3)) + tuple(
        b1[k] + b2[k] for k in range(3))


def kernel_params(table) -> np.ndarray:
    """(alpha, 1/I1, 1/I2, 1/I3, c) per member, shape (n, 5), from a members table."""
    inertia = np.column_stack([np.asarray(table[k], dtype=float) for k in ("I1", "I2", "I3")])
    return np.column_stack([np.asarray(table["alpha"], dtype=float), 1.0 / inertia,
                            np.asarray(table["c"], dtype=float)])


# Geometry: the state on se(3)*, its Casimirs |Gamma|^2 and M . Gamma, the sleeping top.

def gamma_norm2(y):
    """|Gamma|^2, the Casimir the kernels track (1 on the initial history)."""
    return y[3] * y[3] + y[4] * y[4] + y[5] * y[5]


def unit(m):
    """|Gamma|^2 of the initial history, and |Gamma|: 1 for every member."""
    return np.ones_like(np.asarray(m, dtype=float))


def tilt_key(y, two, zero):
    """key = s if Gamma3 >= 0 else 2 - s, s = (Gamma1^2 + Gamma2^2) / |Gamma|^2: increasing in
    the tilt of the figure axis from the upward vertical (0 sleeping, 2 hanging)."""
    rho2 = y[3] * y[3] + y[4] * y[4]
    s = rho2 / (rho2 + y[5] * y[5])
    return where(y[5] < zero, two - s, s)


def gamma_transverse(y):
    """(Gamma1, Gamma2): the tilt's components, whose window maxima are kept."""
    return (y[3], y[4])


def _casimir_coefficients(y, u):
    """Coefficients (c1, c2) of the projection of u on the Casimir normals g1 = (0, Gamma) and
    g2 = (Gamma, M) at y (the orthogonal projection: the 2 x 2 Gram system solved)."""
    m, g = parts(y)
    um, ug = parts(u)
    g11 = dot(g, g)
    g12 = dot(g, m)
    g22 = g11 + dot(m, m)
    b1 = dot(g, ug)
    b2 = dot(g, um) + dot(m, ug)
    det = g11 * g22 - g12 * g12
    return (g22 * b1 - g12 * b2) / det, (g11 * b2 - g12 * b1) / det


def _minus_normals(y, u, c1, c2):
    """u - c1 (0, Gamma) - c2 (Gamma, M), with (M, Gamma) the parts of y."""
    m, g = parts(y)
    return (u[0] - c2 * g[0], u[1] - c2 * g[1], u[2] - c2 * g[2],
            u[3] - c1 * g[0] - c2 * m[0], u[4] - c1 * g[1] - c2 * m[1],
            u[5] - c1 * g[2] - c2 * m[2])


def casimir_tangential(y, u):
    """u without its components along the Casimir normals (0, Gamma), (Gamma, M) at y: the
    direction tangent to the coadjoint orbit (the neutral directions removed)."""
    c1, c2 = _casimir_coefficients(y, u)
    return _minus_normals(y, u, c1, c2)


def casimir_tangential_pair(y, f, u, l):
    """:func:`casimir_tangential` of u and the matching change of its derivative l: the normals
    are linear in y, so removing c1 g1(y) + c2 g2(y) from u removes c1 g1(f) + c2 g2(f) from l
    (both Casimirs are constant along the variational flow, as |M|^2 for the sphere)."""
    c1, c2 = _casimir_coefficients(y, u)
    return _minus_normals(y, u, c1, c2), _minus_normals(f, l, c1, c2)


def tilted_tops(m, eps, psi):
    """The initial histories (k, 6): the sleeping top turned by eps about (cos psi, sin psi, 0)."""
    m, eps, psi = (np.asarray(a, dtype=float) for a in (m, eps, psi))
    se = np.sin(eps)
    axis = np.stack([np.sin(psi) * se, -np.cos(psi) * se, np.cos(eps)], axis=1)
    return np.hstack([m[:, None] * axis, axis])


# Two fixed generic directions, projected at each start (the tangent pair forgets its start).
_SEED_DIRECTIONS = np.array([[0.8, 0.3, 0.1, 0.5, -0.2, 0.05],
                             [-0.25, 0.9, 0.05, 0.3, 0.6, -0.1]])


def initial_tangents(y0):
    """Two orthonormal directions tangent to the coadjoint orbit at y0 (k, 6): (k, 2, 6)."""
    y = tuple(y0.T)
    out = []
    for seed in _SEED_DIRECTIONS:
        u = np.stack(casimir_tangential(y, tuple(np.broadcast_to(seed, y0.shape).T)), axis=1)
        for prev in out:
            u = u - np.sum(u * prev, axis=1, keepdims=True) * prev
        out.append(u / np.linalg.norm(u, axis=1, keepdims=True))
    return np.stack(out, axis=1)


SLEEPING_TOP = Geometry(
    dim=6,
    names=("M1", "M2", "M3", "G1", "G2", "G3"),
    invariant=gamma_norm2,
    reference=unit,
    deviation_key=tilt_key,
    deviation="the tilt of the figure axis from the upward vertical",
    amplitudes=gamma_transverse,
    amplitude_names=("G1", "G2"),
    sections=((3, (4, 5)), (4, (3, 5))),
    tangential=casimir_tangential,
    tangential_pair=casimir_tangential_pair,
    initial_state=tilted_tops,
    initial_tangents=initial_tangents,
    observed=(3, 4, 5),
    observed_radius=unit,
)

HEAVY_TOP = Model(
    name="heavy_top",
    params=("alpha", "inv_I1", "inv_I2", "inv_I3", "c"),
    n_prepared=6,
    prepare=prepare,
    rate=rate,
    tangent=tangent,
    kernel_params=kernel_params,
    geometry=SLEEPING_TOP,
)
