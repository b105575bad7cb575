"""The honest error gauge (issue 12, item 5): Richardson estimates against a tight reference."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from delaymap import integrate_ensemble, make_members
from delaymap.accuracy import error_estimate, survey_error_sample
from delaymap.reference import solve_method_of_steps

ISSUE = dict(tau=0.9, alpha=0.4, m=1.1, inertia=(1.3, 0.9, 0.2), eps=0.1, psi=1.0)


def _true_error(res, case, T):
    _, M = solve_method_of_steps(case["tau"], case["alpha"], case["m"], case["inertia"], T=T,
                                 eps=case["eps"], psi=case["psi"])
    return float(np.linalg.norm(res.final_state[0] - M[-1]))


@pytest.mark.parametrize("case,T", [
    (ISSUE, 50.0),
    (dict(tau=0.8, alpha=0.3, m=1.5, inertia=(0.8, 0.5, 0.4), eps=0.05, psi=0.0), 50.0),
    (dict(tau=0.37, alpha=0.6, m=2.0, inertia=(1.3, 0.9, 0.2), eps=0.3, psi=0.5), 30.0),
])
def test_estimate_within_factor_3_of_true_error_and_norm_drift_is_not(case, T):
    mem = make_members(**case)
    res = integrate_ensemble(mem, T=T, h=0.01, n_windows=2)
    est = error_estimate(mem, T=T, h=0.01, base=res)[0]
    true = _true_error(res, case, T)
    assert true > 1e-9  # a real error to estimate, above the reference's tolerance
    assert true / 3 < est < 3 * true
    if case is ISSUE:  # the issue's member: norm_drift understates the error by ~1e6
        assert res.norm_drift[0] < 1e-4 * true


def test_step_limited_member_is_rerun_at_its_own_half_step():
    case = dict(tau=0.0, alpha=1.5, m=4.0, inertia=(0.3, 0.1, 0.05), eps=0.05, psi=0.0)
    mem = make_members(**case)
    with pytest.warns(UserWarning, match="shrunk"):
        res = integrate_ensemble(mem, T=5.0, h=0.01, n_windows=2)
    assert res.step_limited[0]
    est = error_estimate(mem, T=5.0, h=0.01, base=res)[0]
    true = _true_error(res, case, 5.0)
    assert true / 3 < est < 3 * true


def test_chaotic_member_saturates_the_estimate():
    """Where the estimate stops being meaningful: the issue's member is chaotic; by T = 200 the
    runs at h and h / 2 have separated to the size of the sphere, the estimate is O(m) and no
    longer scales like h^4 (halving h changes it by far less than 16)."""
    T = 200.0
    mem = make_members(**ISSUE)
    e_h = error_estimate(mem, T=T, h=0.01)[0]
    e_h2 = error_estimate(mem, T=T, h=0.005)[0]
    assert e_h > 0.1 * ISSUE["m"]  # saturated: the state at T is not determined
    assert e_h / e_h2 < 4  # the h^4 law (ratio 16) is gone
    short = [error_estimate(mem, T=30.0, h=hh)[0] for hh in (0.01, 0.005)]
    assert short[0] / short[1] == pytest.approx(16, rel=0.3)  # asymptotic early on


def test_survey_sample_summary():
    tau = np.linspace(0.0, 1.0, 7)
    mem = make_members(tau=tau, alpha=0.3, m=1.5, inertia=(0.8, 0.5, 0.4), eps=0.05)
    table, summary = survey_error_sample(mem, T=20.0, h=0.01, sample=4, seed=1)
    assert len(table) == 4 and summary["n"] == 4
    assert summary["max"] == table["error_estimate"].max()
    assert summary["median"] == pytest.approx(np.median(table["error_estimate"]))
    direct = error_estimate(mem.take(table["member"].to_numpy()), T=20.0, h=0.01)
    np.testing.assert_allclose(table["error_estimate"], direct, rtol=1e-12)
    res = integrate_ensemble(mem, T=20.0, h=0.01, n_windows=2)
    t2, s2 = survey_error_sample(mem, T=20.0, h=0.01, sample=4, seed=1,
                                 features=res.features_frame())
    np.testing.assert_allclose(t2["error_estimate"], table["error_estimate"], rtol=1e-12)


def test_exponent_run_estimates_the_same_without_compiling_the_plain_variant(monkeypatch):
    """The h / 2 run of a base run with exponents uses the exponent kernel (so ``simulate
    --lyapunov`` compiles one variant, issue 23 item 1); the state's bits, hence the estimate's,
    are those of the plain variant."""
    import delaymap.accuracy as accuracy

    mem = make_members(**ISSUE)
    plain = error_estimate(mem, T=20.0, h=0.01, base=integrate_ensemble(mem, T=20.0, h=0.01))
    asked = []
    real = accuracy.integrate_ensemble
    monkeypatch.setattr(accuracy, "integrate_ensemble",
                        lambda *a, **k: asked.append(k["lyapunov"]) or real(*a, **k))
    base = integrate_ensemble(mem, T=20.0, h=0.01, lyapunov=True)
    with_exponents = error_estimate(mem, T=20.0, h=0.01, base=base)
    assert asked == [True]
    assert np.array_equal(with_exponents, plain)


def test_survey_with_exponents_samples_with_the_exponent_kernel(monkeypatch):
    """A survey with exponents compiled the exponent kernel: its error sample runs there too
    (no plain variant compiled for 64 members, issue 23 item 2), with the plain run's table."""
    import delaymap.accuracy as accuracy
    from delaymap.spec import spec_from_dict

    def spec(lyapunov):
        return spec_from_dict({
            "grid": {"tau": {"start": 0.2, "stop": 2.0, "num": 4}, "alpha": [0.3, 0.6],
                     "m": [1.5], "inertia": [0.8, 0.5, 0.4]},
            "features": {"lyapunov": lyapunov}, "integration": {"T": 20.0}})

    plain, _ = survey_error_sample(spec(False), sample=6, seed=2)
    asked = []
    real = accuracy.integrate_ensemble
    monkeypatch.setattr(accuracy, "integrate_ensemble",
                        lambda *a, **k: asked.append(k["lyapunov"]) or real(*a, **k))
    with_exponents, _ = survey_error_sample(spec(True), sample=6, seed=2)
    assert asked and all(asked)
    pd.testing.assert_frame_equal(with_exponents, plain)
