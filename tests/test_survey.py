"""The survey runner: chunk layout, Parquet content, manifest, resume, xarray, CLI."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

import delaymap.report
from delaymap.cli import main
from delaymap.errors import DelaymapInputError
from delaymap.spec import spec_from_dict
from delaymap.store import load_survey, load_survey_xarray
from delaymap.survey import member_bytes, plan_chunks, run_survey

REQUIRED = ["member_id", "tau", "alpha", "m", "I1", "I2", "I3", "eps", "psi", "label",
            "growth_rate", "amplitude", "period", "fate", "status", "norm_drift",
            "energy_final", "M1_T", "M2_T", "M3_T", "win_angle_0", "crossing_count",
            "h_member", "horizon", "fate_converged"]


def small_spec(**changes):
    spec = spec_from_dict({
        # tau deliberately unsorted: chunks follow tau order, member_id follows the grid
        "grid": {"tau": [2.5, 0.0, 1.0, 0.3, 1.8, 0.6], "alpha": [0.1, 0.4], "m": [1.0, 2.0],
                 "inertia": [0.8, 0.5, 0.4]},
        "integration": {"T": 30.0, "h": 0.05, "n_windows": 20},
        "run": {"chunk_size": 5},
    })
    return spec.replace(**changes) if changes else spec


@pytest.fixture(scope="module")
def survey(tmp_path_factory):
    out = tmp_path_factory.mktemp("survey")
    run_survey(small_spec(), out, progress=False, report=False)
    return out


def test_rows_columns_and_ids(survey):
    df = load_survey(survey)
    spec = small_spec()
    assert len(df) == spec.n_members == 24
    assert df["member_id"].tolist() == list(range(24))
    for col in REQUIRED:
        assert col in df.columns, col
    pd.testing.assert_frame_equal(df[spec.members().columns], spec.members(),
                                  check_dtype=False)
    assert set(df["label"]) <= {"converging", "periodic", "divergent", "undetermined"}
    assert (df["norm_drift"] < 1e-3).all()  # |M| is conserved (coarse h here)
    # pandas reads the chunk directory directly
    assert len(pd.read_parquet(survey / "members")) == 24


def test_chunks_hold_tau_sorted_members(survey):
    files = sorted((survey / "members").glob("chunk-*.parquet"))
    assert [f.name for f in files] == [f"chunk-{k:05d}.parquet" for k in range(5)]
    taus = [pd.read_parquet(f)["tau"].to_numpy() for f in files]
    flat = np.concatenate(taus)
    assert (np.diff(flat) >= 0).all()
    assert [len(t) for t in taus] == [5, 5, 5, 5, 4]


def test_manifest(survey):
    man = json.loads((survey / "manifest.json").read_text())
    spec = small_spec()
    assert man["config_hash"] == spec.hash()
    assert spec_from_dict(man["config"]) == spec
    assert man["arch"] == "cpu" and man["dtype"] == "float64"
    assert man["status"] == "complete" and man["chunks_done"] == 5
    assert man["report"] == "pending"  # report=False: not written
    assert man["chunks"]["count"] == 5 and man["chunks"]["bounds"] == [0, 5, 10, 15, 20, 24]
    # one record per chunk: its member ids, rows, bytes and checksum
    records = [man["done"][str(k)] for k in range(5)]
    assert [r["rows"] for r in records] == [5, 5, 5, 5, 4]
    for k, r in enumerate(records):
        ids = pd.read_parquet(survey / "members" / r["file"])["member_id"]
        assert r["ids"] == [ids.min(), ids.max()] and r["file"] == f"chunk-{k:05d}.parquet"
    # run-specific details live apart, in run.json (ignored by the repository)
    run = json.loads((survey / "run.json").read_text())
    assert {"delaymap", "taichi", "numpy"} <= set(run["versions"])
    assert run["started"] and run["ended"] and run["host"]
    assert not {"versions", "started", "ended", "sessions"} & set(man)
    bpm = man["bytes_per_member"]
    assert bpm["min"] < bpm["max"]  # tau = 0 has no ring buffer, tau = 2.5 the longest
    by_tau = dict(zip(bpm["by_tau"]["tau"], bpm["by_tau"]["bytes"], strict=True))
    assert by_tau[0.0] < by_tau[0.3] < by_tau[2.5]
    session = run["sessions"][0]
    assert session["status"] == "complete" and session["member_steps"] > 0
    assert (survey / "survey.toml").exists()


def test_resume_skips_finished_chunks_and_redoes_missing(survey):
    files = sorted((survey / "members").glob("chunk-*.parquet"))
    before = load_survey(survey)
    mtimes = {f.name: f.stat().st_mtime_ns for f in files}
    files[2].unlink()
    run_survey(small_spec(), survey, progress=False, report=False)
    after = {f.name: f.stat().st_mtime_ns for f in (survey / "members").glob("chunk-*")}
    assert set(after) == set(mtimes)
    changed = [n for n in after if after[n] != mtimes.get(n)]
    assert changed == [files[2].name]
    pd.testing.assert_frame_equal(load_survey(survey), before)
    man = json.loads((survey / "manifest.json").read_text())
    run = json.loads((survey / "run.json").read_text())
    assert run["sessions"][-1]["chunks_run"] == 1 and man["status"] == "complete"
    # run settings outside the hash (chunk size) keep the stored layout on resume
    run_survey(small_spec(chunk_size=7), survey, progress=False, report=False)
    assert len(list((survey / "members").glob("chunk-*"))) == 5
    tight = int(member_bytes(small_spec())[0].max()) + 1
    with pytest.warns(UserWarning, match="stored chunk layout"):
        run_survey(small_spec(), survey, max_memory=tight, progress=False, report=False)


def test_other_config_is_refused(survey):
    with pytest.raises(DelaymapInputError, match="different config"):
        run_survey(small_spec(T=31.0), survey, progress=False, report=False)


def test_results_do_not_depend_on_chunking(survey, tmp_path):
    run_survey(small_spec(chunk_size=24), tmp_path, progress=False, report=False)
    pd.testing.assert_frame_equal(load_survey(tmp_path), load_survey(survey))


def test_xarray(survey):
    ds = load_survey_xarray(survey)
    spec = small_spec()
    assert dict(ds.sizes) == {"tau": 6, "alpha": 2, "m": 2, "inertia": 1, "eps": 1, "psi": 1}
    df = load_survey(survey)
    row = df[(df.tau == 1.8) & (df.alpha == 0.4) & (df.m == 1.0)].iloc[0]
    cell = ds.sel(tau=1.8, alpha=0.4, m=1.0).isel(inertia=0, eps=0, psi=0)
    assert float(cell["growth_rate"]) == row["growth_rate"] or np.isnan(row["growth_rate"])
    assert cell["label"].item() == row["label"]
    assert list(ds["tau"].values) == list(spec.tau)


def test_memory_aware_chunks():
    spec = small_spec(chunk_size=100)
    nbytes, _ = member_bytes(spec)
    budget = int(nbytes.max() * 4.5)
    layout = plan_chunks(spec, budget)
    assert (layout.chunk_bytes() <= budget).all()
    sizes = np.diff(layout.bounds)
    # short delays are grouped: the first chunks (tau = 0, 0.3) hold more members
    assert sizes[0] > sizes[-1]
    ids = np.concatenate([layout.chunk(k) for k in range(layout.n_chunks)])
    assert sorted(ids) == list(range(24))
    with pytest.raises(DelaymapInputError, match="max_memory = 1000: must be at least"):
        plan_chunks(spec, 1000)
    with pytest.raises(DelaymapInputError, match="max_memory"):
        run_survey(spec, "/nonexistent/never", max_memory="1kB", progress=False)


def test_report_runs_at_the_end(tmp_path, monkeypatch):
    calls = []
    monkeypatch.setattr(delaymap.report, "write_report",
                        lambda out, locked: calls.append((out, locked)))
    spec = small_spec().replace(tau=[0.0, 1.0], alpha=[0.1], m=[1.0])
    assert run_survey(spec, tmp_path, progress=True) == tmp_path
    assert calls == [(tmp_path, True)]  # under the survey's own lock


def test_cli_survey_and_resume(tmp_path, capsys):
    argv = ["survey", "--tau", "0", "1", "3", "--alpha", "0.2", "--m", "1", "--T", "20",
            "--h", "0.05", "--out", str(tmp_path / "s"), "--no-report", "--chunk-size", "2",
            "--histories", "0", "--continuation", "off"]  # one history per point: 3 members
    assert main(argv) == 0
    assert capsys.readouterr().out.strip() == str(tmp_path / "s")
    assert len(load_survey(tmp_path / "s")) == 3
    assert main(argv) == 0  # resume: nothing left to do
    assert main(argv + ["--T", "25", "--no-progress"]) == 2
    assert "different config" in capsys.readouterr().err

