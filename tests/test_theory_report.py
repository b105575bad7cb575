"""member_theory, the errata table and the ``delaymap theory`` CLI."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

from delaymap.cli import main
from delaymap.theory import (
    crossings,
    errata_table,
    hopf_coefficients,
    member_theory,
    paper_thresholds,
    spectral_abscissa,
    tau_star,
)
from delaymap.theory.errata import PRINTED

I_PAPER = (0.8, 0.5, 0.4)


def test_member_theory_aligned_and_consistent():
    rng = np.random.default_rng(5)
    n = 400
    df = pd.DataFrame({"tau": rng.uniform(0, 5, n), "alpha": rng.choice([-0.3, 0.3, 0.8], n),
                       "m": rng.choice([0.7, 1.5], n), "I1": 0.8, "I2": 0.5, "I3": 0.4},
                      index=np.arange(n) * 3 + 7)
    out = member_theory(df)
    assert list(out.index) == list(df.index) and len(out) == n
    np.testing.assert_array_equal(out["spectral_abscissa"],
                                  spectral_abscissa(df.tau, df.alpha, df.m, 0.8, 0.5, 0.4))
    ts, _ = tau_star(df.alpha.to_numpy(), df.m.to_numpy(), 0.8, 0.5, 0.4)
    np.testing.assert_array_equal(out["tau_star"], ts)
    # Before tau* (from a stable start) the abscissa is negative, just after it positive.
    ok = (out.tau_star > 0) & np.isfinite(out.tau_star)
    before = ok & (df.tau < out.tau_star - 1e-6)
    just_after = ok & (df.tau > out.tau_star + 1e-6) & (df.tau < out.tau_star + 0.05)
    assert before.any() and out.predicted_stable[before].all()
    assert not out.predicted_stable[just_after].any()
    pt = paper_thresholds(df.alpha, df.m, 0.8, 0.5, 0.4)
    np.testing.assert_array_equal(out["tau0_paper"], pt["tau0_paper"])
    with pytest.raises(ValueError, match="df"):
        member_theory(df.drop(columns="I3"))


def test_errata_verdicts_follow_from_the_numbers():
    t = errata_table()
    assert list(t.columns) == ["quantity", "case", "paper_printed", "paper_formula", "exact",
                               "verdict"]
    assert set(t.case) == {"m=1.5", "m=1.8"}
    for case, m in (("m=1.5", 1.5), ("m=1.8", 1.8)):
        row = t[t.case == case].set_index("quantity")
        ts, ws = tau_star(0.3, m, *I_PAPER)
        assert row.loc["omega0", "exact"] == pytest.approx(float(ws))
        assert row.loc["tau0", "exact"] == pytest.approx(float(ts))
        # printed omega0/tau0 are neither the exact values nor consistent with tau0 = phase/w0
        assert row.loc["omega0", "verdict"] == "wrong"
        assert row.loc["tau0", "verdict"] == "wrong"
        assert row.loc[row.index.str.startswith("tau0 = ")].verdict.item() == "inconsistent"
        assert row.loc["a (6.13)", "verdict"] == "wrong"
        assert row.loc["b (6.13)", "verdict"] == "agrees"
        # the exact tau* lies below tau_c: the paper's stability claim on [0, tau_c) fails
        assert row.loc["claim stable on [0, tau_c)", "verdict"] == (
            "agrees" if ts >= row.loc["tau_c (6.11)", "paper_formula"] else "wrong")
        h = hopf_coefficients(0.3, m, I_PAPER)
        assert row.loc["direction", "exact"] == h.direction
        assert row.loc["mu2", "exact"] == pytest.approx(h.mu2)
    r18 = t[t.case == "m=1.8"].set_index("quantity")
    assert r18.loc["case of Prop. 6.2", "verdict"] == "wrong"  # |alpha m| = 0.54 < 1
    assert r18.loc["sign(mu2 beta2) = -sign(Re dlambda/dtau)", "verdict"] == "inconsistent"
    assert PRINTED[1.8]["beta2"] > 0 and r18.loc["beta2", "verdict"] == "wrong (sign)"


def _run_cli(capsys, *argv):
    rc = main(["theory", *argv])
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def test_cli_json(capsys):
    rc, out, _ = _run_cli(capsys, "--inertia", "0.8", "0.5", "0.4", "--alpha", "0.3", "--m",
                          "1.5", "--tau-max", "10", "--tau", "0.745", "--json")
    assert rc == 0
    r = json.loads(out)
    for k in ("a", "b", "c", "a_paper", "tau_c_paper", "omega0_paper", "tau0_paper",
              "omega0_formula", "tau0_formula", "tau_star", "omega_star", "crossings",
              "stable_intervals", "hopf", "spectral_abscissa", "rightmost_roots",
              "predicted_cycle"):
        assert k in r, k
    xs = crossings(0.3, 1.5, I_PAPER, 10.0)
    assert [c["tau"] for c in r["crossings"]] == [x.tau for x in xs]
    assert r["stable_intervals"] == [[0.0, r["tau_star"]]]
    assert set(r["hopf"]) >= {"c1_re", "c1_im", "mu2", "beta2", "T2", "dlambda_dtau_re",
                              "dlambda_dtau_im", "direction", "cycle_stable", "normalisation"}
    assert r["spectral_abscissa"] > 0 and math.isfinite(r["predicted_cycle"]["period"])
    assert r["rightmost_roots"][0][0] == pytest.approx(r["spectral_abscissa"])


def test_cli_table_and_errors(capsys):
    rc, out, _ = _run_cli(capsys, "--inertia", "0.8", "0.5", "0.4", "--alpha", "0.3", "--m",
                          "1.8")
    assert rc == 0 and "tau* = 0.575025" in out and "supercritical" in out
    rc, out, _ = _run_cli(capsys, "--inertia", "0.8", "0.5", "0.4", "--alpha", "0", "--m", "1",
                          "--json")
    r = json.loads(out)
    assert rc == 0 and r["tau_star"] is None and r["crossings"] == [] and r["hopf"] is None
    rc, _, err = _run_cli(capsys, "--inertia", "0.8", "0.5", "0.4", "--alpha", "0.3", "--m",
                          "0")
    assert rc == 2 and err.startswith("delaymap: error: m = ") and err.count("\n") == 1
    rc, _, err = _run_cli(capsys, "--inertia", "0.8", "-0.5", "0.4", "--alpha", "0.3", "--m",
                          "1")
    assert rc == 2 and "inertia" in err
    rc, _, err = _run_cli(capsys, "--inertia", "0.8", "0.5", "0.4", "--alpha", "0.3", "--m",
                          "1", "--tau-max", "-1")
    assert rc == 2 and "tau_max" in err
