"""Boundary refinement (delaymap.refine): K rounds of bisection in tau after the grid, stored,
verified and resumed like the grid's chunks; brackets and growth-rate zeros in the report."""

from __future__ import annotations

import json
import os
import shutil
import signal
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from delaymap import executors
from delaymap.cli import main
from delaymap.errors import DelaymapInputError
from delaymap.refine import (
    ROW_COLUMNS,
    STABILITY,
    level_members,
    linear_boundaries,
    result_columns,
)
from delaymap.spec import spec_from_dict
from delaymap.spec_settings import MAX_REFINE
from delaymap.store import SurveyStore, load_survey
from delaymap.survey import SurveyInterrupted, run_survey

K = 3
SPACING = 0.05


def _spec(refine: int = K):
    # 13 delays 0.05 apart around tau* of four (alpha, m) rows (tau* 0.39 ... 0.73)
    return spec_from_dict({
        "grid": {"tau": {"start": 0.3, "stop": 0.9, "num": 13}, "alpha": [0.3, 0.5],
                 "m": [1.5, 2.0], "inertia": [0.8, 0.5, 0.4]},
        "integration": {"T": 100.0, "h": 0.01},
        "run": {"refine": refine},
    })


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("refined")
    run_survey(_spec(), out, progress=False)
    return out


@pytest.fixture
def store(reference, tmp_path):
    out = tmp_path / "store"
    shutil.copytree(reference, out)
    return out


def _level_file(out: Path, level: int) -> Path:
    return out / "refined" / f"level-{level:02d}-chunk-00000.parquet"


def _resume(out: Path) -> int:
    return main(["survey", str(out / "survey.toml"), "--out", str(out), "--no-report",
                 "--no-progress"])


def _differing_pairs(frame: pd.DataFrame) -> int:
    """Differing tau-neighbours of every row, counted by a plain loop (the rule of the
    module docstring written out once more)."""
    n = 0
    for _, g in frame.groupby(ROW_COLUMNS):
        g = g.sort_values("tau")
        primary = g["fate"].str.replace("-e1", "+e1") == "limit cycle about +e1 (symmetric)"
        rows = list(zip(g["label"].map(STABILITY), primary, g["growth_rate"], strict=True))
        for (la, ca, ga), (lb, cb, gb) in zip(rows[:-1], rows[1:], strict=True):
            flip = np.isfinite(ga) and np.isfinite(gb) and ga * gb < 0
            n += la != lb or ca != cb or flip
    return n


def test_brackets_contain_tau_star_with_width_spacing_over_2_to_the_k(reference):
    b = pd.read_csv(reference / "tables" / "boundary.csv")
    assert len(b) == 4
    np.testing.assert_allclose(b["width"], SPACING / 2**K, rtol=1e-9)
    assert ((b["tau_lo"] <= b["tau_star"]) & (b["tau_star"] <= b["tau_hi"])).all(), b
    np.testing.assert_allclose(b["spacing"], SPACING, rtol=1e-9)  # the grid's, not the level's


def test_growth_rate_zero_lies_within_0p1_percent_of_tau_star(reference):
    b = pd.read_csv(reference / "tables" / "boundary.csv")
    assert (b["rel_error"].abs() < 1e-3).all(), b[["alpha", "m", "tau_sim", "tau_star"]]
    listed = pd.read_csv(reference / "tables" / "boundaries.csv")
    loss = listed[listed["kind"] == "loss"].reset_index(drop=True)
    np.testing.assert_allclose(loss["tau_zero"], b["tau_sim"], rtol=1e-12)
    np.testing.assert_allclose(loss["tau_exact"], b["tau_star"], rtol=1e-9)
    # every listed boundary is bracketed to the refined width
    np.testing.assert_allclose(listed["width"], SPACING / 2**K, rtol=1e-9)


def test_extra_members_are_one_per_differing_pair_of_each_level(reference):
    spec = _spec()
    grid = load_survey(reference)
    assert "level" not in grid and len(grid) == spec.n_members  # the grid by default
    every = load_survey(reference, refined=True)
    manifest = SurveyStore(reference).read_manifest()
    levels = manifest["refine"]["levels"]
    assert manifest["refine"]["rounds"] == K and sorted(levels, key=int) == ["1", "2", "3"]
    first = spec.n_members
    for level in range(1, K + 1):
        before = every[every["level"] < level]
        this = every[every["level"] == level]
        assert len(this) == levels[str(level)]["members"] == _differing_pairs(before) > 0
        assert this["member_id"].tolist() == list(range(first, first + len(this)))
        first += len(this)
    assert len(every) - spec.n_members == sum(v["members"] for v in levels.values())
    report = (reference / "report.md").read_text()
    assert f"{K} rounds of bisection in tau ({len(every) - spec.n_members} members" in report


def test_level_members_bisect_every_differing_pair_and_branch():
    spec = _spec()
    RESULT_COLUMNS = result_columns(spec)
    MEMBER_COLUMNS = RESULT_COLUMNS[:-3]
    assert spec.row_columns == ROW_COLUMNS
    base = {c: 0.0 for c in ROW_COLUMNS} | {"alpha": 0.3, "m": 1.5}
    known = pd.DataFrame([
        {**base, "member_id": 0, "tau": 0.0, "label": "converging", "fate": "decayed",
         "growth_rate": -0.2},
        {**base, "member_id": 1, "tau": 0.1, "label": "converging", "fate": "decaying",
         "growth_rate": -0.1},  # decayed / decaying: one class, no boundary
        {**base, "member_id": 2, "tau": 0.2, "label": "undetermined", "fate": "neutral",
         "growth_rate": -0.001},
        {**base, "member_id": 3, "tau": 0.3, "label": "undetermined", "fate": "neutral",
         "growth_rate": 0.001},  # same label and fate, growth changes sign: a boundary
        {**base, "member_id": 4, "tau": 0.4, "label": "divergent", "fate": "chaotic",
         "growth_rate": np.nan},
        {**base, "member_id": 5, "tau": 0.5, "label": "divergent", "fate": "quasi-periodic",
         "growth_rate": np.nan},  # both irregular: no boundary
        {**base, "m": 2.0, "member_id": 6, "tau": 0.0, "label": "periodic",
         "fate": "limit cycle about +e3 (symmetric)", "growth_rate": 0.1},
        {**base, "m": 2.0, "member_id": 7, "tau": 0.2, "label": "periodic",
         "fate": "limit cycle about -e3 (symmetric)", "growth_rate": 0.1},  # mirror images
    ])[RESULT_COLUMNS]
    out = level_members(known, first_id=100, spec=spec)
    assert out.columns.tolist() == MEMBER_COLUMNS
    np.testing.assert_allclose(out["tau"], [0.15, 0.25, 0.35])
    assert out["member_id"].tolist() == [100, 101, 102] and (out["m"] == 1.5).all()
    # a midpoint unlike both ends leaves two brackets for the next level
    mid = pd.DataFrame([{**base, "member_id": 100, "tau": 0.35, "label": "periodic",
                         "fate": "limit cycle about +e1 (symmetric)", "growth_rate": 0.05}])
    nxt = level_members(pd.concat([known, mid[RESULT_COLUMNS]], ignore_index=True), 103,
                        spec)
    np.testing.assert_allclose(nxt["tau"], [0.15, 0.25, 0.325, 0.375])


def test_linear_boundaries_interpolate_the_growth_zero_across_undetermined_members():
    tau = np.array([0.4, 0.45, 0.5, 0.55, 0.6, 0.65])
    growth = 2.0 * (tau - 0.52)  # linear: the interpolated zero is exact
    sim = np.array(["stable", "undetermined", "undetermined", "undetermined", "unstable",
                    "unstable"])
    (b,) = linear_boundaries(tau, sim, growth)
    assert b["direction"] == 1 and (b["lo"], b["hi"]) == (0.5, 0.55)
    assert b["tau_zero"] == pytest.approx(0.52, rel=1e-12) and b["estimate"] == b["tau_zero"]
    (c,) = linear_boundaries(tau, sim, np.full(6, np.nan))  # no rates: the stable/unstable pair
    assert (c["lo"], c["hi"]) == (0.4, 0.6) and c["estimate"] == pytest.approx(0.5)
    assert np.isnan(c["tau_zero"])


def test_interrupted_after_level_1_resumes_to_the_uninterrupted_result(
        reference, tmp_path, monkeypatch):
    out = tmp_path / "interrupted"
    real = executors.compute_chunk
    calls = []

    def interrupt_level_2(spec, members, **kw):
        calls.append(members)
        if len(calls) == 3:  # the grid (one chunk), level 1, then level 2: Ctrl-C
            os.kill(os.getpid(), signal.SIGINT)
        return real(spec, members, **kw)

    monkeypatch.setattr(executors, "compute_chunk", interrupt_level_2)
    with pytest.raises(SurveyInterrupted, match="refinement level 2 of 3"):
        run_survey(_spec(), out, progress=False, report=False)
    manifest = SurveyStore(out).read_manifest()
    assert manifest["status"] == "interrupted"
    assert manifest["refine"]["levels"]["1"]["done"] and not manifest["refine"]["levels"]["2"][
        "done"]
    assert _level_file(out, 1).exists() and not _level_file(out, 2).exists()
    assert main(["verify", str(out)]) == 1
    monkeypatch.setattr(executors, "compute_chunk", real)
    assert _resume(out) == 0
    pd.testing.assert_frame_equal(load_survey(out, refined=True),
                                  load_survey(reference, refined=True))
    assert SurveyStore(out).read_manifest()["status"] == "complete"


def test_tampered_level_file_is_refused_by_report_and_recomputed(store, reference, capsys):
    path = _level_file(store, 1)
    data = bytearray(path.read_bytes())
    data[len(data) // 3] ^= 0xFF
    path.write_bytes(bytes(data))
    assert main(["verify", str(store)]) == 1
    assert "level-01-chunk-00000.parquet" in capsys.readouterr().out
    with pytest.raises(DelaymapInputError, match="level-01-chunk-00000"):
        load_survey(store, refined=True)
    assert main(["report", str(store)]) == 2
    assert "level-01-chunk-00000.parquet" in capsys.readouterr().err
    with pytest.warns(UserWarning, match=r"recomputing .*level-01-chunk-00000\.parquet"):
        assert _resume(store) == 0
    pd.testing.assert_frame_equal(load_survey(store, refined=True),
                                  load_survey(reference, refined=True))


def test_unrecorded_level_chunk_is_adopted_not_recomputed(store, reference, monkeypatch):
    s = SurveyStore(store)
    manifest = s.read_manifest()
    record = manifest["refine"]["levels"]["2"]["done"].pop("0")
    s.write_manifest(manifest)  # as if killed between the file's rename and the record
    calls = []
    monkeypatch.setattr(executors, "compute_chunk", lambda *a, **k: calls.append(a))
    assert _resume(store) == 0
    assert calls == []
    assert s.read_manifest()["refine"]["levels"]["2"]["done"]["0"] == record


def test_a_deeper_refinement_keeps_the_finished_levels(reference, tmp_path, monkeypatch):
    out = tmp_path / "deeper"
    run_survey(_spec(refine=1), out, progress=False, report=False)
    level1 = _level_file(out, 1).read_bytes()
    real = executors.compute_chunk
    calls = []

    def spy(spec, members, **kw):
        calls.append(members)
        return real(spec, members, **kw)

    monkeypatch.setattr(executors, "compute_chunk", spy)
    run_survey(_spec(), out, progress=False, report=False)
    assert len(calls) == K - 1  # levels 2 and 3 only
    assert _level_file(out, 1).read_bytes() == level1
    pd.testing.assert_frame_equal(load_survey(out, refined=True),
                                  load_survey(reference, refined=True))


@pytest.mark.parametrize("value", [-1, MAX_REFINE + 1, 1.5, True, "2"])
def test_bad_refine_is_refused_naming_key_value_and_range(value):
    spec = _spec().to_dict()
    spec["run"]["refine"] = value
    with pytest.raises(DelaymapInputError) as err:
        spec_from_dict(spec)
    assert str(err.value) == (f"run.refine = {value!r}: must be an integer in "
                              f"[0, {MAX_REFINE}]")


@pytest.mark.parametrize("flag", ["-1", "11"])
def test_bad_refine_flag_exits_2_with_one_line(flag, tmp_path, capsys):
    out = tmp_path / "x"
    assert main(["survey", "--tau", "0", "1", "3", "--alpha", "0.3", "--m", "1", "--T", "1",
                 "--refine", flag, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"run.refine = {flag}: must be an integer in [0, 10]" in err
    assert not out.exists()


def test_grid_only_survey_writes_no_refinement(tmp_path):
    out = tmp_path / "grid"
    run_survey(_spec(refine=0).replace(T=5.0), out, progress=False, report=False)
    manifest = json.loads((out / "manifest.json").read_text())
    assert "refine" not in manifest and not (out / "refined").exists()
    assert (load_survey(out, refined=True)["level"] == 0).all()


def test_a_level_whose_recorded_member_set_differs_is_recomputed(store, reference):
    s = SurveyStore(store)
    manifest = s.read_manifest()
    manifest["refine"]["levels"]["2"]["members_digest"] = "0" * 16  # not what level 1 gives
    s.write_manifest(manifest)
    with pytest.warns(UserWarning, match="recomputing refinement level 2 and later"):
        assert _resume(store) == 0
    assert s.read_manifest()["refine"] == SurveyStore(reference).read_manifest()["refine"]
    pd.testing.assert_frame_equal(load_survey(store, refined=True),
                                  load_survey(reference, refined=True))
