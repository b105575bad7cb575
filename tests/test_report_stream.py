"""The report streams over chunks: same tables as the all-members-in-memory route, bounded
figure input, on a synthetic store (written without integrating)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

import delaymap.report_data
from delaymap.classify import LABELS
from delaymap.report_agreement import (
    agreement_from_counts,
    agreement_table,
    confusion_table,
    join_theory,
)
from delaymap.report_boundary import boundary_row, boundary_table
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


def test_horizon_text_streams_to_the_whole_survey_numbers(tmp_path, monkeypatch):
    """horizon_text keeps counts per chunk (horizons as value counts): its numbers are those
    of the whole survey computed at once (undetermined share, decidable members, members run
    past T, final fates, median and mean horizon)."""
    import delaymap.synthetic as synthetic
    from delaymap.report_horizon import horizon_text
    from delaymap.theory import spectral_abscissa

    plain = synthetic.synthetic_rows

    def rows(spec, ids, rng):
        frame = plain(spec, ids, rng)
        frame["horizon"] = rng.choice([200.0, 400.0, 800.0, 1600.0, 3200.0], len(ids))
        frame["fate_converged"] = rng.uniform(size=len(ids)) < 0.8
        frame.loc[rng.uniform(size=len(ids)) < 0.1, "label"] = "undetermined"
        return frame

    monkeypatch.setattr(synthetic, "synthetic_rows", rows)
    spec = synthetic_spec(6000).replace(chunk_size=700)
    write_synthetic_store(spec, tmp_path / "s")
    _, paths, _ = verified_chunk_paths(tmp_path / "s")
    text = horizon_text(spec, paths)
    whole = load_survey(tmp_path / "s")
    und = whole[whole["label"] == "undetermined"]
    cols = ["tau", "alpha", "m", "I1", "I2", "I3"]
    s = spectral_abscissa(*(und[c].to_numpy() for c in cols))
    decidable = int((np.abs(s) * spec.horizon_max >= 2.0).sum())
    hz = whole["horizon"].to_numpy(float)
    assert len(paths) > 1 and 0 < len(und) < len(whole)
    assert f"({len(und)} of {len(whole)} members)" in text
    assert f"({decidable})." in text
    assert f"({int(whole['fate_converged'].sum())});" in text
    assert f"{int((hz > spec.T).sum())} members ran past" in text
    assert f"median horizon {np.median(hz):g}, mean {hz.mean():.4g}" in text


@pytest.mark.parametrize("n_eps, n_psi", [(1, 1), (3, 4), (40, 50)])
def test_the_bifurcation_row_read_back_is_bounded(n_eps, n_psi):
    from delaymap.report import BIFURCATION_MAX_MEMBERS, bifurcation_subset

    spec = synthetic_spec(2000).replace(
        eps=list(np.linspace(0.01, 0.1, n_eps)), psi=list(np.linspace(0.0, 3.0, n_psi)))
    filters = bifurcation_subset(spec)
    if n_eps * n_psi * len(spec.tau) <= BIFURCATION_MAX_MEMBERS:
        assert filters == []
    else:
        (_, _, eps), (_, _, psi) = filters
        assert 0 < len(eps) * len(psi) * len(spec.tau) <= BIFURCATION_MAX_MEMBERS
        assert eps == list(spec.eps[:len(eps)]) and psi == list(spec.psi[:len(psi)])


def test_median_and_mean_of_value_counts_equal_numpy():
    from delaymap.report_horizon import median_and_mean

    rng = np.random.default_rng(7)
    for n in (1, 2, 3, 10, 999, 1000):
        x = rng.choice([200.0, 400.0, 800.0, 1600.0], size=n)
        values, counts = np.unique(x, return_counts=True)
        median, mean = median_and_mean(dict(zip(values.tolist(), counts.tolist(), strict=True)))
        assert median == np.median(x)
        assert mean == pytest.approx(x.mean(), rel=1e-14)


def test_error_line_counts_only_the_sampled_members_with_an_estimate():
    from delaymap.report_text import error_sample_text

    summary = {"n": 64, "n_estimated": 33, "max": 1e-7, "median": 1e-12, "max_relative": 1e-7,
               "median_relative": 1e-12, "worst_member": None}
    text = error_sample_text(summary)
    assert "on 33 of 64 sampled members (the other 31 did not run to T" in text
    assert "on 64 sampled members" in error_sample_text({**summary, "n_estimated": 64})
