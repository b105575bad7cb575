"""The heavy top from the command line: ``delaymap theory --model heavy_top`` against both routes
of its theory, ``delaymap simulate --model heavy_top`` against the exact spectral abscissa and
the package's own numpy integrator (models/heavy_top/reference.py), and its input errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

from delaymap.cli import main
from delaymap.models.heavy_top import equations, reference, theory

TOP = ["--model", "heavy_top", "--alpha", "0.1", "--inertia", "0.5", "0.5", "0.8", "--m", "3",
       "--c", "1"]
INERTIA = (0.5, 0.5, 0.8)


def _json(capsys, argv) -> dict:
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_theory_gives_tau_star_and_intervals_that_the_generator_confirms(capsys):
    """tau* and the stability intervals come from the characteristic equation (route 1); the
    sign of the collocated generator's abscissa (route 2, sharing no formula) on a fine grid of
    delays must agree with them, and the spectrum printed at --tau is route 2's."""
    r = _json(capsys, ["theory", *TOP, "--tau-max", "3", "--tau", "0.5", "--json"])
    assert r["tau_star"] == pytest.approx(theory.tau_star(0.1, INERTIA, 3.0, 1.0, 3.0))
    assert r["tau_star"] == pytest.approx(0.44468, abs=1e-5)  # the README's figure
    assert r["stable_at_zero"] and r["unstable_at_zero"] == 0
    assert r["crossings"][0]["tau"] == pytest.approx(r["tau_star"])
    assert r["crossings"][0]["direction"] == 1
    tau = np.linspace(0.01, 2.99, 150)
    inside = np.zeros_like(tau, dtype=bool)
    for lo, hi in r["stable_intervals"]:
        inside |= (tau > lo) & (tau < hi)
    s = np.array([theory.spectral_abscissa(t, 0.1, INERTIA, 3.0, 1.0) for t in tau])
    assert np.array_equal(inside, s < 0)
    assert r["spectral_abscissa"] == pytest.approx(
        theory.spectral_abscissa(0.5, 0.1, INERTIA, 3.0, 1.0), rel=1e-9)
    assert r["spectral_abscissa"] > 0  # past tau*


def test_theory_of_a_top_unstable_without_delay_names_no_tau_star(capsys):
    """The prolate top I = (1, 1, 0.5), m = 3, c = 1 falls without delay (its ODE has roots
    with Re > 0, the count the table prints): no tau*, no stable interval, said in words."""
    argv = ["theory", "--model", "heavy_top", "--alpha", "0.1", "--inertia", "1", "1", "0.5",
            "--m", "3", "--c", "1", "--tau-max", "3"]
    r = _json(capsys, [*argv, "--json"])
    count = theory.unstable_count_at_zero(0.1, (1.0, 1.0, 0.5), 3.0, 1.0)
    assert count > 0 and r["unstable_at_zero"] == count and not r["stable_at_zero"]
    assert r["tau_star"] is None and r["stable_intervals"] == []
    assert main(argv) == 0
    assert "tau* = none (unstable at tau = 0)" in capsys.readouterr().out


def test_simulate_a_sleeping_top_decays_at_the_exact_rate_and_matches_the_reference(capsys):
    """tau = 0.3 < tau*: the kernels' member returns to the sleeping top at the exact spectral
    abscissa's rate, and its state at T = 50 equals the package's numpy RK4 (an own loop over
    the same scheme: Hermite midpoints of the past) to rounding."""
    out = _json(capsys, ["simulate", *TOP, "--tau", "0.3", "--json"])
    s = theory.spectral_abscissa(0.3, 0.1, INERTIA, 3.0, 1.0)
    assert out["label"] == "converging" and out["model_fate"] == "sleeping"
    assert out["growth_rate"] == pytest.approx(s, rel=0.02)
    assert out["state_names"] == ["M1", "M2", "M3", "G1", "G2", "G3"]
    assert out["norm_drift"] < 1e-10 and out["energy_final"] is None
    assert set(out) >= {"last_window_max_abs_G1", "last_window_max_abs_G2"}
    short = _json(capsys, ["simulate", *TOP, "--tau", "0.3", "--T", "50", "--T-max", "50",
                           "--no-error-estimate", "--json"])
    ref = reference.integrate(reference.tilted(3.0, 0.05), equations.params(0.1, INERTIA, 1.0),
                              0.3, 50.0, 0.01, stride=5000)
    assert short["horizon"] == 50.0
    np.testing.assert_allclose(short["final_state"], ref.y[-1], rtol=0, atol=1e-10)


def test_simulate_names_a_steady_precession_that_the_reference_confirms(capsys):
    """tau = 1.2: the top leaves the vertical and precesses steadily (the report's word). The
    numpy integrator to T = 250 at h = 0.02 (another step) agrees: over [150, 250] the tilt
    stays within 0.5 degrees (PRECESSION_RANGE_DEG), at the kernels' cos(tilt), with the
    kernels' period (the zero crossings of Gamma1); lambda1 = 0 (the flow direction) and
    lambda2 < 0: a stable cycle."""
    out = _json(capsys, ["simulate", *TOP, "--tau", "1.2", "--lyapunov",
                         "--no-error-estimate", "--json"])
    assert out["model_fate"] == "precessing" and out["label"] == "periodic"
    assert abs(out["lyapunov"][0]) < 1e-3 and out["lyapunov"][1] < -0.01
    ref = reference.integrate(reference.tilted(3.0, 0.05), equations.params(0.1, INERTIA, 1.0),
                              1.2, 250.0, 0.02, stride=1)
    late = ref.t >= 150.0
    g1, g3 = ref.y[late, 3], ref.y[late, 5]
    tilt = np.degrees(np.arccos(np.clip(g3, -1, 1)))
    assert tilt.max() - tilt.min() < 0.5
    assert g3.mean() == pytest.approx(out["last_window_mean"][5], abs=1e-3)
    t = ref.t[late]
    up = np.flatnonzero((g1[:-1] < 0) & (g1[1:] >= 0))
    crossings = t[up] - g1[up] * (t[up + 1] - t[up]) / (g1[up + 1] - g1[up])
    assert np.mean(np.diff(crossings)) == pytest.approx(out["period"], rel=0.01)


@pytest.mark.parametrize("argv, word", [
    (["simulate", *TOP[:-2], "--tau", "0.3"], "--c"),
    (["theory", "--model", "heavy_top", "--alpha", "0.1", "--m", "3", "--c", "1"], "--inertia"),
    (["simulate", "--model", "heavy_top", "--alpha", "0", "--inertia", "0.5", "0.5", "0.8",
      "--m", "3", "--c", "1", "--tau", "0.3"], "alpha"),
    (["theory", "--model", "heavy_top", "--alpha", "0.1", "--inertia", "0.5", "-0.5", "0.8",
      "--m", "3", "--c", "1"], "inertia"),
    (["simulate", "--model", "landau_lifshitz", "--lambda", "0.1", "--B", "1", "--tau", "1",
      "--alpha", "0.2"], "alpha"),
])
def test_bad_heavy_top_arguments_are_refused_in_one_line(argv, word, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and word in err[0], err


@pytest.mark.parametrize("model", ["rigid_body", "heavy_top"])
def test_the_trajectory_plot_draws_each_models_own_deviation_angle(model, monkeypatch):
    """simulate's plot: the top panel is the model's deviation angle (from e1 for the sphere
    models, the figure axis's tilt for the top), the bottom one the observed components over
    their sphere's radius; a trajectory of known angles theta gives theta back."""
    import pandas as pd

    from delaymap import figures_members
    from delaymap.models import MODELS

    shown = []
    monkeypatch.setattr(figures_members, "save_figure", lambda fig, path: shown.append(fig))
    geometry = MODELS[model].geometry
    theta = np.linspace(0.01, 3.0, 50)
    m = 2.0
    if model == "rigid_body":  # M = m (cos theta, sin theta, 0)
        cols = {"M1": m * np.cos(theta), "M2": m * np.sin(theta), "M3": 0 * theta}
    else:  # Gamma = (sin theta, 0, cos theta), M = m Gamma
        g = np.stack([np.sin(theta), 0 * theta, np.cos(theta)])
        cols = {**{f"M{k + 1}": m * g[k] for k in range(3)},
                **{f"G{k + 1}": g[k] for k in range(3)}}
    traj = pd.DataFrame({"t": np.arange(theta.size, dtype=float), **cols})
    figures_members.plot_trajectory(traj, m, "unused.png", geometry)
    top, bottom = shown[0].axes
    np.testing.assert_allclose(top.lines[0].get_ydata(), theta, rtol=1e-12)
    radius = m if model == "rigid_body" else 1.0
    first = geometry.names[geometry.observed[0]]
    np.testing.assert_allclose(bottom.lines[0].get_ydata(), traj[first] / radius, rtol=1e-15)


def test_the_model_may_be_named_as_its_preset_is(capsys):
    """``--model heavy-top`` (the preset's spelling) is ``--model heavy_top``; a name that is
    neither is refused by argparse (exit 2) with the choices."""
    argv = ["theory", "--alpha", "0.1", "--inertia", "0.5", "0.5", "0.8", "--m", "3", "--c", "1",
            "--tau-max", "3", "--json"]
    assert (_json(capsys, [*argv, "--model", "heavy-top"])
            == _json(capsys, [*argv, "--model", "heavy_top"]))
    with pytest.raises(SystemExit) as exit_:
        main([*argv, "--model", "heavy-tops"])
    assert exit_.value.code == 2
    assert "heavy_top" in capsys.readouterr().err
