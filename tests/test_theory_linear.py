"""Linear theory: coefficients, crossings, stability switches, tau*, pseudospectral abscissa."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from delaymap.theory import (
    characteristic_coefficients,
    crossings,
    dlambda_dtau,
    paper_coefficients,
    paper_thresholds,
    rightmost_roots,
    spectral_abscissa,
    stability_intervals,
    tau_star,
)
from delaymap.theory._model import rhs_full, tangent_matrices
from delaymap.theory.crossings import char_function, unstable_count

I_PAPER = (0.8, 0.5, 0.4)
# (alpha, m, inertia) cases: the paper's two, strong dissipation (|alpha m| > 1, where the
# "sin" family and two cos0+ frequencies can occur), alpha < 0, I1 smallest, I1 intermediate.
CASES = [
    (0.3, 1.5, I_PAPER),
    (0.3, 1.8, I_PAPER),
    (1.0, 1.5, I_PAPER),
    (0.9, 1.2, (1.0, 0.45, 0.3)),
    (-0.3, 1.5, I_PAPER),
    (-0.3, 1.5, (0.3, 0.8, 0.4)),
    (0.3, 1.5, (0.5, 0.8, 0.4)),
]


def _jacobians(alpha, m, inertia, h=1e-6):
    """Central-difference Jacobians of the full (6.6) right-hand side in M and M~ at M1."""
    M1 = np.array([m, 0.0, 0.0])
    J0 = np.zeros((3, 3))
    J1 = np.zeros((3, 3))
    for j in range(3):
        e = np.zeros(3)
        e[j] = h
        J0[:, j] = (rhs_full(M1 + e, M1, alpha, inertia) - rhs_full(M1 - e, M1, alpha, inertia))
        J1[:, j] = (rhs_full(M1, M1 + e, alpha, inertia) - rhs_full(M1, M1 - e, alpha, inertia))
    return J0 / (2 * h), J1 / (2 * h)


@pytest.mark.parametrize("alpha,m,inertia", CASES)
def test_coefficients_match_finite_difference_linearisation(alpha, m, inertia):
    J0, J1 = _jacobians(alpha, m, inertia)
    # The radial direction decouples: row and column 1 vanish (the lambda = 0 of (6.9)).
    assert np.abs(J0[0]).max() < 1e-8 and np.abs(J0[:, 0]).max() < 1e-8
    assert np.abs(J1[0]).max() < 1e-8 and np.abs(J1[:, 0]).max() < 1e-8
    B0, B1 = J0[1:, 1:], J1[1:, 1:]
    A0, A1 = tangent_matrices(alpha, m, *inertia)
    np.testing.assert_allclose(A0, B0, atol=1e-8)
    np.testing.assert_allclose(A1, B1, atol=1e-8)
    # det(lambda - B0 - B1 E) = lambda^2 + a lambda E + b E^2 + c, read off by polynomial fit.
    a, b, c = characteristic_coefficients(alpha, m, *inertia)
    assert -np.trace(B1) == pytest.approx(a, abs=1e-7)
    assert np.linalg.det(B1) == pytest.approx(b, abs=1e-7)
    assert -B0[0, 1] * B0[1, 0] == pytest.approx(c, abs=1e-7)
    assert B0[0, 0] == pytest.approx(0, abs=1e-8) and B0[1, 1] == pytest.approx(0, abs=1e-8)
    assert B1[0, 1] == pytest.approx(0, abs=1e-8) and B1[1, 0] == pytest.approx(0, abs=1e-8)


def test_paper_a_has_an_extra_factor_i1_and_b_c_agree():
    al, m = np.array([0.3, -0.7, 1.1]), np.array([1.5, 0.4, -2.0])
    I1, I2, I3 = np.array([0.8, 1.3, 2.0]), np.array([0.5, 1.0, 0.7]), np.array([0.4, 0.2, 1.9])
    a, b, c = characteristic_coefficients(al, m, I1, I2, I3)
    ap, bp, cp = paper_coefficients(al, m, I1, I2, I3)
    np.testing.assert_allclose(ap * I1, a, rtol=1e-14)
    np.testing.assert_allclose(bp, b, rtol=1e-14)
    np.testing.assert_allclose(cp, c, rtol=1e-14)
    np.testing.assert_allclose(b, al**2 * m**2 * c, rtol=1e-14)


def test_paper_thresholds_case_split_and_formulas():
    df = paper_thresholds(np.array([0.3, 0.3, 1.0]), np.array([1.5, 1.8, 1.5]), *I_PAPER)
    assert list(df["paper_case"]) == ["6.14", "6.14", "6.15"]
    a, b, c = characteristic_coefficients(0.3, 1.5, *I_PAPER)
    w = (a + math.sqrt(a * a - 4 * (b - c))) / 2
    assert df["omega0_formula"][0] == pytest.approx(w, rel=1e-14)
    assert df["tau0_formula"][0] == pytest.approx(math.pi / (2 * w), rel=1e-14)
    # (6.15) for |alpha m| > 1 gives omega0 < 0 with I1 largest (sqrt < a): no tau0.
    assert df["omega0_formula"][2] < 0 and np.isnan(df["tau0_formula"][2])
    for i in range(3):
        for col in ("tau0_paper", "tau0_formula"):
            t, wcol = df[col][i], col.replace("tau0", "omega0")
            if np.isfinite(t):
                phase = math.pi / 2 if df["paper_case"][i] == "6.14" else 1.5 * math.pi
                assert t * df[wcol][i] == pytest.approx(phase, rel=1e-14)


@pytest.mark.parametrize("alpha,m,inertia", CASES)
def test_crossings_are_roots_and_directions_match_formula(alpha, m, inertia):
    a, b, c = characteristic_coefficients(alpha, m, *inertia)
    xs = crossings(alpha, m, inertia, 12.0)
    assert [x.tau for x in xs] == sorted(x.tau for x in xs)
    for x in xs:
        assert abs(char_function(1j * x.omega, x.tau, a, b, c)) < 1e-10 * (1 + x.omega**2)
        # (6.16) against -P_tau / P_lambda by finite differences in tau of the followed root.
        h = 1e-6
        lam = [_newton(1j * x.omega, x.tau + s, a, b, c) for s in (-h, h)]
        fd = (lam[1] - lam[0]) / (2 * h)
        assert abs(fd - x.dlambda_dtau) < 1e-5 * (1 + abs(fd))
        assert x.direction == int(np.sign(fd.real))


def _newton(z, tau, a, b, c):
    for _ in range(50):
        e = np.exp(-z * tau)
        f = z * z + a * z * e + b * e * e + c
        df = 2 * z + a * e - a * tau * z * e - 2 * b * tau * e * e
        z = z - f / df
    return z


@pytest.mark.parametrize("alpha,m,inertia", CASES)
def test_crossings_agree_with_pseudospectral_zero(alpha, m, inertia):
    """Each crossing is where the raw (unpolished) collocation abscissa changes sign."""
    xs = [x for x in crossings(alpha, m, inertia, 8.0) if x.direction != 0]

    def s(t):
        return float(spectral_abscissa(t, alpha, m, *inertia, polish=False, nodes=48))

    checked = 0
    for x in xs:
        d = 1e-3
        lo, hi = s(x.tau - d), s(x.tau + d)
        # Another root may already be to the right; only simple sign changes are checked.
        if np.sign(lo) != np.sign(hi):
            t0 = brentq(s, x.tau - d, x.tau + d, xtol=1e-13)
            assert abs(t0 - x.tau) < 1e-7
            assert np.sign(hi - lo) == x.direction
            checked += 1
    ts = float(tau_star(alpha, m, *inertia)[0])
    if 0 < ts < 8.0:
        assert checked >= 1  # at least the first loss of stability is a simple sign change


@pytest.mark.parametrize("alpha,m,inertia", CASES)
def test_stability_intervals_against_abscissa(alpha, m, inertia):
    ints = stability_intervals(alpha, m, inertia, 8.0)
    xs = crossings(alpha, m, inertia, 8.0)
    grid = np.linspace(0, 8.0, 161)
    grid = grid[[min(abs(t - x.tau) for x in xs) > 1e-3 if xs else True for t in grid]]
    s = spectral_abscissa(grid, alpha, m, *inertia)
    in_int = np.array([any(lo <= t < (hi if hi is not None else np.inf) for lo, hi in ints)
                       for t in grid])
    np.testing.assert_array_equal(s < 0, in_int)
    # Root counts from the crossing bookkeeping against the collocation spectrum.
    for t in grid[::20]:
        r = rightmost_roots(t, alpha, m, inertia, k=12)
        assert unstable_count(alpha, m, inertia, t) == int(np.sum(r.real > 0))


def test_stability_switches_occur():
    """alpha < 0 with I1 largest: unstable at tau = 0, stable in a window, unstable again."""
    ints = stability_intervals(-0.3, 1.5, I_PAPER, 10.0)
    assert len(ints) == 1 and ints[0][0] > 0 and ints[0][1] is not None
    ts, _ = tau_star(-0.3, 1.5, *I_PAPER)
    assert ts == 0


def test_tau_star_vectorised_equals_first_crossing():
    rng = np.random.default_rng(3)
    n = 60
    al = rng.uniform(-1.5, 1.5, n)
    m = rng.uniform(0.3, 2.5, n)
    I = np.sort(rng.uniform(0.2, 1.5, (n, 3)), axis=1)[:, ::-1]
    perm = rng.permutation(n)[: n // 3]
    I[perm] = I[perm][:, [1, 0, 2]]  # some with I1 intermediate
    ts, ws = tau_star(al, m, I[:, 0], I[:, 1], I[:, 2])
    for i in range(n):
        ints = stability_intervals(al[i], m[i], tuple(I[i]), 50.0)
        if not ints or ints[0][0] > 0:
            assert ts[i] == 0 and np.isnan(ws[i])
            assert spectral_abscissa(0.0, al[i], m[i], *I[i]) > 0
        else:
            first = ints[0][1]
            assert first is not None and ts[i] == pytest.approx(first, rel=1e-12)
            x = [c for c in crossings(al[i], m[i], tuple(I[i]), first * 1.01) if c.tau <= first]
            assert x[-1].direction == 1 and ws[i] == pytest.approx(x[-1].omega, rel=1e-12)


def test_tau_zero_roots_closed_form():
    for alpha, m, inertia in CASES:
        a, b, c = characteristic_coefficients(alpha, m, *inertia)
        disc = complex(a * a - 4 * (b + c))
        expect = sorted([(-a + np.sqrt(disc)) / 2, (-a - np.sqrt(disc)) / 2],
                        key=lambda z: (-round(z.real, 10), -z.imag))
        got = rightmost_roots(0.0, alpha, m, inertia, k=2)
        np.testing.assert_allclose(got, expect, atol=1e-12)
        # Continuity: at a tiny delay the two rightmost roots are still these.
        small = rightmost_roots(1e-6, alpha, m, inertia, k=2)
        np.testing.assert_allclose(np.sort_complex(small), np.sort_complex(expect), atol=1e-4)


def test_scaling_law():
    """lambda(tau, alpha, m) = |m| lambda(tau |m|, alpha |m|, 1); tau* |m| depends on alpha m."""
    tau = np.array([0.3, 0.9, 2.5, 6.0])
    for alpha, m in ((0.3, 1.5), (-0.4, 0.7), (1.2, 2.0)):
        for k in (0.5, 3.0):
            s1 = spectral_abscissa(tau, alpha, m, *I_PAPER, use_cache=False)
            s2 = spectral_abscissa(tau / k, alpha / k, m * k, *I_PAPER, use_cache=False)
            np.testing.assert_allclose(s2, k * s1, rtol=1e-9, atol=1e-12)
            # Raw collocation at a fixed node count (no scaling inside the polish).
            r1 = rightmost_roots(tau[1], alpha, m, I_PAPER, k=2, polish=False, nodes=40)
            r2 = rightmost_roots(tau[1] / k, alpha / k, m * k, I_PAPER, k=2, polish=False,
                                 nodes=40)
            np.testing.assert_allclose(r2, k * r1, rtol=1e-9)
            t1, _ = tau_star(alpha, m, *I_PAPER)
            t2, _ = tau_star(alpha / k, m * k, *I_PAPER)
            if np.isfinite(t1) and t1 > 0:
                assert t2 * k == pytest.approx(t1, rel=1e-12)
    # m -> -m is a symmetry (rotation by pi about e3).
    np.testing.assert_allclose(spectral_abscissa(tau, 0.3, -1.5, *I_PAPER),
                               spectral_abscissa(tau, 0.3, 1.5, *I_PAPER), rtol=1e-12)


def test_pseudospectral_converged_against_doubled_nodes():
    """The adaptive node count gives the rightmost roots the doubled discretisation gives."""
    rng = np.random.default_rng(7)
    from delaymap.theory.spectrum import node_count

    for _ in range(25):
        tau, alpha, m = rng.uniform(0, 12), rng.uniform(-1.5, 1.5), rng.uniform(0.3, 2.5)
        N = node_count(tau, alpha, m, I_PAPER)
        r = rightmost_roots(tau, alpha, m, I_PAPER, k=2)
        ref = rightmost_roots(tau, alpha, m, I_PAPER, k=2, polish=False, nodes=2 * N + 16)
        np.testing.assert_allclose(r.real.max(), ref.real.max(), atol=1e-8)
        raw = rightmost_roots(tau, alpha, m, I_PAPER, k=2, polish=False, nodes=2 * N + 32)
        np.testing.assert_allclose(raw.real.max(), ref.real.max(), atol=1e-10)


def test_dlambda_dtau_formula_616_is_root_derivative():
    a, b, c = characteristic_coefficients(0.3, 1.5, *I_PAPER)
    tau = 1.3
    z = _newton(-0.1 + 2.0j, tau, a, b, c)
    h = 1e-6
    fd = (_newton(z, tau + h, a, b, c) - _newton(z, tau - h, a, b, c)) / (2 * h)
    assert abs(dlambda_dtau(z, tau, a, b) - fd) < 1e-7


def test_alpha_zero_neutral_no_crossing():
    assert crossings(0.0, 1.5, I_PAPER, 20.0) == []
    assert stability_intervals(0.0, 1.5, I_PAPER, 20.0) == []
    ts, ws = tau_star(0.0, 1.5, *I_PAPER)
    assert np.isnan(ts) and np.isnan(ws)
    c = characteristic_coefficients(0.0, 1.5, *I_PAPER)[2]
    r = rightmost_roots(3.0, 0.0, 1.5, I_PAPER, k=2)
    np.testing.assert_allclose(np.sort(r.imag), [-math.sqrt(c), math.sqrt(c)], rtol=1e-12)
    assert abs(spectral_abscissa(3.0, 0.0, 1.5, *I_PAPER)) < 1e-12


def test_alpha_negative_unstable_at_zero_and_i1_not_largest():
    assert spectral_abscissa(0.0, -0.3, 1.5, *I_PAPER) > 0
    assert tau_star(-0.3, 1.5, *I_PAPER)[0] == 0
    # I1 intermediate: a positive real root for every tau (saddle on the sphere).
    for tau in (0.0, 0.7, 4.0):
        r = rightmost_roots(tau, 0.3, 1.5, (0.5, 0.8, 0.4), k=1)[0]
        assert r.real > 0 and abs(r.imag) < 1e-12
    assert stability_intervals(0.3, 1.5, (0.5, 0.8, 0.4), 20.0) == []
    # I1 smallest: dissipation alpha > 0 destabilises (a < 0), alpha < 0 stabilises at 0.
    assert tau_star(0.3, 1.5, 0.3, 0.8, 0.4)[0] == 0
    assert stability_intervals(-0.3, 1.5, (0.3, 0.8, 0.4), 20.0)[0][0] == 0.0


def test_degenerate_and_bad_input():
    with pytest.raises(ValueError, match="inertia"):
        crossings(0.3, 1.5, (0.5, 0.5, 0.4), 10.0)
    assert np.isnan(tau_star(0.3, 1.5, 0.5, 0.5, 0.4)[0])
    with pytest.raises(ValueError, match="^m = "):
        characteristic_coefficients(0.3, 0.0, *I_PAPER)
    with pytest.raises(ValueError, match="^I2 = "):
        characteristic_coefficients(0.3, 1.0, 0.8, -0.5, 0.4)
    with pytest.raises(ValueError, match="^alpha = "):
        tau_star(np.nan, 1.0, *I_PAPER)
    with pytest.raises(ValueError, match="^tau = "):
        spectral_abscissa(-1.0, 0.3, 1.5, *I_PAPER)
    with pytest.raises(ValueError, match="^tau_max = "):
        crossings(0.3, 1.5, I_PAPER, 0.0)
    with pytest.raises(ValueError, match="^inertia = "):
        rightmost_roots(1.0, 0.3, 1.5, (0.8, 0.5))
    with pytest.raises(ValueError, match="^k = "):
        rightmost_roots(1.0, 0.3, 1.5, I_PAPER, k=0)
