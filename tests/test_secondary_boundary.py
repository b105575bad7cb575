"""The secondary boundary: where the primary cycle born at tau* stops being the attractor."""

from __future__ import annotations

import numpy as np
import pandas as pd
from conftest import PAPER_INERTIA

from delaymap import integrate_ensemble, make_members
from delaymap.classify import classify
from delaymap.report import PRIMARY_CYCLE, secondary_boundary


def test_bracket_and_replacement_from_a_row():
    tau = np.arange(8) * 0.1
    fate = ["decaying", "decaying", PRIMARY_CYCLE, PRIMARY_CYCLE, PRIMARY_CYCLE,
            "limit cycle about -e1 (symmetric)", PRIMARY_CYCLE, "chaotic"]
    g = pd.DataFrame({"tau": tau, "fate": fate, "lyapunov2": np.linspace(-0.5, 0, 8)})
    out = secondary_boundary(g, tau_first=0.15)
    assert (out["tau_secondary_lo"], out["tau_secondary_hi"]) == (0.4, 0.5)
    assert out["replaced_by"] == "limit cycle about -e1 (symmetric)"
    assert out["lambda2_before"] == g["lyapunov2"][4]
    # no primary cycle past the first loss, or one lasting to the end: nothing to report
    assert np.isnan(secondary_boundary(g.iloc[:2], 0.15)["tau_secondary"])
    assert np.isnan(secondary_boundary(g.iloc[:5], 0.15)["tau_secondary"])


def test_default_survey_bracket_holds_on_a_finer_tau_grid():
    """Paper body, alpha = 0.3, m = 1.5: the default survey brackets the end of the primary
    cycle in (1.825, 1.85). Members at delays off that grid (0.025 apart) confirm it: on the
    primary cycle, still attracting (lambda2 < 0: the members above jump to another attractor,
    no local bifurcation), below the bracket; off it above."""
    taus = np.array([1.81, 1.82, 1.86, 1.87])
    res = integrate_ensemble(make_members(tau=taus, alpha=0.3, m=1.5, inertia=PAPER_INERTIA),
                             T=200.0, h=0.01, n_windows=40, lyapunov=True)
    fates = list(classify(res)["fate"])
    assert fates[:2] == [PRIMARY_CYCLE] * 2
    assert PRIMARY_CYCLE not in fates[2:]
    assert (res.lyapunov[:2, 1] < -0.05).all()
