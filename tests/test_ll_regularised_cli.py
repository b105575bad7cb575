"""The regularised Landau-Lifshitz variant from the command line: ``delaymap theory --model
landau_lifshitz_regularised`` (the linear part of (2.4), the precession cones in closed form)
and ``delaymap simulate`` on a cone, against the cone's formula; the shared flags."""

from __future__ import annotations

import json
import math

import pytest

from delaymap.choices import MODEL_CLI
from delaymap.cli import main
from delaymap.cli_theory import model_cli

REG = ["--model", "landau_lifshitz_regularised", "--lambda", "0.1", "--B", "1"]
TAU = 1.6  # past tau* = pi / (2 (gamma + |lambda| / m)) = 1.428 for gamma = |B| = m = 1


def _json(capsys, argv) -> dict:
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def _cone_angle(tau: float, gamma=1.0, lam=0.1, B=1.0, m=1.0) -> float:
    """The k = 0 cone of the branch stable at tau = 0, by the formula of the theory module's
    docstring: cos a = m (pi / (2 tau |B|) - gamma) / |lambda|."""
    return math.acos(m * (math.pi / (2 * tau * B) - gamma) / abs(lam))


def test_theory_has_the_linear_part_of_2_4_and_the_closed_form_cone(capsys):
    reg = _json(capsys, ["theory", *REG, "--tau-max", "4", "--tau", str(TAU), "--json"])
    paper = _json(capsys, ["theory", "--model", "landau_lifshitz", "--lambda", "0.1", "--B",
                           "1", "--tau-max", "4", "--json"])
    for key in ("tau_star", "stable_intervals", "crossings", "branch", "sigma"):
        assert reg[key] == paper[key], key
    assert reg["tau_star"] == pytest.approx(math.pi / (2 * 1.1))
    assert "hopf" not in reg  # (2.4)'s coefficients are not the variant's
    assert reg["model"] == "landau_lifshitz_regularised"
    cone = reg["attracting_cone"]
    assert cone["stable"] and cone["k"] == 0
    assert cone["angle"] == pytest.approx(_cone_angle(TAU), rel=1e-12)
    assert cone["period"] == pytest.approx(4 * TAU, rel=1e-12)  # w tau = pi / 2
    below = _json(capsys, ["theory", *REG, "--tau", "1.3", "--json"])
    assert below["cones"] == [] and below["attracting_cone"] is None  # before tau*


def test_simulate_settles_on_the_cone_the_formula_gives(capsys):
    """The kernels' member at tau = 1.6 ends on a stable cycle; its late-half mean of M1 / m
    is the cone's cos a (the transverse part averages out), its period 4 tau."""
    out = _json(capsys, ["simulate", *REG, "--tau", str(TAU), "--no-error-estimate", "--json"])
    assert out["label"] == "periodic" and out["fate_converged"]
    assert out["model"] == "landau_lifshitz_regularised" and out["branch"] == -1.0
    angle = math.acos(out["last_window_mean"][0])
    assert math.degrees(angle) == pytest.approx(math.degrees(_cone_angle(TAU)), abs=0.05)
    assert out["period"] == pytest.approx(4 * TAU, rel=1e-6)
    # RK4 keeps |M| to its local error only: 1.8e-9 after the 320,000 steps to T_max = 3200
    assert out["horizon"] == 3200.0 and out["norm_drift"] < 1e-8


def test_a_model_that_borrows_flags_borrows_them_from_one_that_adds_them():
    """FLAGS_FROM names a model whose module adds its flags to the parser itself."""
    for name in MODEL_CLI:
        source = getattr(model_cli(name), "FLAGS_FROM", None)
        if source is not None:
            assert source in MODEL_CLI and getattr(model_cli(source), "FLAGS_FROM", None) is None
            assert callable(model_cli(source).add_arguments)


@pytest.mark.parametrize("argv, word", [
    (["simulate", "--model", "landau_lifshitz_regularised", "--lambda", "0.1", "--tau", "1"],
     "--B"),
    (["theory", "--model", "landau_lifshitz_regularised", "--lambda", "0", "--B", "1"],
     "lambda"),
    (["simulate", *REG, "--tau", "1", "--inertia", "1", "1", "1"], "inertia"),
])
def test_bad_arguments_are_refused_in_one_line(argv, word, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and word in err[0], err
