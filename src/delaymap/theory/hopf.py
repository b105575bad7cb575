"""Hopf normal form at tau*: C1(0), mu2, beta2, T2 of (6.49) and the predicted cycle.

Method. On the invariant sphere |M| = |m| the chart x = (M2, M3) turns (6.6) into a 2-D delay
equation x' = A0 x(t) + A1 x(t - tau) + F3(x(t), x(t - tau)) + O(|x|^5) with an isolated
equilibrium (``_model``); it is odd in x (rotation by pi about e1), so it has no quadratic
terms. At a crossing lambda = i w, tau = tau* with characteristic matrix
Delta(lambda) = lambda I - A0 - A1 exp(-lambda tau):

- q: Delta(i w) q = 0; p: p^H Delta(i w) = 0, scaled so that p^H Delta'(i w) q = 1 with
  Delta' = I + tau A1 exp(-lambda tau) (the Hale bilinear form <psi, phi> on the eigenvectors
  phi(theta) = q exp(i w theta), psi(s) = p^H exp(-i w s));
- C1(0) = (1/2) p^H C(phi, phi, phi-bar), C the symmetric trilinear form of F3 evaluated on
  (phi(0), phi(-tau)), by exact polarisation of the cubic polynomial (with no quadratic terms
  the h20, h11 corrections of the general DDE formula vanish); the centre-manifold ODE is
  z' = lambda(tau) z + C1(0) z |z|^2 + ..., x(t) = 2 Re(z q) + O(|z|^3);
- dlambda/dtau = -p^H (lambda A1 exp(-lambda tau)) q (equal to (6.16));
- (6.49): mu2 = -Re C1 / Re dlambda/dtau, beta2 = 2 Re C1, T2 = -(Im C1 + mu2 Im dlambda/dtau)/w.

Normalisation. "unit" (default): |q| = 1 in (M2, M3) with q_M2 real > 0; "paper": q is the
Omega-eigenvector (v2, v3) of (6.24), v2 = (I3 - I1) m, v3 = lambda I1 I2 - (I2 - I1) m^2 alpha
exp(-lambda tau), taken to M-coordinates (I2 v2, I3 v3). C1, mu2, beta2, T2 scale with |q|^2;
their signs, the direction and the predicted cycle do not depend on it.

Predicted cycle at tau near tau*: |z|^2 = (tau - tau*) / mu2 (exists where this is > 0),
max |M2| = 2 |z| |q_M2|, max |M3| = 2 |z| |q_M3| (|Omega_i| = |M_i| / I_i) and period
(2 pi / w)(1 + T2 |z|^2), to leading order in tau - tau*.

Axes: ``axis=k`` gives the Hopf point of the rotation m e_k, computed as axis 1 with the
moments permuted cyclically (an exact symmetry of (6.6), see ``_model``); q, p are then in the
chart (M_i, M_j), (k, i, j) cyclic, and the cycle's amplitudes are named by those components.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import bad_value
from ._model import (
    CYCLIC,
    axis_inertia,
    check_axis,
    check_inertia,
    check_scalar,
    cubic_terms,
    tangent_matrices,
)
from .crossings import crossings, stability_intervals

NORMALISATIONS = ("unit", "paper")
# Horizon for the search of tau*: crossings are looked for up to this many periods 2 pi / w.
SEARCH_PERIODS = 4.0


@dataclass(frozen=True)
class HopfCoefficients:
    """Normal-form quantities at the Hopf point (tau_star [time], omega_star [1/time]).

    c1: C1(0) [1/(time (angular momentum)^2) in the "unit" normalisation]; mu2 [time],
    beta2, T2 as in (6.49); dlambda_dtau [1/time^2]; direction "supercritical" (mu2 > 0: cycles
    for tau > tau_star) or "subcritical"; cycle_stable: beta2 < 0; normalisation: how q is
    scaled (see the module docstring); q (M_i, M_j) and p the eigenvectors used; axis: the
    rotation m e_axis ((i, j) = (2, 3), (3, 1), (1, 2) for axis 1, 2, 3).
    """

    tau_star: float
    omega_star: float
    c1: complex
    mu2: float
    beta2: float
    T2: float
    dlambda_dtau: complex
    direction: str
    cycle_stable: bool
    normalisation: str
    q: tuple[complex, complex] = (0j, 0j)
    p: tuple[complex, complex] = (0j, 0j)
    axis: int = 1


def _trilinear(F, u, v, w):
    """C(u, v, w) of a homogeneous cubic F(x) = C(x, x, x) / 6 by inclusion-exclusion."""
    return (F(u + v + w) - F(u + v) - F(u + w) - F(v + w) + F(u) + F(v) + F(w))


def _first_hopf(alpha, m, inertia):
    """(tau*, omega*) of the first destabilising crossing from a stable equilibrium."""
    a_ints = stability_intervals(alpha, m, inertia, 1.0)
    if not a_ints or a_ints[0][0] != 0.0:
        raise bad_value(
            "alpha, m, inertia", (alpha, m, tuple(inertia)),
            "parameters with the rotation asymptotically stable at tau = 0 (tau* is 0 or "
            "undefined otherwise; pass tau_hopf to pick a crossing)",
        )
    horizon = 1.0
    for _ in range(60):
        xs = [x for x in crossings(alpha, m, inertia, horizon) if x.direction != 0]
        if xs:
            return xs[0].tau, xs[0].omega
        horizon *= 2
    raise bad_value("alpha, m, inertia", (alpha, m, tuple(inertia)),
                    "parameters for which stability is lost at a finite delay")


def hopf_coefficients(alpha, m, inertia, *, normalisation: str = "unit",
                      tau_hopf: float | None = None, axis: int = 1) -> HopfCoefficients:
    """C1(0), mu2, beta2, T2 (6.49) at tau* (default) or at the crossing nearest tau_hopf.

    Args:
        alpha, m != 0: scalars; inertia: (I1, I2, I3), I1 different from I2 and I3.
        normalisation: "unit" or "paper" (see the module docstring).
        tau_hopf: pick another crossing (the one nearest this delay [time]).
        axis: 1, 2 or 3, the rotation m e_axis.

    Raises:
        DelaymapInputError if M1 is not stable at tau = 0 and tau_hopf is not given, or no
        crossing exists.
    """
    axis = check_axis(axis)
    I1, I2, I3 = axis_inertia(*check_inertia(inertia), axis)
    alpha = check_scalar(alpha, "alpha")
    m = check_scalar(m, "m")
    if normalisation not in NORMALISATIONS:
        raise bad_value("normalisation", normalisation, f"one of {NORMALISATIONS}")
    if tau_hopf is None:
        tau, w = _first_hopf(alpha, m, (I1, I2, I3))
    else:
        tau_hopf = check_scalar(tau_hopf, "tau_hopf", "finite and > 0", lower=0.0, strict=True)
        xs = crossings(alpha, m, (I1, I2, I3), 2 * tau_hopf + 10.0)
        if not xs:
            raise bad_value("tau_hopf", tau_hopf, "near a crossing (there are none)")
        x = min(xs, key=lambda x: abs(x.tau - tau_hopf))
        tau, w = x.tau, x.omega
    return _coefficients_at(alpha, m, (I1, I2, I3), tau, w, normalisation, axis)


def _coefficients_at(alpha, m, inertia, tau, w, normalisation, axis=1):
    """The normal form at (tau, w) for axis 1 with ``inertia`` (already permuted for axis)."""
    I1, I2, I3 = inertia
    A0, A1 = tangent_matrices(alpha, m, I1, I2, I3)
    lam = 1j * w
    E = np.exp(-lam * tau)
    Delta = lam * np.eye(2) - A0 - A1 * E
    dDelta = np.eye(2) + tau * A1 * E
    _, _, vh = np.linalg.svd(Delta)
    q = vh[-1].conj()
    if normalisation == "unit":
        q = q / np.linalg.norm(q)
        q = q * (abs(q[0]) / q[0]) if q[0] != 0 else q
    else:
        v2 = (I3 - I1) * m
        v3 = lam * I1 * I2 - (I2 - I1) * m**2 * alpha * E
        q = np.array([I2 * v2, I3 * v3])
    u, _, _ = np.linalg.svd(Delta)
    p = u[:, -1]  # p^H Delta = 0
    p = p / np.conj(np.vdot(p, dDelta @ q))  # now p^H Delta' q = 1
    # F3 on the 4-vector (x(0), x(-tau)).
    def F(x):
        f2, f3 = cubic_terms(x[0], x[1], x[2], x[3], alpha, m, inertia)
        return np.array([f2, f3])

    phi = np.array([q[0], q[1], q[0] * E, q[1] * E])
    C = _trilinear(F, phi, phi, phi.conj())
    c1 = 0.5 * np.vdot(p, C)
    dl = -np.vdot(p, lam * (A1 * E) @ q)
    mu2 = -c1.real / dl.real
    beta2 = 2 * c1.real
    T2 = -(c1.imag + mu2 * dl.imag) / w
    return HopfCoefficients(
        tau_star=float(tau), omega_star=float(w), c1=complex(c1), mu2=float(mu2),
        beta2=float(beta2), T2=float(T2), dlambda_dtau=complex(dl),
        direction="supercritical" if mu2 > 0 else "subcritical",
        cycle_stable=bool(beta2 < 0), normalisation=normalisation,
        q=(complex(q[0]), complex(q[1])), p=(complex(p[0]), complex(p[1])), axis=axis,
    )


def predicted_cycle(alpha, m, inertia, tau, *, hopf: HopfCoefficients | None = None,
                    axis: int | None = None) -> dict:
    """Leading-order limit cycle at delay tau near tau*: amplitudes and period.

    Returns dict(amplitude_omega<i>, amplitude_omega<j> [1/time]: max |Omega_i|, |Omega_j| on
    the cycle; amplitude_M<i>, amplitude_M<j> [angular momentum]; period [time]; z2 = |z|^2),
    (i, j) the chart components of the rotation m e_axis ((2, 3) for axis 1, so the keys are
    amplitude_omega2, amplitude_omega3, ...). All nan on the side of tau* where no cycle exists
    ((tau - tau*) / mu2 <= 0). Accurate to relative O(tau - tau*); meaningful only near tau*.
    ``axis`` defaults to that of ``hopf`` (or 1).
    """
    inertia = check_inertia(inertia)
    axis = check_axis(axis if axis is not None else (hopf.axis if hopf is not None else 1))
    if hopf is not None and hopf.axis != axis:
        raise bad_value("axis", axis, f"the axis of the given hopf coefficients ({hopf.axis})")
    tau = check_scalar(tau, "tau", "finite and >= 0", lower=0.0)
    h = hopf if hopf is not None else hopf_coefficients(alpha, m, inertia, axis=axis)
    if h.normalisation != "unit":
        h = _coefficients_at(float(alpha), float(m), axis_inertia(*inertia, axis), h.tau_star,
                             h.omega_star, "unit", axis)
    _, i, j = CYCLIC[axis]
    ni, nj = i + 1, j + 1
    z2 = (tau - h.tau_star) / h.mu2
    if not z2 > 0:
        nan = math.nan
        return {f"amplitude_omega{ni}": nan, f"amplitude_omega{nj}": nan,
                f"amplitude_M{ni}": nan, f"amplitude_M{nj}": nan, "period": nan, "z2": z2}
    r = math.sqrt(z2)
    ai = 2 * r * abs(h.q[0])
    aj = 2 * r * abs(h.q[1])
    return {f"amplitude_omega{ni}": ai / inertia[i], f"amplitude_omega{nj}": aj / inertia[j],
            f"amplitude_M{ni}": ai, f"amplitude_M{nj}": aj,
            "period": 2 * math.pi / h.omega_star * (1 + h.T2 * z2), "z2": z2}
