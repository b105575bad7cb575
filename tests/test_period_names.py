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
