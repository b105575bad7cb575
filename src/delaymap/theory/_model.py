"""The linearisation of eq. (6.6) at M1 = (m, 0, 0) and its reduction to the invariant sphere.

Coordinates: the tangent plane of the sphere |M| = |m| at M1 is spanned by (M2, M3); near M1
the sphere is the graph M1 = sqrt(m^2 - M2^2 - M3^2), so ``x = (M2, M3)`` is a chart in which
(6.6) is a 2-D delay equation ``x' = f(x(t), x(t - tau))`` with an isolated equilibrium 0
(the 3-D problem (6.9) has an extra neutral direction, the radius |M|, which is left out here).

Symmetries used throughout:

- the rotation by pi about e3, (M1, M2, M3) -> (-M1, -M2, M3), commutes with I and with the
  cross product, so it maps solutions to solutions and M1 = (m, 0, 0) to (-m, 0, 0): the theory
  depends on |m| only;
- the rotation by pi about e1, x -> -x, makes f odd, so the reduced system has no quadratic
  terms (f = L x + F3(x) + O(|x|^5));
- scaling: with M = |m| M', t = t' / |m| the equation keeps its form with alpha' = alpha |m|,
  tau' = tau |m|, so eigenvalues scale as lambda = |m| lambda'(tau |m|, alpha |m|).
"""

from __future__ import annotations

import numpy as np

from ..errors import bad_value


def check_params(alpha, m, I1, I2, I3):
    """Validate and broadcast (alpha, m, I1, I2, I3) to float64 arrays of one shape.

    Raises DelaymapInputError (a ValueError) naming the parameter on a non-finite alpha, a
    zero or non-finite m, or a non-positive or non-finite moment of inertia.
    """
    out = []
    for name, v in (("alpha", alpha), ("m", m), ("I1", I1), ("I2", I2), ("I3", I3)):
        try:
            arr = np.asarray(v, dtype=float)
        except (TypeError, ValueError):
            raise bad_value(name, v, "a real number or an array of real numbers") from None
        bad = ~np.isfinite(arr)
        if bad.any():
            raise bad_value(name, float(arr[bad].flat[0]), "finite")
        out.append(arr)
    alpha, m, I1, I2, I3 = out
    if (m == 0).any():
        raise bad_value("m", 0.0, "non-zero (the equilibrium M1 = (m, 0, 0), m in R*)")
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
    """A triple (I1, I2, I3) of positive finite floats; DelaymapInputError otherwise."""
    try:
        arr = np.asarray(inertia, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise bad_value("inertia", inertia, "a triple (I1, I2, I3) of positive numbers") from None
    if arr.shape != (3,) or not np.all(np.isfinite(arr)) or not np.all(arr > 0):
        raise bad_value("inertia", inertia, "a triple (I1, I2, I3) of positive finite numbers")
    return float(arr[0]), float(arr[1]), float(arr[2])


def check_scalar(value, name: str, allowed: str = "finite", lower=None, strict=False) -> float:
    """A finite float (optionally >= lower, or > lower when strict); DelaymapInputError else."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise bad_value(name, value, "a real number") from None
    if not np.isfinite(v):
        raise bad_value(name, value, allowed)
    if lower is not None and (v < lower or (strict and v == lower)):
        raise bad_value(name, value, allowed)
    return v


def check_tau(tau):
    """tau [time] as a float64 array, finite and >= 0."""
    try:
        t = np.asarray(tau, dtype=float)
    except (TypeError, ValueError):
        raise bad_value("tau", tau, "a real number >= 0 or an array of them") from None
    bad = ~np.isfinite(t) | (t < 0)
    if bad.any():
        raise bad_value("tau", float(t[bad].flat[0]), "finite and >= 0")
    return t


def tangent_matrices(alpha, m, I1, I2, I3):
    """A0, A1 of the tangent-plane linearisation x' = A0 x(t) + A1 x(t - tau), x = (M2, M3).

    Derived from (6.6) at M1: d(M x Omega) = dM x Omega1 + M1 x dOmega and
    d(alpha M x (M~ x Omega~)) = alpha M1 x (dM~ x Omega1 + M1 x dOmega~). In Omega coordinates
    these are the lower-right 2x2 blocks of (6.8) (A and alpha G). Broadcast shape S of the
    inputs; returns two arrays of shape S + (2, 2).
    """
    alpha, m, I1, I2, I3 = check_params(alpha, m, I1, I2, I3)
    m = np.abs(m)
    shape = alpha.shape
    A0 = np.zeros(shape + (2, 2))
    A1 = np.zeros(shape + (2, 2))
    A0[..., 0, 1] = m * (1 / I1 - 1 / I3)
    A0[..., 1, 0] = m * (1 / I2 - 1 / I1)
    A1[..., 0, 0] = alpha * m**2 * (1 / I1 - 1 / I2)
    A1[..., 1, 1] = alpha * m**2 * (1 / I1 - 1 / I3)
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


def rhs_full(M, Md, alpha, inertia):
    """Right-hand side of (6.6), M, Md (delayed) of shape (..., 3); inertia a triple."""
    inv = 1.0 / np.asarray(inertia, dtype=float)
    om, omd = M * inv, Md * inv
    return np.cross(M, om) + alpha * np.cross(M, np.cross(Md, omd))


def rhs_sphere(x, xd, alpha, m, inertia):
    """The reduced field f(x, x~) on the sphere chart, x = (M2, M3), shape (..., 2) (real).

    M1 = sqrt(m^2 - |x|^2) (the branch through (|m|, 0, 0)); components 2, 3 of (6.6).
    """
    m = abs(float(m))
    M = np.concatenate([np.sqrt(m**2 - np.sum(x**2, -1, keepdims=True)), x], axis=-1)
    Md = np.concatenate([np.sqrt(m**2 - np.sum(xd**2, -1, keepdims=True)), xd], axis=-1)
    return rhs_full(M, Md, alpha, inertia)[..., 1:]


def cubic_terms(y, z, yd, zd, alpha, m, inertia):
    """F3, the exact cubic part of the reduced field (f = L x + F3 + O(|x|^5)), components 2, 3.

    Expanding M1 = |m| - (y^2 + z^2) / (2 |m|) + O(4) in
      f2 = k23 M1 z + alpha [k1 z y~ z~ - k32 M1 M~1 y~],
      f3 = k32 M1 y + alpha [k13 M1 M~1 z~ - k1 y y~ z~],
    with k23 = 1/I1 - 1/I3, k32 = 1/I2 - 1/I1, k1 = 1/I3 - 1/I2, k13 = 1/I1 - 1/I3 = k23 and
    M1 M~1 = m^2 - (y^2 + z^2 + y~^2 + z~^2) / 2 + O(4). Arguments may be complex (the
    polynomial is evaluated as is, for the polarisation in the normal form); returns
    (F3_2, F3_3).
    """
    I1, I2, I3 = inertia
    m = abs(float(m))
    k23 = 1 / I1 - 1 / I3
    k32 = 1 / I2 - 1 / I1
    k1 = 1 / I3 - 1 / I2
    s = y * y + z * z
    sd = 0.5 * (s + yd * yd + zd * zd)
    f2 = -k23 * z * s / (2 * m) + alpha * (k1 * z * yd * zd + k32 * sd * yd)
    f3 = -k32 * y * s / (2 * m) + alpha * (-k23 * sd * zd - k1 * y * yd * zd)
    return f2, f3
