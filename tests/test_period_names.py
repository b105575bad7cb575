"""Period-k names at the default survey's settings against the independent integrator.

The section test once took the slow transient at tau = 3.775, alpha = 0.1, m = 2 (lambda2 =
-0.0016: its section points scattered at the 1e-3 level) for a period-2 cycle, final at T = 400;
the reference finds the symmetric period-1 cycle. Beside it, two genuine cycles of more than
one crossing, one of them contracting slowly (lambda2 about -0.008), must keep their names.
"""

from __future__ import annotations

import numpy as np
from conftest import PAPER_INERTIA

from delaymap import make_members
from delaymap.attractor import fate_family
from delaymap.fates import FateRun, run_fates
from delaymap.independent import long_run, reference_fate

# (tau, alpha, m) at eps = 0.05, psi = 0, and the fate the reference names
MEMBERS = [
    (3.775, 0.1, 2.0, "limit cycle about e1 (symmetric)"),
    (2.55, 0.3, 2.0, "period-2 cycle about e3"),
    (2.425, 0.25, 1.5, "period-3 cycle crossing the equator"),
]


def test_period_names_agree_with_the_independent_integrator():
    tau, alpha, m, expected = (np.array(c) for c in zip(*MEMBERS, strict=True))
    members = make_members(tau=tau.astype(float), alpha=alpha.astype(float),
                           m=m.astype(float), inertia=PAPER_INERTIA)
    frame, _ = run_fates(members, FateRun(T=200.0, T_max=1600.0, lyapunov=True))
    for i, (t, a, mm, name) in enumerate(MEMBERS):
        # the reference: its own numba RK4, Hermite history and rules, 9000 time units at
        # h = 0.005 (the survey stops at 1600, h = 0.01)
        ref = reference_fate(long_run(tau=t, alpha=a, m=mm, inertia=PAPER_INERTIA, eps=0.05,
                                      psi=0.0, T=9000.0, h=0.005, stride=2), mm)
        assert fate_family(ref["name"]) == name, (t, ref["name"])
        assert frame["fate_converged"].iloc[i], (t, frame["fate"].iloc[i])
        assert fate_family(frame["fate"].iloc[i]) == name, (t, frame["fate"].iloc[i])
        assert abs(frame["period"].iloc[i] / ref["period"] - 1.0) < 1e-3, t


def test_a_return_with_unsettled_exponents_leaves_the_fate_open():
    # A sphere-drawn history of the default survey (tau = 2.25, alpha = 0.35, m = 2): a chaotic
    # transient for more than 3000 time units (the reference's lambda1 = 0.0013 > 0 at T =
    # 3000) that passes a period-4 cycle of return time 47.2 closely enough to return at the
    # neutral tolerance in two successive blocks, with lambda2 = 0.0016 +- 0.0033 (at 0 only
    # within a wide margin). It settles on the period-4 cycle of return time 94.47. The survey
    # named the passing cycle final at T = 800; a fate it names must be the reference's.
    tau, alpha, m, eps, psi = 2.25, 0.35, 2.0, 1.3808388679237462, 1.7742207131260872
    ref = reference_fate(long_run(tau=tau, alpha=alpha, m=m, inertia=PAPER_INERTIA, eps=eps,
                                  psi=psi, T=9000.0, h=0.005, stride=2), m)
    assert ref["name"] == "period-4 cycle crossing the equator"
    members = make_members(tau=np.array([tau]), alpha=np.array([alpha]), m=np.array([m]),
                           inertia=PAPER_INERTIA, eps=np.array([eps]), psi=np.array([psi]))
    frame, _ = run_fates(members, FateRun(T=200.0, T_max=1600.0, lyapunov=True))
    row = frame.iloc[0]
    if row["fate_converged"]:
        assert fate_family(row["fate"]) == fate_family(ref["name"]), row["fate"]
        assert abs(row["period"] / ref["period"] - 1.0) < 1e-3, row["period"]


def test_a_cycle_that_lost_stability_is_not_named_for_its_orbits_passage():
    # The overnight preset's grid (T = 400, T_max = 6400) at tau = 0.91, alpha = 0.62, m = 2.5:
    # just past the period doubling of the cycle crossing the equator, the orbit stays within
    # section_tol of the unstable period-1 cycle (lambda2 = +0.0065 +- 0.0005) on its way to
    # the small period-2 cycle; the survey named the period-1 cycle final at T = 800. 9 of 12
    # final cycles of that store with lambda2 >= 0, drawn at random, were misnamed like this.
    tau, alpha, m = 0.91, 0.62, 2.5
    ref = reference_fate(long_run(tau=tau, alpha=alpha, m=m, inertia=PAPER_INERTIA, eps=0.05,
                                  psi=0.0, T=9600.0, h=0.005, stride=2), m)
    assert ref["name"] == "period-2 cycle crossing the equator"
    members = make_members(tau=np.array([tau]), alpha=np.array([alpha]), m=np.array([m]),
                           inertia=PAPER_INERTIA)
    frame, _ = run_fates(members, FateRun(T=400.0, T_max=6400.0, lyapunov=True))
    row = frame.iloc[0]
    assert row["fate_converged"], row["fate"]
    assert fate_family(row["fate"]) == fate_family(ref["name"]), row["fate"]
    assert abs(row["period"] / ref["period"] - 1.0) < 1e-3, row["period"]
