"""The geometry of a 3-vector state on a sphere |M| = m, deviation measured from e1.

Shared by the models whose motion conserves |M| and whose reference equilibrium is M = +m e1
(the rigid body spinning about its major axis, the Landau-Lifshitz magnetisation along B).
Component form (:mod:`delaymap.models.base`).
"""

from __future__ import annotations

import numpy as np

from .base import where
from .geometry import Geometry
from .vectors import dot


def norm2(y):
    """|y|^2: the conserved |M|^2."""
    return y[0] * y[0] + y[1] * y[1] + y[2] * y[2]


def angle_key(y, two, zero):
    """key = s if M1 >= 0 else 2 - s with s = (M2^2 + M3^2) / |M|^2: increasing in the angle
    between M and e1 on [0, pi]."""
    rho2 = y[1] * y[1] + y[2] * y[2]
    s = rho2 / (rho2 + y[0] * y[0])
    return where(y[0] < zero, two - s, s)


def transverse(y):
    """(M2, M3): the components whose window maxima are kept."""
    return (y[1], y[2])


def tangential(y, u):
    """u without its component along y (projection on the tangent plane of the sphere)."""
    c = dot(y, u) / dot(y, y)
    return (u[0] - c * y[0], u[1] - c * y[1], u[2] - c * y[2])


def tangential_pair(y, f, u, l):
    """A tangent vector u at the node y and its time derivative l, both without the radial
    part c y of u, c = y.u / |y|^2: (u - c y, l - c f), f = dy/dt there (or h f with h l).

    The radial part of a tangent solution is the neutral direction of |M| conservation
    (y.u is constant along the variational flow, so y.u' = -y'.u): removing c y from u removes
    c y' from its derivative. Projecting u' on the tangent plane instead is not the derivative
    of the projected u, and biases the exponents of large orbits.
    """
    c = dot(y, u) / dot(y, y)
    return ((u[0] - c * y[0], u[1] - c * y[1], u[2] - c * y[2]),
            (l[0] - c * f[0], l[1] - c * f[1], l[2] - c * f[2]))


def radius(m):
    """The sphere's radius: m."""
    return m


def squared(m):
    """The invariant |M|^2 of the initial history: m^2."""
    return m**2


def cone(m, eps, psi):
    """The initial history M = m (cos eps, sin eps cos psi, sin eps sin psi), shape (k, 3)."""
    se = np.sin(eps)
    return m[:, None] * np.stack([np.cos(eps), se * np.cos(psi), se * np.sin(psi)], axis=1)


def initial_tangents(y0):
    """Two orthonormal directions tangent to the sphere at y0 (k, 3): shape (k, 2, 3)."""
    e = np.zeros_like(y0)
    e[np.arange(len(y0)), np.argmin(np.abs(y0), axis=1)] = 1.0  # the axis least along y0
    u1 = np.cross(y0, e)
    u1 /= np.linalg.norm(u1, axis=1, keepdims=True)
    u2 = np.cross(y0, u1) / np.linalg.norm(y0, axis=1, keepdims=True)
    return np.stack([u1, u2], axis=1)


SPHERE = Geometry(
    dim=3,
    names=("M1", "M2", "M3"),
    invariant=norm2,
    reference=squared,
    deviation_key=angle_key,
    deviation="the angle between M and e1",
    amplitudes=transverse,
    amplitude_names=("M2", "M3"),
    sections=((1, (0, 2)), (2, (0, 1))),
    tangential=tangential,
    tangential_pair=tangential_pair,
    initial_state=cone,
    initial_tangents=initial_tangents,
    observed=(0, 1, 2),
    observed_radius=radius,
)
