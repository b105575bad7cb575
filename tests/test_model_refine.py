"""Boundary refinement for every model (delaymap.refine through the spec's row columns): the
Landau-Lifshitz equation and the heavy top bisect their stability switches like the rigid body,
store and resume the levels, and their reports bracket every switch to spacing / 2**K.

Independent route: the exact stability switches of each model's closed-form / characteristic-
equation theory (models/*/theory.py), not the kernels' output.
"""

from __future__ import annotations

import hashlib

import numpy as np
import pandas as pd
import pytest

from delaymap.models.heavy_top import theory as ht_theory
from delaymap.models.landau_lifshitz import theory as ll_theory
from delaymap.refine import level_members, result_columns
from delaymap.spec import spec_from_dict
from delaymap.survey import run_survey

K = 3
LL_SPACING = 0.2
LL = {"model": "landau_lifshitz",
      "grid": {"tau": {"start": 1.0, "stop": 2.2, "num": 7}, "lambda": 0.1, "B": 1.0,
               "branch": [-1, 1]},
      "initial": {"eps": 0.05}, "integration": {"T": 100.0, "h": 0.01}}
HT_SPACING = 0.05
HT = {"model": "heavy_top",
      "grid": {"tau": {"start": 0.0, "stop": 0.9, "num": 19}, "alpha": 0.1,
               "inertia": [[0.5, 0.5, 0.8]], "c": [1.0, -1.0], "m": 3.0},
      "initial": {"eps": 0.05}, "integration": {"T": 150.0, "h": 0.01}}


def _run(tmp_path_factory, base: dict, name: str, refine: int):
    out = tmp_path_factory.mktemp(name) / "survey"
    spec = spec_from_dict({**base, "run": {"out": str(out), "refine": refine}})
    run_survey(spec, progress=False)
    return out, spec


@pytest.fixture(scope="module")
def ll_refined(tmp_path_factory):
    return _run(tmp_path_factory, LL, "ll", K)


@pytest.fixture(scope="module")
def ht_refined(tmp_path_factory):
    return _run(tmp_path_factory, HT, "ht", 2)


def test_row_columns_are_every_member_column_but_tau():
    spec = spec_from_dict(LL)
    assert spec.row_columns == ["gamma", "lambda", "B", "branch", "m", "eps", "psi"]
    assert spec_from_dict(HT).row_columns == ["alpha", "I1", "I2", "I3", "c", "m", "eps",
                                              "psi"]
    assert not spec.refines_primary_cycle


def test_other_models_do_not_bisect_the_rigid_body_primary_cycle():
    spec = spec_from_dict(LL)
    row = dict(zip(spec.row_columns, [1.0, 0.1, 1.0, 1.0, 1.0, 0.05, 0.0], strict=True))
    # Same label and growth sign, fates the rigid body's primary cycle and not: a secondary
    # boundary for the rigid body, nothing for Landau-Lifshitz.
    known = pd.DataFrame([
        {"member_id": 0, "tau": 1.0, **row, "label": "periodic",
         "fate": "limit cycle about e1 (symmetric)", "growth_rate": 0.1},
        {"member_id": 1, "tau": 1.2, **row, "label": "periodic",
         "fate": "limit cycle about e2", "growth_rate": 0.1},
    ])[result_columns(spec)]
    assert level_members(known, 2, spec).empty
    flipped = known.assign(growth_rate=[-0.1, 0.1])
    np.testing.assert_allclose(level_members(flipped, 2, spec)["tau"], [1.1])


def _exact_ll(row) -> list[float]:
    out = []
    for lo, hi in ll_theory.stability_intervals(1.0, row.lam, 1.0, 1.0, row.branch, 2.2):
        out += [x for x in (lo, hi) if 1.0 < x < 2.2]
    return out


def test_ll_levels_are_stored_with_their_ids_and_bracket_every_switch(ll_refined):
    out, spec = ll_refined
    levels = sorted((out / "refined").glob("level-*.parquet"))
    refined = pd.concat([pd.read_parquet(p) for p in levels], ignore_index=True)
    assert sorted(refined["level"].unique()) == list(range(1, K + 1))
    assert refined["member_id"].min() == spec.n_members
    assert refined["member_id"].is_unique
    boundary = pd.read_csv(out / "tables" / "boundary.csv").rename(columns={"lambda": "lam"})
    assert len(boundary) == 2
    for row in boundary.itertuples():
        (exact,) = _exact_ll(row)  # one switch per row in (1, 2.2): loss at -1, gain at +1
        assert row.widest_bracket <= LL_SPACING / 2**K + 1e-12
        assert row.spacing == pytest.approx(LL_SPACING)  # the grid's, not the levels'
        assert abs(row.tau_first_sim - exact) <= LL_SPACING / 2**K
    report = (out / "report.md").read_text()
    assert f"Refinement: {K} rounds of bisection in tau ({len(refined)} members" in report


def test_ll_grid_only_brackets_are_the_spacing(tmp_path_factory):
    out, _ = _run(tmp_path_factory, LL, "ll0", 0)
    boundary = pd.read_csv(out / "tables" / "boundary.csv")
    np.testing.assert_allclose(boundary["widest_bracket"], LL_SPACING)
    assert "Brackets: no refinement (grid only)" in (out / "report.md").read_text()


def test_a_lost_ll_level_chunk_is_recomputed_bit_for_bit(ll_refined, tmp_path):
    import shutil

    out, spec = ll_refined
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    victim = sorted((copy / "refined").glob("level-02-*.parquet"))[0]
    digest = hashlib.sha256(victim.read_bytes()).hexdigest()
    victim.unlink()
    with pytest.warns(UserWarning, match="recomputing"):
        run_survey(spec.replace(out=str(copy)), progress=False)
    assert hashlib.sha256(victim.read_bytes()).hexdigest() == digest


def test_heavy_top_first_loss_bracketed_to_a_quarter_spacing(ht_refined):
    out, _ = ht_refined
    boundary = pd.read_csv(out / "tables" / "boundary.csv")
    for row in boundary.itertuples():
        exact = ht_theory.tau_star(row.alpha, (row.I1, row.I2, row.I3), row.m, row.c, 0.9)
        assert row.widest_bracket <= HT_SPACING / 4 + 1e-12
        assert abs(row.tau_first_sim - exact) <= HT_SPACING / 4
