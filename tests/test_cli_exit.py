"""The ``delaymap`` process's quick exit (delaymap.cli_exit): output complete, status kept,
Taichi's kernel cache written, the ordinary exit where other threads run."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading

import pytest

from delaymap.cli_exit import quick_exit

ONE = ["simulate", "--alpha", "0.3", "--m", "1.5", "--tau", "1", "--T", "20"]


def _run(args, cache_dir):
    env = {**os.environ, "TI_OFFLINE_CACHE_FILE_PATH": str(cache_dir)}
    return subprocess.run([sys.executable, "-m", "delaymap", *args], capture_output=True,
                          text=True, env=env, timeout=300)


def test_quick_exit_keeps_the_output_and_writes_taichis_kernel_cache(tmp_path):
    # os._exit alone skips the Taichi program's destruction, where it writes its offline
    # cache: measured, a fresh cache folder stays empty then. quick_exit finalises it first.
    cache = tmp_path / "ticache"
    proc = _run([*ONE, "--json"], cache)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out["fate"] and out["T"] == 20.0
    assert [p for p in cache.rglob("*") if p.is_file()], "no kernel cached"


def test_quick_exit_keeps_the_error_status(tmp_path):
    proc = _run([*ONE, "--tau", "-1"], tmp_path / "ticache")
    assert proc.returncode == 2
    assert proc.stderr.strip().startswith("delaymap: error: tau")
    assert len(proc.stderr.strip().splitlines()) == 1


def test_quick_exit_waits_for_other_threads_the_ordinary_way():
    stop = threading.Event()
    worker = threading.Thread(target=stop.wait)
    worker.start()
    try:
        with pytest.raises(SystemExit) as info:
            quick_exit(3)
        assert info.value.code == 3
    finally:
        stop.set()
        worker.join()
