"""The survey manifest: its form, its checksum, its journal, and the record of a new store.

What is verified (:meth:`ManifestFile.read_manifest`): the manifest is valid JSON of this
format whose ``checksum`` (SHA-256 over the rest) matches, and whose ``config`` gives
``config_hash``; otherwise the store is refused (exit 2, naming the file). Finished chunks are
recorded one journal line each (:meth:`ManifestFile.append_record`); a line whose checksum or
config hash does not match is skipped, and :meth:`ManifestFile.write_manifest` folds the
journal into the manifest. :func:`new_manifest` is the manifest of a new store.

Refinement levels are recorded in the manifest's ``refine`` entry (per level: member count,
first id, the digest of its member table, chunk bounds, one record per finished chunk) and
verified the same way; their member tables are recomputed from the verified earlier levels on
resume (:func:`delaymap.refine.level_members`) and checked against the recorded digest.

:class:`ManifestFile` is a base of :class:`delaymap.store.SurveyStore` (it reads the store's
``root`` and ``manifest_path``).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
from typing import Any

from .atomic import atomic_write
from .chunking import ChunkLayout
from .errors import DelaymapInputError, bad_value
from .outdir import regular_or_absent
from .spec import SurveySpec, spec_from_dict

MANIFEST = "manifest.json"
JOURNAL = "journal.jsonl"
MANIFEST_FORMAT = 2


def _sum(body: dict[str, Any]) -> str:
    """SHA-256 (hex) of a journal line's body, canonical JSON."""
    text = json.dumps(body, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()


_RECORD_KEYS = {"file": str, "rows": int, "ids": list, "ids_digest": str, "bytes": int,
                "sha256": str}


def _record_problem(where: str, record: Any) -> str:
    if not isinstance(record, dict):
        return f"{where} is not a record"
    for key, kind in _RECORD_KEYS.items():
        if not isinstance(record.get(key), kind) or isinstance(record.get(key), bool):
            return f"{where}.{key} is missing or not a {kind.__name__}"
    return ""


def _bounds_problem(where: str, bounds: Any, total: int | None) -> str:
    if (not isinstance(bounds, list) or not bounds
            or not all(isinstance(b, int) and not isinstance(b, bool) for b in bounds)):
        return f"{where} is not a list of integers"
    if bounds[0] != 0 or any(b >= a for a, b in zip(bounds[1:], bounds[:-1], strict=True)):
        return f"{where} does not rise from 0"
    if total is not None and bounds[-1] != total:
        return f"{where} ends at {bounds[-1]}, not at {total}"
    return ""


def manifest_problem(manifest: dict[str, Any], n_members: int) -> str:
    """What is wrong with the form of a checksummed manifest ("" if nothing): the fields the
    store reads, with their types (a valid checksum does not make odd content readable)."""
    if manifest.get("n_members") != n_members:
        return f"n_members is {manifest.get('n_members')!r}, the config has {n_members}"
    chunks = manifest.get("chunks")
    if not isinstance(chunks, dict):
        return "chunks is not a table"
    problem = _bounds_problem("chunks.bounds", chunks.get("bounds"), n_members)
    if problem:
        return problem
    n_chunks = len(chunks["bounds"]) - 1
    done = manifest.get("done")
    if not isinstance(done, dict):
        return "done is not a table"
    for key, record in done.items():
        if not (isinstance(key, str) and key.isdigit() and int(key) < n_chunks):
            return f"done has the key {key!r}, not a chunk index below {n_chunks}"
        problem = _record_problem(f"done.{key}", record)
        if problem:
            return problem
    refine = manifest.get("refine")
    if refine is None:
        return ""
    if not isinstance(refine, dict) or not isinstance(refine.get("levels", {}), dict):
        return "refine is not a table with a levels table"
    rounds = refine.get("rounds", 0)
    if not isinstance(rounds, int) or isinstance(rounds, bool) or rounds < 0:
        return f"refine.rounds is {rounds!r}, not an integer >= 0"
    for key, level in refine.get("levels", {}).items():
        where = f"refine.levels.{key}"
        if not (isinstance(key, str) and key.isdigit() and int(key) >= 1):
            return f"refine.levels has the key {key!r}, not a level number >= 1"
        if not isinstance(level, dict):
            return f"{where} is not a table"
        for name in ("members", "first_id"):
            if not isinstance(level.get(name), int) or isinstance(level.get(name), bool):
                return f"{where}.{name} is missing or not an integer"
        if not isinstance(level.get("members_digest"), str):
            return f"{where}.members_digest is missing or not a string"
        problem = _bounds_problem(f"{where}.bounds", level.get("bounds"), level["members"])
        if problem:
            return problem
        for k, record in (level.get("done") or {}).items():
            if not (isinstance(k, str) and k.isdigit()
                    and int(k) < len(level["bounds"]) - 1):
                return f"{where}.done has the key {k!r}, not a chunk index of the level"
            problem = _record_problem(f"{where}.done.{k}", record)
            if problem:
                return problem
    return ""


def _manifest_checksum(manifest: dict[str, Any]) -> str:
    body = {k: v for k, v in manifest.items() if k != "checksum"}
    text = json.dumps(body, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()


class ManifestFile:
    """Reads and writes a store's manifest.json and journal.jsonl (needs ``root`` and
    ``manifest_path``)."""

    def _refuse(self, what: str) -> DelaymapInputError:
        return bad_value("manifest", str(self.manifest_path),
                         f"{what}; restore it or remove the directory to start over")

    def read_manifest(self) -> dict[str, Any] | None:
        """The verified manifest, or None when the directory holds none.

        Raises:
            DelaymapInputError: unreadable, not this format, checksum mismatch, or a config
                that does not give its config_hash.
        """
        if not regular_or_absent(self.manifest_path, "manifest"):
            return None
        try:
            raw = self.manifest_path.read_bytes()
        except FileNotFoundError:
            return None
        except NotADirectoryError:
            raise bad_value("out", str(self.root), "a directory") from None
        except OSError as exc:
            raise self._refuse(f"a readable file ({exc.strerror})") from None
        try:
            manifest = json.loads(raw.decode("utf-8"))
        except (UnicodeDecodeError, ValueError) as exc:
            raise self._refuse(f"valid UTF-8 JSON ({type(exc).__name__})") from None
        if not isinstance(manifest, dict) or manifest.get("format") != MANIFEST_FORMAT:
            old = isinstance(manifest, dict) and manifest.get("format") == 1
            raise self._refuse(f"a delaymap survey manifest of format {MANIFEST_FORMAT}"
                               + (" (this is format 1, written before chunks were recorded "
                                  "and verified: its chunks cannot be checked)" if old else ""))
        if manifest.get("checksum") != _manifest_checksum(manifest):
            raise self._refuse("a manifest whose checksum matches its content (it was edited "
                               "or damaged)")
        try:
            spec = spec_from_dict(manifest["config"])
        except (DelaymapInputError, KeyError):
            raise self._refuse("a manifest with a valid config") from None
        if spec.hash() != manifest.get("config_hash"):
            raise self._refuse(f"a manifest whose config gives its config_hash "
                               f"({manifest.get('config_hash')!r}; the config gives "
                               f"{spec.hash()!r} here: the config was edited, or the store "
                               f"was written by a delaymap whose classifier defaults differ)")
        problem = manifest_problem(manifest, spec.n_members)
        if problem:
            raise self._refuse(f"a manifest of the expected form ({problem})")
        self._apply_journal(manifest)
        return manifest

    def append_record(self, manifest: dict[str, Any], k: int, record: dict[str, Any],
                      level: int = 0) -> None:
        """Record finished chunk ``k`` (of refinement ``level``) in the journal: one line
        appended and fsynced, constant cost per chunk (rewriting the manifest after every
        chunk grew quadratically with the chunk count). The in-memory ``manifest`` holds the
        record too; :meth:`write_manifest` folds the journal into the manifest file."""
        body = {"config_hash": manifest["config_hash"], "level": int(level), "chunk": int(k),
                "record": record}
        line = json.dumps({**body, "sum": _sum(body)}, sort_keys=True, allow_nan=False)
        path = self.root / JOURNAL
        regular_or_absent(path, "journal")
        fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT | os.O_NOFOLLOW, 0o644)
        try:
            os.write(fd, (line + "\n").encode())
            os.fsync(fd)
        finally:
            os.close(fd)

    def _apply_journal(self, manifest: dict[str, Any]) -> None:
        """Fold the journal's verified lines into ``manifest`` (in memory): a line whose
        checksum or config hash does not match (a torn last line of a killed run, an edit) is
        skipped, so its chunk counts as unrecorded and is adopted only if its content
        verifies, or recomputed."""
        path = self.root / JOURNAL
        if not regular_or_absent(path, "journal"):
            return
        levels = (manifest.get("refine") or {}).get("levels") or {}
        for text in path.read_text(errors="replace").splitlines():
            try:
                entry = json.loads(text)
                body = {key: entry[key] for key in ("config_hash", "level", "chunk", "record")}
            except (ValueError, KeyError, TypeError):
                continue
            if (entry.get("sum") != _sum(body) or body["config_hash"] != manifest["config_hash"]
                    or not isinstance(body["record"], dict)):
                continue
            level, k = body["level"], body["chunk"]
            if level == 0:
                manifest["done"][str(k)] = body["record"]
            elif str(level) in levels:
                levels[str(level)].setdefault("done", {})[str(k)] = body["record"]
        manifest["chunks_done"] = len(manifest["done"])

    def write_manifest(self, manifest: dict[str, Any]) -> None:
        """Write the manifest atomically, with its checksum; the journal's records are in it
        then (``manifest`` holds every record appended), so the journal is emptied."""
        self.root.mkdir(parents=True, exist_ok=True)
        manifest["chunks_done"] = len(manifest.get("done") or {})
        manifest["checksum"] = _manifest_checksum(manifest)
        atomic_write(self.manifest_path, json.dumps(manifest, indent=1, allow_nan=False) + "\n")
        journal = self.root / JOURNAL
        if regular_or_absent(journal, "journal") and journal.stat().st_size:
            atomic_write(journal, b"")


def new_manifest(spec: SurveySpec, layout: ChunkLayout) -> dict[str, Any]:
    """The manifest of a new store: only what the config and layout determine (no times,
    hosts or versions: those go to run.json), so rerunning a survey rewrites it identically."""
    nbytes = layout.member_bytes
    by_tau = nbytes[:: spec.n_members // len(spec.tau)]
    return {
        "format": MANIFEST_FORMAT,
        "config": dataclasses.replace(spec, out=None).to_dict(),  # the directory is DIR
        "config_hash": spec.hash(),
        "arch": spec.arch,
        "dtype": spec.dtype,
        "n_members": spec.n_members,
        "member_steps_total": int(layout.member_steps.sum()),
        "chunks": {
            "count": layout.n_chunks,
            "order": "members sorted by tau, stable in member_id",
            "bounds": layout.bounds.tolist(),
            "chunk_size": spec.chunk_size,
            "max_chunk_bytes": int(layout.chunk_bytes().max()),
        },
        "bytes_per_member": {
            "min": int(nbytes.min()), "max": int(nbytes.max()), "mean": float(nbytes.mean()),
            "by_tau": {"tau": list(spec.tau), "bytes": by_tau.tolist()},
            "estimate": "kernel (ring buffer, state, features) + host copies + result rows",
        },
        "status": "running",
        "report": "pending" if spec.report else "disabled",
        "chunks_done": 0,
        "done": {},
    }
