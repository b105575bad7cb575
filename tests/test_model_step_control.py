"""Step control for every model (contract rule 12): each member's step bounded by its model's
fastest linear rate, the stiff members shrunk, flagged and warned about, a spec whose h is too
large for them accepted; members that need no bound keep their step bit for bit."""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pandas as pd
import pytest

from delaymap import integrate_ensemble
from delaymap.cli import main
from delaymap.errors import DelaymapInputError
from delaymap.members import make_model_members
from delaymap.models import MODELS
from delaymap.models.heavy_top import theory as ht
from delaymap.models.landau_lifshitz import theory as ll
from delaymap.models.landau_lifshitz.step import MAX_RATE_STEP, fastest_rate
from delaymap.registry import declared
from delaymap.spec import load_spec, spec_from_dict
from delaymap.stepcontrol import model_step_bound
from delaymap.store import load_survey
from delaymap.survey import run_survey

# Per model: two members at h = 0.05, both stable at their delay, the first stiff (its bound
# below h), the second not.
STIFF = {
    "landau_lifshitz": pd.DataFrame(dict(tau=[0.02, 0.7], gamma=1.0, **{"lambda": 0.1},
                                         B=[30.0, 1.0], branch=-1.0, m=1.0, eps=0.05, psi=0.0)),
    "landau_lifshitz_regularised": pd.DataFrame(dict(tau=[0.0, 0.7], gamma=1.0,
                                                     **{"lambda": 0.3}, B=[20.0, 1.0],
                                                     branch=-1.0, m=1.0, eps=0.05, psi=0.0)),
    "heavy_top": pd.DataFrame(dict(tau=[0.05, 0.05], alpha=0.1, I1=0.5, I2=0.45, I3=0.8,
                                   c=1.0, m=[10.0, 0.3], eps=0.05, psi=0.0)),
}
H = 0.05


@pytest.mark.parametrize("name", sorted(STIFF))
def test_stiff_member_is_shrunk_flagged_and_warned(name):
    rows = STIFF[name]
    model = MODELS[name]
    bound = model_step_bound(model, make_model_members(rows), H)
    assert bound[0] < H <= bound[1]
    with pytest.warns(UserWarning, match=r"1 member\(s\) had their step shrunk below h = "
                                         r"0.05 by the step control \(first: member 0, tau ="):
        res = integrate_ensemble(rows, T=20.0, h=H, model=name)
    assert list(res.step_limited) == [True, False]
    assert res.plan.h[0] <= bound[0] and res.status_name.tolist() == ["ok", "ok"]
    assert res.features_frame()["step_limited"].tolist() == [True, False]
    off = integrate_ensemble(rows, T=20.0, h=H, model=name, step_control=False)
    assert res.plan.h[1] == off.plan.h[1] and not off.step_limited.any()
    assert np.array_equal(res.final_state[1], off.final_state[1])


@pytest.mark.parametrize("name", sorted(STIFF))
def test_shrunk_member_is_bit_identical_to_a_run_at_its_step(name):
    """The shrunk step h_i = tau / N (or the bound itself at tau = 0) given as h plans the same
    N and h_i (tau / h_i = N exactly up to rounding, which the step count's slack absorbs), so
    the kernels take the same steps: the same bits, not only 1e-12."""
    rows = STIFF[name]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        res = integrate_ensemble(rows, T=20.0, h=H, model=name)
    direct = integrate_ensemble(rows.iloc[[0]], T=20.0, h=float(res.plan.h[0]), model=name,
                                step_control=False)
    assert direct.plan.h[0] == res.plan.h[0] and direct.plan.steps[0] == res.plan.steps[0]
    for field in ("final_state", "window_angle", "crossings", "norm_drift"):
        assert np.array_equal(getattr(direct, field)[0], getattr(res, field)[0],
                              equal_nan=True), field


def test_landau_lifshitz_bound_is_the_norm_of_its_tangent_matrices():
    rows = pd.DataFrame(dict(tau=[0.0, 1.0, 2.0], gamma=[1.0, -2.0, 0.5],
                             **{"lambda": [0.3, 0.1, -0.7]}, B=[1.0, 3.0, 0.2],
                             branch=[-1.0, 1.0, 1.0], m=[1.0, 2.0, 0.5]))
    rho = fastest_rate(make_model_members(rows))
    for i, r in rows.iterrows():
        A0, A1 = ll.tangent_matrices(r.gamma, r["lambda"], r.B, r.m, r.branch)
        norm = np.linalg.norm(A0, 2) + np.linalg.norm(A1, 2)
        assert rho[i] == pytest.approx(norm, rel=1e-14)
        roots = ll.rightmost_roots(max(r.tau, 1e-3), r.gamma, r["lambda"], r.B, r.m,
                                   r.branch, k=4)
        assert np.abs(roots[roots.real >= 0]).max(initial=0.0) <= rho[i]
    assert np.allclose(model_step_bound(MODELS["landau_lifshitz"], make_model_members(rows),
                                        1e-3), MAX_RATE_STEP / rho)


def test_heavy_top_bound_covers_its_roots_where_the_time_scales_miss_them():
    """At alpha = 8.5, m = 0.016 the spin and pendulum time scales, (m / I_min +
    sqrt(|c| / I_min)) (1 + alpha m) = 0.21, miss the root of the ODE at tau = 0 (13.8: the
    delayed term's rate alpha / I); the linear bound covers it, and every root with
    Re >= 0 at a delay."""
    rows = pd.DataFrame(dict(tau=[0.0, 0.4, 0.0, 0.9], alpha=[8.5, 8.5, 0.1, 0.2],
                             I1=[0.62, 0.62, 0.5, 0.5], I2=[2.35, 2.35, 0.45, 0.5],
                             I3=[2.24, 2.24, 0.8, 0.8], c=[0.016, 0.016, 1.0, -1.0],
                             m=[0.016, 0.016, 3.0, 3.0]))
    members = make_model_members(rows)
    rho = ht.fastest_rate(members)
    for i, r in rows.iterrows():
        inertia = (r.I1, r.I2, r.I3)
        scales = (r.m / min(inertia) + math.sqrt(abs(r.c) / min(inertia))) * (1 + r.alpha * r.m)
        roots = ht.rightmost_roots(r.tau, r.alpha, inertia, r.m, r.c, k=8)
        covered = roots[(roots.real >= 0) | (r.tau == 0)]
        assert np.abs(covered).max() <= rho[i] and scales <= rho[i]
        if i == 0:
            assert np.abs(covered).max() > 50 * scales
    assert rho[0] == rho[1]  # the same parameters: one computation


def test_every_model_preset_needs_no_bound():
    """The committed surveys keep their steps (and so their results) bit for bit."""
    for preset in declared("PRESETS"):
        spec = load_spec(preset=preset)
        members = make_model_members(spec.members().drop(columns="member_id"))
        bound = model_step_bound(MODELS[spec.model], members, spec.h)
        assert (bound >= spec.h).all(), preset


def test_a_spec_too_coarse_for_its_stiff_members_is_accepted_and_shrinks_them(tmp_path):
    """B = 20 at h = 0.05: h (|gamma| + |lambda| / m) |B| = 1.1 > 0.5 was refused before the
    step control; now its members run at a shrunk step (h_member < h, step_limited in the
    chunks), B = 1 at h, and the labels follow the exact theory."""
    spec = spec_from_dict({"model": "landau_lifshitz",
                           "grid": {"tau": [0.0, 0.05, 0.5], "lambda": [0.1], "B": [1.0, 20.0],
                                    "branch": [-1]},
                           "integration": {"T": 50.0, "h": H, "T_max": 50.0}})
    with pytest.warns(UserWarning, match=r"3 member\(s\) had their step shrunk"):
        run_survey(spec, tmp_path / "s", progress=False, report=False)
    rows = load_survey(tmp_path / "s")
    stiff = rows["B"] == 20.0
    assert rows.loc[stiff, "step_limited"].all() and (rows.loc[stiff, "h_member"] < H).all()
    assert not rows.loc[~stiff, "step_limited"].any()
    assert (rows.loc[~stiff & (rows["tau"] == 0), "h_member"] == H).all()
    exact = ll.spectral_abscissa(rows["tau"].to_numpy(), 1.0, 0.1, rows["B"].to_numpy(), 1.0,
                                 -1.0)
    assert (rows["label"] == np.where(exact < 0, "converging", "divergent")).all()
    with pytest.raises(DelaymapInputError, match="integration.h"):
        spec_from_dict({"model": "landau_lifshitz", "grid": {"tau": [0.0], "lambda": [0.1],
                                                             "B": [2000.0]},
                        "integration": {"T": 50.0, "h": H}})


def test_heavy_top_spec_is_refused_only_beyond_the_shrink_limit():
    grid = {"tau": [0.0, 0.3], "alpha": 0.1, "inertia": [[0.5, 0.5, 0.8]], "c": 1.0, "m": 3.0}
    # h (m / I_min + sqrt(c / I_min)) (1 + alpha m) = 9.6 h: 0.96 at h = 0.1 (refused before)
    spec_from_dict({"model": "heavy_top", "grid": grid, "integration": {"T": 50.0, "h": 0.1}})
    with pytest.raises(DelaymapInputError, match="integration.h"):
        spec_from_dict({"model": "heavy_top", "grid": grid,
                        "integration": {"T": 50.0, "h": 6.0}})


def test_cli_simulate_landau_lifshitz_runs_a_coarse_h_at_a_shrunk_step(capsys):
    """--h 0.5 against the rate 1.1: the step is shrunk to 1 / 3 (tau / ceil(tau 1.1 / 0.5)),
    flagged, warned about, and the rate matches the spectrum."""
    assert main(["simulate", "--model", "landau_lifshitz", "--lambda", "0.1", "--B", "1",
                 "--tau", "1.0", "--h", "0.5", "--T", "100", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["step_limited"] and out["h_member"] == pytest.approx(1.0 / 3.0, rel=1e-15)
    assert any("had their step shrunk" in w for w in out["warnings"])
    s = float(ll.spectral_abscissa(1.0, 1.0, 0.1, 1.0, 1.0, -1.0))
    assert out["growth_rate"] == pytest.approx(s, rel=0.02)
    assert out["error_estimate"] < 1e-4  # the rerun at h_i / 2 ran with this model
