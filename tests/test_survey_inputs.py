"""Everything a survey needs is checked before the first write: a refusal is one line, exit 2,
and leaves no manifest; safe locations, TOML round trips, signals during the report."""

from __future__ import annotations

import json
import os
import signal

import pytest

import delaymap.report
from delaymap.cli import main
from delaymap.store import SurveyStore, load_survey

# One history per point and no continuation stage (the default survey has both): a
# three-member store.
TINY = ["--tau", "0", "1", "3", "--alpha", "0.2", "--m", "1", "--T", "10", "--h", "0.05",
        "--histories", "0", "--continuation", "off", "--no-report", "--no-progress"]


def _refused(argv, capsys, *fragments) -> str:
    assert main(argv) == 2, argv
    err = capsys.readouterr().err
    assert err.startswith("delaymap: error: ") and err.count("\n") == 1, err
    assert "Traceback" not in err
    for fragment in fragments:
        assert fragment in err, (fragment, err)
    return err


BAD = [
    (["--tau-values", "1e300"], "grid.tau = 1e+300: must be below"),
    (["--tau-values", "0", "1e17"], "grid.tau = 1e+17: must be below"),
    (["--tau-values", "1e16"], "grid.tau = 1e+16: must be below"),
    (["--tau", "0", "1e308", "3"], "grid.tau = 5e+307: must be below"),
    (["--m", "1e200"], "grid.m = 1e+200: must be <= 1e+06"),
    (["--m", "5000"], "integration.h = 0.05: must be <= "),
    (["--alpha", "-0.1"], "grid.alpha = -0.1: must be > 0"),
    (["--inertia", "0.5", "0.8", "0.4"], "grid.inertia[0] = [0.5, 0.8, 0.4]: must be a "
                                          "triple with I1 > I2 and I1 > I3"),
    (["--inertia", "0.8", "0.8", "0.4"], "grid.inertia[0] = [0.8, 0.8, 0.4]"),
    (["--max-memory", "1e400"], "max_memory = '1e400': must be bytes"),
    (["--max-memory", "-5"], "max_memory = '-5'"),
    (["--executor", "dask", "--scheduler", "not a url"], "scheduler = 'not a url': must be an "
                                                          "address such as tcp://host:8786"),
    (["--executor", "dask", "--scheduler", "tcp://host:0"], "scheduler = 'tcp://host:0'"),
    (["--arch", "cuda"], "arch = 'cuda': Taichi could not start"),
]


@pytest.mark.parametrize("flags, fragment", BAD, ids=[" ".join(b[0]) for b in BAD])
def test_bad_input_is_refused_before_anything_is_written(flags, fragment, tmp_path, capsys):
    out = tmp_path / "run"
    base = TINY[4:] if "--tau-values" in flags else TINY  # --tau and --tau-values exclude
    _refused(["survey", *base, *flags, "--out", str(out)], capsys, fragment)  # flags override
    assert not out.exists()


def test_after_a_refused_arch_the_corrected_command_runs(tmp_path, capsys):
    out = str(tmp_path / "run")
    _refused(["survey", *TINY, "--arch", "cuda", "--out", out], capsys, "arch = 'cuda'")
    assert main(["survey", *TINY, "--out", out]) == 0
    assert len(load_survey(out)) == 3


def test_unreachable_scheduler_is_refused_before_any_write(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr("delaymap.executors.DASK_CONNECT_TIMEOUT_S", 1)
    out = tmp_path / "run"
    _refused(["survey", *TINY, "--executor", "dask", "--scheduler", "tcp://127.0.0.1:9",
              "--out", str(out)], capsys, "scheduler = 'tcp://127.0.0.1:9': must be a "
             "reachable Dask scheduler")
    assert not out.exists()


@pytest.mark.parametrize("out, fragment", [
    ("", "out = '': must be a directory path"),
    ("/proc/delaymap-x", "out = '/proc/delaymap-x': must be a writable directory"),
])
def test_bad_output_locations(out, fragment, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    _refused(["survey", *TINY, "--out", out], capsys, fragment)
    assert list(tmp_path.iterdir()) == []


def test_a_file_in_the_way_is_refused(tmp_path, capsys):
    (tmp_path / "file").write_text("x")
    _refused(["survey", *TINY, "--out", str(tmp_path / "file" / "run")], capsys,
             "must be a writable directory", "is not a directory")


def test_read_only_store_is_refused_with_one_line(tmp_path, capsys, monkeypatch):
    """Tests run as root, where chmod does not stop writes: the file system's refusal
    (EROFS / EACCES from creating a file) is injected where the tool creates files."""
    out = tmp_path / "run"
    assert main(["survey", *TINY, "--out", str(out)]) == 0
    before = {p: p.read_bytes() for p in out.rglob("*") if p.is_file()}

    def refuse(*args, **kwargs):
        raise PermissionError(13, "Read-only file system")

    monkeypatch.setattr("tempfile.mkstemp", refuse)
    _refused(["survey", *TINY, "--out", str(out)], capsys, f"out = '{out}': must be a "
             "writable directory (Read-only file system)")
    _refused(["report", str(out)], capsys, f"survey_dir = '{out}': must be a writable "
             "directory (Read-only file system)")
    assert main(["verify", str(out)]) == 1  # reading needs no write access
    assert {p: p.read_bytes() for p in out.rglob("*") if p.is_file()} == before


def test_spec_out_is_relative_to_the_spec_file_and_non_ascii_round_trips(
        tmp_path, capsys, monkeypatch):
    specs = tmp_path / "specs"
    specs.mkdir()
    config = specs / "s.toml"
    config.write_text('[grid]\ntau = [0.0, 1.0]\nalpha = 0.2\nm = 1.0\n'
                      'inertia = [0.8, 0.5, 0.4]\n[integration]\nT = 10.0\nh = 0.05\n'
                      '[run]\nout = "runs/é ü \\"q\\" \\\\ 日本"\n')
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    assert main(["survey", str(config), "--no-report", "--no-progress"]) == 0
    out = specs / "runs" / 'é ü "q" \\ 日本'
    assert capsys.readouterr().out.strip() == str(out)
    assert len(load_survey(out)) == 2 and list(elsewhere.iterdir()) == []
    # the run's own survey.toml holds the absolute directory and resumes from anywhere
    monkeypatch.chdir(tmp_path)
    assert main(["survey", str(out / "survey.toml"), "--no-report", "--no-progress"]) == 0
    assert capsys.readouterr().out.strip() == str(out)


def test_nul_byte_in_run_out_is_refused(tmp_path, capsys):
    config = tmp_path / "s.toml"
    config.write_text('[grid]\ntau = 0.0\nalpha = 0.2\nm = 1.0\ninertia = [0.8, 0.5, 0.4]\n'
                      '[integration]\nT = 10.0\n[run]\nout = "a\\u0000b"\n')
    _refused(["survey", str(config)], capsys, "run.out = 'a\\x00b': must be a directory path")


def test_signal_during_the_report_leaves_it_pending_and_resume_writes_it(
        tmp_path, capsys, monkeypatch):
    out = tmp_path / "run"
    argv = ["survey", *[a for a in TINY if a != "--no-report"], "--out", str(out)]

    def killed_report(root):
        os.kill(os.getpid(), signal.SIGTERM)  # arrives while the report is being written
        raise AssertionError("the signal should have stopped the report")

    monkeypatch.setattr(delaymap.report, "_write_report", killed_report)
    assert main(argv) == 130
    err = capsys.readouterr().err
    assert "report interrupted" in err and f"delaymap report {out}" in err
    assert SurveyStore(out).read_manifest()["report"] == "pending"
    assert SurveyStore(out).read_manifest()["status"] == "complete"

    written = []
    monkeypatch.setattr(delaymap.report, "_write_report",
                        lambda root: written.append(root) or root / "report.md")
    assert main(argv) == 0  # resume: no chunk left, writes the report
    assert written == [out] and SurveyStore(out).read_manifest()["report"] == "written"
    assert main(["verify", str(out)]) == 0
    assert capsys.readouterr().out.strip().endswith("state: complete")


def test_manifest_is_deterministic_run_details_are_apart(tmp_path, capsys):
    """A rerun of a survey rewrites every tracked file identically (item: clean checkout)."""
    runs = [tmp_path / "a", tmp_path / "b"]
    for out in runs:
        assert main(["survey", *TINY, "--out", str(out)]) == 0
    manifests = [(out / "manifest.json").read_bytes() for out in runs]
    assert manifests[0] == manifests[1]
    assert json.loads(manifests[0])["status"] == "complete"
    run_files = [json.loads((out / "run.json").read_text()) for out in runs]
    assert all(r["sessions"][0]["started"] for r in run_files)


def test_a_manifest_without_its_chunks_starts_over(tmp_path, capsys):
    """A fresh clone of committed results holds the manifest but not members/ (ignored)."""
    out = tmp_path / "run"
    assert main(["survey", *TINY, "--out", str(out)]) == 0
    committed = (out / "manifest.json").read_bytes()
    for p in (out / "members").iterdir():
        p.unlink()
    with pytest.warns(UserWarning, match="none of its chunk files: starting the survey over"):
        assert main(["survey", *TINY, "--out", str(out)]) == 0
    assert (out / "manifest.json").read_bytes() == committed and len(load_survey(out)) == 3
    # also when the manifest is of another version or config: nothing is lost
    (out / "members" / "chunk-00000.parquet").unlink()
    (out / "manifest.json").write_text('{"format": 1, "config_hash": "0123"}')
    for p in (out / "members").iterdir():
        p.unlink()
    with pytest.warns(UserWarning, match="starting the survey over"):
        assert main(["survey", *TINY, "--T", "11", "--out", str(out)]) == 0
    assert SurveyStore(out).read_manifest()["config"]["integration"]["T"] == 11.0


def test_T_max_flag_sets_the_horizon_and_is_checked(tmp_path, capsys):
    out = tmp_path / "run"
    _refused(["survey", *TINY, "--T-max", "5", "--out", str(out)], capsys,
             "integration.T_max = 5.0")
    assert main(["survey", *TINY, "--T-max", "40", "--refine", "0", "--out", str(out)]) == 0
    from delaymap.store import survey_spec

    spec = survey_spec(out)
    assert spec.T_max == 40.0 and spec.horizon_max == 40.0
    assert (load_survey(out)["horizon"] <= 40.0).all()
