"""Theory of the rotations about e1, e2, e3 (``axis=k``) against the model seam.

The independent route: the Jacobians J0, J1 of ``RIGID_BODY`` at m e_k, projected on an
orthonormal basis of the tangent plane of the sphere chosen at random (so neither the chart
(M_i, M_j) nor its orientation is built in), and a Chebyshev collocation of that 2-D delay
system written here from scratch (not the library's).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy.optimize import brentq

from delaymap.models import RIGID_BODY
from delaymap.theory import (
    axis_kind,
    axis_theory,
    characteristic_coefficients,
    crossings,
    spectral_abscissa,
    stability_intervals,
    tau_star,
)
from delaymap.theory._model import CYCLIC, cubic_terms, rhs_sphere, tangent_matrices
from delaymap.theory.crossings import char_function

I_PAPER = (0.8, 0.5, 0.4)
I_USER = (1.0, 0.45, 0.9)  # the user's case: e2 minor, e3 intermediate, e1 major
# (alpha, m, inertia, axis): every axis kind, both signs of alpha, the user's minor-axis case.
CASES = [
    (0.3, 1.5, I_PAPER, 3),     # minor, alpha > 0: unstable at 0, windows later
    (-0.3, 1.5, I_PAPER, 3),    # minor, alpha < 0: stable at 0
    (0.01, 4.0, I_USER, 2),     # the user's minor axis
    (0.8, 1.2, I_USER, 2),      # minor, strong dissipation
    (0.3, 1.5, I_PAPER, 2),     # intermediate
    (0.3, 1.5, I_USER, 1),      # major (axis 1 is the paper's case)
    (0.4, 1.1, (0.5, 0.9, 0.7), 2),  # major axis e2
]


def _params(alpha, inertia):
    return np.array([alpha, *(1.0 / np.asarray(inertia))])


def _seam_tangent(alpha, m, inertia, axis, seed=0):
    """(B0, B1, P): the seam's J0, J1 at m e_axis on a random orthonormal tangent basis P."""
    y = np.zeros(3)
    y[axis - 1] = m
    J0, J1 = RIGID_BODY.jacobians(y, y, _params(alpha, inertia))
    rng = np.random.default_rng(seed)
    u = rng.normal(size=3)
    u -= u[axis - 1] * np.eye(3)[axis - 1]
    u /= np.linalg.norm(u)
    v = np.cross(np.eye(3)[axis - 1], u) * (1 if seed % 2 == 0 else -1)  # both orientations
    P = np.stack([u, v], axis=1)
    return P.T @ J0 @ P, P.T @ J1 @ P, P


def _cheb(N):
    x = np.cos(np.pi * np.arange(N + 1) / N)
    c = np.r_[2.0, np.ones(N - 1), 2.0] * (-1.0) ** np.arange(N + 1)
    X = x[:, None] - x[None, :]
    D = np.outer(c, 1 / c) / (X + np.eye(N + 1))
    return D - np.diag(D.sum(axis=1))


def _abscissa(B0, B1, tau, N=48):
    """max Re of the collocated generator of x' = B0 x + B1 x(t - tau) (raw, no polish)."""
    if tau == 0:
        return np.linalg.eigvals(B0 + B1).real.max()
    n = B0.shape[0]
    D = _cheb(N) * (2.0 / tau)  # nodes theta_j = tau (x_j - 1) / 2, theta_0 = 0, theta_N = -tau
    G = np.kron(D, np.eye(n))
    G[:n, :] = 0.0
    G[:n, :n] = B0
    G[:n, -n:] = B1
    return np.linalg.eigvals(G).real.max()


@pytest.mark.parametrize("axis", [1, 2, 3])
@pytest.mark.parametrize("alpha,m,inertia", [(0.3, 1.5, I_PAPER), (-0.7, 2.0, (1.0, 0.3, 0.6)),
                                             (0.2, 0.9, (0.45, 0.9, 1.0))])
def test_tangent_matrices_are_the_seam_jacobians_projected(alpha, m, inertia, axis):
    y = np.zeros(3)
    y[axis - 1] = m
    J0, J1 = RIGID_BODY.jacobians(y, y, _params(alpha, inertia))
    # The seam's Jacobians against central differences of the seam's right-hand side.
    h = 1e-6
    p = _params(alpha, inertia)
    for j in range(3):
        e = h * np.eye(3)[j]
        fd0 = (RIGID_BODY.rhs(y + e, y, p) - RIGID_BODY.rhs(y - e, y, p)) / (2 * h)
        fd1 = (RIGID_BODY.rhs(y, y + e, p) - RIGID_BODY.rhs(y, y - e, p)) / (2 * h)
        np.testing.assert_allclose(J0[:, j], fd0, atol=1e-8)
        np.testing.assert_allclose(J1[:, j], fd1, atol=1e-8)
    # The radial direction e_k decouples (row and column k vanish: the lambda = 0 of |M|).
    k, i, jj = CYCLIC[axis]
    for J in (J0, J1):
        assert np.abs(J[k]).max() < 1e-14 and np.abs(J[:, k]).max() < 1e-14
    P = np.eye(3)[:, [i, jj]]  # the chart (M_i, M_j), (k, i, j) cyclic
    A0, A1 = tangent_matrices(alpha, m, *inertia, axis=axis)
    np.testing.assert_allclose(A0, P.T @ J0 @ P, atol=1e-14)
    np.testing.assert_allclose(A1, P.T @ J1 @ P, atol=1e-14)


@pytest.mark.parametrize("axis", [1, 2, 3])
def test_characteristic_coefficients_any_tangent_basis(axis):
    """det(lam - B0 - B1 E) = lam^2 + a lam E + b E^2 + c in a random basis, either orientation;
    and the closed forms with m < 0."""
    rng = np.random.default_rng(axis)
    for seed, (alpha, m, inertia) in enumerate([(0.3, 1.5, I_PAPER), (-0.4, -2.2, I_USER),
                                                (1.1, 0.7, (0.3, 0.8, 0.55))]):
        B0, B1, _ = _seam_tangent(alpha, m, inertia, axis, seed)
        a, b, c = (float(x) for x in characteristic_coefficients(alpha, m, *inertia, axis=axis))
        for _ in range(4):
            lam, E = rng.normal(size=2) + 1j * rng.normal(size=2)
            det = np.linalg.det(lam * np.eye(2) - B0 - B1 * E)
            assert det == pytest.approx(lam**2 + a * lam * E + b * E**2 + c, rel=1e-12, abs=1e-12)
        # Closed forms of the docs, written out with the moments named by axis.
        Ik = inertia[axis - 1]
        Ii, Ij = (x for n, x in enumerate(inertia) if n != axis - 1)
        assert c == pytest.approx(m**2 * (Ik - Ii) * (Ik - Ij) / (Ik**2 * Ii * Ij), rel=1e-13)
        assert a == pytest.approx(alpha * m**2 * (Ij * (Ik - Ii) + Ii * (Ik - Ij)) / (Ik * Ii * Ij),
                                  rel=1e-13)
        assert b == pytest.approx(alpha**2 * m**2 * c, rel=1e-13)


def test_permutation_orientation():
    """A cyclic permutation of the axes maps (6.6) to itself with permuted moments; a
    transposition flips the sign of the gyroscopic term and keeps the dissipative one."""
    rng = np.random.default_rng(11)
    M, Md = rng.normal(size=(2, 5, 3))
    alpha, inertia = 0.7, np.array([0.8, 0.5, 0.4])

    def f(M, Md, alpha, inertia):
        return RIGID_BODY.rhs(M, Md, np.broadcast_to(_params(alpha, inertia), (5, 4)))

    for perm, det in (((1, 2, 0), 1), ((2, 0, 1), 1), ((1, 0, 2), -1), ((0, 2, 1), -1)):
        P = np.eye(3)[list(perm)]  # (P M)_n = M_perm[n]
        Ip = inertia[list(perm)]
        lhs = f(M, Md, alpha, inertia) @ P.T  # P f(M)
        gyro = f(M @ P.T, Md @ P.T, 0.0, Ip)
        diss = f(M @ P.T, Md @ P.T, alpha, Ip) - gyro
        np.testing.assert_allclose(lhs, det * gyro + diss, atol=1e-13)
        if det < 0:
            assert np.abs(lhs - (gyro + diss)).max() > 1e-2  # not the same equation


@pytest.mark.parametrize("alpha,m,inertia,axis", CASES)
def test_crossings_are_roots_and_zeros_of_the_seam_abscissa(alpha, m, inertia, axis):
    B0, B1, _ = _seam_tangent(alpha, m, inertia, axis, seed=axis)
    xs = crossings(alpha, m, inertia, 6.0 / abs(m), axis=axis)
    checked = 0
    for x in xs:
        lam = 1j * x.omega
        det = np.linalg.det(lam * np.eye(2) - B0 - B1 * np.exp(-lam * x.tau))
        assert abs(det) < 1e-10 * (1 + x.omega**2)
        if x.direction == 0:
            continue

        def s(t):
            return _abscissa(B0, B1, t)

        d = 1e-3
        lo, hi = s(x.tau - d), s(x.tau + d)
        if np.sign(lo) != np.sign(hi):  # no other root already to the right
            t0 = brentq(s, x.tau - d, x.tau + d, xtol=1e-13)
            assert abs(t0 - x.tau) < 1e-7
            assert np.sign(hi - lo) == x.direction
            checked += 1
    ints = stability_intervals(alpha, m, inertia, 6.0 / abs(m), axis=axis)
    for lo, _hi in ints:  # an interval starts at 0 or at a stabilising crossing
        assert lo == 0.0 or any(abs(lo - x.tau) < 1e-12 and x.direction == -1 for x in xs)
    if ints:
        assert checked >= 1


@pytest.mark.parametrize("alpha,m,inertia,axis", CASES)
def test_stability_intervals_against_seam_abscissa(alpha, m, inertia, axis):
    tmax = 6.0 / abs(m)
    B0, B1, _ = _seam_tangent(alpha, m, inertia, axis, seed=3)
    ints = stability_intervals(alpha, m, inertia, tmax, axis=axis)
    xs = crossings(alpha, m, inertia, tmax, axis=axis)
    grid = np.linspace(0, tmax, 61)
    grid = grid[[min((abs(t - x.tau) for x in xs), default=1) > 2e-3 for t in grid]]
    s_ind = np.array([_abscissa(B0, B1, t) for t in grid])
    inside = np.array([any(lo <= t < (hi if hi is not None else np.inf) for lo, hi in ints)
                       for t in grid])
    np.testing.assert_array_equal(s_ind < 0, inside)
    # The library's polished abscissa agrees with the independent raw collocation.
    s_lib = spectral_abscissa(grid, alpha, m, *inertia, axis=axis)
    np.testing.assert_allclose(s_lib, s_ind, atol=1e-8)
    # tau* is the end of the first interval if it starts at 0, else 0.
    ts, _ = tau_star(alpha, m, *inertia, axis=axis)
    if ints and ints[0][0] == 0.0:
        assert ts == pytest.approx(ints[0][1], rel=1e-12) or ints[0][1] == tmax
    else:
        assert ts == 0


def test_user_minor_axis_case_is_stable():
    """I = (1, 0.45, 0.9), alpha = 0.01, m = 4, tau = 2: the user measured abscissa -0.348."""
    B0, B1, _ = _seam_tangent(0.01, 4.0, I_USER, 2, seed=5)
    s_ind = _abscissa(B0, B1, 2.0, N=64)
    assert s_ind == pytest.approx(-0.348, abs=5e-4)
    assert float(spectral_abscissa(2.0, 0.01, 4.0, *I_USER, axis=2)) == pytest.approx(s_ind,
                                                                                     abs=1e-9)
    assert any(lo < 2.0 < hi for lo, hi in stability_intervals(0.01, 4.0, I_USER, 3.0, axis=2))
    # Unstable at tau = 0 (ordinary dissipation destabilises the minor axis), tau* = 0.
    assert _abscissa(B0, B1, 0.0) > 0 and tau_star(0.01, 4.0, *I_USER, axis=2)[0] == 0
    assert axis_kind(I_USER, 2) == "minor" and axis_kind(I_USER, 3) == "intermediate"


def test_intermediate_axis_never_stable():
    for alpha in (-0.5, 0.01, 0.3, 2.0):
        assert stability_intervals(alpha, 1.5, I_PAPER, 20.0, axis=2) == []
        B0, B1, _ = _seam_tangent(alpha, 1.5, I_PAPER, 2)
        for tau in (0.0, 0.4, 3.0, 9.0):
            assert _abscissa(B0, B1, tau, N=64) > 0


def test_scaling_law_every_axis():
    """lambda(tau, alpha, m) = k lambda(tau k, alpha k, m / k) on every axis (the (tau m,
    alpha m) plane), checked on the independent collocation."""
    for axis, inertia in ((2, I_USER), (3, I_PAPER), (1, I_USER)):
        for tau, alpha, m in ((2.0, 0.01, 4.0), (0.7, 0.3, 1.5), (1.3, -0.2, 0.8)):
            for k in (0.5, 3.0):
                B0, B1, _ = _seam_tangent(alpha, m, inertia, axis)
                C0, C1, _ = _seam_tangent(alpha / k, m * k, inertia, axis)
                s1, s2 = _abscissa(B0, B1, tau), _abscissa(C0, C1, tau / k)
                assert s2 == pytest.approx(k * s1, rel=1e-8, abs=1e-10)
                t1 = tau_star(alpha, m, *inertia, axis=axis)[0]
                t2 = tau_star(alpha / k, m * k, *inertia, axis=axis)[0]
                assert t2 * k == pytest.approx(t1, rel=1e-12) or t1 == t2 == 0


def test_axis_theory_per_member():
    rng = np.random.default_rng(2)
    n = 60
    tau = rng.uniform(0, 3, n)
    alpha = rng.choice([-0.3, 0.01, 0.3], n)
    m = rng.choice([-4.0, 1.5, 4.0], n)
    axis = rng.choice([0, 1, 2, 3], n)
    out = axis_theory(tau, alpha, m, *I_USER, axis)
    assert list(out.columns) == ["axis", "spectral_abscissa", "predicted_stable", "tau_star",
                                 "omega_star"]
    assert isinstance(out, pd.DataFrame) and len(out) == n
    none = axis == 0
    assert out.spectral_abscissa[none].isna().all() and not out.predicted_stable[none].any()
    for r in np.flatnonzero(~none):
        B0, B1, _ = _seam_tangent(alpha[r], m[r], I_USER, int(axis[r]), seed=r)
        s = _abscissa(B0, B1, tau[r], N=64)
        assert out.spectral_abscissa[r] == pytest.approx(s, abs=1e-8)
        if abs(s) > 1e-6:
            assert out.predicted_stable[r] == (s < 0)
    with pytest.raises(ValueError, match="^axis = 4"):
        axis_theory(1.0, 0.3, 1.5, *I_USER, 4)


def test_equal_moments_raise_and_axis_validated():
    with pytest.raises(ValueError, match="I2 different from the other two moments"):
        crossings(0.3, 1.5, (0.8, 0.5, 0.5), 5.0, axis=2)
    with pytest.raises(ValueError, match="I3 different"):
        stability_intervals(0.3, 1.5, (0.8, 0.5, 0.5), 5.0, axis=3)
    # The symmetric top's rotation about its symmetry axis is isolated: axis 1 works.
    assert stability_intervals(0.3, 1.5, (0.8, 0.5, 0.5), 5.0, axis=1)[0][0] == 0.0
    assert np.isnan(tau_star(0.3, 1.5, 0.8, 0.5, 0.5, axis=2)[0])
    for bad in (0, 4, 1.5, True, "2"):
        with pytest.raises(ValueError, match="^axis = "):
            tau_star(0.3, 1.5, *I_PAPER, axis=bad)


@pytest.mark.parametrize("axis", [2, 3])
def test_cubic_terms_on_other_axes_from_the_seam(axis):
    """The cyclic permutation also carries the nonlinear terms: F3 of axis k (the axis-1
    formula with permuted moments) is the cubic part of the seam's field on the chart at e_k."""
    rng = np.random.default_rng(axis)
    x, xd = rng.normal(size=(2, 5, 2))
    alpha, m, inertia = 0.4, 1.3, (0.8, 0.5, 0.4)
    A0, A1 = tangent_matrices(alpha, m, *inertia, axis=axis)
    F3 = np.stack(cubic_terms(x[:, 0], x[:, 1], xd[:, 0], xd[:, 1], alpha, m, inertia,
                              axis=axis), -1)

    def g(e):
        lin = e * (x @ A0.T + xd @ A1.T)
        return (rhs_sphere(e * x, e * xd, alpha, m, inertia, axis=axis) - lin) / e**3

    e = 1e-2
    np.testing.assert_allclose((4 * g(e / 2) - g(e)) / 3, F3, rtol=1e-5, atol=1e-6)


def test_char_function_axis_coefficients_match_tangent_det():
    """(6.10) with the axis-k coefficients is det of the library's own tangent matrices too."""
    for axis in (1, 2, 3):
        a, b, c = characteristic_coefficients(0.3, 1.5, *I_USER, axis=axis)
        A0, A1 = tangent_matrices(0.3, 1.5, *I_USER, axis=axis)
        lam, tau = 0.3 + 1.7j, 0.9
        det = np.linalg.det(lam * np.eye(2) - A0 - A1 * np.exp(-lam * tau))
        assert complex(char_function(lam, tau, a, b, c)) == pytest.approx(det, rel=1e-13)


def test_closed_form_windows_equal_crossing_bookkeeping():
    """The reduction's closed-form windows against stability_intervals, random bodies."""
    from delaymap.theory import closed_form_intervals, precession_form

    rng = np.random.default_rng(17)
    seen = {"major": 0, "minor": 0, "intermediate": 0}
    n_windows = 0
    for _ in range(150):
        inertia = tuple(rng.uniform(0.2, 1.5, 3))
        axis = int(rng.integers(1, 4))
        alpha = float(rng.choice([-1, 1]) * rng.uniform(0.0, 0.7) ** 2)
        m = float(rng.choice([-1, 1]) * rng.uniform(0.3, 3.0))
        tmax = float(rng.uniform(5, 40)) / abs(m)
        got = closed_form_intervals(alpha, m, inertia, tmax, axis=axis)
        ref = stability_intervals(alpha, m, inertia, tmax, axis=axis)
        assert len(got) == len(ref), (inertia, axis, alpha, m, got, ref)
        for (lo, hi), (rlo, rhi) in zip(got, ref, strict=True):
            assert lo == pytest.approx(rlo, rel=1e-9, abs=1e-12)
            assert hi == pytest.approx(rhi, rel=1e-9)
        seen[precession_form(inertia, axis).kind] += 1
        n_windows += sum(lo > 0 for lo, _ in ref)
    assert min(seen.values()) > 20 and n_windows > 20


def test_sin_family_never_occurs_and_bound_on_delay_stabilisation():
    """(d_i + d_j)^2 >= 4 d_i d_j rules out the "sin" family; the minor axis is stabilised by
    some delay iff 0 < alpha |m| < 1 / sqrt(3 rho^2 + 1)."""
    from delaymap.theory import delay_stabilisation_bound, precession_form

    rng = np.random.default_rng(23)
    for _ in range(300):
        inertia = tuple(rng.uniform(0.1, 2.0, 3))
        axis = int(rng.integers(1, 4))
        alpha, m = float(rng.uniform(-3, 3)), float(rng.uniform(0.1, 3))
        xs = crossings(alpha, m, inertia, 30.0, axis=axis)
        assert all(x.family in ("cos0+", "cos0-") for x in xs)
    for inertia, axis in ((I_USER, 2), (I_PAPER, 3), ((0.3, 0.31, 1.0), 1)):
        f = precession_form(inertia, axis)
        assert f.kind == "minor" and f.rho >= 1
        bound = delay_stabilisation_bound(f.rho)
        m = 1.7
        for fac, expect in ((0.98, True), (1.02, False)):
            alpha = fac * bound / m
            # horizon: the first window closes before s = 3 pi / (2 mu_big) < 3 pi / 2
            ints = stability_intervals(alpha, m, inertia, 3 * np.pi / (f.omega0_per_m * m),
                                       axis=axis)
            assert bool(ints) == expect, (inertia, fac, ints)
            assert all(lo > 0 for lo, _ in ints)
        # alpha < 0: stable at tau = 0 already (the delay destabilises).
        assert stability_intervals(-0.1, m, inertia, 5.0, axis=axis)[0][0] == 0.0
    # Small dissipation: the first window tends to omega0 tau in (pi/2, 3 pi/2).
    f = precession_form(I_USER, 2)
    (lo, hi), *_ = stability_intervals(1e-5, 1.0, I_USER, 10.0, axis=2)
    assert lo * f.omega0_per_m == pytest.approx(np.pi / 2, rel=1e-4)
    assert hi * f.omega0_per_m == pytest.approx(1.5 * np.pi, rel=1e-4)


@pytest.mark.parametrize("rho", [1.0, 1.107, 2.44])
def test_window_heights(rho):
    """Window n of sigma < 0 exists iff |sigma| < 1 / sqrt(rho^2 ((4n+2)^2 - 1) + 1), and the
    regained window n >= 1 of sigma > 0 iff sigma < 1 / sqrt(rho^2 (16 n^2 - 1) + 1)."""
    from delaymap.theory.axes import windows_scaled

    for n in range(4):
        h = 1 / np.sqrt(rho**2 * ((4 * n + 2) ** 2 - 1) + 1)
        assert len(windows_scaled(-h * 0.999, rho, 1e3)) == n + 1
        assert len(windows_scaled(-h * 1.001, rho, 1e3)) == n
        if n >= 1:
            h = 1 / np.sqrt(rho**2 * (16 * n * n - 1) + 1)
            assert len(windows_scaled(h * 0.999, rho, 1e3)) == n + 1  # [0, .) and n windows
            assert len(windows_scaled(h * 1.001, rho, 1e3)) == n


def test_hopf_on_another_major_axis():
    """Major axis e2 (I = (0.5, 0.9, 0.7)): the Hopf point is a root of the seam's
    characteristic matrix, and dlambda/dtau of the normal form is the root's derivative."""
    from delaymap.theory import hopf_coefficients, predicted_cycle

    alpha, m, inertia = 0.4, 1.1, (0.5, 0.9, 0.7)
    h = hopf_coefficients(alpha, m, inertia, axis=2)
    assert h.axis == 2 and h.tau_star == pytest.approx(
        float(tau_star(alpha, m, *inertia, axis=2)[0]), rel=1e-12)
    B0, B1, _ = _seam_tangent(alpha, m, inertia, 2, seed=8)

    def det(lam, tau):
        return np.linalg.det(lam * np.eye(2) - B0 - B1 * np.exp(-lam * tau))

    lam0 = 1j * h.omega_star
    assert abs(det(lam0, h.tau_star)) < 1e-10

    def root(tau, z=lam0):
        for _ in range(30):
            d = 1e-7
            z = z - det(z, tau) / ((det(z + d, tau) - det(z - d, tau)) / (2 * d))
        return z

    dt = 1e-5
    fd = (root(h.tau_star + dt) - root(h.tau_star - dt)) / (2 * dt)
    assert abs(fd - h.dlambda_dtau) < 1e-5 * abs(fd)
    pc = predicted_cycle(alpha, m, inertia, h.tau_star * 1.01, hopf=h)
    assert set(pc) == {"amplitude_omega3", "amplitude_omega1", "amplitude_M3", "amplitude_M1",
                       "period", "z2"}
