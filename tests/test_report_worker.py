"""The report drawn in a second process while the survey's continuation stage runs
(:mod:`delaymap.report_worker`): the same files as the report written after the stage in this
process, errors raised as their own kind, and a worker that never outlives its survey."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from delaymap.errors import DelaymapInputError
from delaymap.report import write_report
from delaymap.report_worker import BackgroundReport, _outcome, report_beside
from delaymap.spec import spec_from_dict
from delaymap.survey import run_survey

# alpha = 0.25, m = 2: the primary cycle from tau* ~ 1.2 on (test_survey_attractors.py).
SPEC = {"grid": {"tau": [0.0, 1.0, 1.3, 1.6], "alpha": [0.25], "m": [2.0],
                 "inertia": [0.8, 0.5, 0.4]},
        "integration": {"T": 150.0, "T_max": 300.0}, "run": {"continuation": "up"}}
# Tables the survey writes before its continuation stage, not the report.
SURVEY_TABLES = ("error_sample.csv", "secondary_check.csv")


def report_files(root: Path) -> dict[str, bytes]:
    """Every file the report writes, by name under ``root`` (the survey's own two tables
    left out)."""
    names = ["report.md", "members_theory.parquet"]
    names += [f"tables/{p.name}" for p in (root / "tables").glob("*.csv")
              if p.name not in SURVEY_TABLES]
    names += [f"figures/{p.name}" for p in (root / "figures").iterdir()]
    return {name: (root / name).read_bytes() for name in sorted(names)}


# Workers the module's survey started (the fixture counts them), and what the store held then:
# (root, the manifest's status, the chunk files written).
STARTED: list[tuple[Path, str, list[str]]] = []


@pytest.fixture(scope="module")
def survey(tmp_path_factory):
    out = tmp_path_factory.mktemp("beside")
    start = BackgroundReport.start

    def counted(self):
        manifest = json.loads((self.root / "manifest.json").read_text())
        STARTED.append((self.root, manifest["status"],
                        sorted(p.name for p in (self.root / "members").glob("*"))))
        return start(self)

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(BackgroundReport, "start", counted)
        run_survey(spec_from_dict(SPEC), out, progress=False)
    return out


def test_the_report_drawn_beside_the_stage_is_the_report_written_after_it(survey, tmp_path):
    # the survey took the route under test, its worker started as the grid started (to
    # prepare, report_warm.py), once: the manifest written, no chunk yet
    assert STARTED == [(survey, "running", [])]
    drawn = report_files(survey)
    assert "figures/hysteresis.png" in drawn and "tables/attractors.csv" in drawn
    assert json.loads((survey / "manifest.json").read_text())["report"] == "written"
    copy = tmp_path / "copy"
    shutil.copytree(survey, copy)
    for name in drawn:
        (copy / name).unlink()
    write_report(copy)  # in this process, the continuation's tables already there
    again = report_files(copy)
    assert sorted(again) == sorted(drawn)
    assert [n for n in drawn if again[n] != drawn[n]] == []


def test_a_worker_error_is_raised_here_as_its_own_kind(tmp_path):
    with BackgroundReport(tmp_path).start() as worker:  # no survey there
        with pytest.raises(DelaymapInputError, match=r"survey_dir = .*a survey directory"):
            worker.finish()


@pytest.fixture
def workers(monkeypatch) -> list[BackgroundReport]:
    """The workers started during the test, in order."""
    started = []
    start = BackgroundReport.start

    def recorded(self):
        started.append(start(self))
        return started[-1]

    monkeypatch.setattr(BackgroundReport, "start", recorded)
    return started


def test_a_failing_stage_stops_the_worker_and_leaves_the_report_pending(survey, tmp_path,
                                                                       workers):
    copy = tmp_path / "copy"
    shutil.copytree(survey, copy)
    (copy / "report.md").unlink()

    def stage():
        raise RuntimeError("the stage failed")

    with pytest.raises(RuntimeError, match="the stage failed"):
        report_beside(copy, stage)
    assert len(workers) == 1 and workers[0]._proc is None  # one, stopped and waited for
    assert json.loads((copy / "manifest.json").read_text())["report"] == "pending"
    time.sleep(0.5)
    assert not (copy / "report.md").exists()


def process_gone(pid: int) -> bool:
    """True when ``pid`` has ended (gone, or a zombie nobody reaped)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError):
        return True
    return state in ("Z", "X")


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc")
def test_the_worker_ends_when_its_survey_process_dies(survey, tmp_path):
    copy = tmp_path / "copy"
    shutil.copytree(survey, copy)
    (copy / "report.md").unlink()
    script = ("import os, sys, time\n"
              "from delaymap.report_worker import BackgroundReport\n"
              "w = BackgroundReport(sys.argv[1]).start()\n"
              "print(w._proc.pid, flush=True)\n"
              "time.sleep(1.0)\n"
              "os._exit(0)\n")  # dies without a word to its worker
    parent = subprocess.run([sys.executable, "-c", script, str(copy)], capture_output=True,
                            text=True, timeout=120, check=True)
    pid = int(parent.stdout.split()[0])
    deadline = time.monotonic() + 30
    while not process_gone(pid) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert process_gone(pid)
    assert not (copy / "report.md").exists()


def test_the_workers_result_is_raised_as_the_error_it_was():
    with pytest.raises(OSError, match="No space left") as err:
        _outcome(json.dumps({"error": "os", "message": "No space left on device",
                             "errno": 28, "filename": "/x/report.md"}).encode(), 0)
    assert err.value.errno == 28 and err.value.filename == "/x/report.md"
    with pytest.raises(RuntimeError, match="worker process failed:\nTraceback"):
        _outcome(json.dumps({"error": "other", "message": "Traceback (...)"}).encode(), 0)
    with pytest.raises(RuntimeError, match="status -9 and no result"):
        _outcome(b"", -9)
    with pytest.warns(RuntimeWarning, match="empty slice"):
        path = _outcome(json.dumps({"path": "/x/report.md", "warnings": [
            ["RuntimeWarning", "empty slice"]]}).encode(), 0)
    assert path == Path("/x/report.md")



def test_without_a_worker_process_the_report_follows_the_stage(survey, tmp_path, monkeypatch):
    copy = tmp_path / "copy"
    shutil.copytree(survey, copy)
    before = report_files(copy)
    (copy / "report.md").unlink()
    monkeypatch.setattr(sys, "executable", str(tmp_path / "no-such-python"))
    ran = []
    with pytest.warns(UserWarning, match="after the continuation stage, not beside it"):
        path = report_beside(copy, lambda: ran.append(True))
    assert ran == [True] and path == copy / "report.md"
    assert report_files(copy) == before
    assert json.loads((copy / "manifest.json").read_text())["report"] == "written"


def test_the_worker_saves_the_kernels_it_compiled(survey, tmp_path, monkeypatch):
    # the example trajectories are integrated in the worker: their kernels must reach Taichi's
    # offline cache, or every survey compiles them afresh (os._exit alone leaves it empty)
    copy = tmp_path / "copy"
    shutil.copytree(survey, copy)
    cache = tmp_path / "ticache"
    monkeypatch.setenv("TI_OFFLINE_CACHE_FILE_PATH", str(cache))
    with BackgroundReport(copy).start() as worker:
        worker.finish()
    assert [p for p in cache.rglob("*") if p.is_file()], "no kernel cached"


def test_a_signal_while_waiting_for_the_worker_stops_it(survey, tmp_path, workers):
    import signal
    import threading

    from delaymap.report import ReportInterrupted

    copy = tmp_path / "copy"
    shutil.copytree(survey, copy)
    (copy / "report.md").unlink()
    # the stage returns at once; 1 s later, while the worker still draws, a SIGTERM arrives
    timer = threading.Timer(1.0, os.kill, (os.getpid(), signal.SIGTERM))
    with pytest.raises(ReportInterrupted, match="report is pending; write it with"):
        report_beside(copy, timer.start)
    timer.join()
    assert len(workers) == 1 and workers[0]._proc is None
    assert json.loads((copy / "manifest.json").read_text())["report"] == "pending"
    time.sleep(0.5)
    assert not (copy / "report.md").exists()


def test_a_worker_reads_nothing_before_it_is_told_to_begin(survey, tmp_path):
    copy = tmp_path / "copy"
    shutil.copytree(survey, copy)
    before = report_files(copy)
    for name in before:
        (copy / name).unlink()
    with BackgroundReport(copy).start() as worker:
        time.sleep(3.0)  # it prepares (report_warm.py) and waits
        assert worker._proc.poll() is None
        assert not (copy / "members_theory.parquet").exists()
        assert not list((copy / "figures").iterdir())
        worker.finish()
    assert report_files(copy) == before


def test_the_preparation_computes_the_grids_theory_and_writes_nothing(survey, monkeypatch):
    from delaymap.report_warm import warm_report
    from delaymap.theory import member_theory, spectrum

    monkeypatch.setattr(spectrum, "_AHEAD", {})
    spectrum.clear_cache()
    files = {p: p.stat().st_mtime_ns for p in survey.rglob("*")}
    warm_report(survey)
    assert {p: p.stat().st_mtime_ns for p in survey.rglob("*")} == files
    assert len(spectrum._AHEAD) == len(SPEC["grid"]["tau"])  # one alpha, m and inertia
    computed = []
    real = spectrum._roots_scaled
    monkeypatch.setattr(spectrum, "_roots_scaled",
                        lambda t, *a, **k: computed.append(len(t)) or real(t, *a, **k))
    grid = pd.read_parquet(survey / "members_theory.parquet")
    theory = member_theory(grid)
    assert computed == []  # every row computed ahead, with the bits of a fresh computation
    fresh = spectrum.spectral_abscissa(*(grid[c].to_numpy() for c in
                                         ("tau", "alpha", "m", "I1", "I2", "I3")),
                                       use_cache=False)
    assert np.array_equal(theory["spectral_abscissa"].to_numpy(), fresh)
    assert np.array_equal(grid["spectral_abscissa"].to_numpy(), fresh)  # the worker's


@pytest.mark.skipif(not hasattr(os, "SCHED_IDLE"), reason="Linux's SCHED_IDLE")
def test_the_preparation_runs_at_idle_priority_and_its_failure_is_not_the_reports(monkeypatch):
    import delaymap.report_warm as report_warm
    from delaymap.report_worker import _prepare

    seen = []

    def failing(root):
        seen.append((root, os.sched_getscheduler(0)))
        raise RuntimeError("no such survey")

    monkeypatch.setattr(report_warm, "warm_report", failing)
    _prepare("nowhere").join()  # no error comes out of it
    assert seen == [("nowhere", os.SCHED_IDLE)]
    assert os.sched_getscheduler(0) == os.SCHED_OTHER  # the calling thread keeps its own
