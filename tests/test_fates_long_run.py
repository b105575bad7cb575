"""Fates past the first loss of stability, judged by an independent route with long runs.

The reference is :mod:`delaymap.independent`: its own RK4, Hermite history, Jacobian matrices
and tangent code (numba), run to T = 1e4 and judged on the last 40% by rules written apart from
the classifier (:func:`delaymap.independent.reference_fate`). delaymap runs the members at its
default settings with the exponents on (the fate horizon: blocks of 200, 400, ... until two
agree, here T_max = 12800: the slowest member, 3.475, spirals out over 3000 time units and
settles on its cycle at lambda2 = -0.0034, so two blocks see the same orbit (extremes within
1e-3 |M|) only by 12800; every other one is final by 3200). The members are the issue's
reproductions:
each was misnamed before (chaotic while still spiralling out, quasi-periodic as a leftover,
symmetric with a mean off the axis, period-k from an unconverged spiral, not settled within
T = 200).
"""

from __future__ import annotations

import functools

import pytest
from conftest import PAPER_INERTIA

from delaymap import integrate_ensemble, make_members
from delaymap.classifier_config import ClassifierConfig
from delaymap.classify import classify
from delaymap.fates import FateRun, run_fates
from delaymap.independent import long_run, reference_fate

# (tau, alpha, m) at the paper's inertia, eps = 0.05, psi = 0.
ISSUE_MEMBERS = [
    (1.94375, 0.05, 2.0),     # a large symmetric cycle (amplitude 88 degrees): lambda1 biased
    (3.1, 0.35, 0.5),         # "chaotic" at T = 200: still spiralling out to the primary cycle
    (3.6265625, 0.35, 1.0),   # "quasi-periodic" leftover: an asymmetric cycle
    (1.3828125, 0.2, 2.5),    # "symmetric" with its mean off the axis
    (1.821875, 0.6, 1.5),     # "period-2..4" from an unconverged Floquet spiral
    (3.475, 0.05, 0.5),       # "not settled" / growing at T = 200
    (2.475, 0.1, 1.5),        # the cycle about -e1 (the mirror image) from this history
]


@functools.cache
def _ours():
    members = make_members(tau=[x[0] for x in ISSUE_MEMBERS],
                           alpha=[x[1] for x in ISSUE_MEMBERS],
                           m=[x[2] for x in ISSUE_MEMBERS], inertia=PAPER_INERTIA)
    frame, _ = run_fates(members, FateRun(T=200.0, T_max=12800.0, lyapunov=True))
    return frame


@functools.cache
def _reference(i: int) -> dict:
    tau, alpha, m = ISSUE_MEMBERS[i]
    run = long_run(tau=tau, alpha=alpha, m=m, inertia=PAPER_INERTIA, T=10_000.0, h=0.005,
                   stride=2)
    return reference_fate(run, m)


@pytest.mark.parametrize("i", range(len(ISSUE_MEMBERS)))
def test_fate_period_and_lambda1_match_a_long_independent_run(i):
    ours, ref = _ours().iloc[i], _reference(i)
    assert ref["cls"] == "periodic"  # every one of them settles on a cycle
    assert ours["fate_converged"]
    assert ours["fate"] == ref["name"], (ours["fate"], ref["name"])
    assert ours["period"] == pytest.approx(ref["period"], rel=0.005)
    # lambda1 of a stable cycle is 0: within 2e-3 (the issue's bound); lambda2 within 10%
    assert abs(ours["lyapunov1"]) < 2e-3 and abs(ref["lam"][0]) < 2e-3
    assert ours["lyapunov2"] == pytest.approx(ref["lam"][1], rel=0.1)


def test_lambda1_of_a_large_cycle_is_zero_and_independent_of_the_step():
    """The issue's biased member (projection of the tangent derivative): lambda1 was -0.037 at
    T = 2000; now 0 within 2e-3, and lambda2 at h and h / 2 equal within 5%, and equal to the
    independent route's."""
    members = make_members(tau=1.94375, alpha=0.05, m=2.0, inertia=PAPER_INERTIA)
    runs = [integrate_ensemble(members, T=2000.0, h=h, lyapunov=True) for h in (0.01, 0.005)]
    for res in runs:
        assert abs(res.lyapunov[0, 0]) < 2e-3
    assert runs[0].lyapunov[0, 1] == pytest.approx(runs[1].lyapunov[0, 1], rel=0.05)
    assert runs[1].lyapunov[0, 1] == pytest.approx(_reference(0)["lam"][1], rel=0.05)


def test_chaotic_member_lambda1_agrees_with_the_independent_route():
    """Irregular tumbling (a member of the benchmark's kind, inertia (1.26, 1.06, 0.41)): both
    routes name it chaotic, and lambda1 agrees within 10% (finite-time estimates of a chaotic
    exponent scatter by a few per cent at these horizons)."""
    spec = dict(tau=2.9225, alpha=0.355, m=2.129, inertia=(1.261848, 1.061385, 0.406358))
    frame, _ = run_fates(make_members(**spec), FateRun(T=200.0, T_max=3200.0, lyapunov=True))
    ref = reference_fate(long_run(**spec, T=10_000.0, h=0.005, stride=2), spec["m"])
    assert ref["name"] == "chaotic" and frame["fate"].iloc[0] == "chaotic"
    assert frame["lyapunov1"].iloc[0] == pytest.approx(ref["lam"][0], rel=0.1)


def test_a_fate_is_never_final_on_one_block_past_the_linear_regime():
    """At T_max = T a cycle is named but not final (no second block agreed); the same member
    with the horizon on is final on a later block."""
    members = make_members(tau=3.1, alpha=0.35, m=0.5, inertia=PAPER_INERTIA)
    one, _ = run_fates(members, FateRun(T=200.0, T_max=200.0, lyapunov=True))
    assert not one["fate_converged"].iloc[0] and one["horizon"].iloc[0] == 200.0
    assert _ours()["horizon"].iloc[1] > 200.0


def test_symmetric_needs_centred_ranges_and_means():
    """An orbit whose transverse ranges are centred but whose mean is off 0 (or the reverse)
    is asymmetric; the test reads the late-half mean, min and max."""
    members = make_members(tau=[1.3828125, 1.94375], alpha=[0.2, 0.05], m=[2.5, 2.0],
                           inertia=PAPER_INERTIA)
    res = integrate_ensemble(members, T=2000.0, h=0.01, lyapunov=True)
    fates = classify(res, ClassifierConfig())["fate"].tolist()
    assert fates == ["limit cycle about +e1 (asymmetric)", "limit cycle about +e1 (symmetric)"]
    mean = res.last_window_mean[0]
    assert abs(mean[1]) > 0.05 * res.members.m[0]  # the asymmetric one: mean far off the axis
