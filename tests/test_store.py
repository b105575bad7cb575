"""The survey store: atomic files, verified manifest and chunks, the lock."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys

import pandas as pd
import pytest

from delaymap.atomic import atomic_open, atomic_write, remove_orphans
from delaymap.chunk_checks import ADOPT, DAMAGED, MISSING, OK
from delaymap.errors import DelaymapInputError
from delaymap.lock import LOCK_FILE, StoreLock, is_locked
from delaymap.manifest import new_manifest
from delaymap.spec import spec_from_dict
from delaymap.store import SurveyStore, chunk_name, load_survey
from delaymap.survey import plan_chunks


def _spec(T: float = 20.0):
    return spec_from_dict({
        "grid": {"tau": [0.0, 1.0], "alpha": [0.1], "m": [1.0], "inertia": [0.8, 0.5, 0.4]},
        "integration": {"T": T, "h": 0.05},
        "run": {"chunk_size": 1},
    })


def _frame(ids, x=0.5):
    return pd.DataFrame({"member_id": list(ids), "x": [x] * len(ids)})


def _store_with_manifest(tmp_path, spec=None):
    spec = spec or _spec()
    store = SurveyStore(tmp_path)
    layout = plan_chunks(spec, 10**9)
    manifest = new_manifest(spec, layout)
    store.write_manifest(manifest)
    return store, manifest, layout


def test_chunk_names_records_and_no_temp_left(tmp_path):
    assert chunk_name(12) == "chunk-00012.parquet"
    store = SurveyStore(tmp_path)
    frame = _frame([3, 1])
    record = store.write_chunk(12, frame, "abc")
    path = tmp_path / "members" / "chunk-00012.parquet"
    assert record["file"] == path.name and record["rows"] == 2 and record["ids"] == [1, 3]
    assert record["bytes"] == path.stat().st_size and len(record["sha256"]) == 64
    assert store.chunk_files() == {12: path}
    assert [p.name for p in (tmp_path / "members").iterdir()] == [path.name]  # no temp left
    pd.testing.assert_frame_equal(pd.read_parquet(path), frame)
    assert oct(path.stat().st_mode & 0o777) == oct(0o666 & ~_umask())


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def test_atomic_open_never_follows_a_planted_link_and_leaves_no_partial_file(tmp_path):
    victim = tmp_path / "victim.txt"
    victim.write_text("keep me")
    target = tmp_path / "report.md"
    # the fixed temp names of old versions, planted as links to another file
    for name in ("report.md.tmp", ".report.md.tmp"):
        (tmp_path / name).symlink_to(victim)
    atomic_write(target, "new report")
    assert target.read_text() == "new report" and victim.read_text() == "keep me"
    with pytest.raises(RuntimeError), atomic_open(target) as f:
        f.write(b"half")
        raise RuntimeError("writer died")
    assert target.read_text() == "new report"
    assert sorted(p.name for p in tmp_path.iterdir()) == [".report.md.tmp", "report.md",
                                                          "report.md.tmp", "victim.txt"]


def test_orphaned_temp_files_are_removed_and_never_read(tmp_path):
    store = SurveyStore(tmp_path)
    store.write_chunk(0, _frame([0]), "abc")
    orphan = tmp_path / "members" / ".delaymap.chunk-00001.parquet.k3j9_x.tmp"
    orphan.write_bytes(b"PAR1 half a file")
    users = tmp_path / "members" / ".notes.md.x1.tmp"  # not a name this tool writes
    users.write_text("mine")
    assert set(store.chunk_files()) == {0}
    assert len(pd.read_parquet(tmp_path / "members")) == 1  # pyarrow skips dot files
    assert remove_orphans(tmp_path / "members") == [orphan]
    assert not orphan.exists() and store.chunk_path(0).exists() and users.exists()


def test_manifest_checksum_and_config_hash_are_verified(tmp_path):
    store, manifest, _ = _store_with_manifest(tmp_path)
    assert store.read_manifest() == manifest
    text = store.manifest_path.read_text()
    edited = json.loads(text)
    edited["config"]["integration"]["T"] = 999.0  # hash and checksum kept
    store.manifest_path.write_text(json.dumps(edited))
    with pytest.raises(DelaymapInputError, match=r"manifest = .*manifest.json.*checksum"):
        store.read_manifest()
    # even with a recomputed checksum the config must give its hash
    store.write_manifest(edited)
    with pytest.raises(DelaymapInputError, match="config gives its config_hash"):
        store.read_manifest()
    for bad in (b"[]", b"{}", b"\xff\xfe\x00binary", b"", b'{"format": 2}'):
        store.manifest_path.write_bytes(bad)
        with pytest.raises(DelaymapInputError, match="manifest = "):
            store.read_manifest()


def test_claim_refuses_another_config_and_orphan_chunks(tmp_path):
    store, manifest, layout = _store_with_manifest(tmp_path / "a")
    with pytest.warns(UserWarning, match="none of its chunk files"):
        assert store.claim(_spec()) is None  # nothing to protect: start over
    store.write_chunk(0, _frame(layout.chunk(0)), _spec().hash())
    assert store.claim(_spec()) == manifest
    with pytest.raises(DelaymapInputError, match="different config") as info:
        store.claim(_spec(T=30.0))
    assert _spec().hash() in str(info.value) and "--out" in str(info.value)
    bare = SurveyStore(tmp_path / "b")
    bare.write_chunk(0, _frame([0]), "x")
    with pytest.raises(DelaymapInputError, match="no manifest.json"):
        bare.claim(_spec())


def test_check_chunks_states(tmp_path):
    spec = _spec()
    store, manifest, layout = _store_with_manifest(tmp_path, spec)
    ids0, ids1 = layout.chunk(0), layout.chunk(1)
    manifest["done"]["0"] = store.write_chunk(0, _frame(ids0), spec.hash())
    states = [c.state for c in store.check_chunks(manifest)]
    assert states == [OK, MISSING]
    # an unrecorded chunk with the right provenance is adopted, a foreign one is not
    store.write_chunk(1, _frame(ids1), spec.hash())
    assert store.check_chunks(manifest)[1].state == ADOPT
    store.write_chunk(1, _frame(ids1), _spec(T=30.0).hash())
    assert store.check_chunks(manifest)[1].state == DAMAGED
    store.write_chunk(1, _frame(ids0), spec.hash())  # the wrong members
    assert "other members" in store.check_chunks(manifest)[1].reason
    # a recorded chunk replaced by another valid chunk fails its checksum
    store.write_chunk(0, _frame(ids0, x=1.5), spec.hash())
    check = store.check_chunks(manifest)[0]
    assert check.state == DAMAGED and "checksum" in check.reason
    (tmp_path / "members" / "notes.txt").write_text("mine")
    (tmp_path / "members" / "chunk-00099.parquet").write_bytes(b"x")
    assert store.ignored_files(layout.n_chunks) == ["chunk-00099.parquet", "notes.txt"]


def test_load_survey_needs_a_survey(tmp_path):
    with pytest.raises(DelaymapInputError, match="survey_dir = .*manifest.json"):
        load_survey(tmp_path)
    _store_with_manifest(tmp_path)
    with pytest.raises(DelaymapInputError, match="at least one finished chunk"):
        load_survey(tmp_path)


def test_second_lock_names_the_holder_and_a_killed_holder_leaves_no_lock(tmp_path):
    with StoreLock(tmp_path):
        assert is_locked(tmp_path)
        with pytest.raises(DelaymapInputError, match=f"locked by pid {os.getpid()}"), \
                StoreLock(tmp_path):
            pass
    assert not is_locked(tmp_path)
    holder = subprocess.Popen(
        [sys.executable, "-c", "import sys, time; from delaymap.lock import StoreLock; "
         "l = StoreLock(sys.argv[1]).__enter__(); print('held', flush=True); time.sleep(60)",
         str(tmp_path)], stdout=subprocess.PIPE, text=True)
    assert holder.stdout.readline().strip() == "held"
    with pytest.raises(DelaymapInputError, match=f"locked by pid {holder.pid}"), \
            StoreLock(tmp_path):
        pass
    holder.send_signal(signal.SIGKILL)
    holder.wait()
    assert (tmp_path / LOCK_FILE).exists() and not is_locked(tmp_path)
    with StoreLock(tmp_path):  # the stale file does not block
        pass
