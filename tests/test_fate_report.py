"""Fates in the survey and its report: the [features] lyapunov switch, the fate table, words,
maps, Lyapunov maps, other-axis equilibria against their theory, multistability, step
control and the error sample."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from delaymap.spec import spec_from_dict
from delaymap.store import load_survey
from delaymap.survey import run_survey
from delaymap.theory import axis_theory

# I = (1, 0.45, 0.9), alpha = 0.01, m = 4, tau = 0.6: eps = 0.5 settles on -e1, eps = 1.2 on
# +e2 (checked with `delaymap simulate`), so that point is bistable.
INERTIA = [1.0, 0.45, 0.9]


def bistable_spec():
    return spec_from_dict({
        "grid": {"tau": [0.3, 0.6], "alpha": [0.01], "m": [4.0], "inertia": INERTIA},
        "initial": {"eps": [0.5, 1.2]},
        "integration": {"T": 400.0, "h": 0.01},
        "features": {"lyapunov": True},
        "run": {"chunk_size": 2},
    })


@pytest.fixture(scope="module")
def survey(tmp_path_factory):
    out = tmp_path_factory.mktemp("fates")
    run_survey(bistable_spec(), out, progress=False)
    return out


def test_stored_rows_carry_finite_exponents(survey):
    df = load_survey(survey)
    for col in ("lyapunov1", "lyapunov2", "lyapunov1_spread", "lyapunov2_spread",
                "step_limited"):
        assert col in df.columns, col
    assert np.isfinite(df["lyapunov1"]).all() and np.isfinite(df["lyapunov2"]).all()


def test_fate_table_words_and_figures(survey):
    df = load_survey(survey)
    fates = pd.read_csv(survey / "tables" / "fates.csv")
    total = fates.iloc[-1]
    assert total["alpha"] == "all"
    for fate, n in df["fate"].value_counts().items():
        assert int(total[fate]) == n
    text = (survey / "report.md").read_text()
    assert "## What the body does (fates)" in text
    words = [line for line in text.splitlines() if line.startswith("**m = 4**")]
    assert len(words) == 1
    assert any(f in words[0] for f in df["fate"].unique())
    for name in ("fate_map", "lambda1_map", "lambda2_map", "basin"):
        assert (survey / "figures" / f"{name}.png").stat().st_size > 1000, name
        assert f"figures/{name}.png" in text


def test_multistability_flags_the_bistable_point(survey):
    df = load_survey(survey)
    point = df[df["tau"] == 0.6].set_index("eps")["fate"]
    assert point[0.5] == "equilibrium -e1" and point[1.2] == "equilibrium +e2"
    multi = pd.read_csv(survey / "tables" / "multistability.csv")
    flagged = multi[multi["tau"] == 0.6]
    assert len(flagged) == 1 and flagged["n_fates"].iloc[0] == 2
    assert "equilibrium -e1" in flagged["fates"].iloc[0]
    # points flagged are exactly those whose eps members differ
    differ = df.groupby("tau")["fate"].nunique()
    assert sorted(multi["tau"]) == sorted(differ[differ > 1].index)


def test_other_axis_members_agree_with_that_axis_theory(survey):
    df = load_survey(survey)
    at_rest = df[(df["label"] == "divergent") & df["fate"].str.startswith("equilibrium ")
                 & (df["fate"] != "equilibrium +e1")]
    table = pd.read_csv(survey / "tables" / "other_axis.csv")
    assert sorted(table["member_id"]) == sorted(at_rest["member_id"])
    assert len(table) >= 2
    axis = table["fate"].str[-1].astype(int)
    assert (table["axis"] == axis).all()
    theory = axis_theory(table["tau"], table["alpha"], table["m"], table["I1"], table["I2"],
                         table["I3"], table["axis"])
    np.testing.assert_allclose(table["spectral_abscissa"], theory["spectral_abscissa"])
    assert table["predicted_stable"].all()
    # at rest on a stable rotation, the largest exponent is that rotation's spectral abscissa
    lam1 = df.set_index("member_id").loc[table["member_id"], "lyapunov1"].to_numpy()
    np.testing.assert_allclose(lam1, table["spectral_abscissa"], atol=0.01)
    text = (survey / "report.md").read_text()
    assert f"predicts it stable for {len(table)} of them (all agree" in text


def test_step_limited_and_error_sample_in_report(survey):
    df = load_survey(survey)
    text = (survey / "report.md").read_text()
    assert f"Step control: {int(df['step_limited'].sum())} members" in text
    run = json.loads((survey / "run.json").read_text())
    sample = run["error_sample"]
    assert sample["n"] == len(df) and np.isfinite(sample["max"])
    assert sample["median"] <= sample["max"]
    table = pd.read_csv(survey / "tables" / "error_sample.csv")
    assert len(table) == len(df)
    assert f"max {sample['max']:.3g}, median {sample['median']:.3g}" in text
    assert "on 4 sampled members (Richardson h vs h/2" in text
    assert "invariant check" in text
