"""member_theory, theory_report, the errata table and the ``delaymap theory`` CLI.

Asserts go by a second route: the seam's Jacobians (``RIGID_BODY.jacobians``) projected on the
tangent plane, a collocation written in ``test_theory_axes``, and the exact example values
tau* = 0.734999, omega* = 2.137139 (m = 1.5) and tau* = 0.575025, omega* = 2.731701 (m = 1.8)
for I = (0.8, 0.5, 0.4), alpha = 0.3: the first cos0+ crossing w^2 - a w + b - c = 0,
w tau = pi / 2, of the derived coefficients, also quoted in docs/theory.md.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from test_theory_axes import _abscissa, _seam_tangent

from delaymap.cli import main
from delaymap.theory import errata_table, member_theory, theory_report
from delaymap.theory.errata import PRINTED

I_PAPER = (0.8, 0.5, 0.4)
# (m, tau*, omega*) of the paper's example, alpha = 0.3, to the 6 decimals quoted.
EXACT = {1.5: (0.734999, 2.137139), 1.8: (0.575025, 2.731701)}


def _det_at(alpha, m, inertia, axis, lam, tau):
    B0, B1, _ = _seam_tangent(alpha, m, inertia, axis, seed=1)
    return np.linalg.det(lam * np.eye(2) - B0 - B1 * np.exp(-lam * tau))


def test_member_theory_against_independent_route():
    rng = np.random.default_rng(5)
    n = 200
    df = pd.DataFrame({"tau": rng.uniform(0, 5, n), "alpha": rng.choice([-0.3, 0.3], n),
                       "m": rng.choice([-1.5, 1.5, 1.8], n), "I1": 0.8, "I2": 0.5, "I3": 0.4},
                      index=np.arange(n) * 3 + 7)
    out = member_theory(df)
    assert list(out.index) == list(df.index) and len(out) == n
    for i in range(0, n, 10):
        r = df.iloc[i]
        B0, B1, _ = _seam_tangent(r.alpha, r.m, I_PAPER, 1, seed=i)
        s = _abscissa(B0, B1, r.tau, N=64)
        assert out.spectral_abscissa.iloc[i] == pytest.approx(s, abs=1e-8)
    # tau* of the examples; alpha < 0 on the major axis is unstable at tau = 0.
    for m, (ts, ws) in EXACT.items():
        sel = (df.alpha == 0.3) & (df.m.abs() == m)
        np.testing.assert_allclose(out.tau_star[sel], ts, atol=1e-6)
        np.testing.assert_allclose(out.omega_star[sel], ws, atol=1e-6)
    assert (out.tau_star[df.alpha < 0] == 0).all()
    # Before tau* the member is predicted stable; just after, not (by the independent route).
    assert out.predicted_stable[(df.alpha > 0) & (df.tau < out.tau_star - 1e-6)].all()
    # The printed tau0 of (6.14) is pi / (2 omega0) of (6.13) (cases m = 1.5, 1.8: |alpha m| < 1).
    ap = 0.3 * df.m**2 * (0.4 * 0.3 + 0.5 * 0.4) / (0.8**2 * 0.5 * 0.4)
    cp = df.m**2 * 0.3 * 0.4 / (0.8**2 * 0.5 * 0.4)
    w = (ap + np.sqrt(ap**2 - 4 * (0.09 * df.m**2 * cp - cp))) / 2
    sel = df.alpha == 0.3
    np.testing.assert_allclose(out.tau0_paper[sel], (np.pi / (2 * w))[sel], rtol=1e-12)
    with pytest.raises(ValueError, match="df"):
        member_theory(df.drop(columns="I3"))


@pytest.mark.parametrize("m", [1.5, 1.8])
def test_theory_report_exact_example(m):
    r = theory_report(I_PAPER, 0.3, m, tau_max=5.0, tau=EXACT[m][0] * 1.01)
    ts, ws = EXACT[m]
    assert r["axis"] == 1 and r["axis_kind"] == "major"
    assert r["tau_star"] == pytest.approx(ts, abs=1e-6)
    assert r["omega_star"] == pytest.approx(ws, abs=1e-6)
    assert r["stable_intervals"] == [[0.0, r["tau_star"]]]
    for x in r["crossings"]:
        assert abs(_det_at(0.3, m, I_PAPER, 1, 1j * x["omega"], x["tau"])) < 1e-10
    # The spectrum just past tau*: one pair right of the axis, near +-i omega*.
    B0, B1, _ = _seam_tangent(0.3, m, I_PAPER, 1)
    assert r["spectral_abscissa"] == pytest.approx(_abscissa(B0, B1, ts * 1.01), abs=1e-8)
    assert r["spectral_abscissa"] > 0
    re, im = r["rightmost_roots"][0]
    assert re == pytest.approx(r["spectral_abscissa"]) and abs(abs(im) - ws) < 0.05
    assert r["hopf"]["direction"] == "supercritical" and r["predicted_cycle"]["period"] > 0


def test_errata_exact_column_and_verdicts():
    t = errata_table()
    assert list(t.columns) == ["quantity", "case", "paper_printed", "paper_formula", "exact",
                               "verdict"]
    for case, m in (("m=1.5", 1.5), ("m=1.8", 1.8)):
        row = t[t.case == case].set_index("quantity")
        ts, ws = EXACT[m]
        assert row.loc["omega0", "exact"] == pytest.approx(ws, abs=1e-6)
        assert row.loc["tau0", "exact"] == pytest.approx(ts, abs=1e-6)
        # the exact pair is a root of the seam's characteristic matrix
        tau, w = row.loc["tau0", "exact"], row.loc["omega0", "exact"]
        assert abs(_det_at(0.3, m, I_PAPER, 1, 1j * w, tau)) < 1e-10
        # printed omega0/tau0 are neither the exact values nor consistent with tau0 = phase/w0
        assert abs(PRINTED[m]["omega0"] - ws) > 0.1 and row.loc["omega0", "verdict"] == "wrong"
        assert abs(PRINTED[m]["tau0"] - ts) > 0.1 and row.loc["tau0", "verdict"] == "wrong"
        assert row.loc[row.index.str.startswith("tau0 = ")].verdict.item() == "inconsistent"
        # a of (6.13) carries an extra 1/I1: the printed a differs from -trace(J1 on the plane)
        B0, B1, _ = _seam_tangent(0.3, m, I_PAPER, 1)
        assert row.loc["a (6.13)", "exact"] == pytest.approx(-np.trace(B1), rel=1e-12)
        assert row.loc["a (6.13)", "paper_formula"] == pytest.approx(-np.trace(B1) / 0.8)
        assert row.loc["a (6.13)", "verdict"] == "wrong"
        assert row.loc["b (6.13)", "exact"] == pytest.approx(np.linalg.det(B1), rel=1e-12)
        assert row.loc["b (6.13)", "verdict"] == "agrees"
        # tau_c (6.11) lies above the exact tau*: "stable on [0, tau_c)" fails
        tc = row.loc["tau_c (6.11)", "paper_formula"]
        assert tc > ts and _abscissa(B0, B1, (ts + tc) / 2) > 0
        assert row.loc["claim stable on [0, tau_c)", "verdict"] == "wrong"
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
              "predicted_cycle", "axis"):
        assert k in r, k
    assert r["axis"] == 1
    ts, ws = EXACT[1.5]
    assert r["tau_star"] == pytest.approx(ts, abs=1e-6)
    assert r["omega_star"] == pytest.approx(ws, abs=1e-6)
    # Every crossing printed is a root of the characteristic equation and a zero of the
    # (independent) spectral abscissa where that changes sign.
    B0, B1, _ = _seam_tangent(0.3, 1.5, I_PAPER, 1, seed=4)
    for x in r["crossings"]:
        assert abs(_det_at(0.3, 1.5, I_PAPER, 1, 1j * x["omega"], x["tau"])) < 1e-10
    first = r["crossings"][0]
    assert first["tau"] == r["tau_star"] and first["direction"] == 1
    lo, hi = _abscissa(B0, B1, first["tau"] - 1e-7), _abscissa(B0, B1, first["tau"] + 1e-7)
    assert lo < 0 < hi
    # tau* lies in no stable interval's interior.
    assert not any(a < r["tau_star"] < (b if b is not None else np.inf)
                   for a, b in r["stable_intervals"])
    assert set(r["hopf"]) >= {"c1_re", "c1_im", "mu2", "beta2", "T2", "dlambda_dtau_re",
                              "dlambda_dtau_im", "direction", "cycle_stable", "normalisation"}
    assert r["spectral_abscissa"] == pytest.approx(_abscissa(B0, B1, 0.745), abs=1e-8)
    assert math.isfinite(r["predicted_cycle"]["period"])


def test_cli_axis_minor(capsys):
    """The user's case: rotation about the minor axis e2, stabilised by the delay at tau = 2."""
    rc, out, _ = _run_cli(capsys, "--inertia", "1", "0.45", "0.9", "--alpha", "0.01", "--m",
                          "4", "--axis", "2", "--tau", "2", "--tau-max", "3", "--json")
    assert rc == 0
    r = json.loads(out)
    assert r["axis"] == 2 and r["axis_kind"] == "minor" and r["a_paper"] is None
    assert r["tau_star"] == 0 and r["tau_star_kind"] == "unstable at 0" and r["hopf"] is None
    assert any(lo < 2.0 < hi for lo, hi in r["stable_intervals"])
    assert r["spectral_abscissa"] == pytest.approx(-0.348, abs=5e-4)
    B0, B1, _ = _seam_tangent(0.01, 4.0, (1.0, 0.45, 0.9), 2, seed=2)
    for lo, hi in r["stable_intervals"]:
        for t in (lo, hi):  # each end is a crossing: a root on the axis, abscissa ~ 0
            assert abs(_abscissa(B0, B1, t, N=64)) < 1e-7
        assert _abscissa(B0, B1, (lo + hi) / 2, N=64) < 0
    for x in r["crossings"]:
        assert abs(_det_at(0.01, 4.0, (1.0, 0.45, 0.9), 2, 1j * x["omega"], x["tau"])) < 1e-9
    rc, out, _ = _run_cli(capsys, "--inertia", "1", "0.45", "0.9", "--alpha", "0.01", "--m",
                          "4", "--axis", "2", "--tau-max", "3")
    assert rc == 0 and "axis = 2 (minor)" in out and "stable intervals" in out


def test_cli_table_and_errors(capsys):
    rc, out, _ = _run_cli(capsys, "--inertia", "0.8", "0.5", "0.4", "--alpha", "0.3", "--m",
                          "1.8")
    assert rc == 0 and f"tau* = {EXACT[1.8][0]:g}" in out and "supercritical" in out
    rc, out, _ = _run_cli(capsys, "--inertia", "0.8", "0.5", "0.4", "--alpha", "0", "--m", "1",
                          "--json")
    r = json.loads(out)
    assert rc == 0 and r["tau_star"] is None and r["crossings"] == [] and r["hopf"] is None
    for argv, name in (
        (("--inertia", "0.8", "0.5", "0.4", "--alpha", "0.3", "--m", "0"), "m = "),
        (("--inertia", "0.8", "-0.5", "0.4", "--alpha", "0.3", "--m", "1"), "inertia = "),
        (("--inertia", "0.8", "0.5", "0.4", "--alpha", "0.3", "--m", "1", "--tau-max", "-1"),
         "tau_max = "),
        (("--inertia", "0.8", "0.5", "0.4", "--alpha", "nan", "--m", "1"), "alpha = "),
        (("--inertia", "0.8", "0.5", "0.5", "--alpha", "0.3", "--m", "1", "--axis", "3"),
         "inertia = "),
    ):
        rc, out, err = _run_cli(capsys, *argv)
        assert rc == 2 and out == "" and err.startswith("delaymap: error: " + name), err
        assert err.count("\n") == 1
    # argparse's own refusal (axis outside 1, 2, 3): exit 2, one line.
    with pytest.raises(SystemExit) as exc:
        main(["theory", "--inertia", "0.8", "0.5", "0.4", "--alpha", "0.3", "--m", "1",
              "--axis", "4"])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and err.count("\n") == 1 and "axis" in err


def test_cli_subprocess_smoke():
    p = subprocess.run([sys.executable, "-m", "delaymap.cli", "theory", "--inertia", "0.8",
                        "0.5", "0.4", "--alpha", "0.3", "--m", "1.5", "--axis", "3", "--json"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    r = json.loads(p.stdout)
    assert r["axis"] == 3 and r["axis_kind"] == "minor" and r["tau_star"] == 0
