"""The report streams over chunks: same tables as the all-members-in-memory route, bounded
figure input, on a synthetic store (written without integrating)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

import delaymap.report_data
from delaymap.classify import LABELS
from delaymap.report import (
    agreement_from_counts,
    agreement_table,
    boundary_row,
    boundary_table,
    confusion_table,
    join_theory,
)
from delaymap.report_data import digest_survey
from delaymap.store import load_survey, verified_chunk_paths
from delaymap.synthetic import synthetic_spec, write_synthetic_store


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    out = tmp_path_factory.mktemp("synthetic")
    spec = synthetic_spec(6000).replace(chunk_size=700)  # 100 x 5 x 4 x 3 members, 9 chunks
    write_synthetic_store(spec, out)
    return spec, out


@pytest.fixture(scope="module")
def digest(synthetic, tmp_path_factory):
    spec, out = synthetic
    _, paths, missing = verified_chunk_paths(out)
    assert len(paths) > 1 and missing == []
    with open(tmp_path_factory.mktemp("mt") / "members_theory.parquet", "wb") as f:
        d = digest_survey(spec, paths, f)
        name = f.name
    return d, pd.read_parquet(name)


def test_streamed_tables_equal_the_in_memory_route(synthetic, digest):
    spec, out = synthetic
    d, members_theory = digest
    joined = join_theory(load_survey(out), spec.T)
    pd.testing.assert_frame_equal(agreement_from_counts(d.counts), agreement_table(joined))
    streamed = pd.DataFrame([boundary_row(k, d.row_frame(k)) for k in d.row_keys()])
    pd.testing.assert_frame_equal(streamed, boundary_table(joined))
    conf = d.confusion.reindex(columns=list(LABELS), fill_value=0).astype(np.int64)
    pd.testing.assert_frame_equal(conf, confusion_table(joined).astype(np.int64),
                                  check_names=False)
    assert d.finished == spec.n_members == len(members_theory)
    assert sorted(members_theory["member_id"]) == list(range(spec.n_members))


def test_grids_hold_every_member_compactly(synthetic, digest):
    spec, out = synthetic
    d, _ = digest
    df = load_survey(out).set_index("member_id")
    labels = np.asarray(d.labels, dtype=object)[d.codes]
    assert (labels == df["label"].to_numpy()).all()
    assert np.array_equal(d.growth, df["growth_rate"].to_numpy())
    assert d.codes.dtype == np.int8


def test_figure_input_is_thinned_to_the_figure_size(synthetic, digest, monkeypatch):
    spec, _ = synthetic
    d, _ = digest
    assert len(d.figure_frame()) == spec.n_members  # small surveys: every member
    monkeypatch.setattr(delaymap.report_data, "FIGURE_MAX_MEMBERS", 400)
    thin = d.figure_frame()
    assert 0 < len(thin) <= 400 * 1.5
    assert thin["eps"].nunique() == 1 and thin["m"].nunique() == len(spec.m)
    assert set(thin["label"]) <= set(LABELS)
