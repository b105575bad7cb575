"""Streaming features against the recorded trajectory and against known behaviour."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from conftest import PAPER_INERTIA

from delaymap import integrate_ensemble, make_members


def _angle(traj):
    return np.arctan2(np.hypot(traj["M2"], traj["M3"]), traj["M1"]).to_numpy()


def test_window_maxima_and_crossings_match_recorded_trajectory():
    members = make_members(tau=[0.0, 0.8, 1.5], alpha=0.3, m=1.5, inertia=PAPER_INERTIA)
    T, K = 60.0, 12
    res = integrate_ensemble(members, T=T, h=0.01, n_windows=K, record=[0, 1, 2],
                             record_stride=1)
    for i in range(3):
        traj = res.trajectories[i]
        t, ang = traj["t"].to_numpy(), _angle(traj)
        w = np.minimum((t / T * K).astype(int), K - 1)
        rec_max = np.array([ang[w == k].max() for k in range(K)])
        np.testing.assert_allclose(res.window_angle[i], rec_max, rtol=1e-9, atol=1e-300)
        m2 = traj["M2"].to_numpy()
        up = np.nonzero((m2[:-1] < 0) & (m2[1:] >= 0))[0]
        assert res.crossing_count[i] == up.size
        # Linear interpolation between samples is O(h^2); the kernel refines on the Hermite
        # cubic, so the two agree to about h^2 = 1e-4.
        lin = t[up] - m2[up] * (t[up + 1] - t[up]) / (m2[up + 1] - m2[up])
        kept = res.crossings[i][np.isfinite(res.crossings[i])]
        np.testing.assert_allclose(kept, lin[-kept.size:], atol=2e-4)
        last = traj[traj["t"] >= T * (K - 1) / K]
        np.testing.assert_allclose(
            res.last_window_max_abs[i],
            [np.abs(last["M2"]).max(), np.abs(last["M3"]).max()], rtol=1e-12)


def test_energy_decreases_without_delay_and_not_always_with_it():
    """Eq. (2.7): at tau = 0, alpha > 0 the energy falls; with a long delay it can rise."""
    members = make_members(tau=[0.0, 1.2], alpha=0.3, m=1.5, inertia=PAPER_INERTIA, eps=0.3)
    res = integrate_ensemble(members, T=100.0, h=0.01)
    m0 = members.initial_state()
    e0 = 0.5 * np.sum(m0**2 / members.inertia, axis=1)
    assert res.energy_final[0] < e0[0]
    assert res.energy_final[1] > res.energy_final[0]
    # The energy minimum on the sphere |M| = m is the major axis: m^2 / (2 I1).
    assert res.energy_final[0] > 1.5**2 / (2 * 0.8) - 1e-12


@pytest.mark.parametrize("layout", ["lanes", "scalar"])
def test_failed_members_get_blowup_or_nonfinite_status(layout):
    """alpha m = 1250 at h = 0.05 is far beyond RK4's stability region: |M| (conserved by the
    model) grows past the blow-up bound while finite; alpha = 1e300 overflows at once (NaN).
    Each stops at its last good step, and the classifier names the status as the fate."""
    from delaymap import Status
    from delaymap.classify import classify

    members = make_members(tau=[0.0, 0.5, 0.3, 0.5], alpha=[500.0, 500.0, 0.3, 1e300], m=2.5,
                           inertia=PAPER_INERTIA)
    # step_control=False: the stability bound of delaymap.stepcontrol would rescue alpha = 500.
    res = integrate_ensemble(members, T=5.0, h=0.05, layout=layout, step_control=False)
    assert list(res.status) == [Status.BLOWUP, Status.BLOWUP, Status.OK, Status.NONFINITE]
    assert list(res.status_name) == ["blow-up", "blow-up", "ok", "non-finite"]
    assert np.isfinite(res.final_state).all()  # the last good step, not the failed one
    c = classify(res)
    assert list(c["fate"])[:2] == ["blow-up", "blow-up"] and c["fate"][3] == "non-finite"
    assert set(c["label"][[0, 1, 3]]) == {"divergent"}


@pytest.mark.parametrize("lyapunov", [False, True])
def test_failed_lanes_keep_their_last_good_node_beside_running_lanes(lyapunov):
    """Members that fail at different steps share lane groups with members that run on: in
    the lane kernel a failed step's node is set back to the last good one inside the events
    branch (the fast path takes the new node), so every member's final state, stop time,
    status, features and exponents have the bits of the one-member-per-thread kernel."""
    rng = np.random.default_rng(3)
    n = 29  # partly filled groups
    alpha = rng.uniform(0.1, 0.5, n)
    alpha[::3] = rng.uniform(150.0, 600.0, len(alpha[::3]))  # blow up, at different steps
    alpha[7] = 1e300  # non-finite at once
    members = make_members(tau=rng.uniform(0.2, 1.5, n), alpha=alpha, m=2.5,
                           inertia=PAPER_INERTIA, psi=rng.uniform(0, 6, n))
    runs = [integrate_ensemble(members, T=12.0, h=0.05, layout=layout, step_control=False,
                               lyapunov=lyapunov) for layout in ("lanes", "scalar")]
    failed = runs[0].status != 0
    assert failed.sum() >= 8 and (~failed).sum() >= 15
    assert len(np.unique(runs[0].t_stop[failed])) >= 4  # they fail at different steps
    names = ["final_state", "status", "t_stop", "window_angle", "crossings", "crossing_count",
             "energy_final"] + (["lyapunov"] if lyapunov else [])
    for name in names:
        assert np.array_equal(getattr(runs[0], name), getattr(runs[1], name),
                              equal_nan=True), name
    assert np.isfinite(runs[0].final_state).all()


def test_callback_stops_after_block():
    members = make_members(tau=0.5, alpha=0.3, m=1.5, inertia=PAPER_INERTIA)
    calls = []

    def stop_after_two(progress):
        calls.append(progress.step)
        return len(calls) >= 2

    res = integrate_ensemble(members, T=50.0, h=0.01, block_steps=100, callback=stop_after_two)
    assert res.stopped_early and calls == [100, 200]
    assert res.status_name[0] == "ok"


def test_simulate_cli_json_and_plot(tmp_path):
    png = tmp_path / "traj.png"
    proc = subprocess.run(
        [sys.executable, "-m", "delaymap", "simulate", "--alpha", "0.3", "--m", "1.5",
         "--tau", "0.8", "--T", "30", "--T-max", "30", "--json", "--plot", str(png)],
        capture_output=True, text=True, timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    direct = integrate_ensemble(make_members(tau=0.8, alpha=0.3, m=1.5, inertia=PAPER_INERTIA),
                                T=30.0, h=0.01, n_windows=40)
    assert out["final_state"] == direct.final_state[0].tolist()
    assert out["status"] == "ok" and out["norm_drift"] < 1e-9
    assert {"energy_final", "window_max_angle", "crossing_times", "label"} <= set(out)
    assert out["horizon"] == 30.0 and out["T_max"] == 30.0
    assert png.stat().st_size > 10_000
