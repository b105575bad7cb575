"""The linearisation of eq. (6.6) at the relative equilibria m e_k and its reduction to the sphere.

Axes. The steady rotations are M = m e_k, k = 1, 2, 3 (``axis = k``). With (k, i, j) the cyclic
order ((1, 2, 3), (2, 3, 1) or (3, 1, 2)), the tangent plane of the sphere |M| = |m| at m e_k is
spanned by (e_i, e_j); near m e_k the sphere is the graph M_k = sqrt(m^2 - M_i^2 - M_j^2), so
``x = (M_i, M_j)`` is a chart in which (6.6) is a 2-D delay equation ``x' = f(x(t), x(t - tau))``
with an isolated equilibrium 0 (the 3-D problem has an extra neutral direction, the radius
|M|, which is left out here).

Permutation of axes. For a permutation matrix P, P(u x v) = det(P) (Pu x Pv). A cyclic P
(det +1) keeps the cross product, and with M' = P M, I' = P I P^T equation (6.6) keeps its
form exactly: the theory at m e_k with inertia (I1, I2, I3) is the theory at m e_1 with the
cyclically permuted inertia (I_k, I_i, I_j), in the chart (M_i, M_j) (``axis_inertia``). An odd
P (a transposition, det -1) flips the gyroscopic term M x Omega but not the double cross
product alpha M x (M~ x Omega~): it maps (6.6) to a different equation (the sense of rotation
of the free precession reverses), though the characteristic equation, which depends on the
gyroscopic block only through the product of its two entries, is the same. The code uses the
cyclic one; ``tests/test_theory_axes.py`` checks it against the model's Jacobians at m e_k.

Symmetries used throughout:

- the rotation by pi about e_j, (M_k, M_i, M_j) -> (-M_k, -M_i, M_j), commutes with I and
  with the cross product, so it maps solutions to solutions and m e_k to -m e_k: the theory
  depends on |m| only;
- the rotation by pi about e_k, x -> -x, makes f odd, so the reduced system has no quadratic
  terms (f = L x + F3(x) + O(|x|^5));
- scaling: with M = |m| M', t = t' / |m| the equation keeps its form with alpha' = alpha |m|,
  tau' = tau |m|, for every axis, so eigenvalues scale as lambda = |m| lambda'(tau |m|,
  alpha |m|).

The full right-hand side is the model seam's (:data:`delaymap.models.RIGID_BODY`); only the
closed forms (tangent matrices, cubic terms) are written out here, and tests check them
against it.
"""

from __future__ import annotations

import numpy as np

from ..errors import bad_value
from ..models import RIGID_BODY
from ..validation import finite_array, finite_number, inertia_triple

AXES = (1, 2, 3)
# (k, i, j) in cyclic order, zero-based: the axis and the chart coordinates (M_i, M_j).
CYCLIC = {1: (0, 1, 2), 2: (1, 2, 0), 3: (2, 0, 1)}


def check_axis(axis) -> int:
    """The axis k in (1, 2, 3) (an int, not a bool); DelaymapInputError otherwise."""
    if isinstance(axis, bool) or not isinstance(axis, (int, np.integer)) or axis not in AXES:
        raise bad_value("axis", axis, "1, 2 or 3 (the principal axis of the rotation m e_k)")
    return int(axis)


def axis_inertia(I1, I2, I3, axis: int = 1):
    """The cyclically permuted moments (I_k, I_i, I_j) that reduce axis k to axis 1.

    Works on scalars or arrays alike (returns the inputs reordered, nothing copied).
    """
    k, i, j = CYCLIC[check_axis(axis)]
    moments = (I1, I2, I3)
    return moments[k], moments[i], moments[j]


def check_params(alpha, m, I1, I2, I3):
    """Validate and broadcast (alpha, m, I1, I2, I3) to float64 arrays of one shape.

    Raises DelaymapInputError (a ValueError) naming the parameter on a non-finite alpha, a
    zero or non-finite m, or a non-positive or non-finite moment of inertia.
    """
    out = [finite_array(v, name) for name, v in
           (("alpha", alpha), ("m", m), ("I1", I1), ("I2", I2), ("I3", I3))]
    alpha, m, I1, I2, I3 = out
    if (m == 0).any():
        raise bad_value("m", 0.0, "non-zero (the equilibrium m e_k, m in R*)")
    for name, v in (("I1", I1), ("I2", I2), ("I3", I3)):
        if (v <= 0).any():
            raise bad_value(name, float(v[v <= 0].flat[0]), "> 0 (principal moments of inertia)")
    try:
        return np.broadcast_arrays(alpha, m, I1, I2, I3)
    except ValueError:
        raise bad_value(
            "alpha, m, I1, I2, I3", [np.shape(x) for x in out], "broadcastable shapes"
        ) from None


def check_inertia(inertia):
    """A triple (I1, I2, I3) of positive finite floats (``validation.inertia_triple``)."""
    return inertia_triple(inertia)


def check_scalar(value, name: str, allowed: str = "finite", lower=None, strict=False) -> float:
    """A finite float (optionally >= lower, or > lower when strict); DelaymapInputError else.

    :func:`delaymap.validation.finite_number` with this module's wording of ``allowed``.
    """
    return finite_number(value, name, lower=lower, strict_lower=strict, allowed=allowed)


def check_tau(tau):
    """tau [time] as a float64 array, finite and >= 0.

    (Array-valued with a lower bound: delaymap.validation has no such check, so it stays here.)
    """
    try:
        t = np.asarray(tau, dtype=float)
    except (TypeError, ValueError):
        raise bad_value("tau", tau, "a real number >= 0 or an array of them") from None
    bad = ~np.isfinite(t) | (t < 0)
    if bad.any():
        raise bad_value("tau", float(t[bad].flat[0]), "finite and >= 0")
    return t


def tangent_matrices(alpha, m, I1, I2, I3, *, axis: int = 1):
    """A0, A1 of the tangent-plane linearisation x' = A0 x(t) + A1 x(t - tau), x = (M_i, M_j).

    Derived from (6.6) at M = m e_k: d(M x Omega) = dM x Omega_k + M x dOmega and
    d(alpha M x (M~ x Omega~)) = alpha M x (dM~ x Omega_k + M x dOmega~), Omega_k = m e_k / I_k
    (the delayed term's own value vanishes at an equilibrium). With (k, i, j) cyclic:

        A0 = [[0, m (1/I_k - 1/I_j)], [m (1/I_i - 1/I_k), 0]],
        A1 = alpha m^2 diag(1/I_k - 1/I_i, 1/I_k - 1/I_j).

    For axis 1 these are the lower-right 2x2 blocks of (6.8) (A and alpha G). Broadcast shape
    S of the inputs; returns two arrays of shape S + (2, 2) [1/time]. Taken at |m| e_k (the
    theory depends on |m| only).
    """
    alpha, m, I1, I2, I3 = check_params(alpha, m, I1, I2, I3)
    Ik, Ii, Ij = axis_inertia(I1, I2, I3, axis)
    m = np.abs(m)  # the chart is at |m| e_k; -m e_k is its image under a symmetry
    shape = alpha.shape
    A0 = np.zeros(shape + (2, 2))
    A1 = np.zeros(shape + (2, 2))
    A0[..., 0, 1] = m * (1 / Ik - 1 / Ij)
    A0[..., 1, 0] = m * (1 / Ii - 1 / Ik)
    A1[..., 0, 0] = alpha * m**2 * (1 / Ik - 1 / Ii)
    A1[..., 1, 1] = alpha * m**2 * (1 / Ik - 1 / Ij)
    return A0, A1


def char_det(lam, tau, A0, A1):
    """det Delta(lambda), Delta = lambda I - A0 - A1 exp(-lambda tau), and its lambda-derivative.

    lam, tau broadcast against A0[..., 0, 0]; returns (det, d det / d lambda) complex arrays.
    """
    e = np.exp(-lam * tau)
    d11 = lam - A0[..., 0, 0] - A1[..., 0, 0] * e
    d22 = lam - A0[..., 1, 1] - A1[..., 1, 1] * e
    d12 = -A0[..., 0, 1] - A1[..., 0, 1] * e
    d21 = -A0[..., 1, 0] - A1[..., 1, 0] * e
    p11 = 1 + tau * A1[..., 0, 0] * e
    p22 = 1 + tau * A1[..., 1, 1] * e
    p12 = tau * A1[..., 0, 1] * e
    p21 = tau * A1[..., 1, 0] * e
    det = d11 * d22 - d12 * d21
    ddet = p11 * d22 + d11 * p22 - p12 * d21 - d12 * p21
    return det, ddet


def model_params(alpha, inertia) -> np.ndarray:
    """The seam's kernel parameters p = (alpha, 1/I1, 1/I2, 1/I3), shape (4,) (or (..., 4))."""
    inv = 1.0 / np.asarray(inertia, dtype=float)
    alpha = np.asarray(alpha, dtype=float)
    return np.concatenate([np.broadcast_to(alpha, inv.shape[:-1])[..., None], inv], axis=-1)


def rhs_full(M, Md, alpha, inertia):
    """Right-hand side of (6.6) from the model seam, M, Md (delayed) of shape (..., 3).

    ``RIGID_BODY.rhs`` with p = (alpha, 1/I1, 1/I2, 1/I3); inertia a triple [moment of inertia].
    """
    M = np.asarray(M, dtype=float)
    Md = np.asarray(Md, dtype=float)
    p = model_params(alpha, inertia)
    shape = np.broadcast_shapes(M.shape[:-1], Md.shape[:-1])
    return RIGID_BODY.rhs(np.broadcast_to(M, shape + (3,)), np.broadcast_to(Md, shape + (3,)),
                          np.broadcast_to(p, shape + (4,)))


def seam_jacobians(alpha, m, inertia, axis: int = 1):
    """The model seam's J0 = df/dM, J1 = df/dM~ at M = M~ = m e_k, each (3, 3) [1/time]."""
    e = np.zeros(3)
    e[check_axis(axis) - 1] = float(m)
    return RIGID_BODY.jacobians(e, e, model_params(alpha, inertia))


def embed(x, m, axis: int = 1):
    """The point of the sphere |M| = |m| with chart coordinates x = (M_i, M_j), shape (..., 3).

    M_k = sqrt(m^2 - |x|^2) (the branch through |m| e_k); x of shape (..., 2), real.
    """
    k, i, j = CYCLIC[check_axis(axis)]
    m = abs(float(m))
    x = np.asarray(x)
    M = np.empty(x.shape[:-1] + (3,), dtype=x.dtype)
    M[..., k] = np.sqrt(m**2 - np.sum(x**2, -1))
    M[..., i] = x[..., 0]
    M[..., j] = x[..., 1]
    return M


def rhs_sphere(x, xd, alpha, m, inertia, axis: int = 1):
    """The reduced field f(x, x~) on the chart at |m| e_k, x = (M_i, M_j), shape (..., 2).

    Components (i, j) of the seam's (6.6) at the embedded points (:func:`embed`); real.
    """
    k, i, j = CYCLIC[check_axis(axis)]
    f = rhs_full(embed(x, m, axis), embed(xd, m, axis), alpha, inertia)
    return np.stack([f[..., i], f[..., j]], axis=-1)


def cubic_terms(y, z, yd, zd, alpha, m, inertia, axis: int = 1):
    """F3, the exact cubic part of the reduced field (f = L x + F3 + O(|x|^5)), components i, j.

    For axis 1 (y, z) = (M2, M3). Expanding M1 = |m| - (y^2 + z^2) / (2 |m|) + O(4) in
      f2 = k23 M1 z + alpha [k1 z y~ z~ - k32 M1 M~1 y~],
      f3 = k32 M1 y + alpha [k13 M1 M~1 z~ - k1 y y~ z~],
    with k23 = 1/I1 - 1/I3, k32 = 1/I2 - 1/I1, k1 = 1/I3 - 1/I2, k13 = 1/I1 - 1/I3 = k23 and
    M1 M~1 = m^2 - (y^2 + z^2 + y~^2 + z~^2) / 2 + O(4). For axis k the same with the cyclically
    permuted moments (I_k, I_i, I_j) and (y, z) = (M_i, M_j). Arguments may be complex (the
    polynomial is evaluated as is, for the polarisation in the normal form); returns (F3_i, F3_j).
    """
    I1, I2, I3 = axis_inertia(*inertia, axis)
    m = abs(float(m))
    k23 = 1 / I1 - 1 / I3
    k32 = 1 / I2 - 1 / I1
    k1 = 1 / I3 - 1 / I2
    s = y * y + z * z
    sd = 0.5 * (s + yd * yd + zd * zd)
    f2 = -k23 * z * s / (2 * m) + alpha * (k1 * z * yd * zd + k32 * sd * yd)
    f3 = -k32 * y * s / (2 * m) + alpha * (-k23 * sd * zd - k1 * y * yd * zd)
    return f2, f3
