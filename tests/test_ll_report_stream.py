"""The Landau-Lifshitz report's one pass over its chunks (models/landau_lifshitz/digest.py):
its tables are those of the whole survey read at once and grouped by row (the route the report
took before it streamed), on a store of many small chunks."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from delaymap.models.landau_lifshitz.basin import basin_table
from delaymap.models.landau_lifshitz.digest import digest_ll
from delaymap.models.landau_lifshitz.report import (
    LL_ROW_KEYS,
    READ_COLUMNS,
    join_ll_theory,
    ll_fate_runs,
    settled_fates,
)
from delaymap.point_fates import multistability_table
from delaymap.report_agreement import agreement_counts, agreement_from_counts
from delaymap.spec import spec_from_dict
from delaymap.store import load_survey, verified_chunk_paths
from delaymap.survey import run_survey

SPEC = {"model": "landau_lifshitz",
        "grid": {"tau": {"start": 0.0, "stop": 3.0, "num": 13}, "lambda": [0.3, 0.1],
                 "B": 1.0, "branch": [1, -1]},
        "initial": {"eps": [0.5, 0.05]}, "integration": {"T": 60.0, "h": 0.01, "T_max": 60.0},
        "run": {"chunk_size": 16}}


@pytest.fixture(scope="module")
def survey(tmp_path_factory):
    out = tmp_path_factory.mktemp("llstream") / "s"
    spec = spec_from_dict({**SPEC, "run": {**SPEC["run"], "out": str(out)}})
    run_survey(spec, progress=False)
    whole = load_survey(out)
    whole = join_ll_theory(whole, spec.T)
    whole["fate"] = settled_fates(whole)
    return out, spec, whole


def _read(out, name):
    return pd.read_csv(out / "tables" / f"{name}.csv")


def test_the_store_has_many_chunks_and_unsorted_axes(survey):
    out, spec, whole = survey
    assert len(verified_chunk_paths(out)[1]) >= 6
    assert list(spec.lam) == [0.3, 0.1] and list(spec.eps) == [0.5, 0.05]


def test_digest_keeps_every_member_label_fate_and_growth(survey):
    out, spec, whole = survey
    digest = digest_ll(spec, verified_chunk_paths(out)[1], READ_COLUMNS)
    assert digest.finished == spec.n_members == len(whole)
    ids = whole["member_id"].to_numpy()
    frame = digest.frame(ids)
    for col in ("label", "fate"):
        assert frame[col].tolist() == whole[col].astype(str).tolist()
    np.testing.assert_array_equal(frame["growth_rate"], whole["growth_rate"])
    np.testing.assert_array_equal(frame["spectral_abscissa"], whole["spectral_abscissa"])
    rows = list(digest.rows())
    assert [k for k, _ in rows] == sorted(k for k, _ in rows) and len(rows) == 4
    assert sum(len(i) for _, i in rows) == spec.n_members


def test_tables_equal_the_whole_survey_grouped_by_row(survey):
    out, spec, whole = survey
    small = whole[whole["eps"] == whole["eps"].min()]
    agreement = agreement_from_counts(agreement_counts(small, LL_ROW_KEYS)).reset_index()
    got = _read(out, "agreement")
    np.testing.assert_allclose(got["members"], agreement["members"])
    np.testing.assert_allclose(got["agreement_outside"], agreement["agreement_outside"],
                               equal_nan=True)
    fates = whole.groupby(LL_ROW_KEYS)["fate"].value_counts().unstack(fill_value=0)
    got = _read(out, "fates").set_index(LL_ROW_KEYS)
    pd.testing.assert_frame_equal(got[sorted(got.columns)], fates[sorted(fates.columns)],
                                  check_dtype=False, check_names=False,
                                  check_index_type=False)
    runs = ll_fate_runs(whole)
    pd.testing.assert_frame_equal(_read(out, "fate_runs"), runs, check_dtype=False)
    multi = multistability_table(whole, LL_ROW_KEYS)
    got = _read(out, "multistability")
    assert len(got) == len(multi) > 0
    assert got["fates"].tolist() == multi["fates"].tolist()
    basin = basin_table(whole)
    np.testing.assert_allclose(_read(out, "basin")["tau_escape"], basin["tau_escape"],
                               equal_nan=True)


def test_report_names_the_members_the_step_control_shrank(tmp_path):
    """|B| = 100 needs h_i <= 0.5 / (|gamma| |B| + |lambda| |B| / m) = 0.0045 < h: those
    members run shrunk (step_limited) and the report's step line counts them."""
    out = tmp_path / "s"
    spec = spec_from_dict({"model": "landau_lifshitz",
                           "grid": {"tau": [0.5, 1.0], "lambda": 0.1, "B": [1.0, 100.0]},
                           "initial": {"eps": 0.05},
                           "integration": {"T": 20.0, "h": 0.01, "T_max": 20.0},
                           "run": {"out": str(out)}})
    with pytest.warns(UserWarning, match="step"):
        run_survey(spec, progress=False)
    members = load_survey(out)
    limited = members[members["step_limited"]]
    assert set(limited["B"]) == {100.0} and len(limited) == 4
    assert (limited["h_member"] <= 0.5 / (100.0 + 0.1 * 100.0)).all()
    report = (out / "report.md").read_text()
    assert (f"Steps: 4 members ran at a step below h = 0.01, the smallest "
            f"{limited['h_member'].min():.3g} (column step_limited): shrunk by the step "
            f"control, which bounds a member's step by its fastest linear rate, |gamma| |B| + "
            f"|lambda| |B| / m") in report
