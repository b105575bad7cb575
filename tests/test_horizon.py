"""Fate horizon: continued members (state and tangent pair) equal one run to the longer
horizon; slow members are decided by later blocks; the T_max key; the store's horizon and
fate_converged columns; the report's counts."""

from __future__ import annotations

import functools

import numpy as np
import pytest
from conftest import PAPER_INERTIA

from delaymap import integrate_ensemble, make_members
from delaymap.chunking import compute_chunk
from delaymap.errors import DelaymapInputError
from delaymap.horizon import horizons
from delaymap.integrate import continue_ensemble
from delaymap.reference import integrate_reference
from delaymap.result import angle_key, key_to_angle
from delaymap.spec import spec_from_dict
from delaymap.store import load_survey
from delaymap.survey import run_survey
from delaymap.theory import spectral_abscissa

H, K, C = 0.05, 4, 4
T1, T_MID, T2 = 20.0, 24.0, 45.3


def _members():
    """tau = 0, delays sharing a lane group with N and N - 1 delay steps and different step
    counts (so lanes end at different steps), and longer delays."""
    tau = [0.0, 0.5, 0.52, 0.73, 0.74, 1.0, 1.03, 2.0, 2.02, 3.1]
    return make_members(tau=tau, alpha=[0.3, 0.2, 0.25, 0.4, 0.1, 0.3, 0.1, 0.2, 0.3, 0.2],
                        m=[1.0, 1.5, 1.0, 1.0, 2.0, 2.0, 1.0, 0.5, 1.0, 1.0],
                        inertia=PAPER_INERTIA, eps=0.1, psi=0.3)


def _run(members, T, layout, **kw):
    return integrate_ensemble(members, T=T, h=H, n_windows=K, n_crossings=C, layout=layout, **kw)


@functools.cache
def _continued(layout):
    """[0, T1], continued to T_MID, continued again to T2 (all members): (mid, last block)."""
    first = _run(_members(), T1, layout, resumable=True)
    mid = continue_ensemble(first, np.arange(len(first.members)), T=T_MID)
    return mid, continue_ensemble(mid, np.arange(len(mid.members)), T=T2)


@functools.cache
def _once(layout):
    """[0, T2] in one run, every node recorded."""
    return _run(_members(), T2, layout, record=range(len(_members())), record_stride=1)


@pytest.mark.parametrize("layout", ["lanes", "scalar"])
def test_continued_member_equals_one_run_to_the_longer_horizon_bit_for_bit(layout):
    _, cont = _continued(layout)
    once = _once(layout)
    np.testing.assert_array_equal(cont.final_state, once.final_state)
    np.testing.assert_array_equal(cont.status, once.status)
    np.testing.assert_array_equal(cont.plan.steps, once.plan.steps)
    np.testing.assert_array_equal(cont.plan.last, once.plan.last)
    assert cont.T == T2 and cont.t_start == T_MID
    # The last C crossings (absolute times) and section points are the same where the last
    # block holds at least C of them.
    full = cont.crossing_count >= C
    assert full.sum() >= 5
    np.testing.assert_array_equal(cont.crossings[full], once.crossings[full])
    np.testing.assert_array_equal(cont.section_m2[full], once.section_m2[full])
    full3 = cont.crossing_count_m3 >= C
    assert full3.sum() >= 5
    np.testing.assert_array_equal(cont.crossings_m3[full3], once.crossings_m3[full3])
    np.testing.assert_array_equal(cont.section_m3[full3], once.section_m3[full3])


def test_continued_members_are_the_same_bits_in_both_layouts():
    lanes, scalar = _continued("lanes")[1], _continued("scalar")[1]
    a, b = lanes.features_frame(), scalar.features_frame()
    assert list(a.columns) == list(b.columns)
    for col in a.columns:
        np.testing.assert_array_equal(a[col].to_numpy(), b[col].to_numpy(), err_msg=col)


def test_continued_member_agrees_with_the_numpy_reference():
    """The reference evaluates the same scheme in numpy, from t = 0 to T2 in one go: equal to
    round-off (observed 1.5e-14; the kernels agree with it to 1e-9 over T = 50 on chaotic
    members, tests/test_integrator.py)."""
    ref = integrate_reference(_members(), T=T2, h=H)
    np.testing.assert_allclose(_continued("lanes")[1].final_state, ref, rtol=0, atol=1e-12)


def test_continued_windows_cover_the_latest_stretch():
    """Window maxima of the continued block [T_MID, T2], recomputed from the one-go run's
    recorded nodes: the nodes after the grid node the block starts from, in K windows of
    [T_MID, T2], and the angle at that grid node in the first window."""
    once, (mid, cont) = _once("lanes"), _continued("lanes")
    for i in range(len(cont.members)):
        traj = once.trajectories[i]
        k0 = mid.plan.steps[i] - 1  # the grid node the block starts from
        node = np.arange(len(traj))
        ys = traj[["M1", "M2", "M3"]].to_numpy()
        t = node * once.plan.h[i]
        late = node > k0
        t_nodes = np.append(t[late], T2)
        keys = angle_key(np.vstack([ys[late], cont.final_state[i]]))
        w = np.minimum(((t_nodes - T_MID) / (T2 - T_MID) * K).astype(int), K - 1)
        expected = np.array([keys[w == k].max() for k in range(K)])
        expected[0] = max(expected[0], angle_key(ys[k0:k0 + 1])[0])
        np.testing.assert_array_equal(cont.window_angle[i], key_to_angle(expected))


@pytest.mark.parametrize("layout", ["lanes", "scalar"])
def test_continued_tangent_pair_equals_one_run_bit_for_bit(layout):
    """The tangent pair is continued with the state: after [0, T1] and a continuation of a
    subset to T2, the tangent state and ring at the grid node are those of one run to T2,
    and so is the state (the tangent does not touch it)."""
    members = _members()
    first = _run(members, T1, layout, lyapunov=True, resumable=True)
    idx = np.array([7, 1, 4, 9])
    cont = continue_ensemble(first, idx, T=T2)
    once = _run(members.take(idx), T2, layout, lyapunov=True, resumable=True)
    np.testing.assert_array_equal(cont.grid.tangent, once.grid.tangent)
    np.testing.assert_array_equal(cont.grid.tangent_rows, once.grid.tangent_rows)
    np.testing.assert_array_equal(cont.final_state, _once(layout).final_state[idx])
    assert np.isfinite(cont.lyapunov).all() and cont.t_start == T1


def test_continue_ensemble_refuses_bad_input():
    with pytest.raises(DelaymapInputError, match="result.*no grid point.*resumable=True"):
        continue_ensemble(_run(_members(), T1, "lanes"), [0], T=T2)  # not kept by default
    first = _run(_members(), T1, "lanes", resumable=True)
    with pytest.raises(DelaymapInputError, match="T.*later than the result's T = 20"):
        continue_ensemble(first, [0], T=T1)
    with pytest.raises(DelaymapInputError, match="index.*10.*member indices in \\[0, 10\\)"):
        continue_ensemble(first, [10], T=T2)
    stopped = _run(_members(), T1, "lanes", block_steps=10, callback=lambda p: True,
                   resumable=True)
    with pytest.raises(DelaymapInputError, match="result.*stopped early"):
        continue_ensemble(stopped, [0], T=T2)
    blown = integrate_ensemble(make_members(tau=0.5, alpha=1e300, m=1.0,
                                            inertia=PAPER_INERTIA), T=1.0, h=H,
                               step_control=False, resumable=True)
    with pytest.raises(DelaymapInputError, match="index.*status ok"):
        continue_ensemble(blown, [0], T=2.0)


def test_horizons_double_up_to_T_max():
    assert horizons(200.0, 1600.0) == [200.0, 400.0, 800.0, 1600.0]
    assert horizons(200.0, 1000.0) == [200.0, 400.0, 800.0, 1000.0]
    assert horizons(200.0, 200.0) == [200.0]


# A member of the default survey undetermined at T = 200 (spectral abscissa -1.9e-3: the
# deviation falls by e^-0.4 over [0, 200], by e^-3 over [0, 1600]).
SLOW = {"tau": [0.425], "alpha": [0.2], "m": [2.5], "inertia": list(PAPER_INERTIA)}


def _spec(tmp_path, **integration):
    return spec_from_dict({"grid": SLOW, "integration": {"T": 200.0, **integration},
                           "run": {"out": str(tmp_path / "s")}})


def test_slow_member_is_decided_by_the_fate_horizon_and_its_horizon_stored(tmp_path):
    off = compute_chunk(_spec(tmp_path, T_max=200.0), np.array([0]))
    assert off["label"].iloc[0] == "undetermined" and off["horizon"].iloc[0] == 200.0
    assert not off["fate_converged"].iloc[0]
    spec = _spec(tmp_path)
    s = spectral_abscissa(np.array(SLOW["tau"]), np.array(SLOW["alpha"]), np.array(SLOW["m"]),
                          *(np.array([v]) for v in PAPER_INERTIA))[0]
    assert s < 0 and abs(s) * spec.horizon_max > 2
    run_survey(spec, progress=False)
    df = load_survey(tmp_path / "s")
    assert df["label"].iloc[0] == "converging" and df["fate_converged"].iloc[0]
    assert 200.0 < df["horizon"].iloc[0] <= 3200.0
    # The fitted rate is the abscissa's (the block fit is not a fluke of the threshold).
    assert df["growth_rate"].iloc[0] == pytest.approx(s, rel=0.2)
    report = (tmp_path / "s" / "report.md").read_text()
    assert "Undetermined: **0.00%** (0 of 1 members)" in report
    assert "Fates final (two successive blocks agreed, or the linear regime decided): " \
           "**100.00%** (1)" in report
    assert "1 members ran past T = 200 in doubling blocks until their fate was final, up to " \
           "T_max = 3200" in report


def test_T_max_key_defaults_to_16_T_validates_and_round_trips(tmp_path):
    spec = _spec(tmp_path)
    assert spec.T_max is None and spec.horizon_max == 3200.0
    assert _spec(tmp_path, T_max=200.0).horizon_max == 200.0
    with pytest.raises(DelaymapInputError, match="integration.T_max.*150.*>= integration.T = 200"):
        _spec(tmp_path, T_max=150.0)
    with pytest.raises(DelaymapInputError, match="integration.T_max.*a finite number"):
        _spec(tmp_path, T_max="long")
    with pytest.raises(DelaymapInputError, match="integration.T_max"):
        _spec(tmp_path, T_max=float("inf"))
    given = _spec(tmp_path, T_max=900.0)
    assert spec_from_dict(given.to_dict()) == given
    assert given.hash() != spec.hash()


def test_report_counts_undetermined_members_outside_the_slow_ones(tmp_path):
    """A member left undetermined (fate horizon off, T_max = T): with |abscissa| T_max < 2 it
    is one of the slow members and not counted; read with T_max = 8 T (where |abscissa|
    T_max > 2) the same member counts as one a longer horizon should have decided; its fate
    is not final either way."""
    from delaymap.report_horizon import horizon_text
    from delaymap.spec import spec_from_dict
    from delaymap.store import verified_chunk_paths

    spec = spec_from_dict({
        "grid": {"tau": SLOW["tau"], "alpha": SLOW["alpha"], "m": SLOW["m"],
                 "inertia": list(PAPER_INERTIA)},
        "integration": {"T": 200.0, "T_max": 200.0}})
    run_survey(spec, tmp_path / "s", progress=False, report=False)
    _, paths, _ = verified_chunk_paths(tmp_path / "s")
    s = spectral_abscissa(np.array(SLOW["tau"]), np.array(SLOW["alpha"]), np.array(SLOW["m"]),
                          *(np.array([v]) for v in PAPER_INERTIA))[0]
    assert abs(s) * 200.0 < 2 < abs(s) * 1600.0
    text = horizon_text(spec, paths)
    assert "Undetermined: **100.00%** (1 of 1 members)" in text
    assert "(|spectral abscissa| T_max < 2): **0.00%** (0)" in text
    assert "**0.00%** (0); the others are shown" in text
    assert "(|spectral abscissa| T_max < 2): **100.00%** (1)" in horizon_text(
        spec.replace(T_max=1600.0), paths)


def test_a_chaotic_orbit_far_from_e1_is_not_called_a_return():
    """tau = 4.125, alpha = 0.6, m = 2 (far past tau*: +e1 unstable by the exact theory), the
    default survey's second sphere-drawn history: a chaotic orbit (lambda1 = +0.26) whose
    amplitude (1.35 rad) stays below its initial tilt (1.41 rad) while its window maxima fall
    over the tail. The envelope rule once called both blocks "decaying" (converging, final);
    the exponents' chaos vetoes it, and the member is chaotic, as the own numba integrator
    names it at T = 3000, h = 0.005 (benchmarks/attractors_check.py)."""
    from delaymap.basins import sphere_histories
    from delaymap.classifier_config import ClassifierConfig
    from delaymap.fates import FateRun, run_fates

    eps, psi = sphere_histories(2, seed=0)
    members = make_members(tau=4.125, alpha=0.6, m=2.0, inertia=PAPER_INERTIA, eps=eps[1],
                           psi=psi[1])
    assert spectral_abscissa(4.125, 0.6, 2.0, *PAPER_INERTIA) > 0
    run = FateRun(T=200.0, T_max=1600.0, h=0.01, arch="cpu", lyapunov=True,
                  config=ClassifierConfig(chaos_rtol=0.3))
    row = run_fates(members, run)[0].iloc[0]
    assert row["lyapunov1"] > 0.1
    assert (row["fate"], row["label"]) == ("chaotic", "divergent"), row[["fate", "horizon"]]


def test_a_rest_on_an_unstable_rotation_is_never_final():
    """tau = 1.9, alpha = 0.2, m = 2.5 from eps = 0.05: the member approaches -e3 along the
    stable manifold of that saddle (the exact axis theory: abscissa +0.24) and looked at rest
    there through T = 400, where two blocks agreeing once made it final. A rest on a rotation
    the theory calls unstable is never final: it runs on, leaves -e3 and ends on the period-3
    cycle about -e3 that the own numba integrator finds at T = 3000, h = 0.005."""
    from delaymap.classifier_config import ClassifierConfig
    from delaymap.fates import FateRun, run_fates
    from delaymap.theory import axis_theory

    assert not axis_theory(1.9, 0.2, 2.5, *PAPER_INERTIA, 3)["predicted_stable"].iloc[0]
    members = make_members(tau=1.9, alpha=0.2, m=2.5, inertia=PAPER_INERTIA, eps=0.05)
    run = FateRun(T=200.0, T_max=1600.0, h=0.01, arch="cpu", lyapunov=True,
                  config=ClassifierConfig(chaos_rtol=0.3))
    row = run_fates(members, run)[0].iloc[0]
    assert row["horizon"] > 400.0
    assert (row["fate"], bool(row["fate_converged"])) == ("period-3 cycle about -e3", True)


def test_the_rigid_body_hook_holds_open_exactly_the_rests_its_axis_theory_calls_unstable():
    """The rigid body's unstable-rest hook against the exact axis theory, member by member:
    a rest on -e3 at tau = 1.9 (a saddle there) is held open, the same rest at tau = 0.1 is
    not when the theory calls it stable, and neither +e1 nor a cycle ever is."""
    from delaymap.theory import axis_theory
    from delaymap.theory.members import unstable_rests

    tau = np.array([1.9, 0.1, 1.9, 1.9, 0.1])
    members = make_members(tau=tau, alpha=0.2, m=2.5, inertia=PAPER_INERTIA, eps=0.05)
    fate = np.array(["equilibrium -e3", "equilibrium -e3", "equilibrium +e1",
                     "period-3 cycle about -e3", "equilibrium +e2"])
    got = unstable_rests(members, fate)
    e3 = axis_theory(tau[:2], 0.2, 2.5, *PAPER_INERTIA, 3)["predicted_stable"].to_numpy()
    e2 = axis_theory(0.1, 0.2, 2.5, *PAPER_INERTIA, 2)["predicted_stable"].iloc[0]
    assert not e3[0]  # the saddle of the test above
    np.testing.assert_array_equal(got, [not e3[0], not e3[1], False, False, not e2])


def test_a_model_without_the_hook_holds_no_rest_open():
    """horizon.unstable_rest asks the model's hook (contract rule 14): the heavy top declares
    none, so a rest it names is never held open; the rigid body's table entry is the built-in
    hook, and every declared one resolves to a function."""
    from types import SimpleNamespace

    import pandas as pd

    from delaymap.horizon import UNSTABLE_RESTS, unstable_rest
    from delaymap.registry import resolve

    labels = pd.DataFrame({"fate": ["equilibrium -e3", "equilibrium +e1"]})
    result = SimpleNamespace(model=SimpleNamespace(name="heavy_top"), members=None)
    np.testing.assert_array_equal(unstable_rest(result, labels), [False, False])
    assert UNSTABLE_RESTS["rigid_body"] == "delaymap.theory.members:unstable_rests"
    assert all(callable(resolve(ref)) for ref in UNSTABLE_RESTS.values())
    members = make_members(tau=[1.9, 1.9], alpha=0.2, m=2.5, inertia=PAPER_INERTIA, eps=0.05)
    rigid = SimpleNamespace(model=SimpleNamespace(name="rigid_body"), members=members)
    np.testing.assert_array_equal(unstable_rest(rigid, labels), [True, False])
