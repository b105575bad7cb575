"""The survey store: atomic chunk files, manifest, refusing a directory of another survey."""

from __future__ import annotations

import pandas as pd
import pytest

from delaymap.errors import DelaymapInputError
from delaymap.spec import spec_from_dict
from delaymap.store import SurveyStore, chunk_name, load_survey


def _spec(T: float = 20.0):
    return spec_from_dict({
        "grid": {"tau": [0.0, 1.0], "alpha": [0.1], "m": [1.0], "inertia": [0.8, 0.5, 0.4]},
        "integration": {"T": T, "h": 0.05},
    })


def test_chunk_names_sort_and_parse(tmp_path):
    assert chunk_name(12) == "chunk-00012.parquet"
    store = SurveyStore(tmp_path)
    frame = pd.DataFrame({"member_id": [3, 1], "x": [0.5, 1.5]})
    path = store.write_chunk(12, frame)
    assert path == tmp_path / "members" / "chunk-00012.parquet"
    assert store.finished_chunks() == {12}
    assert [p.name for p in (tmp_path / "members").iterdir()] == [path.name]  # no temp left
    pd.testing.assert_frame_equal(pd.read_parquet(path), frame)


def test_partial_temp_files_are_neither_finished_nor_read(tmp_path):
    store = SurveyStore(tmp_path)
    store.write_chunk(0, pd.DataFrame({"member_id": [0], "x": [1.0]}))
    # what a writer killed mid-write leaves behind
    (tmp_path / "members" / ".chunk-00001.parquet.999.tmp").write_bytes(b"PAR1 half a file")
    assert store.finished_chunks() == {0}
    assert len(pd.read_parquet(tmp_path / "members")) == 1


def test_manifest_is_atomic_json(tmp_path):
    store = SurveyStore(tmp_path)
    assert store.read_manifest() is None
    store.write_manifest({"config_hash": "abc", "n": 1})
    assert store.read_manifest() == {"config_hash": "abc", "n": 1}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["manifest.json"]


def test_claim_refuses_another_config(tmp_path):
    store = SurveyStore(tmp_path)
    spec = _spec()
    assert store.claim(spec) is None
    store.write_manifest({"config_hash": spec.hash()})
    assert store.claim(spec) == {"config_hash": spec.hash()}
    with pytest.raises(DelaymapInputError, match="different config") as info:
        store.claim(_spec(T=30.0))
    assert spec.hash() in str(info.value) and "--out" in str(info.value)


def test_claim_refuses_chunks_without_manifest(tmp_path):
    store = SurveyStore(tmp_path)
    store.write_chunk(0, pd.DataFrame({"member_id": [0]}))
    with pytest.raises(DelaymapInputError, match="no manifest.json"):
        store.claim(_spec())


def test_load_survey_needs_a_survey(tmp_path):
    with pytest.raises(DelaymapInputError, match="survey_dir = .*manifest.json"):
        load_survey(tmp_path)
    SurveyStore(tmp_path).write_manifest({"config_hash": "x"})
    with pytest.raises(DelaymapInputError, match="at least one finished chunk"):
        load_survey(tmp_path)
