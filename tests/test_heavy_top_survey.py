"""The heavy top's survey path: spec, kernels, fates and report against its exact theory.

Independent routes: the exact stability intervals of the sleeping top (the characteristic
equation, route 1 of models/heavy_top/theory.py) for the verdicts and tau*, and the kernels'
final states against the numpy reference integrator of the package (no seam code).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from delaymap.errors import DelaymapInputError
from delaymap.models.heavy_top import reference, theory
from delaymap.models.heavy_top.fates import top_fates
from delaymap.models.heavy_top.model import HEAVY_TOP
from delaymap.spec import load_spec, spec_from_dict
from delaymap.store import load_survey
from delaymap.survey import run_survey

SMALL = {"model": "heavy_top",
         "grid": {"tau": {"start": 0.0, "stop": 0.9, "num": 19}, "alpha": 0.1,
                  "inertia": [[0.5, 0.5, 0.8]], "c": [1.0, -1.0], "m": 3.0},
         "initial": {"eps": 0.05}, "integration": {"T": 150.0, "h": 0.01}}


@pytest.fixture(scope="module")
def survey(tmp_path_factory):
    out = tmp_path_factory.mktemp("ht") / "survey"
    spec = spec_from_dict({**SMALL, "run": {"out": str(out)}})
    run_survey(spec, progress=False)
    return out, spec


def test_preset_loads_and_round_trips():
    spec = load_spec(preset="heavy-top")
    assert spec.model == "heavy_top" and spec.n_members == 61 * 2 * 2 * 2
    assert spec_from_dict(spec.to_dict()) == spec


@pytest.mark.parametrize("key, value, field", [
    ("alpha", 0.0, "grid.alpha"), ("m", -1.0, "grid.m"),
    ("inertia", [[0.5, 0.0, 0.8]], "grid.inertia"), ("tau", -0.1, "grid.tau")])
def test_bad_grid_values_are_refused_by_name(key, value, field):
    bad = {**SMALL, "grid": {**SMALL["grid"], key: value}}
    with pytest.raises(DelaymapInputError, match=field):
        spec_from_dict(bad)


def test_map_agrees_with_the_exact_theory_and_tau_star_within_a_spacing(survey):
    out, spec = survey
    boundary = pd.read_csv(out / "tables" / "boundary.csv")
    agreement = pd.read_csv(out / "tables" / "agreement.csv")
    assert agreement.iloc[-1]["agreement_outside"] >= 0.99
    spacing = 0.05
    for row in boundary.itertuples():
        exact = theory.tau_star(row.alpha, (row.I1, row.I2, row.I3), row.m, row.c, 0.9)
        assert row.tau_first_exact == pytest.approx(exact, rel=1e-7)  # CSVs hold 8 digits
        assert abs(row.tau_first_sim - exact) <= spacing
    assert "heavy top" in (out / "report.md").read_text()
    assert (out / "figures" / "stability_map.png").stat().st_size > 0


def test_stored_final_states_match_the_numpy_reference(survey):
    out, spec = survey
    frame = load_survey(out).sort_values("member_id")
    for i in (0, 5, 12, 30):
        row = frame.iloc[i]
        if row["horizon"] != spec.T:  # continued past T: compare the first block only
            continue
        y0 = reference.tilted(3.0, 0.05)  # psi = 0: the tilt about e1
        p = HEAVY_TOP.kernel_params(frame.iloc[[i]])[0]
        ref = reference.integrate(y0, p, float(row["tau"]), spec.T, h_max=0.01)
        got = row[["M1_T", "M2_T", "M3_T", "G1_T", "G2_T", "G3_T"]].to_numpy(dtype=float)
        assert np.abs(got - ref.y[-1]).max() < 1e-9


def test_fates_are_named_for_the_top():
    frame = pd.DataFrame({
        "c": [1.0, -1.0, 1.0, 1.0, 1.0, 1.0],
        "label": ["converging", "converging", "periodic", "periodic", "periodic", "periodic"],
        "fate": ["converging"] * 2 + ["limit cycle"] * 4,
        "fate_converged": [True] * 6,
        "last_min_G3": [1.0, 1.0, 0.6131, 0.64, -0.3, -0.999],
        "last_max_G3": [1.0, 1.0, 0.6132, 0.73, 0.88, -0.99]})
    assert list(top_fates(frame)) == ["sleeping", "hanging spin", "precessing", "nutating",
                                      "tumbling", "fallen over to hanging"]


def test_row_boundaries_count_a_caught_unresolvable_switch_and_refuse_an_extra_one():
    from delaymap.row_boundaries import boundary_row

    tau = np.round(np.arange(0.0, 2.01, 0.1), 10)
    lost_at, regained_at = 0.55, 1.95  # the second's band runs into the end of the range
    stable = (tau < lost_at) | (tau > regained_at)
    g = pd.DataFrame({"tau": tau, "simulated": np.where(stable, "stable", "unstable"),
                      "growth_rate": np.where(stable, -0.1, 0.1),
                      "in_band": tau > 1.85})
    exact = [(lost_at, +1), (regained_at, -1)]
    row = boundary_row(g, exact)
    assert row["n_unresolved"] == 1 and row["n_extra"] == 0 and row["within_spacing"]
    wrong = boundary_row(g, [(lost_at, +1)])  # the theory has no second switch
    assert wrong["n_extra"] == 1 and not wrong["within_spacing"]
