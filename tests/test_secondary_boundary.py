"""The secondary boundary: where the primary cycle born at tau* stops being the attractor
reached from the survey's history, between final fates of different families, and whether it
still coexists above the bracket (the continuation check)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from conftest import PAPER_INERTIA

from delaymap.fates import FateRun, run_fates
from delaymap.independent import long_run, reference_fate
from delaymap.members import make_members
from delaymap.report_boundary import secondary_boundary
from delaymap.secondary import candidates, check_rows, is_primary
from delaymap.spec import spec_from_dict

PRIMARY = "limit cycle about +e1 (symmetric)"


def test_bracket_and_replacement_from_a_row():
    tau = np.arange(8) * 0.1
    fate = ["decaying", "decaying", PRIMARY, PRIMARY, PRIMARY,
            "limit cycle about -e1 (symmetric)", PRIMARY, "chaotic"]
    g = pd.DataFrame({"tau": tau, "fate": fate, "lyapunov2": np.linspace(-0.5, 0, 8)})
    out = secondary_boundary(g, tau_first=0.15)
    # the mirror image about -e1 is the same attractor: the run ends at 0.6, chaos above
    assert (out["tau_secondary_lo"], out["tau_secondary_hi"]) == (tau[6], tau[7])
    assert out["replaced_by"] == "chaotic" and out["secondary"] == "boundary"
    assert out["lambda2_before"] == g["lyapunov2"][6]
    # a fate above that is not final: no boundary is drawn there
    g.loc[7, "fate"] = "chaotic (not final)"
    out = secondary_boundary(g, tau_first=0.15)
    assert np.isnan(out["tau_secondary"]) and out["secondary"] == "open"
    # no primary cycle past the first loss, or one lasting to the end: nothing to report
    assert np.isnan(secondary_boundary(g.iloc[:2], 0.15)["tau_secondary"])
    assert np.isnan(secondary_boundary(g.iloc[:5], 0.15)["tau_secondary"])


# Paper body, alpha = 0.3, m = 1.5, eps = 0.05: the default survey's history leaves the
# primary cycle between these delays (for the rotation about -e2).
BELOW, ABOVE = 2.1671875, 2.16875


def test_a_secondary_boundary_is_real_under_long_independent_runs_and_checked():
    """Both members of the bracket, run by the independent integrator to T = 1e4 (ten times
    their horizon or more), settle where the survey says (the primary cycle below, the
    rotation about -e2's cycle above); restarted from the orbit below, the member above stays
    on the primary cycle: the two attractors coexist there (the check's "coexists")."""
    spec = spec_from_dict({"grid": {"tau": [0.3, BELOW, ABOVE], "alpha": [0.3], "m": [1.5],
                                    "inertia": list(PAPER_INERTIA)},
                           "features": {"lyapunov": True}, "integration": {"T": 200.0}})
    table = spec.members(np.arange(3))
    frame, _ = run_fates(make_members(table), FateRun(T=200.0, T_max=spec.horizon_max,
                                                      lyapunov=True))
    assert frame["fate_converged"].all() and frame["label"].iloc[0] == "converging"
    assert is_primary(frame["fate"].iloc[1:2]).all()
    assert not is_primary(frame["fate"].iloc[2:]).any()
    for i, tau in ((1, BELOW), (2, ABOVE)):
        ref = reference_fate(long_run(tau=tau, alpha=0.3, m=1.5, inertia=PAPER_INERTIA,
                                      T=10_000.0, h=0.005, stride=2), 1.5)
        assert ref["name"] == frame["fate"].iloc[i]
    cand = candidates(frame.assign(member_id=table["member_id"].to_numpy()))
    assert len(cand) == 1 and cand["tau_lo"].iloc[0] == pytest.approx(BELOW)
    verdict = check_rows(spec, cand)
    assert verdict["verdict"].tolist() == ["coexists"]
    assert is_primary(verdict["restarted"]).all() and verdict["restarted_final"].all()
