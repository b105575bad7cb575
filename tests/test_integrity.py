"""A survey store is never silently wrong: tampered, damaged or foreign files are recomputed
or refused (exit 2, naming the file), never read as results; one writer per store."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tempfile
import warnings
from pathlib import Path

import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from delaymap.cli import main
from delaymap.lock import StoreLock
from delaymap.spec import spec_from_dict
from delaymap.store import SurveyStore, load_survey
from delaymap.survey import run_survey

N_CHUNKS = 4


def _spec(T: float = 10.0):
    # 4 delays x 2 m = 8 members in 4 chunks of 2 (T small: this is about files, not physics)
    return spec_from_dict({
        "grid": {"tau": [0.0, 0.5, 1.0, 1.5], "alpha": [0.2], "m": [1.0, 2.0],
                 "inertia": [0.8, 0.5, 0.4]},
        "integration": {"T": T, "h": 0.05, "n_windows": 4},
        "run": {"chunk_size": 2},
    })


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("reference")
    run_survey(_spec(), out, progress=False, report=False)
    return out


@pytest.fixture
def store(reference, tmp_path):
    """A fresh copy of the complete reference store."""
    out = tmp_path / "store"
    shutil.copytree(reference, out)
    return out


def _chunk(out: Path, k: int) -> Path:
    return out / "members" / f"chunk-{k:05d}.parquet"


def _resume(out: Path) -> int:
    return main(["survey", str(out / "survey.toml"), "--out", str(out), "--no-report",
                 "--no-progress"])


def _one_line(err: str) -> str:
    assert err.count("\n") == 1 and "Traceback" not in err, err
    return err


def _replace_by_copy(out):
    shutil.copy(_chunk(out, 2), _chunk(out, 1))


def _truncate(out):
    data = _chunk(out, 1).read_bytes()
    _chunk(out, 1).write_bytes(data[: len(data) // 2])


def _garbage(out):
    _chunk(out, 1).write_bytes(b"not parquet at all" * 100)


def _empty(out):
    _chunk(out, 1).write_bytes(b"")


def _delete(out):
    _chunk(out, 1).unlink()


def _flip_byte(out):
    data = bytearray(_chunk(out, 1).read_bytes())
    data[len(data) // 3] ^= 0xFF
    _chunk(out, 1).write_bytes(bytes(data))


def _symlink(out):
    _chunk(out, 1).unlink()
    _chunk(out, 1).symlink_to(_chunk(out, 2))


def _foreign(out):
    other = out.parent / "other"
    run_survey(_spec(T=12.0), other, progress=False, report=False)
    shutil.copy(_chunk(other, 1), _chunk(out, 1))


# (name, tamper) -> chunk 1 is damaged; resume recomputes it, report refuses before that
DAMAGE = [("copy of another chunk", _replace_by_copy), ("truncated", _truncate),
          ("garbage", _garbage), ("0 bytes", _empty), ("missing", _delete),
          ("one byte flipped", _flip_byte), ("symlink to another chunk", _symlink),
          ("chunk of another survey", _foreign)]


@pytest.mark.parametrize("name, tamper", DAMAGE, ids=[d[0] for d in DAMAGE])
def test_damaged_chunk_is_refused_by_report_and_recomputed_by_resume(
        name, tamper, store, reference, capsys):
    tamper(store)
    assert main(["verify", str(store)]) == 1
    out = capsys.readouterr().out
    assert "chunk-00001.parquet" in out and "state: incomplete" in out
    if name != "missing":
        assert main(["report", str(store)]) == 2
        err = _one_line(capsys.readouterr().err)
        assert "chunk-00001.parquet" in err and "delaymap survey" in err
    with pytest.warns(UserWarning, match=r"recomputing .*chunk-00001\.parquet"):
        assert _resume(store) == 0
    pd.testing.assert_frame_equal(load_survey(store), load_survey(reference))
    assert main(["verify", str(store)]) == 1  # complete, but --no-report left it pending
    assert "state: complete, report pending" in capsys.readouterr().out


def test_cli_warnings_are_one_line(store, monkeypatch):
    import warnings

    from delaymap.cli import _one_line_warning

    shown = []
    import delaymap.survey

    real = delaymap.survey._repair

    def spy(*args):
        shown.append(warnings.formatwarning(UserWarning("m"), UserWarning, "f.py", 1))
        return real(*args)

    monkeypatch.setattr("delaymap.survey._repair", spy)
    before = warnings.formatwarning
    assert _resume(store) == 0
    assert shown == ["delaymap: warning: m\n"]  # while the command runs: one line, no source
    assert warnings.formatwarning is before  # restored after the command
    assert _one_line_warning("recomputing x", UserWarning, "f.py", 1) == \
        "delaymap: warning: recomputing x\n"


def test_stray_files_in_members_are_moved_to_quarantine(store, reference, capsys):
    """members/ holds only verified chunks after a session, so reading the directory whole
    (pandas.read_parquet(OUT/members), the first thing a user types) reads the right rows;
    the user's strays are moved aside intact, never deleted."""
    shutil.copy(_chunk(store, 0), _chunk(store, 9))          # an extra copied chunk
    shutil.copy(_chunk(store, 0), store / "members" / "mine.parquet")
    (store / "members" / "notes.txt").write_text("my notes")
    (store / "members" / "sub").mkdir()
    pd.testing.assert_frame_equal(load_survey(store), load_survey(reference))
    assert main(["verify", str(store)]) == 1
    out = capsys.readouterr().out
    for name in ("chunk-00009.parquet", "mine.parquet", "notes.txt", "sub"):
        assert f"stray: {store / 'members' / name}" in out
    with pytest.warns(UserWarning, match="moved 4 file"):
        assert _resume(store) == 0
    assert sorted(p.name for p in (store / "members").iterdir()) == [
        f"chunk-{k:05d}.parquet" for k in range(len(list((store / "members").iterdir())))]
    quarantined = store / "quarantine" / "members"
    assert (quarantined / "notes.txt").read_text() == "my notes"
    assert (quarantined / "sub").is_dir()
    whole = pd.read_parquet(store / "members").sort_values("member_id").reset_index(drop=True)
    expected = load_survey(reference).sort_values("member_id").reset_index(drop=True)
    assert len(whole) == len(expected)
    pd.testing.assert_frame_equal(whole, expected)
    capsys.readouterr()
    main(["verify", str(store)])
    assert "stray:" not in capsys.readouterr().out


def test_unrecorded_chunk_is_verified_by_content_and_kept(store, reference):
    """What SIGKILL between a chunk's rename and the manifest update leaves behind."""
    s = SurveyStore(store)
    manifest = s.read_manifest()
    del manifest["done"]["3"]
    s.write_manifest(manifest)
    before = _chunk(store, 3).stat().st_mtime_ns
    assert _resume(store) == 0
    assert _chunk(store, 3).stat().st_mtime_ns == before
    assert "3" in s.read_manifest()["done"]
    pd.testing.assert_frame_equal(load_survey(store), load_survey(reference))


def _edit_config(out):
    m = json.loads((out / "manifest.json").read_text())
    m["config"]["integration"]["T"] = 999.0  # config_hash and checksum kept
    (out / "manifest.json").write_text(json.dumps(m))


def _edit_bounds(out):
    m = json.loads((out / "manifest.json").read_text())
    m["chunks"]["bounds"] = [0, 2, 4, 8]
    (out / "manifest.json").write_text(json.dumps(m))


def _edit_rehashed(out):
    """An edit that also recomputes the checksum: the config must still give its hash."""
    s = SurveyStore(out)
    m = json.loads((out / "manifest.json").read_text())
    m["config"]["integration"]["T"] = 999.0
    s.write_manifest(m)


MANIFEST_TAMPER = [
    ("config edited", _edit_config), ("bounds edited", _edit_bounds),
    ("config edited, checksum recomputed", _edit_rehashed),
    ("a JSON list", lambda out: (out / "manifest.json").write_text("[]")),
    ("keys missing", lambda out: (out / "manifest.json").write_text('{"format": 2}')),
    ("binary", lambda out: (out / "manifest.json").write_bytes(b"\x89PNG\xff\x00\x01")),
    ("0 bytes", lambda out: (out / "manifest.json").write_bytes(b"")),
]


@pytest.mark.parametrize("name, tamper", MANIFEST_TAMPER, ids=[m[0] for m in MANIFEST_TAMPER])
def test_tampered_manifest_is_refused_everywhere(name, tamper, store, capsys):
    tamper(store)
    before = (store / "manifest.json").read_bytes()
    for argv in (["verify", str(store)], ["report", str(store)],
                 ["survey", str(store / "survey.toml"), "--out", str(store), "--no-progress"]):
        assert main(argv) == 2, argv
        err = _one_line(capsys.readouterr().err)
        assert err.startswith("delaymap: error: manifest = ") and "manifest.json" in err
    assert (store / "manifest.json").read_bytes() == before  # nothing rewritten


def test_a_locked_store_is_refused_naming_the_holder(store, capsys):
    with StoreLock(store):
        assert _resume(store) == 2
        err = _one_line(capsys.readouterr().err)
        assert f"locked by pid {os.getpid()}" in err
        assert main(["report", str(store)]) == 2
        assert f"locked by pid {os.getpid()}" in capsys.readouterr().err
        assert main(["verify", str(store)]) == 1  # read-only, works; report pending
        assert f"locked: a survey or report is writing it now (pid {os.getpid()})" in \
            capsys.readouterr().out


def test_two_surveys_started_at_once_into_one_directory(tmp_path):
    """Different configs, same --out, started together: one runs, the other exits 2."""
    out = tmp_path / "race"
    procs = [subprocess.Popen(
        [sys.executable, "-m", "delaymap", "survey", "--tau", "0", "1", "3", "--alpha", "0.2",
         "--m", "1", "--T", str(T), "--h", "0.05", "--out", str(out), "--no-report",
         "--no-progress", "--histories", "0", "--continuation", "off"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        for T in (10, 11)]
    results = [(p.wait(timeout=300), p.stderr.read()) for p in procs]
    codes = sorted(rc for rc, _ in results)
    assert codes == [0, 2], results
    err = next(e for rc, e in results if rc == 2)
    assert "locked by pid" in err or "different config" in err
    winner = next(T for (rc, _), T in zip(results, (10, 11), strict=True) if rc == 0)
    assert SurveyStore(out).read_manifest()["config"]["integration"]["T"] == winner
    assert len(load_survey(out)) == 3


def test_a_directory_made_by_another_survey_between_check_and_mkdir(tmp_path, monkeypatch):
    """The race above, made certain: the directory appears after any existence check this
    process could make (every check says "absent"); the lock is taken all the same."""
    out = tmp_path / "race"
    out.mkdir()
    monkeypatch.setattr(Path, "exists", lambda self: False)
    with StoreLock(out) as lock:
        assert lock.fd is not None and not lock.created  # held, and not ours to remove


# Random byte-level corruption of one file of a complete store: the tool repairs it to the
# uninterrupted result or refuses with exit 2; never exit 0 with other data, no traceback.
_files = st.sampled_from(["manifest.json", *[f"members/chunk-{k:05d}.parquet"
                                              for k in range(N_CHUNKS)]])
_edits = st.one_of(
    st.tuples(st.just("flip"), st.lists(st.tuples(st.floats(0, 1), st.integers(1, 255)),
                                        min_size=1, max_size=4)),
    st.tuples(st.just("truncate"), st.floats(0, 1)),
    st.tuples(st.just("append"), st.binary(min_size=1, max_size=16)),
)


def _corrupt(path: Path, edit) -> None:
    data = bytearray(path.read_bytes())
    kind, arg = edit
    if kind == "flip":
        for where, mask in arg:
            data[min(int(where * len(data)), len(data) - 1)] ^= mask
    elif kind == "truncate":
        data = data[: int(arg * (len(data) - 1))]
    else:
        data += arg
    path.write_bytes(bytes(data))


@settings(max_examples=30, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(target=_files, edit=_edits)
def test_random_corruption_is_repaired_or_refused(reference, target, edit):
    expected = load_survey(reference)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "store"
        shutil.copytree(reference, out)
        _corrupt(out / target, edit)
        verify_code = main(["verify", str(out)])
        assert verify_code in (0, 1, 2)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the warnings name recomputed chunks
            code = _resume(out)
        assert code in (0, 2)
        if code == 2:
            assert target == "manifest.json"  # a damaged chunk is always repairable
            return
        pd.testing.assert_frame_equal(load_survey(out), expected)
        assert main(["verify", str(out)]) == 1  # complete, report pending (--no-report)


def test_a_new_session_removes_orphaned_temp_files(store, reference):
    orphans = [store / "members" / ".delaymap.chunk-00001.parquet.a1b2c3.tmp",
               store / ".delaymap.manifest.json.zz9_k.tmp"]
    for p in orphans:
        p.write_bytes(b"what a killed writer left")
    users = store / ".draft.md.tmp"          # a user's temp file: not a name this tool writes
    users.write_text("mine")
    assert _resume(store) == 0
    assert not any(p.exists() for p in orphans)
    assert users.read_text() == "mine"
    pd.testing.assert_frame_equal(load_survey(store), load_survey(reference))
