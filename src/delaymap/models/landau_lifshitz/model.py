"""The Landau-Lifshitz equation with delay, eq. (2.4) of the seed paper, for constant B:

    dM/dt = gamma M x B + lambda / (|M|^2 cos theta) M x (M~ x B),   M~ = M(t - tau),

theta the angle between M and M~, so cos theta = M . M~ / (|M| |M~|). Exactly, with no
assumption on |M~|:

    lambda / (|M|^2 cos theta) = lambda |M~| / (|M| (M . M~))
                               = lambda sqrt(|M~|^2 / |M|^2) / (M . M~).

(|M| is conserved along every solution, M . f = 0 identically, but the history need not have
the same norm, and the model does not assume it: the kernels evaluate f at stage points where
|M| and |M~| differ by round-off and by the scheme's error.)

Kernel parameters per member: ``p = (gamma, lambda, B1, B2, B3)`` (gamma [1/(time field)],
lambda [angular momentum / (time field)] in the units where M is an angular momentum-like
magnetisation, B [field]). The prepared delayed term is D = (lambda M~ x B (3), M~ (3),
|M~|^2 (1)), n_prepared = 7, so f = gamma M x B + c M x D[0:3] with
c = sqrt(D6 / |M|^2) / (M . M~): one square root per evaluation of ``rate``, through
:func:`delaymap.models.base.sqrt` (numpy here; the kernels bind ti.sqrt).

Equilibria: M = +-m B/|B| (parallel, antiparallel); no others (M x B and M x (M x B) are
orthogonal and vanish only for M parallel to B). The convention of the members table
(:func:`kernel_params`): B = branch |B| e1, so the equilibrium under study is always m e1
(branch +1: M parallel to B, branch -1: antiparallel), which is the axis the kernels measure
their angle key from; a full vector B1, B2, B3 may be given instead.

Singularity. cos theta = 0 (M perpendicular to M~) makes the damping coefficient
lambda / (|M|^2 cos theta) infinite; for cos theta < 0 it has the opposite sign. Physically
the magnetisation has turned by 90 degrees or more within one delay time: the decomposition
(2.5) of a vector into a part tangent to the sphere at M and a part along M~ degenerates (M~
is itself tangent at M), so the delayed-damping law (2.4) is undefined there; a solution cannot
be continued through it. Starting from a history with cos theta > 0 (the constant history
gives cos theta = 1), a solution reaches cos theta = 0 before it can reach cos theta < 0, so
:func:`singular` (= cos theta) <= 0 marks the first step past the singularity. Near the
equilibria cos theta is 1 - O(angle^2): small precessions never come near it; it is met only
by large excursions (the unstable equilibrium left behind, a swing over the equator within a
delay time, a precession of period close to 4 tau on a wide cone).

The kernels check cos theta at every RK stage. Within a step the right-hand side is bounded by
(|gamma| + |lambda| / (m cos theta)) |B| m and |M| is conserved exactly, so a step that fails
in another way (|M| blown up or non-finite: the stages met a coefficient 1 / cos theta of order
1 / h) has met the singularity inside it: the model declares ``failure_is_singular`` and such
a member is singular too (checked: at half the step it ends singular within that step).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ...errors import bad_value
from ..base import Model, sqrt
from ..sphere import SPHERE
from ..vectors import cross, dot


def prepare(yd, p):
    """D = (lambda M~ x B, M~, |M~|^2): 7 components, from the delayed state only."""
    lam = p[1]
    w = cross(yd, (p[2], p[3], p[4]))
    return (lam * w[0], lam * w[1], lam * w[2], yd[0], yd[1], yd[2], dot(yd, yd))


def coefficient(y, d):
    """c = sqrt(|M~|^2 / |M|^2) / (M . M~) = 1 / (|M|^2 cos theta) (lambda is in D)."""
    return sqrt(d[6] / dot(y, y)) / dot(y, (d[3], d[4], d[5]))


def rate(y, d, p):
    """f = gamma M x B + lambda / (|M|^2 cos theta) M x (M~ x B), 3 components."""
    g = p[0]
    c = coefficient(y, d)
    a = cross(y, (p[2], p[3], p[4]))
    b = cross(y, (d[0], d[1], d[2]))
    return (g * a[0] + c * b[0], g * a[1] + c * b[1], g * a[2] + c * b[2])


def singular(y, d, p):
    """cos theta = M . M~ / (|M| |M~|), dimensionless in [-1, 1]; <= 0: singular (see module).

    The kernels flag a member whose value is <= 0 at a stage (their own status code).
    """
    return dot(y, (d[3], d[4], d[5])) / sqrt(dot(y, y) * d[6])


def tangent(y, yd, dy, dyd, p):
    """J0 dy + J1 dyd: the derivative of f along (dy, dyd).

    With P = |M|^2, Q = |M~|^2, S = M . M~, c = sqrt(Q / P) / S and W = lambda M~ x B:
    dc = c (M~ . dM~ / Q - M . dM / P - (dM . M~ + M . dM~) / S),
    df = gamma dM x B + dc M x W + c (dM x W + M x dW),  dW = lambda dM~ x B.
    """
    g, lam = p[0], p[1]
    B = (p[2], p[3], p[4])
    d = prepare(yd, p)
    W = (d[0], d[1], d[2])
    c = coefficient(y, d)
    P, Q, S = dot(y, y), d[6], dot(y, yd)
    dc = c * (dot(yd, dyd) / Q - dot(y, dy) / P - (dot(dy, yd) + dot(y, dyd)) / S)
    dW = cross(dyd, B)
    t1 = cross(dy, B)
    t2 = cross(y, W)
    t3 = cross(dy, W)
    t4 = cross(y, dW)
    return tuple(g * t1[k] + dc * t2[k] + c * (t3[k] + lam * t4[k]) for k in range(3))


def _column(members, name):
    """Column ``name`` of a DataFrame / mapping / attribute table as float64 (n,), or None."""
    if isinstance(members, Mapping) or hasattr(members, "columns"):
        if name in members:
            return np.asarray(members[name], dtype=float).reshape(-1)
        return None
    value = getattr(members, name, None)
    return None if value is None else np.asarray(value, dtype=float).reshape(-1)


def field_vectors(members) -> np.ndarray:
    """B per member, shape (n, 3) [field]: columns B1, B2, B3, or B (= |B| > 0) and branch.

    ``branch`` (+1 default, or -1) puts B = branch |B| e1, so the equilibrium m e1 is M
    parallel (+1) or antiparallel (-1) to B.
    """
    comps = [_column(members, k) for k in ("B1", "B2", "B3")]
    if all(c is not None for c in comps):
        return np.stack(np.broadcast_arrays(*comps), axis=1)
    mag = _column(members, "B")
    if mag is None:
        raise bad_value("B", None, "columns B1, B2, B3 or B (|B|, with optional branch)")
    branch = _column(members, "branch")
    branch = np.ones_like(mag) if branch is None else branch
    if not np.all(np.isin(branch, (-1.0, 1.0))):
        raise bad_value("branch", branch[~np.isin(branch, (-1.0, 1.0))][0], "+1 or -1")
    mag, branch = np.broadcast_arrays(mag, branch)
    out = np.zeros(mag.shape + (3,))
    out[:, 0] = branch * mag
    return out


def kernel_params(members) -> np.ndarray:
    """(gamma, lambda, B1, B2, B3) per member, shape (n, 5), float64.

    ``members``: a DataFrame, mapping or attribute table with columns gamma, lambda (or
    ``lam``) and B1, B2, B3 or B (+ branch) as in :func:`field_vectors`.
    """
    gamma = _column(members, "gamma")
    lam = _column(members, "lambda")
    lam = _column(members, "lam") if lam is None else lam
    if gamma is None or lam is None:
        raise bad_value("gamma, lambda", None, "columns of the members table")
    B = field_vectors(members)
    gamma, lam = np.broadcast_to(gamma, B.shape[:1]), np.broadcast_to(lam, B.shape[:1])
    return np.column_stack([gamma, lam, B]).astype(np.float64)


def unit_frame(B) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(b, u, v): b = B / |B| and u, v with (u, v, b) right-handed orthonormal (u x v = b).

    B of shape (3,). For B along +-e1: u, v = (e2, e3) or (e3, e2) rotated so that u x v = b.
    """
    B = np.asarray(B, dtype=float)
    b = B / np.linalg.norm(B)
    helper = np.array([0.0, 1.0, 0.0]) if abs(b[1]) < 0.9 else np.array([0.0, 0.0, 1.0])
    u = helper - b * (helper @ b)
    u /= np.linalg.norm(u)
    v = np.cross(b, u)
    return b, u, v


def equilibria(m: float, B) -> dict[str, np.ndarray]:
    """The two equilibria of |M| = m: M parallel and antiparallel to B, by name."""
    b = unit_frame(B)[0]
    return {"parallel": m * b, "antiparallel": -m * b}


def initial_state(m, B, eps, psi, branch=1.0) -> np.ndarray:
    """Constant history near the equilibrium m n, n = branch B/|B|: eps [rad] away, towards psi.

    M0 = m (cos(eps) n + sin(eps) (cos(psi) u + sin(psi) v)), (n, u, v) of :func:`unit_frame`
    applied to n; shape (3,). With B = branch |B| e1 (the members convention) n = e1 and this
    is the rigid body's m (cos eps, sin eps cos psi, sin eps sin psi) for either branch.
    """
    n, u, v = unit_frame(branch * np.asarray(B, dtype=float))
    return m * (np.cos(eps) * n + np.sin(eps) * (np.cos(psi) * u + np.sin(psi) * v))


LANDAU_LIFSHITZ = Model(
    name="landau_lifshitz",
    params=("gamma", "lambda", "B1", "B2", "B3"),
    n_prepared=7,
    prepare=prepare,
    rate=rate,
    tangent=tangent,
    kernel_params=kernel_params,
    geometry=SPHERE,
    singular=singular,
    failure_is_singular=True,
)
