"""The regularised Landau-Lifshitz equation (NOT the paper's (2.4)): its linear map is (2.4)'s,
its precession cones by hand (route 1) and by simulation (route 2, scipy DOP853), the kernels
settling on the predicted cone, and the two models agreeing where cos theta stays near 1."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from delaymap import integrate_ensemble
from delaymap.method_of_steps import solve_model
from delaymap.models import MODELS
from delaymap.models.landau_lifshitz import theory as ll
from delaymap.models.landau_lifshitz.model import LANDAU_LIFSHITZ, initial_state
from delaymap.models.ll_regularised import model as model_module
from delaymap.models.ll_regularised import theory
from delaymap.models.ll_regularised.model import LL_REGULARISED

NAME = "landau_lifshitz_regularised"
# (tau, gamma, lambda, |B|, m, branch), all past the first Hopf point tau* of the branch stable
# at tau = 0 (or, branch = -sign(lambda)'s mirror, the branch unstable at tau = 0).
PAST_HOPF = [
    (1.2, 1.0, 0.4, 1.0, 1.0, -1),  # the issue's case
    (1.2, 1.0, 0.4, 1.0, 1.0, 1),   # the same field, B along +e1: the same cone seen from -B
    (0.7, 1.0, 0.3, 2.0, 1.5, -1),
    (1.0, -0.8, -0.5, 1.5, 1.2, 1),
    (3.0, 0.3, 0.6, 1.0, 1.0, -1),
    (4.0, 1.0, 0.3, 1.0, 1.0, -1),  # past the second crossing: the cone has k = 1
]
# parameter sets for the linear map: (gamma, lambda, |B|, m)
LINEAR = [(1.0, 0.4, 1.0, 1.0), (1.0, 0.3, 2.0, 1.5), (-0.8, -0.5, 1.5, 1.2)]


def _rows(sets, eps=0.05, psi=0.3):
    return pd.DataFrame([dict(tau=s[0], gamma=s[1], **{"lambda": s[2]}, B=s[3], m=s[4],
                              branch=float(s[5]), eps=eps, psi=psi) for s in sets])


def test_registered_and_not_the_paper_model():
    assert MODELS[NAME] is LL_REGULARISED
    assert LL_REGULARISED.singular is None
    assert "NOT the seed paper's equation (2.4)" in " ".join(model_module.__doc__.split())


@pytest.mark.parametrize("branch", [-1, 1])
@pytest.mark.parametrize("pars", LINEAR)
def test_jacobians_coincide_with_the_paper_models_at_the_equilibria(pars, branch):
    gamma, lam, B, m = pars
    p = theory.params(gamma, lam, B, branch)[None]
    eq = np.array([[m, 0.0, 0.0]])
    for y in (eq, -eq):  # both equilibria of |M| = m
        Jr = LL_REGULARISED.jacobians(y, y, p)
        Jp = LANDAU_LIFSHITZ.jacobians(y, y, p)
        for a, b in zip(Jr, Jp, strict=True):
            assert np.allclose(a, b, rtol=0, atol=1e-14)
    # ... and only there (the test can tell them apart): off the equilibrium they differ
    y, yd = np.array([[0.6 * m, 0.8 * m, 0.0]]), np.array([[0.8 * m, 0.0, 0.6 * m]])
    assert not np.allclose(LL_REGULARISED.jacobians(y, yd, p)[0],
                           LANDAU_LIFSHITZ.jacobians(y, yd, p)[0], atol=1e-3)


@pytest.mark.parametrize("pars", LINEAR)
def test_spectral_abscissa_from_the_jacobians_is_the_papers(pars):
    """The rightmost root of the regularised model's own linearisation (its Jacobians at m e1
    on the tangent plane, roots by collocation + Newton) is (2.4)'s Re W0(...) / tau, on
    both sides of tau*."""
    gamma, lam, B, m = pars
    branch = -int(np.sign(lam))
    ts = float(ll.tau_star(gamma, lam, B, m, branch))
    p = theory.params(gamma, lam, B, branch)[None]
    eq = np.array([[m, 0.0, 0.0]])
    J0, J1 = LL_REGULARISED.jacobians(eq, eq, p)
    A0, A1 = J0[0][1:, 1:], J1[0][1:, 1:]  # the tangent plane at m e1: (e2, e3)
    signs = []
    for tau in (0.5 * ts, 0.9 * ts, 1.1 * ts, 2.0 * ts):
        got = theory.delay_roots(tau, A0, A1)[0].real
        want = float(ll.spectral_abscissa(tau, gamma, lam, B, m, branch))
        assert got == pytest.approx(want, abs=1e-9), tau
        signs.append(got < 0)
    assert signs == [True, True, False, False]


@pytest.mark.parametrize("s", PAST_HOPF)
def test_route_one_waves_solve_the_model_exactly(s):
    tau, gamma, lam, B, m, branch = s
    p = theory.params(gamma, lam, B, branch)
    waves = theory.cone_solutions(*s)
    assert waves
    t = np.linspace(0.0, 7.0, 11)

    def residual(a, w):
        M = m * np.stack([np.full_like(t, math.cos(a)), math.sin(a) * np.cos(w * t),
                          math.sin(a) * np.sin(w * t)], axis=1)
        Md = M @ theory.rotation(-w * tau).T  # M(t - tau): the cone rotated back by w tau
        return np.abs(LL_REGULARISED.rhs(M, Md, p) - w * np.cross([1.0, 0.0, 0.0], M)).max()

    for a, w, _ in waves:
        assert residual(a, w) < 1e-13
        # a slightly wider cone, or a slightly faster one, is no solution
        assert residual(a + 1e-3, w) > 1e-5
        assert residual(a, w * (1 + 1e-3)) > 1e-5


@pytest.mark.parametrize("s", PAST_HOPF)
def test_the_two_routes_agree(s):
    """Route 1 (closed form, stability from the co-rotating frame's characteristic roots) and
    route 2 (a long DOP853 run from near the equilibrium, the cone measured)."""
    tau, gamma, lam, B, m, branch = s
    assert tau > ll.tau_star(gamma, lam, B, m, -int(np.sign(lam)))
    wave = theory.predicted_cone(*s)
    assert wave is not None and wave.stable
    orbit = theory.settled_orbit(*s)
    assert orbit.spread < 1e-6  # it is a cone (route 2 assumes nothing of the form)
    assert abs(orbit.angle - wave.angle) < 1e-3
    assert orbit.period == pytest.approx(2 * math.pi / abs(wave.frequency), rel=1e-3)
    assert math.copysign(1.0, orbit.frequency) == math.copysign(1.0, wave.frequency)


def test_the_issues_cone_angle():
    """tau = 1.2, lambda = 0.4 (gamma = |B| = m = 1): 39.42 degrees from the equilibrium that is
    stable at tau = 0 (antiparallel, branch = -sign(lambda) = -1); with B along +e1 (branch +1)
    the same cone is 180 - 39.42 degrees from e1 (= B/|B|)."""
    wave = theory.predicted_cone(1.2, 1.0, 0.4, 1.0, 1.0)  # default branch -1
    assert math.degrees(wave.angle) == pytest.approx(39.42, abs=0.005)
    mirror = theory.predicted_cone(1.2, 1.0, 0.4, 1.0, 1.0, branch=1)
    assert math.degrees(mirror.angle) == pytest.approx(180 - 39.42, abs=0.005)
    assert mirror.frequency == pytest.approx(-wave.frequency)


def test_no_stable_wave_no_cone():
    """Where every rotating wave is unstable (route 1), route 2 settles on no cone."""
    s = (3.0, 1.0, 2.0, 1.0, 1.0, -1)
    waves = theory.rotating_waves(*s)
    assert len(waves) >= 2 and not any(w.stable for w in waves)
    assert theory.predicted_cone(*s) is None
    assert theory.settled_orbit(*s, T=200.0).spread > 0.1


def test_no_cone_before_the_first_hopf_point():
    gamma, lam, B, m = LINEAR[0]
    ts = float(ll.tau_star(gamma, lam, B, m))
    assert theory.rotating_waves(0.9 * ts, gamma, lam, B, m, -1) == []
    wave = theory.predicted_cone(1.01 * ts, gamma, lam, B, m)
    assert wave.stable and wave.angle < 0.3  # supercritical: a small cone just past tau*


def test_the_kernels_settle_on_the_predicted_cone():
    res = integrate_ensemble(_rows(PAST_HOPF), T=300.0, h=0.01, model=NAME)
    assert (res.status == 0).all()
    for i, s in enumerate(PAST_HOPF):
        wave = theory.predicted_cone(*s)
        got = res.window_angle[i, -1]  # the largest angle from e1 in the last window
        assert abs(math.degrees(got - wave.angle)) < 0.5, (s, math.degrees(got))
        m = s[4]
        cone = np.arccos(np.clip(res.final_state[i, 0] / m, -1, 1))
        assert abs(math.degrees(cone - wave.angle)) < 0.5


def test_the_kernels_linear_map_is_the_papers():
    """Members at 0.9 tau* converge (both models), members at 1.1 tau* do not: (2.4)'s map."""
    sets = []
    for gamma, lam, B, m in LINEAR:
        ts = float(ll.tau_star(gamma, lam, B, m))
        sets += [(f * ts, gamma, lam, B, m, -int(np.sign(lam))) for f in (0.9, 1.1)]
    rows = _rows(sets, eps=0.02)
    stable = [bool(ll.is_stable(*s)) for s in sets]
    assert stable == [True, False] * len(LINEAR)
    for name in (NAME, "landau_lifshitz"):
        res = integrate_ensemble(rows, T=80.0, h=0.01, model=name)
        last = res.window_angle[:, -1]
        converging = (res.status == 0) & (last < 0.5 * res.initial_angle)
        assert list(converging) == stable, name
    res = integrate_ensemble(rows, T=80.0, h=0.01, model=NAME, lyapunov=True)
    assert (res.status == 0).all()  # the regularised model is never singular


def test_the_models_agree_where_cos_theta_stays_near_one():
    """Over a short run from a small tilt eps the difference of the right-hand sides is
    O(lambda |B| eps^3) (cos theta = 1 - O(eps^2)): below 1e-10 for eps = 2e-4, scaling as
    eps^3; on a large excursion (cos theta far from 1) the two solutions differ at O(1)."""
    s = PAST_HOPF[0]
    T = 2.0
    diffs = {}
    for eps in (2e-4, 2e-3, 0.5):
        rows = _rows([s], eps=eps)
        a = integrate_ensemble(rows, T=T if eps < 0.1 else 10.0, h=0.01, model=NAME)
        b = integrate_ensemble(rows, T=T if eps < 0.1 else 10.0, h=0.01,
                               model="landau_lifshitz")
        assert (a.status == 0).all() and (b.status == 0).all()
        diffs[eps] = np.abs(a.final_state - b.final_state).max()
    assert diffs[2e-4] < 1e-10
    assert diffs[2e-3] / diffs[2e-4] == pytest.approx(1e3, rel=0.05)
    assert diffs[0.5] > 1e-2
    # cos theta along the two runs (regularised model, DOP853): near 1 for the small tilt only
    tau, gamma, lam, B, m, branch = s
    p = theory.params(gamma, lam, B, branch)
    for eps, T_run, near in ((2e-4, T, True), (0.5, 10.0, False)):
        y0 = initial_state(m, p[2:], eps, 0.3, branch)
        dt = tau / 120
        t = np.arange(0.0, T_run + dt / 2, dt)
        _, y = solve_model(LL_REGULARISED, p, y0, tau, T_run, t_eval=t)
        yd = np.concatenate([np.repeat(y0[None], 120, axis=0), y[:-120]])
        cos = np.einsum("ij,ij->i", y, yd) / (np.linalg.norm(y, axis=1)
                                              * np.linalg.norm(yd, axis=1))
        assert (1 - cos.min() < 1e-6) == near, (eps, cos.min())


def test_survey_of_the_variant_maps_its_cones_against_the_exact_ones(tmp_path):
    """A small survey through the registries: the spec is the Landau-Lifshitz one for another
    model (another hash), the report compares the settled cones with the closed form."""
    from delaymap.spec import spec_from_dict
    from delaymap.store import load_survey
    from delaymap.survey import run_survey

    grid = {"tau": [0.5, 1.2, 1.4, 1.6], "lambda": 0.4, "B": 1.0, "branch": -1}
    spec = spec_from_dict({"model": "landau_lifshitz_regularised", "grid": grid,
                           "integration": {"T": 200.0}})
    paper = spec_from_dict({"model": "landau_lifshitz", "grid": grid,
                            "integration": {"T": 200.0}})
    assert spec.model == "landau_lifshitz_regularised" and spec.hash() != paper.hash()
    run_survey(spec, tmp_path / "s", progress=False)
    frame = load_survey(tmp_path / "s")
    assert (frame["status"] == "ok").all()  # no singularity in the variant
    cones = pd.read_csv(tmp_path / "s" / "tables" / "cones.csv")
    assert len(cones) >= 2 and cones["error_deg"].max() < 0.05
    issue = cones[np.isclose(cones["tau"], 1.2)]  # the issue's case: 39.42 degrees
    assert np.degrees(issue["measured"]).round(2).tolist() == [39.42]
    assert "not the seed paper's equation" in (tmp_path / "s" / "report.md").read_text()
