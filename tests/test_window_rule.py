"""simulate's window count K from each model's exact theory (contract rule 13,
classify.suggested_windows), against the exact spectral abscissa: the survey's K = 40 kept
where it resolves the fit, more windows where it does not, and few long ones for a growth
that starts at a large tilt (benchmarks/window_rule_check.py has the full table)."""

from __future__ import annotations

import warnings

import numpy as np
import pandas as pd
import pytest

from delaymap.classify import suggested_windows
from delaymap.fates import FateRun, run_fates
from delaymap.members import make_members, make_model_members
from delaymap.models.heavy_top import theory as ht
from delaymap.models.landau_lifshitz import theory as ll
from delaymap.simulate import simulate_member
from delaymap.theory import spectral_abscissa

T, H = 200.0, 0.01


def test_landau_lifshitz_growth_from_a_large_tilt_is_fitted_on_the_whole_linear_run():
    """The member where the rigid body's rule (40 windows in the linear regime: K = 454 here)
    fitted 0.0708 against s = 0.0785: from eps = 0.05 the linear run holds 1.4 e-folds, none
    to skip, and its settled quarter lay in the first delay interval's transient. Six
    windows there (K = 68): the fit uses the whole run after window 0, within 1.5%; K = 40
    (0.0804) is off by 2.5%."""
    s = float(ll.spectral_abscissa(3.0, 1.0, 0.1, 1.0, 1.0, -1.0))
    kw = dict(model="landau_lifshitz", tau=3.0, m=1.0, lam=0.1, B=1.0, branch=-1.0,
              error_estimate=False)
    auto = simulate_member(**kw)
    fixed = simulate_member(n_windows=40, **kw)
    assert 40 < auto["n_windows"] < 100
    assert auto["growth_rate"] == pytest.approx(s, rel=0.015)
    assert abs(auto["growth_rate"] - s) < abs(fixed["growth_rate"] - s)


def test_fast_growth_from_a_large_tilt_gets_a_rate_k40_cannot_give():
    """s = 0.334: from eps = 0.05 the linear regime lasts 4.1 time units, less than one of
    the survey's windows (K = 40 gives no rate); K = 290 gives it to 1%."""
    case = dict(tau=2.1, alpha=0.3, m=1.5, inertia=(0.8, 0.5, 0.4), eps=0.05)
    s = float(spectral_abscissa(2.1, 0.3, 1.5, 0.8, 0.5, 0.4))
    assert simulate_member(n_windows=40, error_estimate=False, **case)["growth_rate"] is None
    auto = simulate_member(error_estimate=False, **case)
    assert auto["n_windows"] > 200 and auto["growth_rate"] == pytest.approx(s, rel=0.01)


def test_the_surveys_k_is_kept_where_its_settled_fit_has_its_windows():
    """A Landau-Lifshitz decay from eps = 0.05 (24.6 e-folds to the floor, the settled fit
    over 46 time units: 9 windows of 5) keeps K = 40, the same windows as its survey; the same
    decay from eps = 1e-6 (13.8 e-folds, 28 time units) and the rigid body's growth of
    tests/test_growth_rates.py (K = 40: 2.4% off) get 40 windows in the linear regime."""
    ll_rows = pd.DataFrame(dict(tau=0.0, gamma=1.0, **{"lambda": 0.3}, B=1.0, branch=-1.0,
                                m=1.0, eps=[0.05, 1e-6], psi=0.0))
    k = suggested_windows(make_model_members(ll_rows), T, H, model="landau_lifshitz")
    assert k[0] == 40 and k[1] == np.ceil(40 * T / (np.log(1e-6 / 1e-12) / 0.3))
    rigid = make_members(tau=1.2, alpha=0.3, m=1.5, inertia=(0.8, 0.5, 0.4), eps=1e-6)
    assert suggested_windows(rigid, T, H)[0] > 150


def test_heavy_top_growth_from_a_large_tilt_gets_a_rate_at_its_k():
    rows = pd.DataFrame(dict(tau=[1.3], alpha=0.1, I1=0.5, I2=0.5, I3=0.8, c=1.0, m=3.0,
                             eps=0.05, psi=0.0))
    members = make_model_members(rows)
    s = float(ht.member_abscissa(members)[0])
    k = int(suggested_windows(members, T, H, model="heavy_top")[0])
    rates = {}
    for windows in (40, k):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            frame, _ = run_fates(members, FateRun(T=T, T_max=T, h=H, n_windows=windows,
                                                  model="heavy_top"))
        rates[windows] = float(frame["growth_rate"].iloc[0])
    assert s > 0.3 and k > 200
    assert np.isnan(rates[40]) and rates[k] == pytest.approx(s, rel=0.02)
