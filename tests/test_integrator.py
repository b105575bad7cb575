"""The ensemble integrator: order, agreement with independent routes, invariants, features."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import PAPER_INERTIA, fitted_order

from delaymap import integrate_ensemble, make_members
from delaymap.plan import plan_steps
from delaymap.reference import integrate_reference, solve_method_of_steps


def _mos_final(tau, alpha, m, inertia, T, eps=0.05, psi=0.0):
    return solve_method_of_steps(tau, alpha, m, inertia, T=T, eps=eps, psi=psi)[1][-1]


@pytest.mark.parametrize("tau", [0.8333, 1.37])
def test_fourth_order_against_method_of_steps(final_state_of, tau):
    """Halving h: the error against scipy's method of steps falls at order >= 3.8."""
    T = 20.0
    exact = _mos_final(tau, 0.3, 1.5, PAPER_INERTIA, T)
    hs = np.array([0.04, 0.02, 0.01, 0.005])
    member = make_members(tau=tau, alpha=0.3, m=1.5, inertia=PAPER_INERTIA)
    h_member = np.array([plan_steps(member.tau, T, h).h[0] for h in hs])
    errs = np.array([np.abs(final_state_of(member, T, h)[0] - exact).max() for h in hs])
    assert fitted_order(h_member, errs) >= 3.8


def test_delay_shorter_than_step_keeps_fourth_order(final_state_of):
    """0 < tau < h steps with h_i = tau; that point sits on the same 4th-order line.

    Errors are the max over a few final times early in the run (t = 5..9), where they stand
    well above round-off; one final time alone can land on a near-cancellation.
    """
    tau = 0.15
    finals = 5.0 + 1.37 * np.arange(4)
    exact = solve_method_of_steps(tau, 0.3, 1.5, PAPER_INERTIA, T=finals[-1], t_eval=finals)[1]
    member = make_members(tau=tau, alpha=0.3, m=1.5, inertia=PAPER_INERTIA)
    hs = np.array([0.2, 0.075, 0.0375, 0.01875])  # the first is > tau
    plans = [plan_steps(member.tau, 5.0, h) for h in hs]
    assert plans[0].h[0] == pytest.approx(tau) and plans[0].delay_steps[0] == 1
    errs = [
        max(np.abs(final_state_of(member, T, h)[0] - ex).max()
            for T, ex in zip(finals, exact, strict=True))
        for h in hs
    ]
    assert fitted_order(np.array([p.h[0] for p in plans]), np.array(errs)) >= 3.8


def test_taichi_matches_numpy_reference_to_1e9():
    """Same scheme, two codes: agreement to 1e-9 at T = 50 wherever round-off allows it.

    Some members of a random ensemble are chaotic (a 1e-14 change of eps moves M(50) by 1e-7);
    there no two codes can agree to 1e-9. They are found by rerunning with eps * (1 + 1e-13)
    and left out; at least three quarters of the members must remain.
    """
    rng = np.random.default_rng(7)
    n = 24
    tau = np.concatenate([[0.0, 0.004, 0.01, 0.8, 2.95], rng.uniform(0, 3, n - 5)])
    inertia = np.tile(PAPER_INERTIA, (n, 1))
    inertia[-4:] = (1.0, 0.7, 0.3)
    params = dict(
        tau=tau, alpha=rng.uniform(0.05, 0.6, n), m=rng.uniform(0.5, 2.5, n), inertia=inertia,
        eps=rng.uniform(0.01, 0.1, n), psi=rng.uniform(0, 2 * np.pi, n),
    )
    got = integrate_ensemble(make_members(**params), T=50.0, h=0.01).final_state
    ref = integrate_reference(make_members(**params), T=50.0, h=0.01)
    params["eps"] = params["eps"] * (1 + 1e-13)
    nudged = integrate_ensemble(make_members(**params), T=50.0, h=0.01).final_state
    robust = np.abs(nudged - got).max(axis=1) < 1e-10
    assert robust.sum() >= 0.75 * n
    np.testing.assert_allclose(got[robust], ref[robust], rtol=0, atol=1e-9)


@pytest.mark.parametrize("layout", ["lanes", "scalar"])
def test_norm_drift_fourth_order_and_below_1e8(paper_member, layout):
    """|M| is conserved by (6.6); the kernels' drift is O(h^4) and < 1e-8 over T = 200."""
    drift = integrate_ensemble(paper_member, T=200.0, h=0.01, layout=layout).norm_drift[0]
    assert drift < 1e-8
    hs = np.array([0.08, 0.04, 0.02])
    drifts = np.array([integrate_ensemble(paper_member, T=50.0, h=h, layout=layout).norm_drift[0]
                       for h in hs])
    h_member = np.array([plan_steps(paper_member.tau, 50.0, h).h[0] for h in hs])
    assert fitted_order(h_member, drifts) >= 3.5  # drift is a max over time: allow some scatter


def test_norm_at_T_fourth_order(paper_member, final_state_of):
    """| |M(T)| / m - 1 | of every implementation falls at order >= 3.5 in h."""
    hs = np.array([0.08, 0.04, 0.02])
    dev = np.array([abs(np.linalg.norm(final_state_of(paper_member, 50.0, h)[0]) / 1.5 - 1)
                    for h in hs])
    h_member = np.array([plan_steps(paper_member.tau, 50.0, h).h[0] for h in hs])
    assert dev.max() < 1e-5
    assert fitted_order(h_member, dev) >= 3.5


@pytest.mark.parametrize("tau", [0.0, 0.45, 1.3])
def test_final_state_is_at_exactly_T(tau, final_state_of):
    T = 10.337  # not a whole number of steps for any of these delays
    plan = plan_steps(np.array([tau]), T, 0.01)
    assert plan.last[0] < plan.h[0] * 0.999
    member = make_members(tau=tau, alpha=0.3, m=1.5, inertia=PAPER_INERTIA)
    got = final_state_of(member, T, 0.01)[0]
    np.testing.assert_allclose(got, _mos_final(tau, 0.3, 1.5, PAPER_INERTIA, T), atol=1e-8)


def test_tau_zero_matches_solve_ivp(final_state_of):
    member = make_members(tau=0.0, alpha=[0.3, -0.1, 0.0], m=1.5, inertia=PAPER_INERTIA, psi=0.7)
    got = final_state_of(member, 50.0, 0.01)
    for i, alpha in enumerate([0.3, -0.1, 0.0]):
        ref = _mos_final(0.0, alpha, 1.5, PAPER_INERTIA, 50.0, psi=0.7)
        np.testing.assert_allclose(got[i], ref, atol=1e-9)


def test_float32_agrees_with_float64_to_1e4():
    members = make_members(tau=[0.0, 0.3, 0.8, 1.5], alpha=0.3, m=1.5, inertia=PAPER_INERTIA)
    f64 = integrate_ensemble(members, T=50.0, h=0.01).final_state
    f32 = integrate_ensemble(members, T=50.0, h=0.01, dtype="float32").final_state
    np.testing.assert_allclose(f32, f64, atol=1e-4)
    assert np.abs(f32 - f64).max() > 0  # it really ran in float32


def test_two_runs_bit_identical():
    members = make_members(tau=np.linspace(0, 3, 16), alpha=0.3, m=1.5, inertia=PAPER_INERTIA)
    a = integrate_ensemble(members, T=30.0, h=0.01)
    b = integrate_ensemble(members, T=30.0, h=0.01)
    assert np.array_equal(a.final_state, b.final_state)
    assert np.array_equal(a.window_angle, b.window_angle)
    assert np.array_equal(a.crossings, b.crossings, equal_nan=True)


def test_member_result_independent_of_chunk_mates():
    """A member's trajectory does not depend on which other members share the launch."""
    members = make_members(tau=np.linspace(0, 3, 9), alpha=0.25, m=1.2, inertia=PAPER_INERTIA)
    whole = integrate_ensemble(members, T=20.0, h=0.01).final_state
    part = integrate_ensemble(members.take(np.array([7, 2])), T=20.0, h=0.01).final_state
    assert np.array_equal(part, whole[[7, 2]])


@pytest.mark.parametrize("dtype", ["float64", "float32"])
def test_lane_and_scalar_layouts_bit_identical(dtype):
    """The CPU's SIMD-lane kernel and the one-member-per-thread (GPU) kernel run the same
    building blocks in the same order: every feature of every member has the same bits."""
    rng = np.random.default_rng(11)
    n = 37  # not a multiple of the lane width: partly filled groups, mixed delay steps
    members = make_members(tau=np.concatenate([[0.0, 0.004], rng.uniform(0, 3, n - 2)]),
                           alpha=rng.uniform(0.05, 0.6, n), m=rng.uniform(0.5, 2.5, n),
                           inertia=PAPER_INERTIA, psi=rng.uniform(0, 6, n))
    lanes = integrate_ensemble(members, T=30.3, h=0.01, dtype=dtype, record=[3, 30])
    scalar = integrate_ensemble(members, T=30.3, h=0.01, dtype=dtype, record=[3, 30],
                                layout="scalar")
    assert (lanes.layout, scalar.layout) == ("lanes", "scalar")
    for name in ("final_state", "window_angle", "crossings", "crossing_count", "norm_drift",
                 "last_window_max_abs", "status", "energy_final"):
        assert np.array_equal(getattr(lanes, name), getattr(scalar, name), equal_nan=True), name
    for r in (3, 30):
        assert lanes.trajectories[r].equals(scalar.trajectories[r])
    assert (lanes.crossing_count > 0).any()


@pytest.mark.parametrize("layout", ["lanes", "scalar"])
def test_launch_split_does_not_change_bits(layout):
    """A run cut into many short launches (block_steps 37) and the default split (a small
    ensemble takes long launches: delaymap.backend.launch_steps) give the same bits, with
    the exponents and a resumable history too."""
    from delaymap import backend

    rng = np.random.default_rng(5)
    n = 11
    members = make_members(tau=rng.uniform(0.2, 2.5, n), alpha=rng.uniform(0.05, 0.6, n),
                           m=rng.uniform(0.5, 2.5, n), inertia=PAPER_INERTIA)
    assert backend.launch_steps("cpu", n) > 3000 >= backend.launch_steps("cpu", 4096)
    runs = [integrate_ensemble(members, T=30.3, h=0.01, layout=layout, lyapunov=True,
                               resumable=True, block_steps=b) for b in (37, None)]
    for name in ("final_state", "window_angle", "crossings", "crossing_count", "norm_drift",
                 "status", "energy_final", "lyapunov"):
        assert np.array_equal(getattr(runs[0], name), getattr(runs[1], name),
                              equal_nan=True), name


def test_repeated_lane_runs_do_not_keep_their_device_tables():
    """Taichi 1.7 never frees vector ndarrays by itself (taichi-dev/taichi#8763); the lane
    layout frees its own after the read-back. Without that, each of these runs kept about
    47 MB (1024 members with the exponents and a resumable history): 280 MB over six."""
    import gc

    def rss_mb() -> float:
        with open("/proc/self/status") as f:
            line = next(x for x in f if x.startswith("VmRSS:"))
        return int(line.split()[1]) / 1024

    rng = np.random.default_rng(2)
    n = 1024
    members = make_members(tau=rng.uniform(0.5, 5.0, n), alpha=0.3, m=1.5,
                           inertia=PAPER_INERTIA)
    sizes = []
    for _ in range(8):
        res = integrate_ensemble(members, T=20.0, h=0.01, lyapunov=True, resumable=True)
        assert res.layout == "lanes"
        del res
        gc.collect()
        sizes.append(rss_mb())
    assert sizes[-1] - sizes[1] < 100.0, sizes


def test_layout_lanes_refused_off_cpu():
    with pytest.raises(ValueError, match="layout"):
        integrate_ensemble(make_members(tau=0.5, alpha=0.3, m=1.5, inertia=PAPER_INERTIA),
                           T=1.0, arch="cuda", layout="lanes")
