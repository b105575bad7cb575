"""Verification of a survey's chunk files against their manifest records.

Every chunk file is checked against its record (member-id range and digest, row count, byte
count, SHA-256 of the file); a chunk file without a record (the writer was killed between the
rename and the manifest update) is adopted only if its Parquet page checksums hold, its
metadata names this config and chunk, and its member ids are exactly the chunk's. The verdict
per chunk is a :class:`ChunkCheck` (:data:`OK`, :data:`ADOPT`, :data:`MISSING`,
:data:`DAMAGED`); the checks read only and change nothing.

:class:`ChunkVerifier` is a base of :class:`delaymap.store.SurveyStore` (it reads the store's
``chunk_path``, ``level_path`` and ``layout``).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from pathlib import Path
from typing import Any

import numpy as np

from .chunking import ChunkLayout, ids_digest

# Key of the chunk's provenance in the Parquet file's key-value metadata.
PARQUET_META_KEY = b"delaymap"
# Bytes read at a time when hashing a file.
_HASH_BLOCK = 1 << 20

# Chunk states of :meth:`SurveyStore.check_chunks`.
OK, ADOPT, MISSING, DAMAGED = "ok", "adopt", "missing", "damaged"


def file_sha256(path: str | Path) -> str:
    """SHA-256 of a file's bytes (hex)."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while block := f.read(_HASH_BLOCK):
            h.update(block)
    return h.hexdigest()


@dataclasses.dataclass(frozen=True)
class ChunkCheck:
    """Verdict on chunk k: state ok / adopt / missing / damaged, why, and its record
    (the manifest's, or for "adopt" the one computed from the file)."""

    k: int
    state: str
    reason: str = ""
    record: dict[str, Any] | None = None


def chunk_record(path: Path, ids: np.ndarray) -> dict[str, Any]:
    """The manifest record of the chunk file ``path`` holding the member ids ``ids``: name,
    rows, id range and digest, byte count, SHA-256."""
    return {"file": path.name, "rows": int(len(ids)),
            "ids": [int(ids.min()), int(ids.max())] if len(ids) else [],
            "ids_digest": ids_digest(ids), "bytes": path.stat().st_size,
            "sha256": file_sha256(path)}


class ChunkVerifier:
    """Verifies a store's chunk files, the grid's and the refinement levels' (needs
    ``chunk_path``, ``level_path`` and ``layout``)."""

    def check_chunks(self, manifest: dict[str, Any],
                     layout: ChunkLayout | None = None) -> list[ChunkCheck]:
        """Verify every chunk of the manifest's layout (reads only; changes nothing)."""
        layout = layout or self.layout(manifest)
        records = manifest.get("done") or {}
        spec_hash = manifest["config_hash"]
        out = []
        for k in range(layout.n_chunks):
            path = self.chunk_path(k)
            expected = layout.chunk(k)
            record = records.get(str(k))
            if path.is_symlink():
                out.append(ChunkCheck(k, DAMAGED, "a symbolic link, not a chunk file"))
            elif not path.exists():
                out.append(ChunkCheck(k, MISSING, "missing" if record else "not run yet"))
            elif record is not None:
                out.append(self._check_recorded(k, path, record, expected))
            else:
                out.append(self._check_unrecorded(k, path, expected, spec_hash))
        return out

    def _check_recorded(self, k, path, record, expected) -> ChunkCheck:
        """``expected``: the chunk's member ids, or None to trust the (checksummed)
        manifest's record for them and check the file against it."""
        if not isinstance(record, dict) or (expected is not None and (
                record.get("rows") != len(expected)
                or record.get("ids_digest") != ids_digest(expected))):
            return ChunkCheck(k, DAMAGED, "its manifest record does not match the chunk layout")
        size = path.stat().st_size
        if size != record.get("bytes"):
            return ChunkCheck(k, DAMAGED, f"{size} bytes, the manifest records "
                              f"{record.get('bytes')} (truncated, replaced or damaged)")
        if file_sha256(path) != record.get("sha256"):
            return ChunkCheck(k, DAMAGED, "content checksum mismatch (replaced or damaged)")
        return ChunkCheck(k, OK, record=record)

    def check_level(self, manifest: dict[str, Any], level: int,
                    chunks: list[np.ndarray]) -> list[ChunkCheck]:
        """Verify the chunks of refinement level ``level`` whose expected member ids are
        ``chunks`` (one int array per chunk) against the level's record in the manifest
        (reads only; changes nothing)."""
        record = manifest["refine"]["levels"][str(level)]
        records = record.get("done") or {}
        extra = {"level": level, "members_digest": record["members_digest"]}
        out = []
        for k, expected in enumerate(chunks):
            path = self.level_path(level, k)
            rec = records.get(str(k))
            if path.is_symlink():
                out.append(ChunkCheck(k, DAMAGED, "a symbolic link, not a chunk file"))
            elif not path.exists():
                out.append(ChunkCheck(k, MISSING, "missing" if rec else "not run yet"))
            elif rec is not None:
                out.append(self._check_recorded(k, path, rec, expected))
            else:
                out.append(self._check_unrecorded(k, path, expected, manifest["config_hash"],
                                                  extra))
        return out

    def check_level_records(self, manifest: dict[str, Any]) -> dict[int, list[ChunkCheck]]:
        """{level: checks of its recorded chunks} for the levels 1 ... ``refine.rounds`` the
        manifest records (in order, up to the first level not recorded yet): each file against
        its record (byte count, SHA-256; the member ids are the checksummed record's). Reads
        only; a recorded chunk whose file is missing is DAMAGED."""
        refine = manifest.get("refine") or {}
        out: dict[int, list[ChunkCheck]] = {}
        for level in range(1, int(refine.get("rounds", 0)) + 1):
            record = (refine.get("levels") or {}).get(str(level))
            if record is None:
                break
            checks = []
            for key in sorted(record.get("done") or {}, key=int):
                path = self.level_path(level, int(key))
                checks.append(
                    ChunkCheck(int(key), DAMAGED, "a symbolic link, not a chunk file")
                    if path.is_symlink() else
                    ChunkCheck(int(key), DAMAGED, "missing") if not path.exists() else
                    self._check_recorded(int(key), path, record["done"][key], None))
            out[level] = checks
        return out

    def _check_unrecorded(self, k, path, expected, spec_hash, extra=None) -> ChunkCheck:
        import pyarrow.parquet as pq

        try:
            table = pq.read_table(path, page_checksum_verification=True)
            meta = json.loads((table.schema.metadata or {})[PARQUET_META_KEY])
            ids = table.column("member_id").to_numpy()
        except Exception as exc:  # noqa: BLE001 - any failure to parse untrusted bytes
            return ChunkCheck(k, DAMAGED, f"not a readable delaymap chunk ({type(exc).__name__})")
        if (meta.get("config_hash") != spec_hash or meta.get("chunk") != k
                or any(meta.get(key) != value for key, value in (extra or {}).items())):
            return ChunkCheck(k, DAMAGED, "written for another survey or chunk (foreign)")
        if len(ids) != len(expected) or not np.array_equal(ids, expected):
            return ChunkCheck(k, DAMAGED, "holds other members than this chunk's")
        return ChunkCheck(k, ADOPT, "unrecorded, content verified", chunk_record(path, ids))
