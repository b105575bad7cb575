"""Step control against stiffness (issue 12, item 4): the RK4 stability bound on each step."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from conftest import PAPER_INERTIA

from delaymap import integrate_ensemble, make_members
from delaymap.plan import plan_steps
from delaymap.stepcontrol import RK4_REAL_LIMIT, fastest_rate, stability_step_bound
from delaymap.theory import rightmost_roots, spectral_abscissa

STIFF = dict(tau=0.0, alpha=1.5, m=4.0, inertia=(0.3, 0.1, 0.05))


def test_bound_covers_the_fastest_root_and_is_inside_rk4_region():
    """rho >= |lambda| for both roots at tau = 0 and every root with Re lambda >= 0 at tau > 0
    (the module's bound), so h_bound |lambda| < 2.785 for those."""
    cases = [(0.0, 1.5, 4.0, (0.3, 0.1, 0.05)), (0.0, 0.8, 2.5, (2.0, 1.5, 1.2)),
             (1.5, 0.3, 1.5, PAPER_INERTIA), (0.01, 1.5, 4.0, (0.3, 0.1, 0.05)),
             (0.9, 0.4, 1.1, (1.3, 0.9, 0.2))]
    checked = 0
    for tau, alpha, m, inertia in cases:
        mem = make_members(tau=tau, alpha=alpha, m=m, inertia=inertia)
        roots = rightmost_roots(tau, alpha, m, inertia, k=6)
        keep = np.isfinite(roots) & ((roots.real >= 0) | (tau == 0))
        if not keep.any():
            continue
        lam = np.abs(roots[keep])
        rho = fastest_rate(mem)[0]
        assert lam.max() <= rho
        assert stability_step_bound(mem)[0] * lam.max() < RK4_REAL_LIMIT
        checked += 1
    assert checked == len(cases)  # every case has roots of the kind the bound covers


def test_unbounded_members_keep_their_step_bit_for_bit():
    tau = np.array([0.0, 0.005, 0.3, 0.73, 2.0])
    free = plan_steps(tau, 50.0, 0.01)
    bound = plan_steps(tau, 50.0, 0.01, max_step=np.array([0.5, 0.01, 1.0, np.inf, 0.02]))
    for name in ("h", "delay_steps", "steps", "last", "buffer_rows", "offset"):
        assert np.array_equal(getattr(free, name), getattr(bound, name)), name
    assert not bound.step_limited.any()
    mem = make_members(tau=[0.0, 0.8], alpha=0.3, m=1.5, inertia=PAPER_INERTIA)
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)  # no step-control warning for these
        on = integrate_ensemble(mem, T=5.0, h=0.01)
    off = integrate_ensemble(mem, T=5.0, h=0.01, step_control=False)
    assert np.array_equal(on.final_state, off.final_state)
    assert np.array_equal(on.plan.h, off.plan.h) and not on.step_limited.any()


def test_bounded_step_is_aligned_and_flagged():
    tau = np.array([0.0, 0.2, 0.2])
    plan = plan_steps(tau, 10.0, 0.01, max_step=np.array([0.003, 0.003, 1.0]))
    assert plan.h[0] == 0.003 and plan.h[1] <= 0.003
    assert plan.delay_steps[1] * plan.h[1] == pytest.approx(0.2, rel=1e-14)
    assert plan.h[2] == plan_steps(tau[2:], 10.0, 0.01).h[0]
    assert list(plan.step_limited) == [True, True, False]


def test_stiff_member_converges_at_default_h_with_the_bound():
    mem = make_members(eps=0.05, **STIFF)
    s = float(spectral_abscissa(STIFF["tau"], STIFF["alpha"], STIFF["m"], *STIFF["inertia"]))
    off = integrate_ensemble(mem, T=50.0, h=0.01, step_control=False)
    assert off.status_name[0] != "ok"  # without the bound RK4 is unstable at h = 0.01
    with pytest.warns(UserWarning, match=r"1 member\(s\) had their step shrunk.*alpha = 1.5"):
        res = integrate_ensemble(mem, T=50.0, h=0.01, n_windows=4000)
    assert res.status_name[0] == "ok" and res.step_limited[0]
    assert res.features_frame()["step_limited"].iloc[0]
    from delaymap.classify import classify

    c = classify(res).iloc[0]
    assert c.label == "converging"
    assert c.growth_rate == pytest.approx(s, rel=0.02)


def test_default_survey_members_need_no_bound():
    from delaymap.spec import load_spec

    spec = load_spec()
    mem = make_members(spec.members())
    assert (stability_step_bound(mem) > spec.h).all()


def test_stiff_grid_runs_as_a_survey_with_its_step_shrunk(tmp_path):
    """The issue's stiff member as a survey: accepted (the step control can resolve it), the
    steps are shrunk, and the labels follow the exact theory (tau* = 0.0039 for this body:
    tau = 0 converges, tau = 0.05 is unstable)."""
    from delaymap.spec import spec_from_dict
    from delaymap.store import load_survey
    from delaymap.survey import run_survey

    spec = spec_from_dict({"grid": {"tau": [0.0, 0.05], "alpha": [1.5], "m": [4.0],
                                    "inertia": [0.3, 0.1, 0.05]},
                           "integration": {"T": 5.0, "h": 0.01}})
    run_survey(spec, tmp_path / "s", progress=False, report=False)
    rows = load_survey(tmp_path / "s")
    assert rows["step_limited"].all() and (rows["h_member"] < 0.01).all()
    assert (rows["status"] == "ok").all()
    exact = spectral_abscissa(rows["tau"].to_numpy(), 1.5, 4.0, 0.3, 0.1, 0.05)
    expected = np.where(exact < 0, "converging", "divergent")
    assert list(rows["label"]) == list(expected) == ["converging", "divergent"]
