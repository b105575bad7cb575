"""Small-grid surveys across the Hopf boundary agree with the exact theory.

Each survey has at most a few hundred members; outside the boundary band (members too close to
the boundary to be decided within T) every label must match the exact linear stability, and
the simulated critical delay must lie within one grid spacing of tau*.
"""

from __future__ import annotations

import numpy as np
import pytest

from delaymap.report_agreement import join_theory
from delaymap.report_boundary import boundary_table
from delaymap.spec import spec_from_dict
from delaymap.store import load_survey
from delaymap.survey import run_survey

SURVEYS = {
    "paper inertia": ({"tau": {"start": 0.0, "stop": 1.6, "num": 33}, "alpha": [0.2, 0.45],
                       "m": [1.0, 2.0], "inertia": [0.8, 0.5, 0.4]}, 0.05),
    "second inertia": ({"tau": {"start": 0.0, "stop": 2.0, "num": 41}, "alpha": [0.3],
                        "m": [1.0, 1.5], "inertia": [1.0, 0.7, 0.3]}, 0.05),
    # alpha m = 0.2: stable on [0, 0.67), unstable, stable again on (3.06, 3.36).
    "stability regained": ({"tau": {"start": 0.0, "stop": 3.6, "num": 73}, "alpha": [0.1],
                            "m": [2.0], "inertia": [0.8, 0.5, 0.4]}, 0.01),
}


def _survey(tmp_path, name):
    grid, eps = SURVEYS[name]
    spec = spec_from_dict({"grid": grid, "initial": {"eps": eps},
                           "integration": {"T": 200.0, "h": 0.01}})
    assert spec.n_members <= 300
    run_survey(spec, tmp_path / "survey", progress=False, report=False)
    joined = join_theory(load_survey(tmp_path / "survey"), spec.T)
    return joined, boundary_table(joined)


@pytest.mark.parametrize("name", list(SURVEYS))
def test_labels_and_boundary_agree_with_theory(tmp_path, name):
    joined, boundary = _survey(tmp_path, name)
    outside = joined[~joined["in_band"]]
    assert len(outside) >= 0.9 * len(joined)
    bad = outside[~outside["agrees"]]
    assert bad.empty, bad[["tau", "alpha", "m", "spectral_abscissa", "label", "fate"]]
    assert np.isfinite(boundary["tau_sim"]).all()
    assert (np.abs(boundary["tau_sim"] - boundary["tau_star"]) <= boundary["spacing"]).all()


def test_regained_stability_switches_match(tmp_path):
    _, boundary = _survey(tmp_path, "stability regained")
    row = boundary.iloc[0]
    sim = [float(x) for x in row["switches_sim"].split()]
    exact = [float(x) for x in row["switches_exact"].split()]
    assert len(sim) == len(exact) == 3  # lost, regained, lost again
    assert np.sign(sim).tolist() == np.sign(exact).tolist() == [1, -1, 1]
    spacing = 3.6 / 72
    assert np.all(np.abs(np.abs(sim) - np.abs(exact)) <= spacing)
