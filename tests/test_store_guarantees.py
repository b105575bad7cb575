"""The store's promises to its user (README, "What the store guarantees"), one test per
defect found by a hostile user (issue 19): a survey writes only into an empty or missing
directory or its own store; a moved or copied store resumes where it now is; meaningless or
subnormal input is refused; nothing hangs; no command crashes without a message; the cost per
chunk is constant; links are not written through; odd manifests are refused in one line."""

from __future__ import annotations

import http.server
import json
import os
import re
import shutil
import socket
import subprocess
import sys
import threading
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

from delaymap import DelaymapInputError, integrate_ensemble, make_members
from delaymap.atomic import TMP_PREFIX
from delaymap.cli import main
from delaymap.manifest import JOURNAL, _manifest_checksum
from delaymap.outdir import MARKER
from delaymap.store import SurveyStore, load_survey

REPO = Path(__file__).resolve().parents[1]
# The issue's reproduction: two delays, one alpha, one m, a short run, no refinement, one
# history per point and no continuation stage (plus no progress bar and no report: these
# tests are about files).
SMALL = ["--tau-values", "0", "1", "--alpha", "0.1", "--m", "1", "--T", "20", "--refine", "0",
         "--histories", "0", "--continuation", "off", "--no-progress"]


def _survey(out: Path, *extra: str) -> int:
    return main(["survey", *SMALL, "--out", str(out), *extra])


def _one_line(err: str) -> str:
    assert err.count("\n") == 1 and "Traceback" not in err, err
    return err


def _cli(*args: str, timeout: float = 120, env: dict | None = None, stdout=subprocess.PIPE):
    return subprocess.run([sys.executable, "-m", "delaymap", *args], capture_output=False,
                          stdout=stdout, stderr=subprocess.PIPE, text=True, timeout=timeout,
                          env=env, check=False)


def _snapshot(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): (p.read_bytes() if p.is_file() else b"<dir>")
            for p in sorted(root.rglob("*"))}


@pytest.fixture(scope="module")
def small_store(tmp_path_factory):
    """A complete store of the issue's small survey in 2 chunks (no report)."""
    out = tmp_path_factory.mktemp("small") / "store"
    assert _survey(out, "--no-report", "--chunk-size", "1") == 0
    return out


@pytest.fixture
def store(small_store, tmp_path):
    out = tmp_path / "store"
    shutil.copytree(small_store, out)
    return out


# -- 1. a directory that is not a store is never written into ----------------------------


def test_the_issue_repro_a_users_directory_is_refused_untouched(tmp_path, capsys, monkeypatch):
    mine = tmp_path / "mine"
    (mine / "figures").mkdir(parents=True)
    (mine / "report.md").write_text("my report")
    (mine / "run.json").write_text('{"mine": true}')
    (mine / "figures" / "stability_map.png").write_bytes(b"my figure")
    (mine / ".draft.md.tmp").write_text("my draft")
    before = _snapshot(mine)
    monkeypatch.chdir(mine)
    assert _survey(Path(".")) == 2
    err = _one_line(capsys.readouterr().err)
    assert "'.draft.md.tmp'" in err and "delaymap did not write" in err
    assert _snapshot(mine) == before


@pytest.mark.parametrize("name", ["report.md", "run.json", "manifest.json", "survey.toml"])
def test_a_single_foreign_file_named_like_a_store_file_is_refused(tmp_path, capsys, name):
    """A file with a store file's name that this tool did not write (no marker; a
    manifest.json that is not a delaymap manifest) makes the directory foreign."""
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / name).write_text('{"name": "my web app"}\n')
    before = _snapshot(mine)
    assert _survey(mine) == 2
    assert repr(name) in _one_line(capsys.readouterr().err)
    assert _snapshot(mine) == before


def test_an_empty_or_missing_directory_becomes_a_marked_store(tmp_path):
    empty = tmp_path / "empty"
    empty.mkdir()
    assert _survey(empty, "--no-report") == 0
    assert (empty / MARKER).is_file() and (empty / "manifest.json").is_file()
    assert len(load_survey(empty)) == 2


# -- 2. a moved or copied store resumes where it is ------------------------------------------


def test_a_moved_store_resumes_in_its_new_place(store, tmp_path, capsys):
    moved = tmp_path / "B"
    store.rename(moved)
    (moved / "members" / "chunk-00000.parquet").unlink()
    assert main(["verify", str(moved)]) == 1
    hint = capsys.readouterr().out.splitlines()[-1]
    assert hint.endswith(f"resume with: delaymap survey {moved}")
    assert main(["survey", str(moved), "--no-progress", "--no-report"]) == 0
    assert not store.exists()
    assert len(load_survey(moved)) == 2


def test_a_copied_store_resumes_itself_not_the_original(store, tmp_path):
    copy = tmp_path / "C"
    shutil.copytree(store, copy)
    (copy / "members" / "chunk-00000.parquet").unlink()
    original = _snapshot(store)
    assert main(["survey", str(copy / "survey.toml"), "--no-progress", "--no-report"]) == 0
    assert _snapshot(store) == original
    assert len(load_survey(copy)) == 2
    assert "out = \".\"" in (copy / "survey.toml").read_text()


# -- 3. meaningless and subnormal input ---------------------------------------------------


@pytest.mark.parametrize(("flag", "value", "name"), [
    ("--eps", "0", "eps"),            # no perturbation: nothing can be learned
    ("--m", "1e-200", "m"),           # the body does not turn within T
    ("--m", "5e-324", "m"),           # subnormal: flushed to 0 by the kernels
    ("--alpha", "5e-324", "alpha"),
])
def test_degenerate_input_is_refused_with_the_allowed_range(tmp_path, capsys, flag, value,
                                                            name):
    args = list(SMALL)
    if flag in args:
        args[args.index(flag) + 1] = value
    else:
        args += [flag, value]
    out = tmp_path / "out"
    # a fresh process: after a Taichi kernel has run, this process flushes subnormals, and
    # float("5e-324") reads 0.0 here
    res = _cli("survey", *args, "--out", str(out), timeout=120)
    assert res.returncode == 2
    err = _one_line(res.stderr)
    assert re.search(rf"\b{name}(\[\d+\])? = ", err) and re.search("[<>]=", err), err
    assert not out.exists()


# -- 4. nothing hangs --------------------------------------------------------------------


@pytest.mark.parametrize("name", ["manifest.json", "run.json"])
def test_a_fifo_in_the_store_is_refused_not_read(store, name):
    (store / name).unlink()
    os.mkfifo(store / name)
    for command in (["verify", str(store)], ["report", str(store)],
                    ["survey", str(store), "--no-progress", "--no-report"]):
        if name == "run.json" and command[0] == "verify":
            continue  # verify does not read run.json
        res = _cli(*command, timeout=60)
        assert res.returncode == 2, (command, res.stderr)
        assert "FIFO" in _one_line(res.stderr)


class _Silent(threading.Thread):
    """A TCP listener that accepts and says nothing (as a server of another protocol)."""

    def __init__(self) -> None:
        super().__init__(daemon=True)
        self.sock = socket.create_server(("127.0.0.1", 0))
        self.port = self.sock.getsockname()[1]
        self.held: list[socket.socket] = []

    def run(self) -> None:
        while True:
            try:
                conn, _ = self.sock.accept()
            except OSError:
                return
            self.held.append(conn)


@pytest.fixture
def silent_listener():
    server = _Silent()
    server.start()
    yield server.port
    server.sock.close()


@pytest.fixture
def http_listener():
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), http.server.BaseHTTPRequestHandler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    yield server.server_address[1]
    server.shutdown()


def _dask_refused_within_the_connect_timeout(tmp_path, capsys, address):
    from delaymap.executors import DASK_CONNECT_TIMEOUT_S

    out = tmp_path / "out"
    t0 = time.monotonic()
    code = _survey(out, "--executor", "dask", "--scheduler", address)
    took = time.monotonic() - t0
    assert code == 2
    err = _one_line(capsys.readouterr().err)
    assert "scheduler" in err
    assert took < DASK_CONNECT_TIMEOUT_S + 20, took  # + the survey's start (imports, spec)
    assert not out.exists()
    return err


def test_a_silent_tcp_listener_is_no_dask_scheduler(tmp_path, capsys, silent_listener):
    err = _dask_refused_within_the_connect_timeout(tmp_path, capsys,
                                                   f"tcp://127.0.0.1:{silent_listener}")
    assert "sent nothing" in err


def test_an_http_server_is_no_dask_scheduler(tmp_path, capsys, http_listener):
    _dask_refused_within_the_connect_timeout(tmp_path, capsys, f"127.0.0.1:{http_listener}")


@pytest.mark.parametrize("scheme", ["ucx", "tls"])
def test_other_schemes_give_one_line(tmp_path, capsys, silent_listener, scheme):
    _dask_refused_within_the_connect_timeout(tmp_path, capsys,
                                             f"{scheme}://127.0.0.1:{silent_listener}")


# -- 5. no silent crash: HOME and Taichi's cache --------------------------------------------

_SIMULATE = ["simulate", "--alpha", "0.1", "--m", "1", "--tau", "1", "--T", "10", "--json"]


@pytest.mark.parametrize("case", ["home unset", "cache unwritable", "home read-only"])
def test_taichi_cache_problems_fall_back_with_a_notice(tmp_path, case):
    env = {k: v for k, v in os.environ.items() if k != "TI_OFFLINE_CACHE_FILE_PATH"}
    if case == "home unset":
        env.pop("HOME", None)
        notice = "HOME is not set"
    elif case == "cache unwritable":
        env["TI_OFFLINE_CACHE_FILE_PATH"] = "/proc/delaymap-no-such-cache"  # even for root
        notice = "not writable"
    else:
        home = tmp_path / "home"
        home.mkdir()
        (home / ".cache").write_text("a file where the cache directory would go")
        env["HOME"] = str(home)
        notice = "not writable"
    res = _cli(*_SIMULATE, env=env, timeout=300)
    assert res.returncode == 0, res.stderr
    assert "Traceback" not in res.stderr and "[W " not in res.stderr, res.stderr
    answer = json.loads(res.stdout)
    assert answer["label"]
    # simulate --json reports its warnings in its answer, one line each
    assert [w for w in answer["warnings"] if notice in w and "\n" not in w], answer["warnings"]


# -- 6. bounded cost --------------------------------------------------------------------------


def test_a_finished_chunk_appends_a_record_not_a_manifest(tmp_path, monkeypatch):
    """The manifest is written a fixed number of times per session whatever the chunk
    count; each chunk appends one journal line."""
    calls: dict[int, tuple[int, int]] = {}
    for size in (4, 1):  # 2 or 8 chunks of the same 8 members
        writes = appends = 0
        real_write, real_append = SurveyStore.write_manifest, SurveyStore.append_record

        def write(self, manifest, _real=real_write):
            nonlocal writes
            writes += 1
            _real(self, manifest)

        def append(self, *a, _real=real_append, **kw):
            nonlocal appends
            appends += 1
            _real(self, *a, **kw)

        monkeypatch.setattr(SurveyStore, "write_manifest", write)
        monkeypatch.setattr(SurveyStore, "append_record", append)
        out = tmp_path / f"size{size}"
        assert main(["survey", "--tau-values", "0", "0.5", "1", "1.5", "--alpha", "0.1",
                     "--m", "1", "2", "--T", "20", "--refine", "0", "--no-progress",
                     "--no-report", "--chunk-size", str(size), "--out", str(out),
                     "--histories", "0", "--continuation", "off"]) == 0
        monkeypatch.undo()
        calls[size] = (writes, appends)
        assert not (out / JOURNAL).exists() or (out / JOURNAL).stat().st_size == 0
        assert len(load_survey(out)) == 8
    assert calls[1][0] == calls[4][0]               # manifest writes: constant
    assert calls[1][1] == 8 and calls[4][1] == 2    # one record per chunk


def test_journal_records_survive_a_kill_and_a_torn_line_is_skipped(store):
    """Records appended after the last manifest write are read back (the chunk counts as
    recorded); a torn or edited line is skipped, so its chunk is verified by content."""
    s = SurveyStore(store)
    manifest = s.read_manifest()
    record = manifest["done"].pop("0")
    s.write_manifest(manifest)                          # chunk 0 now unrecorded
    assert "0" not in s.read_manifest()["done"]
    s.append_record(manifest, 0, record)
    assert s.read_manifest()["done"]["0"] == record     # the journal's line counts
    text = (store / JOURNAL).read_text()
    (store / JOURNAL).write_text(text.replace(record["sha256"], "0" * 64))
    assert "0" not in s.read_manifest()["done"]         # edited: not a record
    (store / JOURNAL).write_text(text[: len(text) // 2])
    assert "0" not in s.read_manifest()["done"]         # torn: not a record


@pytest.mark.parametrize(("kwargs", "name"), [
    ({"n_crossings": 10**8}, "n_crossings"),
    ({"n_windows": 10**6}, "n_windows"),
    ({"record": [float("nan")]}, "record"),
    ({"record": [1.7]}, "record"),
    ({"record": [True]}, "record"),
    ({"record": list(range(1001))}, "record"),
])
def test_api_sizes_have_caps_and_types(kwargs, name):
    members = make_members(tau=np.zeros(1001), alpha=0.1, m=1.0, inertia=(0.8, 0.5, 0.4))
    with pytest.raises(DelaymapInputError, match=f"^{name} = "):
        integrate_ensemble(members, T=1.0, **kwargs)


def test_classify_refuses_what_is_not_a_result():
    from delaymap.classify import classify

    with pytest.raises(TypeError, match="EnsembleResult"):
        classify("x")


def test_theory_tau_max_is_bounded(capsys):
    t0 = time.monotonic()
    assert main(["theory", "--alpha", "0.1", "--m", "1", "--inertia", "0.8", "0.5", "0.4",
                 "--tau-max", "1e9"]) == 2
    assert "tau_max = " in _one_line(capsys.readouterr().err)
    assert time.monotonic() - t0 < 10


# -- 7. links are not written through -----------------------------------------------------


@pytest.mark.parametrize("sub", ["members", "figures"])
def test_a_symlinked_store_directory_is_refused(store, tmp_path, capsys, sub):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    if (store / sub).exists():
        shutil.rmtree(store / sub)
    (store / sub).symlink_to(elsewhere, target_is_directory=True)
    assert main(["survey", str(store), "--no-progress"]) == 2
    assert f"{sub}/" in _one_line(capsys.readouterr().err)
    assert main(["report", str(store)]) == 2
    assert "symbolic link" in _one_line(capsys.readouterr().err)
    assert list(elsewhere.iterdir()) == []


# -- 8. a checksummed manifest of odd form ------------------------------------------------


def _edit_manifest(store: Path, edit) -> None:
    manifest = json.loads((store / "manifest.json").read_text())
    edit(manifest)
    manifest["checksum"] = _manifest_checksum(manifest)
    (store / "manifest.json").write_text(json.dumps(manifest))


@pytest.mark.parametrize(("edit", "says"), [
    (lambda m: m["done"].update({"x": m["done"]["0"]}), "done has the key 'x'"),
    (lambda m: m["chunks"].pop("bounds"), "chunks.bounds"),
    (lambda m: m.update({"n_members": "2"}), "n_members"),
    (lambda m: m["chunks"].update({"bounds": [0, 2, 1, 2]}), "does not rise"),
    (lambda m: m["done"]["0"].pop("sha256"), "done.0.sha256"),
])
def test_a_manifest_of_odd_form_is_refused_in_one_line(store, capsys, edit, says):
    _edit_manifest(store, edit)
    for command in (["verify", str(store)], ["survey", str(store), "--no-progress"],
                    ["report", str(store)]):
        assert main(command) == 2, command
        assert says in _one_line(capsys.readouterr().err)


# -- 10. smaller ones -----------------------------------------------------------------------


def test_report_removes_its_own_temp_files_only(store):
    ours = [store / f"{TMP_PREFIX}report.md.k1ll3d.tmp",
            store / "tables" / f"{TMP_PREFIX}fates.csv.k1ll3d.tmp"]
    (store / "tables").mkdir(exist_ok=True)
    for p in ours:
        p.write_text("left by a killed report")
    users = store / "tables" / ".notes.txt.tmp"
    users.write_text("mine")
    assert main(["report", str(store)]) == 0
    assert not any(p.exists() for p in ours)
    assert users.read_text() == "mine"


def test_a_full_stdout_does_not_fail_a_finished_command(store):
    with open("/dev/full", "w") as full:
        res = _cli("verify", str(store), stdout=full, timeout=120)
    assert res.returncode == 1  # verify's own answer: complete, report pending
    assert "could not be written to stdout" in _one_line(res.stderr)


def test_a_full_stdout_does_not_fail_a_finished_survey(tmp_path):
    out = tmp_path / "out"
    with open("/dev/full", "w") as full:
        res = _cli("survey", *SMALL, "--no-report", "--out", str(out), stdout=full,
                   timeout=600)
    assert res.returncode == 0, res.stderr
    assert "could not be written to stdout" in res.stderr
    assert len(load_survey(out)) == 2


def test_float32_on_the_default_preset_needs_no_lyapunov_from_flags(tmp_path, capsys):
    from delaymap.cli import build_parser
    from delaymap.cli_survey import overrides_from_args
    from delaymap.spec import load_spec

    def spec(*flags):
        args = build_parser().parse_args(["survey", *flags])
        return load_spec(None, overrides_from_args(args), preset="default")

    with pytest.raises(DelaymapInputError, match="lyapunov"):
        spec("--dtype", "float32")
    s = spec("--dtype", "float32", "--no-lyapunov")
    assert s.dtype == "float32" and not s.lyapunov
    assert spec("--lyapunov").lyapunov


# -- 11. a GPU without float64 ----------------------------------------------------------------


def test_a_device_without_float64_is_refused_before_anything_is_written(tmp_path, capsys,
                                                                       monkeypatch):
    from delaymap import backend

    def no_f64():
        raise RuntimeError("Type f64 not supported on this device")

    monkeypatch.setattr(backend, "ensure_backend", lambda arch="cpu": None)
    monkeypatch.setattr("delaymap.survey.ensure_backend", lambda arch="cpu": None)
    monkeypatch.setattr(backend, "_run_float64_probe", no_f64)
    monkeypatch.setattr(backend, "_FLOAT64_OK", set())
    out = tmp_path / "out"
    assert _survey(out, "--arch", "vulkan", "--no-lyapunov") == 2
    err = _one_line(capsys.readouterr().err)
    assert "64-bit float" in err and "float32" in err
    assert not out.exists()


# -- 12. committed results: what a user reads, not the store's bookkeeping --------------------


def test_committed_results_hold_no_bookkeeping():
    if not (REPO / ".git").exists():
        pytest.skip("not a git checkout")
    tracked = subprocess.run(["git", "ls-files", "results"], cwd=REPO, capture_output=True,
                             text=True, check=True).stdout.split()
    for name in ("manifest.json", "run.json", JOURNAL, ".delaymap.lock"):
        assert not [p for p in tracked if p.endswith("/" + name)], name
        ignored = subprocess.run(["git", "check-ignore", "-q", f"results/default/{name}"],
                                 cwd=REPO, check=False)
        assert ignored.returncode == 0, name
    for store_dir in ("results/default", "results/landau-lifshitz"):
        assert f"{store_dir}/{MARKER}" in tracked
        assert f"{store_dir}/report.md" in tracked


def test_a_report_rewritten_is_byte_identical(store):
    assert main(["report", str(store)]) == 0
    first = {k: v for k, v in _snapshot(store).items() if not k.startswith(("run.json",
                                                                           "manifest.json"))}
    assert main(["report", str(store)]) == 0
    second = {k: v for k, v in _snapshot(store).items() if not k.startswith(("run.json",
                                                                            "manifest.json"))}
    assert first == second
    # tables at the stated precision (CSV_DIGITS significant digits: another machine's
    # last-digit round-off does not change a committed table)
    from delaymap.atomic import CSV_DIGITS

    for table in (store / "tables").glob("*.csv"):
        for cell in re.findall(r"(?<![\w.])-?\d+\.\d+(?:e[-+]?\d+)?", table.read_text()):
            mantissa = cell.lstrip("-").split("e")[0].replace(".", "").lstrip("0")
            assert len(mantissa) <= CSV_DIGITS, (table.name, cell)


def test_the_secondary_check_joins_after_its_csv_round_trip(tmp_path):
    """The report reads the survey's continuation check back from its CSV (8 significant
    digits): a bracket end such as 1.9578125000000002 must still find its verdict."""
    import pandas as pd

    from delaymap.atomic import atomic_csv
    from delaymap.report_agreement import ROW_KEYS
    from delaymap.report_boundary import join_secondary_check

    row = {k: 0.1 for k in ROW_KEYS} | {"alpha": 0.05, "m": 2.0,
                                         "tau_secondary_lo": 1.9578125000000002,
                                         "tau_secondary_hi": 1.959375}
    boundary = pd.DataFrame([row, {**row, "m": 2.5}])
    check = pd.DataFrame([{**{k: row[k] for k in ROW_KEYS}, "tau_lo": row["tau_secondary_lo"],
                           "tau_hi": row["tau_secondary_hi"], "verdict": "replaced"}])
    atomic_csv(check, tmp_path / "check.csv")
    read_back = pd.read_csv(tmp_path / "check.csv")
    assert read_back["m"].dtype.kind == "i"  # "2" in the CSV: integers, against floats
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # pandas warns on joining int keys to floats
        joined = join_secondary_check(boundary, read_back)
    assert list(joined["secondary_check"]) == ["replaced", ""]
