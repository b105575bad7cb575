"""Hopf normal form at tau*: the cubic terms, normalisation invariance, and simulation."""

from __future__ import annotations

import numpy as np
import pytest

from delaymap import integrate_ensemble, make_members
from delaymap.theory import hopf_coefficients, predicted_cycle
from delaymap.theory._model import cubic_terms, rhs_sphere, tangent_matrices
from delaymap.theory.coefficients import characteristic_coefficients
from delaymap.theory.crossings import dlambda_dtau

I_PAPER = (0.8, 0.5, 0.4)


@pytest.mark.parametrize("alpha,m,inertia", [(0.3, 1.5, I_PAPER), (-0.7, 2.0, (1.0, 0.3, 0.6))])
def test_cubic_terms_are_the_third_order_part_of_the_sphere_field(alpha, m, inertia):
    rng = np.random.default_rng(1)
    x, xd = rng.normal(size=(5, 2)), rng.normal(size=(5, 2))
    A0, A1 = tangent_matrices(alpha, m, *inertia)
    F3 = np.stack(cubic_terms(x[:, 0], x[:, 1], xd[:, 0], xd[:, 1], alpha, m, inertia), -1)
    # f odd: (f(e x) - e L x) / e^3 = F3 + O(e^2); Richardson on e and e/2.
    def g(e):
        lin = e * (x @ A0.T + xd @ A1.T)
        return (rhs_sphere(e * x, e * xd, alpha, m, inertia) - lin) / e**3

    e = 1e-2
    rich = (4 * g(e / 2) - g(e)) / 3
    np.testing.assert_allclose(rich, F3, rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("m", [1.5, 1.8])
def test_signs_and_cycle_do_not_depend_on_normalisation(m):
    hu = hopf_coefficients(0.3, m, I_PAPER)
    hp = hopf_coefficients(0.3, m, I_PAPER, normalisation="paper")
    scale = hu.mu2 / hp.mu2
    assert scale > 0
    for name in ("mu2", "beta2", "T2"):
        assert np.sign(getattr(hu, name)) == np.sign(getattr(hp, name))
    assert hu.beta2 / hp.beta2 == pytest.approx(scale, rel=1e-10)  # all scale with |q|^2
    assert hu.T2 / hp.T2 == pytest.approx(scale, rel=1e-10)
    assert hu.direction == hp.direction and hu.cycle_stable == hp.cycle_stable
    a, b, _ = characteristic_coefficients(0.3, m, *I_PAPER)
    dl = dlambda_dtau(1j * hu.omega_star, hu.tau_star, a, b)
    assert abs(hu.dlambda_dtau - dl) < 1e-12 * abs(dl)
    pu = predicted_cycle(0.3, m, I_PAPER, hu.tau_star + 0.01, hopf=hu)
    pp = predicted_cycle(0.3, m, I_PAPER, hu.tau_star + 0.01, hopf=hp)
    for k in ("amplitude_omega2", "amplitude_omega3", "period"):
        assert pu[k] == pytest.approx(pp[k], rel=1e-12)
    # mu2 beta2 = -2 (Re C1)^2 / Re dlambda/dtau
    assert hu.mu2 * hu.beta2 == pytest.approx(-2 * hu.c1.real**2 / hu.dlambda_dtau.real)
    # no cycle on the other side of a supercritical point
    assert np.isnan(predicted_cycle(0.3, m, I_PAPER, hu.tau_star - 0.01, hopf=hu)["period"])


def test_hopf_requires_stable_equilibrium_at_zero():
    with pytest.raises(ValueError, match="alpha, m, inertia"):
        hopf_coefficients(-0.3, 1.5, I_PAPER)
    with pytest.raises(ValueError, match="normalisation"):
        hopf_coefficients(0.3, 1.5, I_PAPER, normalisation="bogus")
    # the crossing that ends the stability window of alpha < 0 can still be picked
    h = hopf_coefficients(-0.3, 1.5, I_PAPER, tau_hopf=2.2)
    assert h.dlambda_dtau.real > 0


# Simulation check. Offsets tau - tau* where the cycle settles within T (relaxation rate
# 2 Re(dlambda/dtau) (tau - tau*) >= 0.01) and the O((tau - tau*)^2) terms stay small.
OFFSETS = np.array([0.006, 0.008, 0.010, 0.013, 0.016, 0.020, 0.024, 0.028])
T_SIM = 600.0
# Agreement demanded (relative): slope of |Omega|^2 against tau - tau* at 0 (measured 0.07-0.14 %),
# period (measured <= 1e-4).
SLOPE_RTOL = 0.005
PERIOD_RTOL = 2e-4


@pytest.mark.slow
def test_hopf_prediction_against_simulation():
    cases = [(0.3, 1.5), (0.3, 1.8)]  # the paper's two examples
    hs = [hopf_coefficients(al, m, I_PAPER) for al, m in cases]
    assert all(h.direction == "supercritical" and h.cycle_stable for h in hs)
    tau, alpha, mm, eps, pred = [], [], [], [], []
    for (al, m), h in zip(cases, hs, strict=True):
        for d in OFFSETS:
            pc = predicted_cycle(al, m, I_PAPER, h.tau_star + d, hopf=h)
            tau.append(h.tau_star + d)
            alpha.append(al)
            mm.append(m)
            eps.append(np.arcsin(pc["amplitude_M2"] / m))  # start near the cycle
            pred.append(pc)
    mem = make_members(tau=np.array(tau), alpha=np.array(alpha), m=np.array(mm),
                       inertia=I_PAPER, eps=np.array(eps), psi=0.0)
    r = integrate_ensemble(mem, T=T_SIM, h=0.01, n_windows=30, n_crossings=8)
    amp = r.last_window_max_abs / np.array(I_PAPER[1:])
    period = np.nanmean(np.diff(r.crossings, axis=1), axis=1)
    n = len(OFFSETS)
    for j, h in enumerate(hs):
        sl = slice(j * n, (j + 1) * n)
        # settled: the last two windows agree
        wa = r.window_angle[sl]
        assert np.all(np.abs(wa[:, -1] - wa[:, -2]) < 1e-3 * wa[:, -1])
        X = np.stack([OFFSETS, OFFSETS**2], axis=1)  # amplitude^2 = s d + O(d^2), no constant
        for comp, key in ((0, "amplitude_omega2"), (1, "amplitude_omega3")):
            slope_sim = np.linalg.lstsq(X, amp[sl, comp] ** 2, rcond=None)[0][0]
            slope_pred = pred[j * n][key] ** 2 / OFFSETS[0]
            assert slope_sim == pytest.approx(slope_pred, rel=SLOPE_RTOL), (j, comp)
        per_pred = np.array([p["period"] for p in pred[sl]])
        np.testing.assert_allclose(period[sl], per_pred, rtol=PERIOD_RTOL)
        # The period shift itself is resolved: T2 matters at these offsets.
        assert np.all(np.abs(period[sl] - 2 * np.pi / h.omega_star)
                      > 10 * PERIOD_RTOL * per_pred)
