"""Landau-Lifshitz with delay (2.4) in the Taichi kernels, through the model seam only.

Independent route: scipy's method of steps on the seam's right-hand side
(``method_of_steps.solve_model``); the exact stability of the equilibria
(``models.landau_lifshitz.theory``), here through the sign of the measured growth.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from delaymap import Status, integrate_ensemble
from delaymap.method_of_steps import solve_model
from delaymap.models import MODELS

LL = MODELS["landau_lifshitz"]
# (gamma, lambda, |B|, m) = (1, 0.3, 2, 1.5): M antiparallel to B (branch -1) is stable for
# tau < tau* = pi / (2 |B| (|gamma| + |lambda| / m)) = 0.6545.
BASE = dict(gamma=1.0, **{"lambda": 0.3}, B=2.0, m=1.5, eps=0.05, psi=0.3)


def _members(**over):
    rows = pd.DataFrame([{**BASE, **over}])
    return rows


def test_layouts_bit_identical_and_match_method_of_steps():
    table = pd.concat([_members(tau=t, branch=b) for t in (0.0, 0.3, 0.5, 0.9)
                       for b in (-1.0, 1.0)], ignore_index=True)
    lanes = integrate_ensemble(table, T=20.0, h=0.01, model="landau_lifshitz")
    scalar = integrate_ensemble(table, T=20.0, h=0.01, model=LL, layout="scalar")
    assert np.array_equal(lanes.final_state, scalar.final_state)
    assert np.array_equal(lanes.status, scalar.status)
    params = LL.kernel_params(table)
    for i, row in table.iterrows():
        y0 = row["m"] * np.array([np.cos(row["eps"]), np.sin(row["eps"]) * np.cos(row["psi"]),
                                  np.sin(row["eps"]) * np.sin(row["psi"])])
        _, ref = solve_model(LL, params[i], y0, float(row["tau"]), 20.0, t_eval=[20.0],
                             rtol=1e-12, atol=1e-13)
        if lanes.status[i] == Status.OK:
            np.testing.assert_allclose(lanes.final_state[i], ref[-1], atol=1e-7)
    assert (lanes.norm_drift[lanes.status == Status.OK] < 1e-8).all()  # |M| is conserved


def test_stable_branch_converges_and_the_other_leaves():
    """At tau = 0.3 < tau*: antiparallel (branch -1) attracts, parallel (branch +1) repels."""
    table = pd.concat([_members(tau=0.3, branch=-1.0), _members(tau=0.3, branch=1.0)],
                      ignore_index=True)
    res = integrate_ensemble(table, T=60.0, h=0.01, model=LL)
    angle_end = res.window_angle[:, -1]
    assert angle_end[0] < 1e-6 < res.window_angle[1].max()


def test_singular_status_when_m_turns_perpendicular_to_its_delayed_value():
    """Past tau* with a long delay the precession carries M a quarter turn within one delay:
    cos theta reaches 0, the kernel stops the member with its own status, state finite."""
    table = _members(tau=1.309, branch=-1.0, eps=0.02)
    stops = []
    for layout in ("lanes", "scalar"):
        res = integrate_ensemble(table, T=60.0, h=0.01, model=LL, layout=layout, record=[0],
                                 record_stride=1)
        assert res.status[0] == Status.SINGULAR and res.status_name[0] == "singular"
        assert np.isfinite(res.final_state).all()
        stops.append(res.trajectories[0]["t"].iloc[-1])
    # the independent integration stops where cos theta falls to 1e-3: within the step that
    # follows the kernel's last good node (h_i = 1.309 / 131)
    _, _, t_stop = solve_model(LL, LL.kernel_params(table)[0],
                               1.5 * np.array([np.cos(0.02), np.sin(0.02) * np.cos(0.3),
                                               np.sin(0.02) * np.sin(0.3)]),
                               1.309, 60.0, return_stop=True)
    assert stops[0] == stops[1]
    assert stops[0] <= t_stop < stops[0] + 1.309 / 131


def test_unknown_model_refused():
    with pytest.raises(ValueError, match="model = 'nope'"):
        integrate_ensemble(_members(tau=0.1, branch=-1.0), T=1.0, model="nope")
