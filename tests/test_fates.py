"""Fates past the first loss of stability, each on a member found by a scan of our own.

Each fate is checked by a route that does not use the classifier's features: the recorded
trajectory (periodicity by return after the period, and not after a fraction of it; the axis
it circles), the exact theory of the equilibrium it settles on (``theory.axis_theory``), and
the Lyapunov exponents' own tests (tests/test_lyapunov.py).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from delaymap import integrate_ensemble, make_members
from delaymap.classify import classify
from delaymap.theory import axis_theory

T = 800.0
BODY_A = dict(alpha=0.01, m=4.0, inertia=(1.0, 0.45, 0.9))  # minor axis e2
BODY_B = dict(alpha=0.1, m=1.5, inertia=(1.3, 0.9, 0.2))  # minor axis e3
CASES = {  # name: (member, fate)
    "cycle about +e1": (dict(tau=0.8, alpha=0.3, m=1.5, inertia=(0.8, 0.5, 0.4), eps=0.05),
                        "limit cycle about +e1 (symmetric)"),
    "rest on the minor axis": (dict(tau=0.6, eps=1.2, **BODY_A), "equilibrium +e2"),
    "flip to -e1": (dict(tau=0.6, eps=0.5, **BODY_A), "equilibrium -e1"),
    "cycle about the minor axis": (dict(tau=1.0, eps=0.5, **BODY_A),
                                   "limit cycle about +e2 (symmetric)"),
    "period-3 about +e3": (dict(tau=1.6, eps=0.05, **BODY_B), "period-3 cycle about +e3"),
    "chaos": (dict(tau=1.0, eps=0.05, **BODY_B), "chaotic"),
}


@pytest.fixture(scope="module")
def run():
    rows = []
    for member, _ in CASES.values():
        row = {k: v for k, v in member.items() if k != "inertia"}
        row["I1"], row["I2"], row["I3"] = member["inertia"]
        rows.append(row)
    members = make_members(pd.DataFrame(rows))
    res = integrate_ensemble(members, T=T, h=0.01, lyapunov=True,
                             record=list(range(len(rows))), record_stride=5)
    return members, res, classify(res)


@pytest.mark.parametrize("name", list(CASES))
def test_fate(run, name):
    members, res, c = run
    i = list(CASES).index(name)
    assert c["fate"][i] == CASES[name][1]
    label = {"equilibrium": "divergent", "chaotic": "divergent"}.get(
        CASES[name][1].split()[0], "periodic")
    assert c["label"][i] == label


def _returns(traj, period, m):
    """max | M(t + period) - M(t) | / m over the last 100 time units of a trajectory."""
    t = traj["t"].to_numpy()
    y = traj[["M1", "M2", "M3"]].to_numpy()
    late = t > t[-1] - 100 - period
    tt = t[late]
    shifted = np.stack([np.interp(tt + period, t, y[:, j]) for j in range(3)], axis=1)
    keep = tt + period <= t[-1]
    return np.abs(shifted[keep] - y[late][keep]).max() / m


@pytest.mark.parametrize("name", ["cycle about +e1", "cycle about the minor axis",
                                  "period-3 about +e3"])
def test_cycles_return_after_their_period_and_circle_the_named_axis(run, name):
    members, res, c = run
    i = list(CASES).index(name)
    traj, m, period = res.trajectories[i], members.m[i], c["period"][i]
    assert _returns(traj, period, m) < 5e-3
    k = int(name.startswith("period-3")) * 2 + 1
    if k > 1:  # k distinct section points: no return after period / k
        assert _returns(traj, period / k, m) > 0.05
    axis = CASES[name][1].split("about ")[1][:3]
    comp = int(axis[2]) - 1
    sign = 1.0 if axis[0] == "+" else -1.0
    late = traj[traj["t"] > T - 100]
    assert (sign * late[f"M{comp + 1}"] > 0).all()  # stays in that axis's hemisphere
    assert res.lyapunov[i, 1] < 0 and abs(res.lyapunov[i, 0]) < 5e-3
    # amplitude: the largest angle from that axis over the last tenth (sampled every 5 steps)
    last = traj[traj["t"] >= T * 0.9]  # the span the attractor features cover
    along = sign * last[f"M{comp + 1}"].to_numpy() / m
    assert c["amplitude"][i] == pytest.approx(np.arccos(along.min()), abs=2e-3)


def test_simulate_cli_reports_exponents_and_axis(capsys):
    import json

    from delaymap.cli import main

    member = CASES["cycle about the minor axis"][0]
    argv = ["simulate", "--inertia", *map(str, member["inertia"]), "--alpha", "0.01", "--m", "4",
            "--tau", "1.0", "--eps", "0.5", "--T", "400", "--lyapunov", "--json",
            "--no-error-estimate"]
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["fate"] == "limit cycle about +e2 (symmetric)"
    assert abs(out["lyapunov"][0]) < 5e-3 and out["lyapunov"][1] < 0
    assert np.argmax(np.abs(out["last_window_mean"])) == 1


@pytest.mark.parametrize("name", ["rest on the minor axis", "flip to -e1"])
def test_equilibria_reached_are_stable_by_the_theory_of_their_axis(run, name):
    members, res, _ = run
    i = list(CASES).index(name)
    axis = CASES[name][1].split()[1]
    k = int(axis[2])
    exact = axis_theory(members.tau[i], members.alpha[i], members.m[i], members.I1[i],
                        members.I2[i], members.I3[i], k)
    assert bool(exact["predicted_stable"].iloc[0])
    # the exponent measured on the way in is the abscissa of that axis's linearisation
    np.testing.assert_allclose(res.lyapunov[i, 0], exact["spectral_abscissa"].iloc[0],
                               rtol=0.05)
    target = np.zeros(3)
    target[k - 1] = members.m[i] * (1.0 if axis[0] == "+" else -1.0)
    assert np.abs(res.final_state[i] - target).max() < 1e-3 * members.m[i]

