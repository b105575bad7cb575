"""The two largest Lyapunov exponents from the variational equation integrated in the kernels.

Independent routes: the exact spectral abscissa of the linearisation (converging members), the
phase direction of a stable cycle (lambda1 = 0), and the separation rate of twin trajectories
started 1e-9 apart (a chaotic member).
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import PAPER_INERTIA

from delaymap import integrate_ensemble, make_members
from delaymap.errors import DelaymapInputError
from delaymap.theory import spectral_abscissa


def test_converging_members_lambda1_is_the_spectral_abscissa():
    """At the equilibrium the tangent dynamics are the linearisation: lambda1 = abscissa."""
    tau = np.array([0.0, 0.3, 0.5, 0.62, 0.3, 0.0, 0.2])
    alpha = np.array([0.3, 0.3, 0.3, 0.3, 0.1, 0.8, 0.8])
    m = np.array([1.5, 1.5, 1.5, 1.5, 2.0, 2.5, 2.5])
    inertia = np.array([PAPER_INERTIA] * 5 + [(2.0, 1.5, 1.2)] * 2)
    members = make_members(tau=tau, alpha=alpha, m=m, inertia=inertia)
    res = integrate_ensemble(members, T=300.0, h=0.01, lyapunov=True)
    exact = spectral_abscissa(tau, alpha, m, inertia[:, 0], inertia[:, 1], inertia[:, 2])
    assert (exact < -0.01).all()  # all converging, none in the band
    np.testing.assert_allclose(res.lyapunov[:, 0], exact, rtol=0.02)
    assert (res.lyapunov[:, 1] <= res.lyapunov[:, 0] + 3 * res.lyapunov_spread.max()).all()


def test_stable_cycle_has_zero_lambda1_and_negative_lambda2():
    """Past tau* the member settles on the Hopf cycle: lambda1 is its phase (0), lambda2 < 0."""
    members = make_members(tau=[0.8, 0.9], alpha=0.3, m=1.5, inertia=PAPER_INERTIA)
    res = integrate_ensemble(members, T=2000.0, h=0.01, lyapunov=True)
    assert (np.abs(res.lyapunov[:, 0]) < 2e-3).all()
    assert (res.lyapunov[:, 1] < -0.05).all()
    assert (res.lyapunov_spread[:, 0] < 2e-3).all()


def test_chaotic_member_positive_lambda1_matches_twin_separation():
    """Irregular tumbling: lambda1 > 0, and twins started 1e-9 apart separate at that rate."""
    base = dict(tau=4.0, alpha=0.05, m=3.5, inertia=(1.7, 0.6, 0.55))
    res = integrate_ensemble(make_members(**base), T=600.0, h=0.01, lyapunov=True)
    lam1 = res.lyapunov[0, 0]
    assert lam1 > 0.05 and lam1 > 5 * res.lyapunov_spread[0, 0]
    # Twins from a point on the attractor: the log separation grows at about lambda1 until it
    # saturates; fit its slope over the growth phase, averaged over several start points.
    rates = []
    for k, t0 in enumerate((300.0, 350.0, 400.0, 450.0)):
        start = integrate_ensemble(make_members(**base), T=t0, h=0.01)
        y0 = start.final_state[0]
        eps = np.arctan2(np.hypot(y0[1], y0[2]), y0[0])
        psi = np.arctan2(y0[2], y0[1])
        twins = make_members(**base, eps=[eps, eps + 1e-9], psi=psi)
        run = integrate_ensemble(twins, T=0.0 + 60.0, h=0.01, record=[0, 1], record_stride=10)
        a, b = run.trajectories[0], run.trajectories[1]
        sep = np.linalg.norm(a[["M1", "M2", "M3"]].to_numpy() - b[["M1", "M2", "M3"]].to_numpy(),
                             axis=1)
        t = a["t"].to_numpy()
        grow = (sep > 1e-7) & (sep < 1e-3)
        if grow.sum() > 20:
            rates.append(np.polyfit(t[grow], np.log(sep[grow]), 1)[0])
        assert k < 4
    assert len(rates) >= 3
    assert 0.5 * lam1 < np.median(rates) < 2.0 * lam1


@pytest.mark.parametrize("T", [60.3])
def test_layouts_bit_identical_with_lyapunov_and_state_unchanged(T):
    rng = np.random.default_rng(5)
    n = 21
    members = make_members(tau=np.concatenate([[0.0], rng.uniform(0.05, 2.5, n - 1)]),
                           alpha=rng.uniform(0.05, 0.6, n), m=rng.uniform(0.5, 2.5, n),
                           inertia=PAPER_INERTIA, psi=rng.uniform(0, 6, n))
    lanes = integrate_ensemble(members, T=T, h=0.01, lyapunov=True)
    scalar = integrate_ensemble(members, T=T, h=0.01, lyapunov=True, layout="scalar")
    plain = integrate_ensemble(members, T=T, h=0.01)
    assert np.array_equal(lanes.lyapunov, scalar.lyapunov)
    assert np.array_equal(lanes.lyapunov_spread, scalar.lyapunov_spread)
    assert np.array_equal(lanes.final_state, plain.final_state)
    assert np.array_equal(scalar.final_state, plain.final_state)
    assert plain.lyapunov is None
    frame = lanes.features_frame()
    assert {"lyapunov1", "lyapunov2", "lyapunov1_spread", "lyapunov2_spread"} <= set(frame)


def test_lyapunov_refused_in_float32_and_non_bool():
    members = make_members(tau=0.5, alpha=0.3, m=1.5, inertia=PAPER_INERTIA)
    with pytest.raises(DelaymapInputError, match="lyapunov = True: .*float64"):
        integrate_ensemble(members, T=1.0, dtype="float32", lyapunov=True)
    with pytest.raises(DelaymapInputError, match="lyapunov = 1"):
        integrate_ensemble(members, T=1.0, lyapunov=1)


def test_tangent_split_equals_the_tangent_map():
    """The kernels' shared/apply split of the rigid body's tangent map is the same map."""
    from delaymap.models import RIGID_BODY as rb

    rng = np.random.default_rng(2)
    y, yd, dy, dyd = (tuple(rng.normal(size=(4, 3))[k]) for k in range(4))
    p = (0.3, 1 / 0.8, 1 / 0.5, 1 / 0.4)
    s = rb.tangent_shared(y, yd, rb.prepare(yd, p), p)
    np.testing.assert_allclose(rb.tangent_apply(y, yd, s, dy, dyd, p),
                               rb.tangent(y, yd, dy, dyd, p), rtol=1e-14, atol=1e-14)
