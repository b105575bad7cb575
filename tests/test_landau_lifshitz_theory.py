"""Exact theory of (2.4) at M = +-m B/|B|, checked by independent routes: the seam's numerical
linearisation, Chebyshev collocation of the generator, and simulation (method of steps)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from delaymap.method_of_steps import solve_model
from delaymap.models.landau_lifshitz import theory as T
from delaymap.models.landau_lifshitz.model import LANDAU_LIFSHITZ as LL
from delaymap.models.landau_lifshitz.model import initial_state, unit_frame
from delaymap.theory import spectrum

# (gamma, lambda, |B|, m): several precession/damping ratios G / K = gamma m / lambda,
# gamma < 0, lambda < 0.
CASES = [
    (1.0, 0.3, 2.0, 1.5),   # G/K = 5: re-stabilisation window and a delay-stabilised branch
    (0.7, 0.5, 1.0, 1.0),   # G/K = 1.4: no re-stabilisation, other branch stabilised
    (-2.0, 0.2, 0.8, 1.2),  # G/K = 12, gamma < 0
    (1.3, -0.4, 1.5, 0.9),  # lambda < 0: the parallel branch is the stable one
]
BRANCHES = (1, -1)
B_DIR = np.array([0.3, -0.5, 0.8])


def _seam_matrices(gamma, lam, B, m, branch):
    """Model.jacobians at M = M~ = branch m b, projected on the tangent plane (u, v)."""
    b, u, v = unit_frame(B_DIR)
    Bv = B * b
    M = branch * m * b
    J0, J1 = LL.jacobians(M, M, np.array([gamma, lam, *Bv]))
    E = np.stack([u, v], axis=1)
    return E.T @ J0 @ E, E.T @ J1 @ E, b @ J0 @ E, b @ J1 @ E


def _colloc_roots(tau, A0, A1, N=48, k=6):
    """Rightmost k roots: spectrum's collocation of the generator on these matrices, polished
    by Newton on det(mu I - A0 - A1 e^{-mu tau}) (spectrum's lower-level functions)."""
    t = np.array([float(tau)])
    ev = np.linalg.eigvals(spectrum._generator(t, A0[None], A1[None], N))
    ev = spectrum._sort_desc(ev)[:, :k]
    return spectrum._sort_desc(spectrum._polish(ev, t, A0[None], A1[None]))[0]


@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("branch", BRANCHES)
def test_tangent_matrices_match_seam(case, branch):
    A0s, A1s, r0, r1 = _seam_matrices(*case, branch)
    A0, A1 = T.tangent_matrices(*case, branch)
    np.testing.assert_allclose(A0s, A0, atol=1e-12)
    np.testing.assert_allclose(A1s, A1, atol=1e-12)
    np.testing.assert_allclose(r0, 0, atol=1e-12)  # tangent directions stay tangent
    np.testing.assert_allclose(r1, 0, atol=1e-12)


@pytest.mark.parametrize("case", CASES)
def test_char_function_is_the_characteristic_determinant(case):
    A0, A1 = T.tangent_matrices(*case, -1)
    g, sigma = T.rates(*case, -1)
    rng = np.random.default_rng(3)
    mu = rng.normal(size=20) + 1j * rng.normal(size=20)
    tau = 0.7
    e = np.exp(-mu * tau)
    D = mu[:, None, None] * np.eye(2) - A0 - A1 * e[:, None, None]
    np.testing.assert_allclose(T.char_function(mu, tau, g, sigma), np.linalg.det(D), rtol=1e-12)
    # the factorisation: the product of the scalar factor and its conjugate equation
    f1 = T.char_factor(mu, tau, g, sigma)
    f2 = mu - 1j * g - sigma * e
    np.testing.assert_allclose(f1 * f2, np.linalg.det(D), rtol=1e-12)


def test_sign_convention_at_tau_zero():
    """At tau = 0 the roots are sigma -+ i g: branch = -sign(lambda) is stable."""
    assert T.stable_branch_at_zero(0.3) == -1 and T.stable_branch_at_zero(-0.3) == 1
    for case in CASES:
        lam = case[1]
        for branch in BRANCHES:
            a = T.spectral_abscissa(0.0, *case, branch)
            assert (a < 0) == (branch == -np.sign(lam))
            A0, A1 = _seam_matrices(*case, branch)[:2]
            assert np.max(np.linalg.eigvals(A0 + A1).real) == pytest.approx(float(a), abs=1e-12)


@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("branch", BRANCHES)
def test_crossings_are_roots_and_collocation_zeros(case, branch):
    A0, A1 = _seam_matrices(*case, branch)[:2]
    g, sigma = T.rates(*case, branch)
    xs = T.crossings(*case, branch, tau_max=12.0)
    assert xs
    ints = T.stability_intervals(*case, branch)
    edges = {e for iv in ints for e in iv if e > 0}
    for c in xs:
        lam = 1j * c.omega
        assert abs(T.char_function(lam, c.tau, g, sigma)) < 1e-10
        det = np.linalg.det(lam * np.eye(2) - A0 - A1 * np.exp(-lam * c.tau))
        assert abs(det) < 1e-10
        roots = _colloc_roots(c.tau, A0, A1, N=64, k=12)
        assert np.min(np.abs(roots - lam)) < 1e-7
        if any(abs(c.tau - e) < 1e-12 for e in edges):  # a stability boundary
            assert abs(roots[0].real) < 1e-7
    # every interval end is a destabilising crossing, every start > 0 a stabilising one
    for lo, hi in ints:
        assert [c.direction for c in xs if abs(c.tau - hi) < 1e-12] == [1]
        if lo > 0:
            assert [c.direction for c in xs if abs(c.tau - lo) < 1e-12] == [-1]


@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("branch", BRANCHES)
def test_crossing_direction_matches_collocation(case, branch):
    """Re dmu/dtau at each crossing against a central difference of the collocation root."""
    A0, A1 = _seam_matrices(*case, branch)[:2]
    for c in T.crossings(*case, branch, tau_max=6.0)[:4]:
        h = 1e-5 * c.tau
        near = []
        for t in (c.tau - h, c.tau + h):
            r = _colloc_roots(t, A0, A1, N=64, k=12)
            near.append(r[np.argmin(np.abs(r - 1j * c.omega))])
        d = (near[1] - near[0]) / (2 * h)
        assert d == pytest.approx(c.dlambda_dtau, rel=1e-5, abs=1e-7)
        assert np.sign(d.real) == c.direction


@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("branch", BRANCHES)
def test_abscissa_and_stability_against_collocation(case, branch):
    A0, A1 = _seam_matrices(*case, branch)[:2]
    taus = np.linspace(0.05, 8.0, 41)
    closed = T.spectral_abscissa(taus, *case, branch)
    stable = T.is_stable(taus, *case, branch)
    ints = T.stability_intervals(*case, branch)
    for t, a, s in zip(taus, closed, stable, strict=True):
        r = _colloc_roots(t, A0, A1)
        r2 = _colloc_roots(t, A0, A1, N=96)
        assert r[0].real == pytest.approx(r2[0].real, abs=1e-10)  # converged in N
        assert r[0].real == pytest.approx(a, abs=1e-9)
        if abs(a) > 1e-9:
            assert s == (a < 0)
            assert s == any(lo < t < hi for lo, hi in ints)
    # the Lambert roots beyond the rightmost
    t = 2.5
    np.testing.assert_allclose(T.rightmost_roots(t, *case, branch, k=4).real,
                               _colloc_roots(t, A0, A1, k=4).real, atol=1e-9)


def test_interval_formulas_and_tau_star():
    """The closed forms in the module docstring, on the first case (G = 2, K = 0.4)."""
    gamma, lam, B, m = CASES[0]
    G, K = abs(gamma) * B, abs(lam) * B / m
    assert T.tau_star(*CASES[0]) == pytest.approx(math.pi / (2 * (G + K)), rel=1e-15)
    assert T.tau_star(*CASES[0], branch=1) == 0.0
    ints = T.stability_intervals(*CASES[0], branch=-1)
    assert len(ints) == 1 + sum(1 for j in (2, 4, 6) if G > 2 * j * K) == 2
    assert ints[1] == pytest.approx((1.5 * math.pi / (G - K), 2.5 * math.pi / (G + K)))
    other = T.stability_intervals(*CASES[0], branch=1)
    assert len(other) == 1
    assert other[0] == pytest.approx((0.5 * math.pi / (G - K), 1.5 * math.pi / (G + K)))
    # G < 2K: the unstable-at-0 branch is never stabilised, the stable one never regained
    assert T.stability_intervals(0.3, 1.0, 1.0, 1.0, branch=1) == []
    assert len(T.stability_intervals(0.3, 1.0, 1.0, 1.0, branch=-1)) == 1


def test_scaling_laws():
    """Stability depends on (|gamma| |B| tau, |lambda| |B| tau / m) only: mu tau is invariant;
    the direction of B and the sign of gamma do not matter."""
    rng = np.random.default_rng(7)
    gamma, lam, B, m = rng.uniform(0.2, 2, 4)
    tau = np.linspace(0.1, 6, 30)
    ref = T.spectral_abscissa(tau, gamma, lam, B, m, -1) * tau
    for c in (0.5, 3.0):
        np.testing.assert_allclose(T.spectral_abscissa(tau / c, gamma, lam, c * B, m, -1)
                                   * tau / c, ref, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(T.spectral_abscissa(tau, gamma, c * lam, B, c * m, -1) * tau,
                                   ref, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(T.spectral_abscissa(tau / c, c * gamma, c * lam, B, m, -1)
                                   * tau / c, ref, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(T.spectral_abscissa(tau, -gamma, lam, B, m, -1) * tau, ref,
                               rtol=1e-10, atol=1e-12)
    # the sign of lambda only swaps the branches
    np.testing.assert_allclose(T.spectral_abscissa(tau, gamma, -lam, B, m, 1) * tau, ref,
                               rtol=1e-10, atol=1e-12)


def test_scaling_of_trajectories():
    """The nonlinear equation: M_{c B, tau / c}(t / c) = M_{B, tau}(t) and
    M_{c lambda, c m}(t) = c M_{lambda, m}(t) (|M| = m, same angles)."""
    gamma, lam, Bm, m, tau = 0.9, 0.4, 1.1, 1.3, 0.5
    Bv = Bm * np.array([0, 0, 1.0])
    M0 = initial_state(m, Bv, 0.4, 0.3, branch=-1)
    t = np.linspace(0, 10, 11)
    _, ref = solve_model(LL, np.array([gamma, lam, *Bv]), M0, tau, 10.0, t_eval=t)
    c = 2.5
    _, s1 = solve_model(LL, np.array([gamma, lam, *(c * Bv)]), M0, tau / c, 10.0 / c,
                        t_eval=t / c)
    _, s2 = solve_model(LL, np.array([gamma, c * lam, *Bv]), c * M0, tau, 10.0, t_eval=t)
    np.testing.assert_allclose(s1, ref, atol=1e-7)
    np.testing.assert_allclose(s2, c * ref, atol=1e-7)


def _angle_to(M, n):
    return np.arccos(np.clip(M @ n / np.linalg.norm(M, axis=-1), -1, 1))


@pytest.mark.parametrize("tau_frac, branch, expect_stable", [
    (0.0, -1, True), (0.0, 1, False),          # tau = 0: antiparallel (lambda > 0) attracts
    (0.5, -1, True), (1.3, -1, False),         # below / above tau*
    (4.75, -1, True),                          # the re-stabilisation window (fraction of tau*)
    (2.2, 1, True), (1.2, 1, False),           # parallel: delay-stabilised around pi / G
])
def test_stability_against_simulation(tau_frac, branch, expect_stable):
    """The predicted stable equilibrium attracts and the unstable one repels (simulation)."""
    gamma, lam, Bm, m = CASES[0]
    ts = float(T.tau_star(gamma, lam, Bm, m))
    tau = tau_frac * ts
    assert bool(T.is_stable(tau, gamma, lam, Bm, m, branch)) == expect_stable
    a = float(T.spectral_abscissa(tau, gamma, lam, Bm, m, branch))
    Bv = Bm * unit_frame(B_DIR)[0]
    n = branch * unit_frame(B_DIR)[0]
    eps = 0.02
    Tend = min(60.0, 3.0 / abs(a))
    t, M, stop = solve_model(LL, np.array([gamma, lam, *Bv]),
                             initial_state(m, Bv, eps, 0.0, branch), tau, Tend,
                             t_eval=np.linspace(0, Tend, 400), return_stop=True)
    ang = _angle_to(M, n)
    if expect_stable:
        assert np.isnan(stop) and ang[-40:].max() < 0.2 * eps
    else:  # it leaves: far from the equilibrium, or on to the singularity cos theta = 0
        assert np.nanmax(ang) > 5 * eps
    # growth rate of the envelope against the spectral abscissa (while still small)
    small = (t > 2 * max(tau, 0.5)) & (ang < 0.2) & (ang > 1e-9)
    idx = np.flatnonzero(small)
    if idx.size > 40:
        slope = np.polyfit(t[idx], np.log(ang[idx]), 1)[0]
        assert slope == pytest.approx(a, abs=0.15 * abs(a) + 0.02)


def test_hopf_quantities_closed_form_consistency():
    h = T.hopf(*CASES[0])
    assert h.tau_c == pytest.approx(float(T.tau_star(*CASES[0])))
    assert h.direction == "subcritical" and h.c1_real > 0 and h.mu2 < 0
    assert h.dlambda_dtau.real > 0  # tau* destabilises
    # along the exact branch: delta^2 / (tau - tau_c) -> ddelta2_dtau as tau -> tau_c, the
    # error O(tau - tau_c); the period to the same order
    errs, perrs = [], []
    m2 = CASES[0][3] ** 2
    for frac in (1e-3, 1e-4):
        tau = h.tau_c * (1 - frac)
        wave = T.predicted_cycle(tau, *CASES[0])
        errs.append(abs(wave.delta**2 / (tau - h.tau_c) / h.ddelta2_dtau - 1))
        z2 = m2 * wave.delta**2 / 2
        period0 = 2 * math.pi / h.omega
        perrs.append(abs(wave.period / (period0 * (1 + h.T2 * z2)) - 1))
    assert errs[0] < 1e-2 and errs[1] < 0.2 * errs[0]
    assert perrs[0] < 1e-4 and perrs[1] < 0.2 * perrs[0]
    # no cycle on the unstable side
    assert T.predicted_cycle(h.tau_c * 1.01, *CASES[0]) is None
    # every crossing of every case is subcritical
    for case in CASES:
        for branch in BRANCHES:
            for c in T.crossings(*case, branch, tau_max=6.0):
                assert T.hopf(*case, branch, crossing=c).c1_real > 0


def test_rotating_wave_is_an_exact_solution():
    """History on the predicted cone: the simulated solution stays on it, with its period."""
    gamma, lam, Bm, m = CASES[0]
    ts = float(T.tau_star(gamma, lam, Bm, m))
    tau = 0.995 * ts
    wave = T.predicted_cycle(tau, gamma, lam, Bm, m)
    b = unit_frame(B_DIR)[0]
    Bv = Bm * b

    def hist(s):
        return T.rotating_wave_state(np.array([s]), wave, Bv, m, -1)[0]

    t = np.linspace(0, 3 * wave.period, 301)
    _, M = solve_model(LL, np.array([gamma, lam, *Bv]), hist, tau, t[-1], t_eval=t,
                       rtol=1e-12, atol=1e-13)
    exact = T.rotating_wave_state(t, wave, Bv, m, -1)
    assert np.max(np.linalg.norm(M - exact, axis=1)) < 1e-6 * m
    # cos theta on the cone = cos^2 delta (the singular observable stays positive)
    Md = T.rotating_wave_state(t - tau, wave, Bv, m, -1)
    p = np.array([gamma, lam, *Bv])
    d = LL.prepare(tuple(Md.T), tuple(p))
    np.testing.assert_allclose(LL.singular(tuple(M.T), d, tuple(p)), wave.cos_theta, rtol=1e-6)


def test_subcritical_cycle_separates_basins():
    """Below tau* the unstable cone of angle delta(tau) is the threshold: a slightly narrower
    precession decays to the equilibrium, a slightly wider one moves away, here until the
    singularity cos theta = 0 (simulation)."""
    gamma, lam, Bm, m = CASES[0]
    ts = float(T.tau_star(gamma, lam, Bm, m))
    tau = 0.95 * ts
    wave = T.predicted_cycle(tau, gamma, lam, Bm, m)
    b = unit_frame(B_DIR)[0]
    Bv = Bm * b
    runs = []
    for f in (0.9, 1.1):
        w2 = wave._replace(delta=f * wave.delta)

        def hist(s, w2=w2):
            return T.rotating_wave_state(np.array([s]), w2, Bv, m, -1)[0]

        t, M, stop = solve_model(LL, np.array([gamma, lam, *Bv]), hist, tau, 30.0,
                                 t_eval=np.linspace(0, 30, 61), return_stop=True)
        runs.append((_angle_to(M, -b), stop))
    (narrow, stop_n), (wide, stop_w) = runs
    assert np.isnan(stop_n) and narrow[-1] < 0.7 * wave.delta
    assert np.all(np.diff(narrow) < 0)
    ok = ~np.isnan(wide)
    assert np.all(np.diff(wide[ok]) > 0) and wide[ok][-1] > 1.05 * wave.delta
    assert np.isfinite(stop_w)  # reached M perpendicular to M~


def _trilinear(F, u, v, w):
    """C(u, v, w) of a real homogeneous cubic F(x) = C(x, x, x) / 6 (inclusion-exclusion)."""
    return F(u + v + w) - F(u + v) - F(u + w) - F(v + w) + F(u) + F(v) + F(w)


def _complex_trilinear(F, u, v, w):
    """The complex-trilinear extension of the real form, from real evaluations only."""
    parts = [(u.real, 1), (u.imag, 1j)]
    out = 0j
    for a, ca in parts:
        for b, cb in ((v.real, 1), (v.imag, 1j)):
            for c, cc in ((w.real, 1), (w.imag, 1j)):
                out = out + ca * cb * cc * _trilinear(F, a, b, c)
    return out


@pytest.mark.parametrize("case", CASES)
def test_hopf_normal_form_from_the_seam(case):
    """Re C1 and T2 from a normal-form computation on the seam's right-hand side (cubic terms
    of the reduced field by Richardson extrapolation, the DDE Hopf formula with no quadratic
    terms), against the closed forms from the exact rotating-wave branch."""
    gamma, lam, Bm, m = case
    branch = float(T.stable_branch_at_zero(lam))
    b, u, v = unit_frame(B_DIR)
    p = np.array([gamma, lam, *(Bm * b)])
    E = np.stack([u, v], axis=1)

    def embed(x):
        return E @ x + branch * np.sqrt(m * m - x @ x) * b

    def reduced(x4):
        M, Md = embed(x4[:2]), embed(x4[2:])
        return E.T @ LL.rhs(M, Md, p)

    A0, A1 = T.tangent_matrices(gamma, lam, Bm, m, branch)
    L = np.concatenate([A0, A1], axis=1)

    def F3(x4):
        def g(h):
            return (reduced(h * x4) - h * (L @ x4)) / h**3
        return (4 * g(0.005) - g(0.01)) / 3

    h = T.hopf(gamma, lam, Bm, m)
    w, tau = h.omega, h.tau_c
    lamc = 1j * w
    Ee = np.exp(-lamc * tau)
    Delta = lamc * np.eye(2) - A0 - A1 * Ee
    dDelta = np.eye(2) + tau * A1 * Ee
    q = np.linalg.svd(Delta)[2][-1].conj()
    q = q / np.linalg.norm(q)
    pv = np.linalg.svd(Delta)[0][:, -1]
    pv = pv / np.conj(np.vdot(pv, dDelta @ q))
    phi = np.concatenate([q, q * Ee])
    c1 = 0.5 * np.vdot(pv, _complex_trilinear(F3, phi, phi, phi.conj()))
    dl = -np.vdot(pv, lamc * (A1 * Ee) @ q)
    assert dl == pytest.approx(h.dlambda_dtau, rel=1e-10)
    assert c1.real == pytest.approx(h.c1_real, rel=1e-5)
    mu2 = -c1.real / dl.real
    assert mu2 == pytest.approx(h.mu2, rel=1e-5)
    T2 = -(c1.imag + mu2 * dl.imag) / w
    assert T2 == pytest.approx(h.T2, rel=1e-4, abs=1e-8)
