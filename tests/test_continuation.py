"""Continuation in tau (delaymap.continuation) and the independent Floquet route
(delaymap.floquet): following an attractor, bracketing its loss, validation, the CLI."""

from __future__ import annotations

import warnings

import numpy as np
import pandas as pd
import pytest
from conftest import PAPER_INERTIA

from delaymap.classify import classify
from delaymap.cli import main
from delaymap.continuation import STEP_COLUMNS, continue_in_tau, delay_grid
from delaymap.continuation_tables import PRIMARY_COLUMNS, loss_kind, primary_loss
from delaymap.errors import DelaymapInputError
from delaymap.floquet import floquet, jacobians, rhs
from delaymap.integrate import integrate_ensemble
from delaymap.members import make_members

PRIMARY = "limit cycle about e1 (symmetric)"


@pytest.fixture(autouse=True)
def _quiet():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        yield


def test_following_keeps_the_primary_cycle_where_a_fresh_start_lands_elsewhere():
    """alpha = 0.3, m = 2: the survey's history reaches the primary cycle at tau = 1.41 and
    another attractor just above (results/default/tables/secondary_check.csv: 1.4109 |
    1.4125, "coexists"). Followed from 1.41, the member at 1.43 stays on the primary cycle
    (seeded from the orbit, "followed"); started fresh at 1.43 it does not."""
    res = continue_in_tau(tau=[1.41, 1.43], alpha=0.3, m=2.0, inertia=PAPER_INERTIA,
                          direction="up")
    steps = res.steps
    assert list(steps.columns) == STEP_COLUMNS
    assert steps["family"].tolist() == [PRIMARY, PRIMARY]
    assert steps["seed"].tolist() == ["fresh", "orbit"]
    assert steps["followed"].tolist() == ["start", "followed"]
    fresh = integrate_ensemble(make_members(tau=[1.43], alpha=0.3, m=2.0,
                                            inertia=PAPER_INERTIA),
                               T=600.0, h=0.01, lyapunov=True)
    fate = classify(fresh)["fate"].iloc[0]
    assert fate.replace("+e", "e").replace("-e", "e") != PRIMARY, fate
    # on the cycle lambda1 = 0 and lambda2 < 0 (it attracts)
    assert (steps["lambda1"].abs() < 0.01).all() and (steps["lambda2"] < -0.02).all()


def test_an_up_sweep_brackets_the_pitchfork_between_consecutive_delays():
    """alpha = 0.25, m = 2: the independent Floquet route (benchmarks/primary_cycle_check.py)
    puts the symmetry-breaking pitchfork of the primary cycle at tau = 1.6823. The up sweep
    1.66, 1.68, 1.70 keeps the cycle to 1.68 and leaves it for the asymmetric cycle at 1.70:
    the loss bracketed by those consecutive delays, kind pitchfork, lambda2 near 0 before."""
    res = continue_in_tau(tau=[1.66, 1.68, 1.70], alpha=0.25, m=2.0, inertia=PAPER_INERTIA,
                          direction="up")
    p = res.primary.iloc[0]
    assert list(res.primary.columns) == PRIMARY_COLUMNS
    assert (p["tau_loss_lo"], p["tau_loss_hi"]) == (1.68, 1.70)
    assert p["tau_loss_lo"] < p["tau_loss"] < p["tau_loss_hi"]
    assert p["tau_loss_lo"] < 1.6823 < p["tau_loss_hi"]
    assert p["kind"] == "pitchfork" and p["replaced_by"].endswith("(asymmetric)")
    assert -0.05 < p["lambda2_before"] < 0
    loss = res.losses.iloc[0]
    assert (loss["attractor"], loss["tau_lo"], loss["tau_hi"]) == (PRIMARY, 1.68, 1.70)


def test_primary_loss_rule_on_a_made_up_sweep():
    """lambda2 linear in tau with its zero at 1.683: the estimate is that zero; a run that
    never leaves has no loss; an equilibrium far from lambda2 = 0 is a jump."""
    tau = np.array([1.60, 1.65, 1.70, 1.75])
    lam = -2.0 * (1.683 - tau)
    fam = np.array([PRIMARY, PRIMARY, "limit cycle about e1 (asymmetric)", "chaotic"])
    fate = np.array(["limit cycle about +e1 (symmetric)"] * 2
                    + ["limit cycle about +e1 (asymmetric)", "chaotic"])
    out = primary_loss(tau, fam, fate, np.ones(4, bool), lam)
    assert out["kind"] == "pitchfork"
    assert (out["tau_loss_lo"], out["tau_loss_hi"]) == (1.65, 1.70)
    assert out["tau_loss"] == pytest.approx(1.683, abs=1e-12)
    assert primary_loss(tau, np.array([PRIMARY] * 4), fate, np.ones(4, bool), lam)["kind"] \
        == "not lost"
    assert loss_kind("equilibrium +e3", -0.3) == "jump"
    assert loss_kind("equilibrium +e3", -0.001) == "fold"
    assert loss_kind("period-2 cycle about +e1", -0.3) == "period doubling"
    assert loss_kind("quasi-periodic", -0.3) == "torus"


def test_an_unsettled_step_inside_the_run_is_passed_over():
    """The cycle, one step not settled, the cycle again, then rest on e3: one run on the
    cycle, lost between its last step (3.825) and the rest (4.025), not at the unsettled step
    and not "replaced by" the cycle itself."""
    tau = np.array([3.425, 3.625, 3.825, 4.025, 4.225])
    fam = np.array([PRIMARY, "not settled", PRIMARY, "equilibrium e3", "equilibrium e3"])
    fate = np.array(["limit cycle about +e1 (symmetric)", "not settled",
                     "limit cycle about +e1 (symmetric)", "equilibrium +e3", "equilibrium +e3"])
    final = np.array([True, False, True, True, True])
    out = primary_loss(tau, fam, fate, final, np.full(5, -0.05))
    assert (out["tau_loss_lo"], out["tau_loss_hi"]) == (3.825, 4.025)
    assert out["replaced_by"] == "equilibrium +e3" and out["kind"] == "jump"


@pytest.mark.parametrize(("kwargs", "name"), [
    (dict(tau=[1.0]), "tau"),
    (dict(tau=[1.0, 0.9]), "tau"),
    (dict(tau=[0.0, 1.0]), "tau"),
    (dict(direction="sideways"), "direction"),
    (dict(span=-1.0), "span"),
    (dict(max_blocks=1), "max_blocks"),
    (dict(m=-2.0), "m"),
    (dict(inertia=(1.0, 0.0, 1.0)), "I2"),
])
def test_bad_input_names_the_parameter(kwargs, name):
    args = dict(tau=[1.0, 1.1], alpha=0.1, m=1.0) | kwargs
    with pytest.raises(DelaymapInputError, match=rf"^{name} = "):
        continue_in_tau(**args)


def test_delay_grid_validates():
    np.testing.assert_allclose(delay_grid(0.5, 1.0, 3), [0.5, 0.75, 1.0])
    for args, name in (((1.0, 0.5, 3), "tau_to"), ((0.5, 1.0, 1), "num"),
                       ((-0.5, 1.0, 3), "tau_from")):
        with pytest.raises(DelaymapInputError, match=rf"^{name} = "):
            delay_grid(*args)


def test_cli_writes_the_tables_and_the_figure(tmp_path, capsys):
    out = tmp_path / "cont"
    code = main(["continue", "--alpha", "0.25", "--m", "2", "--tau-from", "1.6", "--tau-to",
                 "1.62", "--num", "2", "--span", "150", "--max-blocks", "2", "--out",
                 str(out)])
    assert code == 0
    steps = pd.read_csv(out / "continuation.csv")
    assert len(steps) == 4 and set(steps["direction"]) == {"up", "down"}
    assert list(pd.read_csv(out / "primary_cycle.csv").columns) == PRIMARY_COLUMNS
    assert (out / "losses.csv").exists() and (out / "hysteresis.png").stat().st_size > 1000
    code = main(["continue", "--alpha", "0.25", "--m", "2", "--tau-from", "1.6", "--tau-to",
                 "1.5", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "tau_to = 1.5" in err


def test_floquet_jacobians_are_the_derivatives_of_the_rhs():
    rng = np.random.default_rng(3)
    inertia = np.array(PAPER_INERTIA)
    x, xd = rng.normal(size=3), rng.normal(size=3)
    a, b = jacobians(x, xd, 0.3, inertia)
    e = 1e-6
    for k in range(3):
        d = np.eye(3)[k] * e
        np.testing.assert_allclose((rhs(x + d, xd, 0.3, inertia) - rhs(x - d, xd, 0.3, inertia))
                                   / (2 * e), a[:, k], atol=1e-8)
        np.testing.assert_allclose((rhs(x, xd + d, 0.3, inertia) - rhs(x, xd - d, 0.3, inertia))
                                   / (2 * e), b[:, k], atol=1e-8)


def test_floquet_route_on_the_primary_cycle_before_its_pitchfork():
    """alpha = 0.25, m = 2, tau = 1.6: the Floquet route's own integrator finds the symmetric
    cycle with the kernels' period (two different schemes, both O(h^4)); two multipliers
    near 1 (the phase and the |M| Jordan pair), the dominant other one of the half-period
    map real, negative, inside the unit circle (stable, losing stability at a pitchfork),
    its eigenvector antisymmetric (parity -1) and the monodromy's eigenvector of mu^2."""
    r = floquet(1.6, 0.25, 2.0, PAPER_INERTIA)
    kernel = integrate_ensemble(make_members(tau=[1.6], alpha=0.25, m=2.0,
                                             inertia=PAPER_INERTIA), T=600.0, h=0.01)
    lab = classify(kernel).iloc[0]
    assert lab["fate"] == "limit cycle about +e1 (symmetric)" and r.symmetric
    assert r.period == pytest.approx(lab["period"], rel=1e-4)
    assert np.sum(np.abs(r.multipliers - 1) < 0.01) == 2
    assert r.kind == "pitchfork" and -1 < r.mu.real < -0.2 and r.mu.imag == 0
    assert r.parity == pytest.approx(-1.0, abs=1e-6) and r.monodromy_gap < 1e-6
    assert r.residual < 1e-5


def test_floquet_cross_product_of_two_vectors_has_numpys_bits():
    """The rhs and the Jacobians take a x b of two 3-vectors written out (numpy's own
    np.cross costs most of the Floquet route's time on single vectors): the same bits as
    np.cross, one vector or rows of them."""
    from delaymap.floquet import _cross

    rng = np.random.default_rng(11)
    a, b = rng.normal(size=(200, 3)) * 10.0 ** rng.integers(-8, 8, (200, 1)), rng.normal(
        size=(200, 3))
    for u, v in zip(a, b, strict=True):
        assert np.array_equal(_cross(u, v), np.cross(u, v))
    assert np.array_equal(_cross(a, b), np.cross(a, b))


def test_the_half_period_map_alone_gives_the_full_routes_kind_bit_for_bit():
    """floquet(half_period_only=True), which the continuation's kinds use, forms H over K / 2
    steps and skips the monodromy's spectrum: on a symmetric cycle its mu, rho, kind, period,
    amplitude, residual and orbit are the full computation's exactly."""
    full = floquet(1.75, 0.25, 2.0, PAPER_INERTIA)
    half = floquet(1.75, 0.25, 2.0, PAPER_INERTIA, half_period_only=True)
    assert full.symmetric and half.symmetric and full.kind == "pitchfork"
    for name in ("mu", "rho", "kind", "period", "amplitude", "residual"):
        assert getattr(half, name) == getattr(full, name), name
    assert np.array_equal(half.history[0], full.history[0])
    assert len(half.multipliers) == 0 and np.isnan(half.parity) and len(full.multipliers) == 8


def test_a_followed_rest_is_left_where_its_rotation_turns_unstable():
    """alpha = 0.05, m = 1: the down sweep from tau = 5 rests on -e3, whose rotation the exact
    axis theory calls stable down to tau ~ 2.1 and unstable below. An exact rest holds no
    perturbation, so a member seeded from it would sit there for hundreds of time units; the
    successor of a rest starts tilted from it instead, and every rest the sweep reports is a
    stable one by the theory (an independent route: the characteristic roots of that axis)."""
    from delaymap.theory import axis_theory

    taus = [1.825, 2.025, 2.225, 3.0, 4.0, 5.0]
    steps = continue_in_tau(tau=taus, alpha=0.05, m=1.0, direction="down", span=200.0,
                            max_blocks=4).steps
    assert steps["fate"].iloc[0] == "equilibrium -e3"
    assert (steps["seed"].iloc[1:4] == "tilted").all()
    rest = steps[steps["fate"].str.match(r"equilibrium [+-]e[123]$") & steps["final"]]
    rest = rest[rest["fate"] != "equilibrium +e1"]
    th = axis_theory(rest["tau"].to_numpy(), rest["alpha"].to_numpy(), rest["m"].to_numpy(),
                     rest["I1"].to_numpy(), rest["I2"].to_numpy(), rest["I3"].to_numpy(),
                     rest["fate"].str[-1].astype(int).to_numpy())
    assert th["predicted_stable"].all(), rest[["tau", "fate"]]
    at = steps.set_index("tau")["fate"]
    assert at[2.225] == "equilibrium -e3" and at[2.025] != "equilibrium -e3"


def test_a_loss_to_a_distant_cycle_is_named_by_its_floquet_multiplier():
    """alpha = 0.35, m = 2: lambda2 -> 0 at the loss, but the asymmetric cycle born there does
    not last (not final one step on) and the sweep lands on a cycle crossing the equator; from
    the successor alone that reads "fold". The half-period map at the last step on the cycle
    has mu real < 0 (a multiplier through +1 that breaks the half-period symmetry): a
    pitchfork, as the independent Floquet bisection finds it at tau = 1.52845
    (`python benchmarks/primary_cycle_check.py 0.35,2 --tau-to 1.8`, 2026-12-20)."""
    taus = np.round(np.arange(1.2, 1.5501, 0.01), 4)
    primary = continue_in_tau(tau=taus, alpha=0.35, m=2.0, direction="up").primary.iloc[0]
    assert primary["tau_loss_lo"] <= 1.52845 <= primary["tau_loss_hi"]
    assert (primary["kind"], primary["kind_from"]) == ("pitchfork", "Floquet")
    assert primary["replaced_by"] == "limit cycle crossing the equator"
