"""Growth rates that match the spectrum (issue 12, item 2): the measured rate of a member in its
linear regime against the exact spectral abscissa, decaying or growing, fast or slow."""

from __future__ import annotations

import numpy as np
import pytest

from delaymap.classifier_config import ClassifierConfig
from delaymap.simulate import simulate_member
from delaymap.theory import spectral_abscissa

P = (0.8, 0.5, 0.4)
# (inertia, alpha, m, tau, eps): the fast decays, slow and fast decays and growth at the
# paper's inertia, a strongly flattened body, and the stiff member (step-limited).
MEMBERS = [
    ((2.0, 1.5, 1.2), 0.8, 2.5, 0.0, 0.05), ((2.0, 1.5, 1.2), 0.8, 2.5, 0.2, 0.05),
    (P, 0.3, 1.5, 0.0, 0.05), (P, 0.3, 1.5, 0.5, 0.05), (P, 0.3, 1.5, 0.7, 0.05),
    (P, 0.3, 1.5, 0.8, 1e-6), (P, 0.3, 1.5, 1.2, 1e-6), (P, 0.3, 1.5, 2.0, 1e-6),
    (P, 0.1, 1.0, 3.0, 1e-6), (P, 0.6, 2.5, 0.2, 0.05), (P, 0.05, 0.5, 1.0, 0.05),
    ((1.3, 0.9, 0.2), 0.4, 1.1, 0.3, 0.05), ((1.3, 0.9, 0.2), 0.4, 1.1, 0.0, 0.05),
    ((1.3, 0.9, 0.2), 0.4, 1.1, 0.9, 1e-6), ((0.3, 0.1, 0.05), 1.5, 4.0, 0.0, 0.05),
]
T = 200.0


def _linear_efolds(s, eps):
    """e-folds the member spends in its linear regime within T (theory)."""
    cfg = ClassifierConfig()
    room = np.log(eps / cfg.floor_angle) if s < 0 else np.log(cfg.linear_max_angle / eps)
    return min(room, abs(s) * T)


def _check(case):
    inertia, alpha, m, tau, eps = case
    s = float(spectral_abscissa(tau, alpha, m, *inertia))
    out = simulate_member(tau=tau, alpha=alpha, m=m, inertia=inertia, eps=eps, T=T,
                          error_estimate=False)
    return s, out


@pytest.mark.parametrize("case", MEMBERS, ids=[f"{c[0]}-a{c[1]}-m{c[2]}-tau{c[3]}"
                                               for c in MEMBERS])
def test_rate_within_2_percent_of_abscissa(case):
    s, out = _check(case)
    if abs(s) <= 0.01 or _linear_efolds(s, case[4]) < 3:
        pytest.skip("outside the claim: |abscissa| <= 0.01 or under three e-folds linear")
    assert out["status"] == "ok"
    assert out["growth_rate"] == pytest.approx(s, rel=0.02)


def test_fixed_40_windows_miss_the_fast_decay():
    """Why K is chosen per member: with the old fixed K = 40 over T = 200 the fast decay of the
    issue hits the floor within three windows and the rate is far off."""
    inertia, alpha, m, tau, eps = MEMBERS[1]
    s = float(spectral_abscissa(tau, alpha, m, *inertia))
    out = simulate_member(tau=tau, alpha=alpha, m=m, inertia=inertia, eps=eps, T=T,
                          n_windows=40, error_estimate=False)
    assert abs(out["growth_rate"] / s - 1) > 0.02
    auto = simulate_member(tau=tau, alpha=alpha, m=m, inertia=inertia, eps=eps, T=T,
                           error_estimate=False)
    assert auto["n_windows"] > 40
