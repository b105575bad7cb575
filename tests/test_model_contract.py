"""The model contract, checked for every registered model x every implementation.

Implementations: the lane kernels, the scalar kernels and an independent route (scipy's DOP853
by the method of steps on the model's own right-hand side, :func:`method_of_steps.solve_model`;
no scheme code shared with the kernels). Every model in ``delaymap.models.MODELS`` must have a
case here (a test fails for a model without one), as diffrax tests every solver.

Each case: a members table with a member stable at its delay (its exact spectral abscissa
from the model's theory, for the exponent check) and members past the first loss of stability.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from delaymap import integrate_ensemble
from delaymap.classify import ABSCISSAE
from delaymap.members import make_members, make_model_members
from delaymap.method_of_steps import solve_model
from delaymap.models import MODELS
from delaymap.registry import declared, resolve
from delaymap.result import key_to_angle
from delaymap.stepcontrol import MAX_STEPS, RK4_REAL_LIMIT, SAFETY, model_step_bound
from delaymap.theory import spectral_abscissa as rigid_body_abscissa


def _rigid_body():
    rows = pd.DataFrame(dict(tau=[0.0, 0.6, 1.5, 2.5], alpha=0.1, m=1.5, I1=2.0, I2=1.2, I3=0.7,
                             eps=0.05, psi=0.3))
    r0 = rows.iloc[1]
    lam = float(rigid_body_abscissa(r0.tau, r0.alpha, r0.m, r0.I1, r0.I2, r0.I3))
    return rows, 1, lam


# Every other model's case lives in its package (declared as CONTRACT, found by the registry).
CASES = {"rigid_body": _rigid_body,
         **{name: resolve(ref) for name, ref in declared("CONTRACT").items()}}
T = 20.0


def _kernel_params(model, rows):
    """The model's kernel parameters of a members table (the rigid body's from its Members)."""
    return model.kernel_params(make_members(rows) if model.name == "rigid_body" else rows)


def test_every_model_has_a_case():
    assert set(CASES) == set(MODELS)


@pytest.fixture(scope="module", params=sorted(MODELS))
def runs(request):
    """Per model: its case and the lane and scalar runs (with exponents) of its members."""
    model = MODELS[request.param]
    rows, stable, lam = CASES[request.param]()
    out = {layout: integrate_ensemble(rows, T=T, h=0.01, model=model, layout=layout,
                                      lyapunov=True, step_control=False)
           for layout in ("lanes", "scalar")}
    return model, rows, stable, lam, out


def test_layouts_give_the_same_bits(runs):
    _, _, _, _, out = runs
    a, b = out["lanes"], out["scalar"]
    for name in ("final_state", "window_angle", "crossings", "lyapunov", "last_window_mean"):
        assert np.array_equal(getattr(a, name), getattr(b, name), equal_nan=True), name


def test_kernels_match_the_independent_route(runs):
    model, rows, _, _, out = runs
    params = _kernel_params(model, rows)
    geo = model.geometry
    y0 = geo.initial_state(rows.m.to_numpy(), rows.eps.to_numpy(), rows.psi.to_numpy())
    for i in range(len(rows)):
        _, ref = solve_model(model, params[i], y0[i], float(rows.tau[i]), T, t_eval=[T])
        for layout in ("lanes", "scalar"):
            err = np.abs(out[layout].final_state[i] - ref[-1]).max()
            # RK4 at h = 0.01 over 20 time units: global error ~1e-9 on these members.
            assert err < 1e-7, (model.name, layout, i, err)


def test_invariant_is_kept(runs):
    _, _, _, _, out = runs
    for res in out.values():
        ok = res.status == 0
        assert ok.all()
        assert res.norm_drift.max() < 1e-9  # RK4 does not conserve it exactly; far below h^4


def test_exponent_of_a_stable_member_is_its_spectral_abscissa(runs):
    model, rows, stable, lam, _ = runs
    assert lam < 0
    res = integrate_ensemble(rows.iloc[[stable]], T=120.0, h=0.01, model=model, lyapunov=True,
                             step_control=False)
    got = res.lyapunov[0, 0]
    # Over the late half of [0, 120] the next mode's transient has died out (the slope is the
    # slowest decay rate to < 1%; at T = 20 it is off by 5%).
    assert got == pytest.approx(lam, rel=0.01), model.name


def test_step_bound_keeps_rk4_well_inside_its_region_at_the_equilibrium():
    """Contract rule 12: every model has a step bound, and at its members' largest steps h_i
    every root of the linearisation at the equilibrium without delay (the eigenvalues of
    J0 + J1 there) has h_i |lambda| <= SAFETY * 2.785, half RK4's real stability limit."""
    assert set(MAX_STEPS) == set(MODELS)
    for name, model in MODELS.items():
        rows, _, _ = CASES[name]()
        members = make_members(rows) if name == "rigid_body" else make_model_members(rows)
        bound = model_step_bound(model, members, h=1.0)
        y = model.geometry.initial_state(members.m, np.zeros(len(rows)), np.zeros(len(rows)))
        J0, J1 = model.jacobians(y, y, _kernel_params(model, rows))
        fastest = np.abs(np.linalg.eigvals(J0 + J1)).max(axis=1)
        assert (fastest > 0).all() and (bound * fastest <= SAFETY * RK4_REAL_LIMIT).all(), name


def test_abscissa_hook_is_the_exact_abscissa_of_the_case():
    """Contract rule 13: every model gives its members' spectral abscissae, which simulate's
    window count reads; at the case's stable member it is the case's exact abscissa."""
    assert set(ABSCISSAE) == set(MODELS)
    for name in MODELS:
        rows, stable, lam = CASES[name]()
        members = make_members(rows) if name == "rigid_body" else make_model_members(rows)
        s = np.asarray(resolve(ABSCISSAE[name])(members))
        assert s.shape == (len(rows),) and np.isfinite(s).all(), name
        assert s[stable] == pytest.approx(lam, rel=1e-9), name
        assert s[-1] > 0, name  # the case's last member is past the first loss of stability


def test_tangent_is_the_jacobian_of_the_right_hand_side():
    rng = np.random.default_rng(5)
    for name, model in MODELS.items():
        rows, _, _ = CASES[name]()
        p = _kernel_params(model, rows)[1]
        n = model.geometry.dim
        y, yd, u, ud = rng.normal(size=(4, n))
        J0, J1 = model.jacobians(y[None], yd[None], p[None])
        step = 1e-6
        fd0 = (model.rhs(y + step * u, yd, p) - model.rhs(y - step * u, yd, p)) / (2 * step)
        fd1 = (model.rhs(y, yd + step * ud, p) - model.rhs(y, yd - step * ud, p)) / (2 * step)
        assert np.allclose(J0[0] @ u, fd0, atol=1e-7), name
        assert np.allclose(J1[0] @ ud, fd1, atol=1e-7), name


def test_tangential_removes_the_invariants_normals():
    rng = np.random.default_rng(6)
    for name, model in MODELS.items():
        geo = model.geometry
        y, u, f, l = (tuple(v) for v in rng.normal(size=(4, geo.dim)))
        ut = np.array(geo.tangential(y, u))
        assert np.allclose(geo.tangential(y, tuple(ut)), ut, atol=1e-12), name  # a projection
        step = 1e-6  # the invariant is stationary along the projected direction
        yp, ym = np.array(y) + step * ut, np.array(y) - step * ut
        d = (geo.invariant(tuple(yp)) - geo.invariant(tuple(ym))) / (2 * step)
        assert abs(d) < 1e-8, name
        up, lp = geo.tangential_pair(y, f, u, l)
        assert np.allclose(up, ut, atol=1e-14), name
        # the derivative loses the normals' image of f, with u's coefficients: linear in f
        # (zero for f = 0), so the pair stays a solution and its derivative
        _, l0 = geo.tangential_pair(y, (0.0,) * geo.dim, u, l)
        assert np.allclose(l0, l, atol=1e-14), name
        _, l2 = geo.tangential_pair(y, tuple(2 * np.array(f)), u, l)
        assert np.allclose(np.array(l) - l2, 2 * (np.array(l) - lp), atol=1e-12), name


def test_deviation_key_measures_the_initial_tilt():
    for name, model in MODELS.items():
        geo = model.geometry
        eps = np.array([0.0, 0.05, 0.7, 2.0, math.pi - 0.1])
        y = geo.initial_state(np.full(5, 1.3), eps, np.full(5, 0.4))
        key = np.asarray(geo.deviation_key(tuple(y.T), 2.0, 0.0))
        assert np.allclose(key_to_angle(key), eps, atol=1e-7), name
        q = geo.invariant(tuple(y.T)) / geo.reference(np.full(5, 1.3))
        assert np.allclose(q, 1.0, atol=1e-14), name
