"""Interruption safety: SIGTERM stops cleanly and resumes; SIGKILL loses only chunks in flight."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pandas as pd
import pytest

from delaymap.lock import LOCK_FILE, is_locked
from delaymap.signals import stop_on_signals
from delaymap.spec import spec_from_dict
from delaymap.store import load_survey
from delaymap.survey import run_survey

N_CHUNKS = 60


def _spec():
    # 60 delays x 3 alpha x 2 m = 360 members in 60 chunks of 6: many small chunks
    return spec_from_dict({
        "grid": {"tau": {"start": 0.0, "stop": 2.0, "num": 60}, "alpha": [0.1, 0.3, 0.5],
                 "m": [1.0, 2.0], "inertia": [0.8, 0.5, 0.4]},
        "integration": {"T": 400.0, "h": 0.02, "n_windows": 20},
        "run": {"chunk_size": 6},
    })


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("reference")
    run_survey(_spec(), out, progress=False, report=False)
    return load_survey(out)


def _start(config: Path, out: Path) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "delaymap", "survey", str(config), "--out", str(out),
         "--no-report", "--no-progress"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )


def _wait_for_first_chunk(proc: subprocess.Popen, out: Path, timeout: float = 120.0) -> None:
    t0 = time.monotonic()
    while not list((out / "members").glob("chunk-*.parquet")):
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() - t0 < timeout
        time.sleep(0.005)


def _finished(out: Path) -> int:
    return len(list((out / "members").glob("chunk-*.parquet")))


def test_sigkill_then_resume_gives_identical_parquet(tmp_path, reference):
    config = tmp_path / "s.toml"
    config.write_text(_spec().to_toml())
    out = tmp_path / "out"
    proc = _start(config, out)
    _wait_for_first_chunk(proc, out)
    proc.send_signal(signal.SIGKILL)
    proc.communicate()
    assert proc.returncode == -signal.SIGKILL
    assert 0 < _finished(out) < N_CHUNKS
    # no partial file counts as finished, and what is there reads
    assert len(pd.read_parquet(out / "members")) == 6 * _finished(out)
    # the killed writer's lock file stays behind; it does not block the resume
    assert (out / LOCK_FILE).exists() and not is_locked(out)

    proc = _start(config, out)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    assert _finished(out) == N_CHUNKS
    pd.testing.assert_frame_equal(load_survey(out), reference)
    man = json.loads((out / "manifest.json").read_text())
    run = json.loads((out / "run.json").read_text())
    assert man["status"] == "complete" and len(run["sessions"]) == 2
    assert len(man["done"]) == N_CHUNKS


def test_sigterm_stops_after_block_keeps_chunks_and_says_how_to_resume(tmp_path, reference):
    config = tmp_path / "s.toml"
    config.write_text(_spec().to_toml())
    out = tmp_path / "out"
    proc = _start(config, out)
    _wait_for_first_chunk(proc, out)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    done = _finished(out)
    assert 0 < done < N_CHUNKS
    man = json.loads((out / "manifest.json").read_text())
    assert man["status"] == "interrupted" and man["chunks_done"] == done
    hint = f"resume with: delaymap survey {out}"
    assert hint in err

    # the printed command resumes (the store's directory: its survey.toml resumes it)
    proc = subprocess.run([sys.executable, "-m", "delaymap", "survey", str(out),
                           "--no-report", "--no-progress"], capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr
    pd.testing.assert_frame_equal(load_survey(out), reference)


def test_signal_handlers_set_stop_then_interrupt_and_are_restored():
    stop = threading.Event()
    before = signal.getsignal(signal.SIGTERM)
    with stop_on_signals(stop):
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(0.01)
        assert stop.is_set()
        with pytest.raises(KeyboardInterrupt):
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.01)
    assert signal.getsignal(signal.SIGTERM) is before
