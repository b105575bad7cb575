"""Landau-Lifshitz surveys: the spec's model key, the store, classifier and report on a small grid
checked against the closed-form theory of delaymap.models.landau_lifshitz.theory."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from delaymap.classify import classify
from delaymap.cli import main
from delaymap.errors import DelaymapInputError
from delaymap.integrate import integrate_ensemble
from delaymap.method_of_steps import solve_model
from delaymap.models import MODELS
from delaymap.models.landau_lifshitz import theory as ll
from delaymap.models.landau_lifshitz.report import READ_COLUMNS, join_ll_theory, ll_boundary_row
from delaymap.models.landau_lifshitz.spec import LL_GRID_AXES, LandauLifshitzSpec
from delaymap.spec import load_spec, spec_from_dict
from delaymap.store import load_survey
from delaymap.survey import run_survey


def ll_dict(**grid):
    return {"model": "landau_lifshitz",
            "grid": {"tau": {"start": 0.0, "stop": 4.0, "num": 41}, "lambda": [0.1, 0.3],
                     "B": [1.0], **grid},
            "integration": {"T": 200.0, "h": 0.01}, "run": {"chunk_size": 64}}


def test_spec_members_follow_the_grid_and_round_trip(tmp_path):
    spec = spec_from_dict(ll_dict(branch=[1, -1], gamma=[1.0, -0.5]))
    assert isinstance(spec, LandauLifshitzSpec) and spec.model == "landau_lifshitz"
    assert spec.shape == (41, 2, 2, 1, 2, 1, 1, 1) and spec.n_members == 41 * 8
    members = spec.members()
    assert list(members.columns) == ["member_id", *LL_GRID_AXES]
    # C order over (tau, gamma, lambda, B, branch, m, eps, psi): branch varies fastest here
    assert members["branch"].iloc[:2].tolist() == [1.0, -1.0]
    assert members["lambda"].iloc[[0, 2]].tolist() == [0.1, 0.3]
    assert members["gamma"].iloc[[0, 4]].tolist() == [1.0, -0.5]
    assert np.array_equal(spec.member_tau(), members["tau"].to_numpy())
    path = tmp_path / "ll.toml"
    path.write_text(spec.to_toml())
    assert load_spec(path) == spec
    # the model is part of what the hash covers
    assert spec.hash() != spec_from_dict(ll_dict(branch=[1, -1], gamma=[1.0, 0.5])).hash()


@pytest.mark.parametrize("data, name", [
    ({**ll_dict(), "model": "heisenberg"}, "model"),
    (ll_dict(alpha=[0.1]), "grid.alpha"),
    (ll_dict(lambda_=[0.1]), "grid.lambda_"),
    (ll_dict(**{"lambda": [0.0, 0.1]}), "grid.lambda"),
    (ll_dict(B=[0.0]), "grid.B"),
    (ll_dict(branch=[2]), "grid.branch"),
    (ll_dict(m=[-1.0]), "grid.m"),
    # h (|gamma| + |lambda| / m) |B| = 1300 at h = 0.01: past the step control's 100-fold
    # shrink of the bound 0.5 (B = 100, h |rate| = 1.3, is accepted now: tests/
    # test_model_step_control.py)
    (ll_dict(B=[1e5]), "integration.h"),
    ({"model": "landau_lifshitz", "grid": {"tau": [0.0]}, "integration": {"T": 1.0}},
     "grid.lambda"),
])
def test_spec_errors_name_the_key(data, name):
    with pytest.raises(DelaymapInputError) as exc:
        spec_from_dict(data)
    assert str(exc.value).startswith(name)


def test_rigid_body_keys_refused_in_a_landau_lifshitz_spec_and_vice_versa():
    with pytest.raises(DelaymapInputError, match="grid.inertia"):
        spec_from_dict(ll_dict(inertia=[0.8, 0.5, 0.4]))
    with pytest.raises(DelaymapInputError, match="grid.lambda"):
        spec_from_dict({"grid": {"tau": [0.0], "alpha": [0.1], "m": [1.0],
                                 "inertia": [0.8, 0.5, 0.4], "lambda": [0.1]},
                        "integration": {"T": 10.0}})


def test_preset_is_valid_and_small():
    spec = load_spec(preset="landau-lifshitz")
    assert spec.model == "landau_lifshitz"
    assert set(spec.branch) == {-1.0, 1.0}
    # covers the first loss of stability of every row of the branch stable at tau = 0
    ts = ll.tau_star(1.0, np.array(spec.lam)[:, None], np.array(spec.B)[None, :], 1.0)
    assert ts.max() < max(spec.tau)


@pytest.fixture(scope="module")
def ll_survey(tmp_path_factory):
    out = tmp_path_factory.mktemp("ll")
    spec = spec_from_dict(ll_dict(branch=[-1, 1]))
    run_survey(spec, out, progress=False)
    return out, spec


def test_survey_agrees_with_the_exact_theory_outside_the_band(ll_survey):
    out, spec = ll_survey
    df = load_survey(out)
    assert len(df) == spec.n_members
    joined = join_ll_theory(df[READ_COLUMNS], spec.T)
    outside = joined[~joined["in_band"]]
    assert len(outside) > 0.8 * len(joined)
    assert outside["agrees"].mean() >= 0.99
    # both verdicts occur, so the agreement is not one-sided
    assert outside["predicted_stable"].any() and (~outside["predicted_stable"]).any()


def test_survey_boundaries_within_one_grid_spacing(ll_survey):
    out, spec = ll_survey
    joined = join_ll_theory(load_survey(out)[READ_COLUMNS], spec.T)
    rows = [ll_boundary_row(key, g) for key, g in
            joined.groupby(["gamma", "lambda", "B", "branch", "m"])]
    assert len(rows) == 4
    # the branch stable at tau = 0 loses stability at tau* = pi / (2 |B| (gamma + lambda))
    for r in rows:
        if r["branch"] == -1.0:
            assert r["tau_first_exact"] == pytest.approx(np.pi / (2 * (1 + r["lambda"])))
        assert r["n_exact"] >= 1
        assert r["within_spacing"], r
        assert abs(r["first_error"]) <= r["spacing"]


def test_survey_conserves_m_and_reports_the_singular_status(ll_survey):
    out, spec = ll_survey
    df = load_survey(out)
    ok = df["status"] == "ok"
    kept = ok & (df["fate"] != "invariant lost")
    assert (df.loc[kept, "norm_drift"] < 1e-6).all()
    # unstable members leave on large excursions and meet M perpendicular to M(t - tau)
    singular = df["status"] == "singular"
    assert singular.sum() > 10
    assert (df.loc[singular, "label"] == "divergent").all()
    assert (df.loc[singular, "fate"] == "singular").all()


def test_report_compares_with_the_model_theory_and_says_there_is_no_errata(ll_survey):
    out, _ = ll_survey
    text = (out / "report.md").read_text()
    assert "Landau-Lifshitz" in text
    assert "no paper errata table" in text
    assert not (out / "tables" / "errata.csv").exists()
    boundary = pd.read_csv(out / "tables" / "boundary.csv")
    assert boundary["within_spacing"].all()
    for name in ("stability_map.png", "fate_map.png"):
        assert (out / "figures" / name).stat().st_size > 10_000


def test_report_maps_and_explains_the_time_the_solutions_end(ll_survey):
    out, _ = ll_survey
    df = load_survey(out)
    singular = df["status"] == "singular"
    assert np.isfinite(df.loc[singular, "t_singular"]).all()
    assert df.loc[~singular, "t_singular"].isna().all()
    assert (df.loc[singular, "t_singular"] < df.loc[singular, "horizon"]).all()
    text = (out / "report.md").read_text()
    assert "end in finite time" in text and "e-folds of the linear growth" in text
    assert (out / "figures" / "singular_map.png").stat().st_size > 10_000


def test_a_step_that_blows_up_next_to_the_singularity_is_singular():
    """This member's |M| blows up inside the step (t = 69.29 to 69.30) whose stages meet a
    coefficient 1 / cos theta of order 1 / h, before any stage shows cos theta <= 0; |M| is
    conserved by (2.4) and f is bounded where cos theta > 0, so the step met the singularity
    (the model's failure_is_singular): status singular, at the step's midpoint, within 1e-3 of
    DOP853's event time (it was "blow-up" before)."""
    members = pd.DataFrame({"tau": [6.55], "gamma": 1.0, "lambda": 0.1, "B": 0.5,
                            "branch": -1.0, "m": 1.0, "eps": 0.05, "psi": 0.0})
    result = integrate_ensemble(members, T=200.0, h=0.01, model="landau_lifshitz")
    assert result.status_name.tolist() == ["singular"]
    params = MODELS["landau_lifshitz"].kernel_params(members)[0]
    y0 = np.array([np.cos(0.05), np.sin(0.05), 0.0])
    _, _, t_end = solve_model(MODELS["landau_lifshitz"], params, y0, 6.55, 200.0,
                              return_stop=True, singular_at=1e-6)
    assert result.t_stop[0] == pytest.approx(t_end, rel=1e-3)


def test_member_whose_stage_meets_cos_theta_zero_is_singular_where_dop853_ends():
    """This member's solution ends at t = 74.17 (M turns perpendicular to M(t - tau), where the
    1 / cos theta factor of (2.4) blows up). The kernels used to check cos theta at the step
    nodes only: the step passed it, |M| grew from 1 to 4.9 with status ok and the member was
    called "invariant lost" (issue 21). Checked at every RK stage, it stops there: status
    singular, the stored state a solution's (|M| kept), and the stop time agrees with an
    adaptive DOP853 run stopped by an event at cos theta = 1e-6 (independent route) and with
    the kernels at h / 4 to 1e-3 relative."""
    members = pd.DataFrame({"tau": [6.6, 0.5], "gamma": 1.0, "lambda": 0.3, "B": 1.0,
                            "branch": -1.0, "m": 1.0, "eps": 0.05, "psi": 0.0})
    result = integrate_ensemble(members, T=200.0, h=0.01, model="landau_lifshitz")
    fine = integrate_ensemble(members, T=200.0, h=0.0025, model="landau_lifshitz")
    assert result.status_name.tolist() == ["singular", "ok"]
    assert result.norm_drift[0] < 1e-5
    params = MODELS["landau_lifshitz"].kernel_params(members)[0]
    y0 = np.array([np.cos(0.05), np.sin(0.05), 0.0])
    _, _, t_end = solve_model(MODELS["landau_lifshitz"], params, y0, 6.6, 200.0,
                              return_stop=True, singular_at=1e-6)
    assert result.t_stop[0] == pytest.approx(t_end, rel=1e-3)
    assert result.t_stop[0] == pytest.approx(fine.t_stop[0], rel=1e-3)
    frame = result.features_frame()
    assert frame["t_singular"].iloc[0] == result.t_stop[0]
    assert np.isnan(frame["t_singular"].iloc[1])
    labels = classify(result)
    assert labels["fate"].tolist()[1] == "decayed"
    assert float(ll.spectral_abscissa(6.6, 1.0, 0.3, 1.0, 1.0, -1.0)) > 0.04


def test_cli_survey_errors_for_a_bad_landau_lifshitz_spec(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text('model = "landau_lifshitz"\n[grid]\ntau = [0.0, 1.0]\nlambda = [0.1]\n'
                    'B = [1.0]\nbranch = [0]\n[integration]\nT = 10.0\n')
    assert main(["survey", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "grid.branch" in err[0]
    assert not (tmp_path / "o").exists()


def test_cli_simulate_landau_lifshitz_growth_rate_matches_the_spectrum(capsys):
    import json

    assert main(["simulate", "--model", "landau_lifshitz", "--lambda", "0.1", "--B", "1",
                 "--tau", "1.0", "--T", "100", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["model"] == "landau_lifshitz" and out["branch"] == -1.0  # stable at tau = 0
    s = float(ll.spectral_abscissa(1.0, 1.0, 0.1, 1.0, 1.0, -1.0))
    assert s < -0.04  # about 4.8 e-folds over T = 100
    assert out["label"] == "converging"
    assert out["growth_rate"] == pytest.approx(s, rel=0.02)
    assert out["norm_drift"] < 1e-10 and out["energy_final"] is None


def test_cli_theory_landau_lifshitz_json_is_consistent_with_the_spectrum(capsys):
    import json

    assert main(["theory", "--model", "landau_lifshitz", "--lambda", "0.1", "--B", "1",
                 "--tau-max", "8", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["tau_star"] == pytest.approx(np.pi / (2 * 1.1))
    assert r["hopf"]["direction"] == "subcritical"
    assert [c["tau"] for c in r["crossings"]][0] == pytest.approx(r["tau_star"])
    # the closed-form intervals against the sign of the Lambert-W abscissa on a fine grid
    tau = np.linspace(0.01, 8.0, 400)
    inside = np.zeros_like(tau, dtype=bool)
    for lo, hi in r["stable_intervals"]:
        inside |= (tau > lo) & (tau < hi)
    s = ll.spectral_abscissa(tau, 1.0, 0.1, 1.0, 1.0, r["branch"])
    assert np.array_equal(inside, s < 0)


@pytest.mark.parametrize("argv, flag", [
    (["theory", "--model", "landau_lifshitz", "--B", "1"], "--lambda"),
    (["simulate", "--model", "landau_lifshitz", "--lambda", "0.1", "--tau", "1"], "--B"),
    (["simulate", "--model", "landau_lifshitz", "--lambda", "0.1", "--B", "1", "--tau", "1",
      "--branch", "0.5"], "branch"),
])
def test_cli_model_arguments_are_checked(argv, flag, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and flag in err[0]


def test_xarray_view_has_the_model_axes(ll_survey):
    pytest.importorskip("xarray")
    from delaymap.store import load_survey_xarray

    out, spec = ll_survey
    ds = load_survey_xarray(out)
    assert tuple(ds["label"].dims) == LL_GRID_AXES
    assert ds.sizes["tau"] == 41 and ds.sizes["branch"] == 2
    df = load_survey(out).set_index("member_id")
    # one member read through the grid coordinates equals its row
    row = df.iloc[7]
    cell = ds["growth_rate"].sel(tau=row["tau"], gamma=row["gamma"], B=row["B"],
                                 branch=row["branch"], m=row["m"], eps=row["eps"],
                                 psi=row["psi"]).sel({"lambda": row["lambda"]})
    assert float(cell) == pytest.approx(row["growth_rate"], nan_ok=True)


def test_a_slowly_widening_precession_is_not_called_a_cycle():
    """Just past tau* = 2.856 (lambda 0.1, |B| 0.5) the deviation widens by about 0.12% per
    time unit while the M2 crossings keep a steady period (the rotation symmetry about B).
    With the tolerance a block [800, 1600] of the survey uses (0.004 * 200 / 800) that is
    "not settled", not a limit cycle; run on, the member meets the singularity, so there was
    no cycle to name (the exact theory has none either: the Hopf bifurcation is
    subcritical)."""
    from delaymap.classifier_config import ClassifierConfig

    member = pd.DataFrame({"tau": [2.9], "gamma": 1.0, "lambda": 0.1, "B": 0.5,
                           "branch": -1.0, "m": 1.0, "eps": 0.05, "psi": 0.0})
    run = integrate_ensemble(member, T=1600.0, h=0.01, model="landau_lifshitz")
    assert run.status_name[0] == "ok"
    assert classify(run, ClassifierConfig(rate_tol=0.004 * 200 / 800)).loc[0, "fate"] == (
        "not settled")
    assert ll.hopf(1.0, 0.1, 0.5, 1.0, -1.0).direction == "subcritical"
    longer = integrate_ensemble(member, T=4000.0, h=0.01, model="landau_lifshitz")
    assert longer.status_name[0] == "singular"


def test_a_spiral_into_the_opposite_equilibrium_is_not_called_a_cycle():
    """M parallel to B is unstable at tau = 0.3 (lambda 0.05, |B| 1); the member swings over to
    the antiparallel equilibrium, stable there, and spirals in at its exact decay rate
    (abscissa of the antiparallel branch) with perfectly regular section crossings: it
    settles on the opposite equilibrium, it does not circle it."""
    member = pd.DataFrame({"tau": [0.3], "gamma": 1.0, "lambda": 0.05, "B": 1.0,
                           "branch": 1.0, "m": 1.0, "eps": 0.05, "psi": 0.0})
    run = integrate_ensemble(member, T=200.0, h=0.01, model="landau_lifshitz")
    assert not ll.is_stable(0.3, 1.0, 0.05, 1.0, 1.0, 1.0)
    decay = float(ll.spectral_abscissa(0.3, 1.0, 0.05, 1.0, 1.0, -1.0))
    assert decay < -0.04
    k = run.window_angle.shape[1]
    dev = np.pi - run.window_angle[0, -k // 4:]  # deviation from -e1 over the last windows
    t = np.arange(k - k // 4 + 1, k + 1) * 200.0 / k  # the windows' end times
    assert np.polyfit(t, np.log(dev), 1)[0] == pytest.approx(decay, rel=0.05)
    labels = classify(run)
    assert labels.loc[0, "fate"] == "equilibrium -e1"
    assert str(labels.loc[0, "label"]) == "divergent"  # it left the equilibrium under study


def test_a_deviation_still_growing_at_its_linear_rate_is_growing_not_a_cycle():
    """Just past a crossing (abscissa +0.0033) the deviation grows at its exact rate beyond the
    classifier's linear range (0.2 rad) with steady section crossings; its tail still widens
    at the linear rate, so it is growing, not a limit cycle of that size."""
    member = pd.DataFrame({"tau": [1.65], "gamma": 1.0, "lambda": 0.075, "B": 1.0,
                           "branch": 1.0, "m": 1.0, "eps": 0.05, "psi": 0.0})
    s = float(ll.spectral_abscissa(1.65, 1.0, 0.075, 1.0, 1.0, 1.0))
    assert 0.003 < s < 0.004
    labels = classify(integrate_ensemble(member, T=400.0, h=0.01, n_windows=40,
                                         model="landau_lifshitz"))
    assert labels.loc[0, "fate"] == "growing"
    assert labels.loc[0, "amplitude"] > 0.2
    assert labels.loc[0, "growth_rate"] == pytest.approx(s, rel=0.05)


def test_report_figures_do_not_depend_on_the_hash_seed(ll_survey, tmp_path):
    """Committed figures must not change on a rerun: the fate legend lists the fate groups
    in their fixed order, whatever order Python's string hashing gives a set (a legend built
    from a set changed with PYTHONHASHSEED)."""
    import os
    import shutil
    import subprocess
    import sys

    out, _ = ll_survey
    figures = {}
    for seed in ("1", "2"):
        copy = tmp_path / f"seed{seed}"
        shutil.copytree(out, copy)
        res = subprocess.run([sys.executable, "-m", "delaymap", "report", str(copy)],
                             env={**os.environ, "PYTHONHASHSEED": seed}, capture_output=True,
                             text=True, timeout=300, check=False)
        assert res.returncode == 0, res.stderr
        figures[seed] = {p.name: p.read_bytes() for p in (copy / "figures").glob("*.png")}
    assert figures["1"] and figures["1"] == figures["2"]


def test_the_scaling_of_time_by_gamma_B_is_exact_bit_for_bit():
    """(2.4) with constant B depends on gamma |B| tau and lambda / (gamma |M|) only: doubling
    |B| and halving tau, T and h multiplies every rate by 2 and every step by 1/2 exactly
    (powers of two), so the kernels give the same bits (the report's scaling sentence)."""
    one = pd.DataFrame([{"tau": 1.2, "gamma": 1.0, "lambda": 0.3, "B": 1.0, "branch": -1.0,
                         "m": 1.0, "eps": 0.05, "psi": 0.3}])
    two = one.assign(tau=0.6, B=2.0)
    a = integrate_ensemble(one, T=40.0, h=0.01, model="landau_lifshitz")
    b = integrate_ensemble(two, T=20.0, h=0.005, model="landau_lifshitz")
    assert np.array_equal(a.final_state, b.final_state)
    assert np.array_equal(a.window_angle, b.window_angle)
    c = integrate_ensemble(one.assign(B=2.0), T=40.0, h=0.01, model="landau_lifshitz")
    assert not np.array_equal(a.final_state, c.final_state)  # |B| alone is not a symmetry


def test_large_tilts_escape_below_tau_star_where_the_unstable_cone_is_small():
    """Subcritical Hopf: a history tilted by 1 rad leaves the linearly stable equilibrium
    before tau*, one tilted by 0.05 rad does not; the unstable rotating wave's cone angle
    equals the tilt at cone_delay (checked against predicted_cycle)."""
    from delaymap.models.landau_lifshitz.basin import basin_table, cone_delay

    lam = 0.3
    ts = float(ll.tau_star(1.0, lam, 1.0, 1.0, -1.0))
    rows = pd.DataFrame([{"tau": f * ts, "gamma": 1.0, "lambda": lam, "B": 1.0,
                          "branch": -1.0, "m": 1.0, "eps": eps, "psi": 0.0}
                         for f in (0.7, 0.8, 0.9, 0.95, 0.99) for eps in (0.05, 1.0)])
    res = integrate_ensemble(rows, T=200.0, h=0.01, model="landau_lifshitz")
    frame = pd.concat([rows, classify(res)[["label"]]], axis=1)
    frame["growth_rate"] = 0.0
    table = basin_table(join_ll_theory(frame, 200.0))
    small, large = table.sort_values("eps").itertuples()
    assert np.isnan(small.tau_escape)
    assert large.tau_escape < ts
    tau_c = cone_delay(1.0, 1.0, lam, 1.0, 1.0, -1.0)
    assert ll.predicted_cycle(tau_c, 1.0, lam, 1.0, 1.0, -1.0).delta == pytest.approx(1.0)
    assert 0.8 * ts < tau_c < ts


def test_a_cycle_not_confirmed_by_the_next_block_is_no_cycle_in_the_report():
    from delaymap.models.landau_lifshitz.report import settled_fates

    frame = pd.DataFrame({"fate": ["limit cycle about +e1 (symmetric)"] * 2 + ["singular"],
                          "fate_converged": [False, True, False]})
    assert settled_fates(frame).tolist() == ["precession not settled",
                                             "limit cycle about +e1 (symmetric)", "singular"]
