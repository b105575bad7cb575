"""The heavy top with delayed dissipation (delaymap.models.heavy_top): the derivation's claims
(reduction to (6.6), conserved Casimirs, the energy law without delay), and its linear theory
about the sleeping top by two routes (the characteristic equation; collocation of the
generator from the model's own Jacobians), checked by a third (the nonlinear equations
integrated by a plain numpy RK4)."""

from __future__ import annotations

import numpy as np
import pytest

from delaymap.models import RIGID_BODY
from delaymap.models.heavy_top import equations as eq
from delaymap.models.heavy_top import reference as ref
from delaymap.models.heavy_top import theory as th

# (alpha, inertia, m, c): oblate Lagrange tops upright and hanging, an asymmetric top.
STABLE_AT_ZERO = [
    (0.1, (0.5, 0.5, 0.8), 3.0, 1.0),
    (0.2, (0.5, 0.5, 0.8), 2.0, -1.0),
    (0.1, (0.5, 0.45, 0.8), 3.0, 1.0),
    (0.3, (0.7, 0.6, 1.0), 2.5, 0.4),
]
rng = np.random.default_rng(20261220)


def _random(n=200):
    y, yd = rng.normal(size=(n, 6)), rng.normal(size=(n, 6))
    p = eq.params(rng.uniform(0.05, 1.0, n), rng.uniform(0.3, 1.2, (n, 3)), rng.normal(size=n))
    return y, yd, p


def test_reduces_to_the_rigid_body_when_gamma_drops_out():
    y, yd, p = _random()
    y[:, 3:] = yd[:, 3:] = 0.0
    f = eq.rhs(y, yd, p)
    rigid = RIGID_BODY.rhs(y[:, :3], yd[:, :3], p[:, :4])   # (alpha, 1/I1, 1/I2, 1/I3)
    np.testing.assert_allclose(f[:, :3], rigid, rtol=0, atol=1e-13)
    assert np.all(f[:, 3:] == 0)


def test_casimirs_are_conserved_by_the_vector_field():
    """d|Gamma|^2/dt = 2 Gamma.Gamma' and d(M.Gamma)/dt = M'.Gamma + M.Gamma' vanish to rounding
    for any state and any delayed state (the motion stays on its coadjoint orbit)."""
    y, yd, p = _random()
    f = eq.rhs(y, yd, p)
    M, G, dM, dG = y[:, :3], y[:, 3:], f[:, :3], f[:, 3:]
    scale = np.abs(f).max(axis=1) * np.abs(y).max(axis=1)
    assert np.all(np.abs(2 * np.sum(G * dG, axis=1)) <= 1e-14 * scale)
    assert np.all(np.abs(np.sum(dM * G, axis=1) + np.sum(M * dG, axis=1)) <= 1e-14 * scale)


def test_energy_decreases_without_delay_as_in_2_7():
    y, _, p = _random()
    f = eq.rhs(y, y, p)
    _, inv_i, c = eq.split(p)
    dh = np.sum(y[:, :3] * inv_i * f[:, :3], axis=1) + c * f[:, 5]   # grad h . f
    np.testing.assert_allclose(dh, eq.energy_rate_without_delay(y, p), rtol=1e-12, atol=1e-13)
    assert np.all(dh <= 0)
    # along a large nonlinear motion: h falls at every sample, the Casimirs stay put
    p1 = eq.params(0.2, np.array([0.5, 0.45, 0.8]), 1.0)
    run = ref.integrate(ref.tilted(2.0, 0.8), p1, 0.0, T=30.0, h_max=0.005, stride=20)
    h = eq.energy(run.y, p1)
    assert np.all(np.diff(h) < 0) and h[-1] < h[0] - 0.1
    cas = eq.casimirs(run.y)
    assert np.abs(cas - cas[0]).max() < 1e-10


@pytest.mark.parametrize("alpha, inertia, m, c", STABLE_AT_ZERO)
def test_closed_form_linearisation_is_the_models_jacobian(alpha, inertia, m, c):
    L0, L1 = th.transverse_matrices(alpha, inertia, m, c)
    J0, J1 = th.model_transverse_matrices(alpha, inertia, m, c)
    np.testing.assert_allclose(J0, L0, atol=1e-9)
    np.testing.assert_allclose(J1, L1, atol=1e-9)
    # the axial pair (dM3, dGamma3) is decoupled and neutral
    p = eq.params(alpha, np.array(inertia), c)
    F0, F1 = eq.jacobians(eq.sleeping_top(m), eq.sleeping_top(m), p)
    axial = [2, 5]
    for F in (F0, F1):
        assert np.abs(F[np.ix_(axial, th.TRANSVERSE)]).max() < 1e-9
        assert np.abs(F[np.ix_(th.TRANSVERSE, axial)]).max() < 1e-9
        assert np.abs(F[np.ix_(axial, axial)]).max() < 1e-9


@pytest.mark.parametrize("c", [0.5, 1.0, -1.0])
def test_without_dissipation_the_sleeping_top_obeys_maxwell_klein(c):
    """alpha = 0, I1 = I2 = I: the upright top (c > 0) is spectrally stable iff m^2 > 4 c I;
    the hanging top (c < 0) always."""
    inertia = (0.5, 0.5, 0.8)
    threshold = np.sqrt(4 * c * inertia[0]) if c > 0 else 0.0
    for m in (threshold * 0.97, threshold * 1.03, 2.0):
        if m == 0:
            continue
        L0, L1 = th.transverse_matrices(0.0, inertia, m, c)
        real = np.abs(np.linalg.eigvals(L0 + L1).real).max()
        assert (real < 1e-9) == (c < 0 or m > threshold), (m, real)


def test_lagrange_scalar_characteristic_function_holds_the_spectrum():
    alpha, (I, _, I3), m, c = 0.1, (0.5, 0.5, 0.8), 3.0, 1.0
    for tau in (0.0, 0.3, 0.9):
        for lam in th.rightmost_roots(tau, alpha, (I, I, I3), m, c, k=6):
            plus = th.lagrange_characteristic(lam, tau, alpha, I, I3, m, c)
            minus = th.lagrange_characteristic(np.conj(lam), tau, alpha, I, I3, m, c)
            assert min(abs(plus), abs(minus)) < 1e-8 * (1 + abs(lam)) ** 2, (tau, lam)


@pytest.mark.parametrize("alpha, inertia, m, c", STABLE_AT_ZERO)
def test_first_loss_of_stability_by_both_routes(alpha, inertia, m, c):
    tau_star = th.tau_star(alpha, inertia, m, c, tau_max=5.0)
    assert np.isfinite(tau_star)
    assert abs(th.spectral_abscissa(tau_star, alpha, inertia, m, c)) < 1e-9
    assert th.spectral_abscissa(0.999 * tau_star, alpha, inertia, m, c) < 0
    assert th.spectral_abscissa(1.001 * tau_star, alpha, inertia, m, c) > 0
    # stable everywhere below it (collocation on a grid)
    for tau in np.linspace(0, tau_star, 12)[:-1]:
        assert th.spectral_abscissa(tau, alpha, inertia, m, c) < 0


@pytest.mark.parametrize("alpha, inertia, m, c", STABLE_AT_ZERO + [(0.1, (1, 1, 0.5), 3, 1)])
def test_crossings_directions_and_counts_agree_with_collocation(alpha, inertia, m, c):
    xs = th.crossings(alpha, inertia, m, c, tau_max=3.0)
    assert xs
    count = th.unstable_count_at_zero(alpha, inertia, m, c)
    edges = [0.0] + [x.tau for x in xs] + [3.0]
    for k, x in enumerate(xs):
        # the root pair is on the imaginary axis there, and moves the stated way
        roots = th.rightmost_roots(x.tau, alpha, inertia, m, c, k=40)
        assert np.abs(roots - 1j * x.w).min() < 1e-8
        d = 1e-4 * x.tau
        after = th.rightmost_roots(x.tau + d, alpha, inertia, m, c, k=40)
        before = th.rightmost_roots(x.tau - d, alpha, inertia, m, c, k=40)
        moved = (after[np.argmin(np.abs(after - 1j * x.w))].real
                 - before[np.argmin(np.abs(before - 1j * x.w))].real)
        assert np.sign(moved) == x.direction
        # the unstable count between this crossing and the last matches route 1's count
        mid = 0.5 * (edges[k] + edges[k + 1])
        if edges[k + 1] - edges[k] > 1e-3:
            roots = th.rightmost_roots(mid, alpha, inertia, m, c, k=60)
            assert int(np.sum(roots.real > 1e-10)) == count, (mid, count)
        count += 2 * x.direction


def test_collocation_is_converged():
    for tau in (0.2, 1.0, 2.5):
        a = th.rightmost_roots(tau, 0.1, (0.5, 0.45, 0.8), 3.0, 1.0, k=4)
        b = th.rightmost_roots(tau, 0.1, (0.5, 0.45, 0.8), 3.0, 1.0,
                               n_nodes=2 * max(th.NODE_MIN, int(np.ceil(th.NODE_MIN + 40 * tau))),
                               k=4)
        np.testing.assert_allclose(np.sort_complex(a), np.sort_complex(b), atol=1e-10)


@pytest.mark.parametrize("offset", [-0.15, 0.1])
def test_the_nonlinear_equations_grow_or_decay_at_the_theory_rate(offset):
    """A third route: the full equations, integrated from a 1e-6 rad tilt, grow (decay) at the
    spectral abscissa on either side of the first loss of stability (T = 120: the next root
    pair, 0.13 to the left, has faded by the last two thirds of the run)."""
    alpha, inertia, m, c = 0.3, (0.7, 0.6, 1.0), 2.5, 0.4
    tau = th.tau_star(alpha, inertia, m, c, 5.0) * (1 + offset)
    s = th.spectral_abscissa(tau, alpha, inertia, m, c)
    run = ref.integrate(ref.tilted(m, 1e-6), eq.params(alpha, np.array(inertia), c), tau,
                        T=120.0, h_max=0.01, stride=1)
    dev = np.linalg.norm(run.y[:, th.TRANSVERSE], axis=1)
    windows = np.array_split(np.arange(len(dev) // 3, len(dev)), 12)
    t = np.array([run.t[w].mean() for w in windows])
    log_max = np.array([np.log(dev[w].max()) for w in windows])
    rate = np.polyfit(t, log_max, 1)[0]
    assert abs(rate - s) < 0.01 * abs(s) + 2e-4, (rate, s)


def test_reference_integrator_is_fourth_order():
    p = eq.params(0.3, np.array([0.7, 0.6, 1.0]), 0.4)
    ends = [ref.integrate(ref.tilted(2.5, 0.3), p, 0.5, T=10.0, h_max=h, stride=10**9).y[-1]
            for h in (0.02, 0.01, 0.005)]
    ratio = np.linalg.norm(ends[0] - ends[1]) / np.linalg.norm(ends[1] - ends[2])
    assert 12 < ratio < 20, ratio


def test_which_tops_are_stable_without_delay():
    """The README's examples: an oblate top upright and hanging is stable at tau = 0 (and has
    a first loss of stability), a slow upright one (m^2 < 4 c I1) falls, the prolate example
    is unstable."""
    for c in (1.0, -1.0):
        assert th.unstable_count_at_zero(0.1, (0.5, 0.5, 0.8), 3.0, c) == 0
        assert np.isfinite(th.tau_star(0.1, (0.5, 0.5, 0.8), 3.0, c, tau_max=5.0))
    slow = 0.9 * np.sqrt(4 * 1.0 * 0.5)
    assert th.unstable_count_at_zero(0.1, (0.5, 0.5, 0.8), slow, 1.0) > 0
    assert th.unstable_count_at_zero(0.1, (1.0, 1.0, 0.5), 3.0, 1.0) > 0
