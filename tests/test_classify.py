"""The classifier on synthetic feature series and on simulated members of known theory."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import PAPER_INERTIA

from delaymap import integrate_ensemble, make_members
from delaymap.classifier_config import ClassifierConfig
from delaymap.classify import classify
from delaymap.errors import DelaymapInputError
from delaymap.plan import plan_steps
from delaymap.result import EnsembleResult
from delaymap.status import Status
from delaymap.theory import hopf_coefficients, predicted_cycle, spectral_abscissa

T, K = 200.0, 40


def synthetic(window_angle, crossings=None, status=None, initial=0.05) -> EnsembleResult:
    """An EnsembleResult carrying the given features (rows = members)."""
    window_angle = np.atleast_2d(np.asarray(window_angle, dtype=float))
    n = window_angle.shape[0]
    members = make_members(tau=np.ones(n), alpha=0.3, m=1.5, inertia=PAPER_INERTIA)
    crossings = np.full((n, 8), np.nan) if crossings is None else np.atleast_2d(crossings)
    return EnsembleResult(
        members=members, T=T, final_state=np.zeros((n, 3)), window_angle=window_angle,
        initial_angle=np.full(n, initial), last_window_max_abs=np.zeros((n, 2)),
        crossings=crossings, crossing_count=np.zeros(n, dtype=int), norm_drift=np.zeros(n),
        energy_final=np.zeros(n), status=np.zeros(n, dtype=int) if status is None else status,
        plan=plan_steps(members.tau, T, 0.01), bytes_per_member=np.zeros(n), dtype="float64",
        arch="cpu", layout="lanes",
    )


T_END = T / K * np.arange(1, K + 1)
REGULAR = T - 3.0 * np.arange(8)[::-1]  # crossings every 3.0 up to T


def test_exponential_decay_is_converging_with_its_rate():
    c = classify(synthetic(0.05 * np.exp(-0.1 * T_END))).iloc[0]
    assert c.label == "converging" and c.fate == "decaying"
    assert c.growth_rate == pytest.approx(-0.1, rel=1e-9)


def test_decay_below_floor_is_converging():
    c = classify(synthetic(0.05 * np.exp(-0.5 * T_END))).iloc[0]
    assert c.label == "converging" and c.fate == "decayed"
    assert c.growth_rate == pytest.approx(-0.5, rel=1e-9)


def test_growth_then_saturation_with_regular_crossings_is_periodic():
    env = np.minimum(1e-4 * np.exp(0.08 * T_END), 0.3)
    c = classify(synthetic(env, crossings=REGULAR, initial=1e-4)).iloc[0]
    assert c.label == "periodic" and c.fate == "limit cycle"
    assert c.period == pytest.approx(3.0) and c.amplitude == pytest.approx(0.3)
    assert c.growth_rate == pytest.approx(0.08, rel=1e-6)


def test_still_growing_at_the_end_is_divergent():
    c = classify(synthetic(1e-8 * np.exp(0.05 * T_END), initial=1e-8)).iloc[0]
    assert c.label == "divergent" and c.fate == "growing"


def test_far_from_e1_and_still_moving_away_is_not_settled():
    """Past the linear range (0.3 rad and more) and still drifting outwards at T: it has left
    the equilibrium and settled on nothing within T."""
    c = classify(synthetic(0.3 * np.exp(0.01 * T_END))).iloc[0]
    assert c.label == "divergent" and c.fate == "not settled"


def test_far_excursion_without_repetition_and_nonfinite_are_divergent():
    """Far from +e1 (2 rad) with no repeating motion: divergent, "aperiodic" (no exponents
    to tell quasi-periodic from chaotic); how far it went does not decide (no "escaped")."""
    env = np.minimum(0.05 * np.exp(0.2 * T_END), 2.0)
    res = synthetic([env, 0.05 * np.exp(-0.1 * T_END)],
                    status=np.array([Status.OK, Status.NONFINITE]))
    c = classify(res)
    assert list(c["fate"]) == ["aperiodic", "non-finite"]
    assert set(c["label"]) == {"divergent"}


def test_flat_small_envelope_is_undetermined_and_irregular_large_is_aperiodic():
    irregular = T - np.array([0.0, 1.0, 5.0, 6.5, 11.0, 12.0, 17.0, 19.0])[::-1]
    res = synthetic([np.full(K, 0.05), np.full(K, 0.6)], crossings=[REGULAR, irregular])
    c = classify(res)
    assert list(c["label"]) == ["undetermined", "divergent"]
    assert list(c["fate"]) == ["neutral", "aperiodic"]


def test_thresholds_validated():
    with pytest.raises(DelaymapInputError, match="classify.rate_tol"):
        ClassifierConfig(rate_tol=-1.0)
    with pytest.raises(DelaymapInputError, match="classify.tail_fraction"):
        ClassifierConfig(tail_fraction=0.0)


def test_growth_rate_matches_spectral_abscissa_within_5_percent():
    """Small perturbation (eps = 1e-6): measured rate vs the exact rightmost root, |s| > 0.05."""
    tau = np.array([0.0, 0.2, 0.4, 0.6, 0.8, 1.0, 0.3, 0.9, 1.3])
    alpha = np.array([0.3] * 6 + [0.1, 0.1, 0.45])
    m = np.array([1.5] * 6 + [2.0, 1.0, 1.0])
    s = spectral_abscissa(tau, alpha, m, *PAPER_INERTIA)
    assert np.all(np.abs(s) > 0.05)
    res = integrate_ensemble(make_members(tau=tau, alpha=alpha, m=m, inertia=PAPER_INERTIA,
                                          eps=1e-6), T=T, h=0.01, n_windows=K)
    rate = classify(res)["growth_rate"].to_numpy()
    np.testing.assert_allclose(rate, s, rtol=0.05)


def test_period_near_supercritical_hopf_within_1_percent():
    """Started on the predicted cycle just past tau*: periodic, period as predicted to 1%."""
    alpha, m = 0.3, 1.5
    hopf = hopf_coefficients(alpha, m, PAPER_INERTIA)
    assert hopf.direction == "supercritical"
    taus = hopf.tau_star + np.array([0.02, 0.04])
    cycles = [predicted_cycle(alpha, m, PAPER_INERTIA, t, hopf=hopf) for t in taus]
    eps = [np.arcsin(max(c["amplitude_M2"], c["amplitude_M3"]) / m) for c in cycles]
    res = integrate_ensemble(make_members(tau=taus, alpha=alpha, m=m, inertia=PAPER_INERTIA,
                                          eps=eps), T=400.0, h=0.01, n_windows=K)
    got = classify(res)
    assert list(got["label"]) == ["periodic", "periodic"]
    np.testing.assert_allclose(got["period"], [c["period"] for c in cycles], rtol=0.01)


def test_status_labels_name_every_code_and_refuse_others():
    from delaymap.status import status_labels

    codes = [int(s) for s in Status] * 2
    assert status_labels(np.array(codes)) == [Status(c).label for c in codes]
    assert status_labels([]) == []
    for bad in ([len(Status)], [-1]):
        with pytest.raises(ValueError, match="status codes must be 0 to"):
            status_labels(bad)
