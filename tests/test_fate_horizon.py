"""The fate horizon's rules (delaymap.horizon), step halving (delaymap.fates), sparse lane
groups, restarts from another member's orbit, and the secondary boundary (delaymap.secondary).
"""

from __future__ import annotations

import warnings

import numpy as np
import pandas as pd
import pytest
from conftest import PAPER_INERTIA

from delaymap import integrate_ensemble, make_members
from delaymap.classifier_config import ClassifierConfig
from delaymap.classify import classify
from delaymap.errors import DelaymapInputError
from delaymap.fates import FateRun, run_fates
from delaymap.horizon import OPEN_FATES, PERIOD_RTOL, fates_agree
from delaymap.integrate import continue_ensemble, integrate_from_orbit, integrate_from_orbits
from delaymap.orbit_segments import stretched_history
from delaymap.secondary import is_primary, row_secondary

CFG = ClassifierConfig()


def _frame(fates, labels, periods):
    return pd.DataFrame({"fate": fates, "label": labels, "period": periods})


def test_blocks_agree_on_name_period_and_lambda1_only():
    names = ["limit cycle about +e1 (symmetric)"] * 4 + ["chaotic", "chaotic", *OPEN_FATES]
    labels = ["periodic"] * 4 + ["divergent"] * (2 + len(OPEN_FATES))
    labels[-3] = "divergent"
    a = _frame(names, labels, [10.0] * len(names))
    per = np.array([10.0, 10.0 * (1 + 2 * PERIOD_RTOL), 10.0, 10.0] + [10.0] * (len(names) - 4))
    b = _frame(names, labels, per)
    b.loc[3, "fate"] = "limit cycle about -e1 (symmetric)"  # a mirror image is another name
    lam_a = np.zeros((len(names), 2))
    lam_b = np.zeros((len(names), 2))
    lam_a[4:6, 0] = 0.2
    rtol = CFG.chaos_rtol
    lam_b[4, 0] = 0.2 * (1 + 0.5 * rtol)  # chaos within chaos_rtol: agrees
    lam_b[5, 0] = 0.2 * (1 + 2 * rtol)  # beyond: not yet converged
    spread = np.full((len(names), 2), 0.05)  # wide spreads: only chaos_rtol separates them
    spread[4:6, 0] = 0.2 * rtol / 4  # three spreads within chaos_rtol
    agree = fates_agree(a, b, CFG, (lam_a, spread), (lam_b, spread))
    expected = [True, False, True, False, True, False] + [False] * len(OPEN_FATES)
    assert agree.tolist() == expected
    # a chaotic lambda1 known to less than chaos_rtol is not final either
    loose = spread.copy()
    loose[4, 0] = 0.2 * rtol
    assert not fates_agree(a, b, CFG, (lam_a, loose), (lam_b, loose))[4]
    # lambda1 off by more than three combined spreads: no agreement
    tight = np.full((len(names), 2), 1e-4)
    lam_c = lam_a.copy()
    lam_c[0, 0] = 0.01
    assert not fates_agree(a, a, CFG, (lam_a, tight), (lam_c, tight))[0]


def test_one_block_names_no_final_fate_past_the_linear_regime_and_T_max_caps_the_horizon():
    members = make_members(tau=[0.3, 3.1, 2.475], alpha=[0.3, 0.35, 0.1], m=[1.5, 0.5, 1.5],
                           inertia=PAPER_INERTIA)
    one, _ = run_fates(members, FateRun(T=200.0, T_max=200.0, lyapunov=True))
    # a decay inside the linear regime over 20+ delays is final at once; cycles are not
    assert one["fate_converged"].tolist() == [True, False, False]
    assert (one["horizon"] == 200.0).all()
    more, _ = run_fates(members, FateRun(T=200.0, T_max=1600.0, lyapunov=True))
    assert more["fate_converged"].all() and more["horizon"].iloc[0] == 200.0
    assert (more["horizon"].iloc[1:] > 200.0).all() and (more["horizon"] <= 1600.0).all()
    # growth rates stay those of [0, T]: the small-perturbation rate
    np.testing.assert_array_equal(more["growth_rate"], one["growth_rate"])


def test_member_that_loses_the_invariant_is_rerun_at_half_the_step():
    """m = 3, I3 = 0.1: at h = 0.01 |M| drifts by 3.6e-3 (invariant lost), the step bound of
    the linearisation does not shrink the step; at h / 2 the drift is 1.2e-4."""
    members = make_members(tau=[1.0], alpha=0.3, m=3.0, inertia=(0.8, 0.5, 0.1))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        plain = integrate_ensemble(members, T=200.0, h=0.01)
        assert classify(plain)["fate"].iloc[0] == "invariant lost" and not plain.step_limited[0]
        frame, _ = run_fates(members, FateRun(T=200.0, T_max=200.0))
    row = frame.iloc[0]
    assert row["fate"] != "invariant lost" and row["step_limited"]
    assert row["h_member"] <= 0.005 and row["norm_drift"] < CFG.invariant_tol


@pytest.mark.parametrize("lyapunov", [False, True])
def test_sparse_delays_share_lane_groups_with_the_same_bits_as_one_member_per_thread(lyapunov):
    """Delays 0.05 ... 2.5 apart share groups of up to 32 delay steps (each lane reads its own
    history rows): states, exponents and continued tangent pairs equal the scalar layout's."""
    rng = np.random.default_rng(3)
    n = 19
    members = make_members(tau=np.concatenate([[0.0], rng.uniform(0.05, 2.5, n - 1)]),
                           alpha=rng.uniform(0.05, 0.6, n), m=rng.uniform(0.5, 2.5, n),
                           inertia=PAPER_INERTIA, psi=rng.uniform(0, 6, n))
    out = {}
    for layout in ("lanes", "scalar"):
        first = integrate_ensemble(members, T=50.3, h=0.01, lyapunov=lyapunov, layout=layout,
                                   resumable=True)
        out[layout] = continue_ensemble(first, [1, 5, 10, 8, 3], T=60.0)
    a, b = out["lanes"], out["scalar"]
    np.testing.assert_array_equal(a.final_state, b.final_state)
    np.testing.assert_array_equal(a.grid.rows, b.grid.rows)
    if lyapunov:
        np.testing.assert_array_equal(a.lyapunov, b.lyapunov)
        np.testing.assert_array_equal(a.grid.tangent, b.grid.tangent)
        np.testing.assert_array_equal(a.grid.tangent_rows, b.grid.tangent_rows)


def test_stretched_history_resamples_the_segment_and_scales_its_slopes():
    """A segment of N_s = 4 steps of M(s) = (cos s, sin s, 0) on [0, 1] (slopes h dM/ds):
    onto N = 4 it is the same rows; onto N = 8 the even rows are the source rows, the slopes
    halve (tau doubles), and the odd rows are the Hermite interpolant (exact to O(h^4))."""
    s = np.linspace(0.0, 1.0, 5)
    h = 0.25
    rows = np.column_stack([np.cos(s), np.sin(s), 0 * s, -h * np.sin(s), h * np.cos(s), 0 * s])
    same, end, start = stretched_history(rows, np.array([4]), np.array([4]))
    np.testing.assert_allclose(same, rows, atol=1e-15)
    np.testing.assert_array_equal(end[0], rows[-1, :3])
    np.testing.assert_array_equal(start[0], rows[0, :3])
    twice, _, _ = stretched_history(rows, np.array([4]), np.array([8]))
    np.testing.assert_allclose(twice[::2, :3], rows[:, :3], atol=1e-15)
    np.testing.assert_allclose(twice[::2, 3:], 0.5 * rows[:, 3:], atol=1e-15)
    fine = np.linspace(0.0, 1.0, 9)
    np.testing.assert_allclose(twice[:, 0], np.cos(fine), atol=2e-5)


def test_restart_from_its_own_orbit_follows_the_same_cycle():
    """Member 2.475 of the paper's inertia settles on the cycle about -e1 from eps = 0.05;
    restarted from its own last delay segment it stays there (same name, same period), and
    restarted at tau = 2.5 from that segment it follows the cycle to the new delay."""
    m = make_members(tau=[2.475], alpha=0.1, m=1.5, inertia=PAPER_INERTIA)
    run = integrate_ensemble(m, T=800.0, h=0.01, lyapunov=True, resumable=True)
    base = classify(run).iloc[0]
    again = integrate_from_orbit(run, [0], m, span=400.0, h=0.01)
    assert again.t_start == pytest.approx(2.475) and again.T == pytest.approx(402.475)
    lab = classify(again).iloc[0]
    assert lab["fate"] == base["fate"] == "limit cycle about -e1 (symmetric)"
    assert lab["period"] == pytest.approx(base["period"], rel=1e-6)
    moved = integrate_from_orbit(run, [0], make_members(tau=[2.5], alpha=0.1, m=1.5,
                                                        inertia=PAPER_INERTIA),
                                 span=400.0, h=0.01)
    assert classify(moved)["fate"].iloc[0] == base["fate"]


def test_members_seeded_from_several_runs_share_one_launch_bit_for_bit():
    """integrate_from_orbits: new members seeded from two different runs, interleaved, in
    one launch, have the bits of the same members seeded run by run (same delays, so the
    same launch end; a lane's result never depends on its lane-mates)."""
    a = integrate_ensemble(make_members(tau=[1.0, 2.0], alpha=0.1, m=1.5,
                                        inertia=PAPER_INERTIA), T=50.0, h=0.01,
                           lyapunov=True, resumable=True)
    b = integrate_ensemble(make_members(tau=[1.5], alpha=0.3, m=1.0, inertia=PAPER_INERTIA),
                           T=60.0, h=0.01, lyapunov=True, resumable=True)
    new = make_members(tau=[1.2, 1.2, 1.2], alpha=[0.1, 0.3, 0.1], m=[1.5, 1.0, 1.5],
                       inertia=PAPER_INERTIA)
    both = integrate_from_orbits([(a, 1), (b, 0), (a, 0)], new, span=30.0, h=0.01)
    from_a = integrate_from_orbit(a, [1, 0], new.take([0, 2]), span=30.0, h=0.01)
    from_b = integrate_from_orbit(b, [0], new.take([1]), span=30.0, h=0.01)
    for name in ("final_state", "lyapunov", "crossings", "window_angle", "section_m2"):
        got = getattr(both, name)
        np.testing.assert_array_equal(got[[0, 2]], getattr(from_a, name))
        np.testing.assert_array_equal(got[[1]], getattr(from_b, name))
    with pytest.raises(DelaymapInputError, match="one source member per new member"):
        integrate_from_orbits([(a, 1)], new, span=30.0, h=0.01)
    not_resumable = integrate_ensemble(make_members(tau=[1.0], alpha=0.1, m=1.5,
                                                    inertia=PAPER_INERTIA), T=50.0, h=0.01)
    with pytest.raises(DelaymapInputError, match="source = 'no grid point'"):
        integrate_from_orbits([(a, 1), (not_resumable, 0), (a, 0)], new, span=30.0, h=0.01)


def test_secondary_boundary_needs_final_fates_of_another_family():
    tau = np.arange(8) * 0.1
    cyc, mirror = "limit cycle about +e1 (symmetric)", "limit cycle about -e1 (symmetric)"
    fate = np.array(["decaying", cyc, mirror, cyc, "equilibrium +e3", "chaotic", cyc, cyc])
    final = np.ones(8, dtype=bool)
    assert is_primary(fate).tolist() == [False, True, True, True, False, False, True, True]
    # the mirror image continues the run; the boundary is between 0.3 and 0.4
    assert row_secondary(tau, fate, final, 0.05) == (3, 4, "boundary")
    open_ = final.copy()
    open_[4] = False
    assert row_secondary(tau, fate, open_, 0.05) == (3, 4, "open")
    # a member on the cycle that is not final ends the run there
    stop = final.copy()
    stop[2] = False
    assert row_secondary(tau, fate, stop, 0.05) == (1, 2, "open")
    assert row_secondary(tau, fate, final, np.nan) is None
    assert row_secondary(tau[:4], fate[:4], final[:4], 0.05) is None  # lasts to the end
