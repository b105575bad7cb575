"""The heavy top with delayed dissipation: the equations, their invariants and energy balance.

Derivation (the seed's section 5, eq. 5.13, on se(3)*): mu = (M, Gamma) (body angular momentum,
and the unit vertical seen from the body), Hamiltonian h = M . I^-1 M / 2 + c Gamma . chi with
c = M g l (weight times the distance of the centre of mass from the fixed point, along the unit
body vector chi), so xi = dh/dmu = (Omega, c chi), Omega = I^-1 M. With the coadjoint action of
se(3), ad*_(w, v) (M, Gamma) = (M x w + Gamma x v, Gamma x w), the conservative motion is
mu' = ad*_xi mu (the Euler-Poisson equations). The seed's delayed dissipation (2.3) is
mu' = ad*_xi mu + ad*_eta mu with eta = alpha ad*_(xi~) mu~ (se(3) identified with its dual by
the standard metric; ~ marks the value at t - tau):

    M'     = M x Omega + Gamma x (c chi) + M x eta1 + Gamma x eta2,
    Gamma' = Gamma x Omega + Gamma x eta1,
    eta1   = alpha (M~ x Omega~ + Gamma~ x c chi),   eta2 = alpha Gamma~ x Omega~.

With Gamma = Gamma~ = 0 the first line is the rigid body (6.6) (tested). Both Casimirs of se(3)*,
|Gamma|^2 and M . Gamma, are conserved exactly by any vector field of the form ad*_(.) mu (the
motion stays on a coadjoint orbit; tested to rounding on the vector field). Without delay
eta = alpha ad*_xi mu, and dh/dt = <xi, ad*_eta mu> = -<ad*_xi mu, eta> = -alpha |ad*_xi mu|^2:

    dh/dt = -alpha (|M x Omega + c Gamma x chi|^2 + |Gamma x Omega|^2)  <= 0     (tau = 0),

the heavy top's form of (2.7) (tested): the dissipation drives the top down in energy on its
orbit, towards hanging (Gamma = -chi).

Here chi = e3 (the centre of mass on the third principal axis, as for the Lagrange top and the
sleeping top). State y = (M1, M2, M3, Gamma1, Gamma2, Gamma3); parameters per member
p = (alpha, 1/I1, 1/I2, 1/I3, c). All functions take arrays of shape (..., 6) and (..., 5)
and broadcast.
"""

from __future__ import annotations

import numpy as np

# The body vector of the centre of mass (unit): the third principal axis.
CHI = np.array([0.0, 0.0, 1.0])


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b over the last axis (length 3); faster than np.cross on small arrays."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def split(p: np.ndarray):
    """(alpha, 1/I as (..., 3), c) from parameters p of shape (..., 5)."""
    p = np.asarray(p, dtype=float)
    return p[..., 0], p[..., 1:4], p[..., 4]


def params(alpha, inertia, c) -> np.ndarray:
    """p = (alpha, 1/I1, 1/I2, 1/I3, c), shape (..., 5), from alpha, inertia (..., 3), c."""
    inertia = np.asarray(inertia, dtype=float)
    alpha, c = np.broadcast_arrays(np.asarray(alpha, float), np.asarray(c, float))
    shape = np.broadcast_shapes(alpha.shape, inertia.shape[:-1])
    return np.concatenate([np.broadcast_to(alpha, shape)[..., None],
                           np.broadcast_to(1.0 / inertia, shape + (3,)),
                           np.broadcast_to(c, shape)[..., None]], axis=-1)


def coadjoint_parts(y: np.ndarray, p: np.ndarray):
    """ad*_xi mu = (M x Omega + c Gamma x chi, Gamma x Omega) at y: two arrays (..., 3)."""
    _, inv_i, c = split(p)
    M, G = y[..., :3], y[..., 3:]
    omega = M * inv_i
    return (cross(M, omega) + c[..., None] * cross(G, CHI), cross(G, omega))


def rhs(y: np.ndarray, yd: np.ndarray, p: np.ndarray) -> np.ndarray:
    """f(y, y~) of shape (..., 6): the delayed heavy top (module docstring)."""
    alpha = split(p)[0][..., None]
    a, b = coadjoint_parts(y, p)          # ad*_xi mu, the conservative motion
    ad, bd = coadjoint_parts(yd, p)       # ad*_xi~ mu~
    eta1, eta2 = alpha * ad, alpha * bd
    M, G = y[..., :3], y[..., 3:]
    return np.concatenate([a + cross(M, eta1) + cross(G, eta2), b + cross(G, eta1)],
                          axis=-1)


def casimirs(y: np.ndarray) -> np.ndarray:
    """(|Gamma|^2, M . Gamma), shape (..., 2): conserved by the motion."""
    M, G = y[..., :3], y[..., 3:]
    return np.stack([np.sum(G * G, axis=-1), np.sum(M * G, axis=-1)], axis=-1)


def energy(y: np.ndarray, p: np.ndarray) -> np.ndarray:
    """h = M . I^-1 M / 2 + c Gamma . chi, shape (...)."""
    _, inv_i, c = split(p)
    M, G = y[..., :3], y[..., 3:]
    return 0.5 * np.sum(M * M * inv_i, axis=-1) + c * (G @ CHI)


def energy_rate_without_delay(y: np.ndarray, p: np.ndarray) -> np.ndarray:
    """dh/dt at tau = 0 in closed form: -alpha (|ad*_xi mu|^2), shape (...)."""
    alpha = split(p)[0]
    a, b = coadjoint_parts(y, p)
    return -alpha * (np.sum(a * a, axis=-1) + np.sum(b * b, axis=-1))


def sleeping_top(m: float, upright: bool = True) -> np.ndarray:
    """The equilibrium spinning about the figure axis: M = m e3, Gamma = +e3 (upright, the
    sleeping top) or -e3 (hanging)."""
    return np.array([0.0, 0.0, m, 0.0, 0.0, 1.0 if upright else -1.0])


def jacobians(y: np.ndarray, yd: np.ndarray, p: np.ndarray, step: float = 1e-6):
    """J0 = df/dy and J1 = df/dy~ (6 x 6 each) at one point, by central differences of
    :func:`rhs` (f is quadratic, so the difference is exact up to rounding)."""
    y, yd = np.asarray(y, float), np.asarray(yd, float)
    J0, J1 = np.zeros((6, 6)), np.zeros((6, 6))
    for j in range(6):
        e = np.zeros(6)
        e[j] = step
        J0[:, j] = (rhs(y + e, yd, p) - rhs(y - e, yd, p)) / (2 * step)
        J1[:, j] = (rhs(y, yd + e, p) - rhs(y, yd - e, p)) / (2 * step)
    return J0, J1
