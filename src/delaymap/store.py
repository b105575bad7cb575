"""The survey store: one Parquet file per finished chunk, a verified manifest, atomic files.

Layout of a survey directory ``DIR``::

    DIR/manifest.json                 config, its hash, chunk layout, one record per finished
                                      chunk, status, report state; self-checksummed
    DIR/run.json                      run-specific details: versions, host, times, sessions
                                      (the repository ignores it)
    DIR/survey.toml                   the spec, with run.out = "." (this directory):
                                      ``delaymap survey DIR`` resumes, wherever DIR is
    DIR/members/chunk-00012.parquet   one row per member of chunk 12 (tau-sorted order)
    DIR/refined/level-01-chunk-00000.parquet
                                      chunk 0 of refinement level 1 (:mod:`delaymap.refine`):
                                      members between grid delays, ids from n_members up,
                                      a ``level`` column
    DIR/.delaymap.lock                held (fcntl.flock) by the one process writing the store

What is verified (:meth:`SurveyStore.read_manifest`, :meth:`SurveyStore.check_chunks`):

- the manifest: valid JSON of this format whose ``checksum`` (SHA-256 over the rest) matches,
  and whose ``config`` gives ``config_hash``; otherwise the store is refused (exit 2, naming
  the file);
- every chunk file against its record (member-id range and digest, row count, byte count,
  SHA-256 of the file); a chunk file without a record (the writer was killed between the
  rename and the manifest update) is adopted only if its Parquet page checksums hold, its
  metadata names this config and chunk, and its member ids are exactly the chunk's.

Refinement levels are recorded in the manifest's ``refine`` entry (per level: member count,
first id, the digest of its member table, chunk bounds, one record per finished chunk) and
verified the same way; their member tables are recomputed from the verified earlier levels on
resume (:func:`delaymap.refine.level_members`) and checked against the recorded digest.

Files in ``members/`` other than ``chunk-<k>.parquet`` for k below the chunk count are ignored
(:func:`load_survey` reads the verified chunk files by name). Every file is written through
:mod:`delaymap.atomic` (mkstemp in the target directory, fsync, rename, fsync directory).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import re
import socket
import warnings
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .atomic import atomic_open, atomic_write, is_temp_name
from .chunking import ChunkLayout, ids_digest, stored_layout
from .errors import DelaymapInputError, bad_value
from .outdir import regular_or_absent
from .spec import GRID_AXES, SurveySpec, spec_from_dict

MANIFEST = "manifest.json"
JOURNAL = "journal.jsonl"
QUARANTINE = "quarantine"
RUN_FILE = "run.json"
SPEC_FILE = "survey.toml"
MEMBERS = "members"
REFINED = "refined"
MANIFEST_FORMAT = 2
# Key of the chunk's provenance in the Parquet file's key-value metadata.
PARQUET_META_KEY = b"delaymap"
_CHUNK_RE = re.compile(r"^chunk-(\d{5,})\.parquet$")
# Bytes read at a time when hashing a file.
_HASH_BLOCK = 1 << 20

# Chunk states of :meth:`SurveyStore.check_chunks`.
OK, ADOPT, MISSING, DAMAGED = "ok", "adopt", "missing", "damaged"


def chunk_name(k: int) -> str:
    """File name of chunk ``k``: ``chunk-00012.parquet``."""
    return f"chunk-{k:05d}.parquet"


def file_sha256(path: str | Path) -> str:
    """SHA-256 of a file's bytes (hex)."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while block := f.read(_HASH_BLOCK):
            h.update(block)
    return h.hexdigest()


def versions() -> dict[str, str]:
    """Versions of the packages that determine the results."""
    out = {}
    for pkg in ("delaymap", "taichi", "numpy", "pandas", "pyarrow"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = "unknown"
    return out


def host() -> str:
    return socket.gethostname()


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


@dataclasses.dataclass(frozen=True)
class ChunkCheck:
    """Verdict on chunk k: state ok / adopt / missing / damaged, why, and its record
    (the manifest's, or for "adopt" the one computed from the file)."""

    k: int
    state: str
    reason: str = ""
    record: dict[str, Any] | None = None


class SurveyStore:
    """A survey directory: its manifest, its chunk files and their verification."""

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)
        self.members_dir = self.root / MEMBERS
        self.manifest_path = self.root / MANIFEST

    def chunk_path(self, k: int) -> Path:
        return self.members_dir / chunk_name(k)

    def level_path(self, level: int, k: int) -> Path:
        """Chunk ``k`` of refinement level ``level`` (>= 1)."""
        return self.root / REFINED / f"level-{level:02d}-{chunk_name(k)}"

    # -- manifest -------------------------------------------------------------------------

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

    # -- journal: one appended line per finished chunk --------------------------------------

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

    def quarantine(self, names: list[str], sub: str = MEMBERS) -> list[str]:
        """Move the files ``names`` of ``DIR/sub`` (not this survey's chunks) to
        ``DIR/quarantine/sub/`` so the store's data directories hold only verified data
        (``pandas.read_parquet(DIR/members)`` reads the whole directory); returns the names
        moved."""
        if not names:
            return []
        target = self.root / QUARANTINE / sub
        target.mkdir(parents=True, exist_ok=True)
        moved = []
        for name in names:
            src = self.root / sub / name
            if not (src.exists() or src.is_symlink()):
                continue
            dest, n = target / name, 1
            while dest.exists() or dest.is_symlink():  # an earlier stray of the same name
                dest, n = target / f"{name}.{n}", n + 1
            os.replace(src, dest)
            moved.append(name)
        return moved

    def read_run(self) -> dict[str, Any]:
        """run.json (run-specific details), or a fresh one when absent or unreadable (a FIFO
        or other non-regular file there is refused: reading it could block)."""
        regular_or_absent(self.root / RUN_FILE, "run.json")
        try:
            run = json.loads((self.root / RUN_FILE).read_text())
            if isinstance(run, dict) and isinstance(run.get("sessions"), list):
                return run
        except (OSError, ValueError):
            pass
        return {"versions": versions(), "host": host(), "started": None, "ended": None,
                "sessions": []}

    def write_run(self, run: dict[str, Any]) -> None:
        atomic_write(self.root / RUN_FILE, json.dumps(run, indent=1) + "\n")

    def manifest_spec(self, manifest: dict[str, Any]) -> SurveySpec:
        return spec_from_dict(manifest["config"])

    def layout(self, manifest: dict[str, Any], estimates: bool = False) -> ChunkLayout:
        """The chunk layout the manifest records (DelaymapInputError naming it if invalid);
        ``estimates`` adds the per-member byte and step estimates."""
        try:
            return stored_layout(self.manifest_spec(manifest), manifest["chunks"]["bounds"],
                                 estimates=estimates)
        except (KeyError, TypeError, DelaymapInputError):
            raise self._refuse("a manifest with valid chunks.bounds") from None

    def claim(self, spec: SurveySpec) -> dict[str, Any] | None:
        """Check that this directory may hold ``spec``; returns the existing manifest or None.

        Raises:
            DelaymapInputError: the directory holds a survey of a different config, chunk
                files without a manifest, or a manifest that does not verify.
        """
        if not self.chunk_files():
            # no chunk file: nothing to protect or resume (e.g. a fresh clone of committed
            # results, whose members/ the repository ignores): start over
            if self.manifest_path.exists():
                warnings.warn(f"{self.root} holds a {MANIFEST} but none of its chunk files: "
                              f"starting the survey over", stacklevel=3)
            return None
        manifest = self.read_manifest()
        if manifest is None:
            raise bad_value("out", str(self.root), f"a survey directory: it has chunk "
                            f"files but no {MANIFEST}; choose another --out or remove it")
        old = manifest.get("config_hash")
        if old != spec.hash():
            raise bad_value(
                "out", str(self.root),
                f"empty or holding this same survey: it holds a survey of a different config "
                f"(hash {old}, this one is {spec.hash()}); choose another --out, or remove the "
                f"directory to start over",
            )
        return manifest

    def write_spec(self, spec: SurveySpec) -> None:
        """DIR/survey.toml: the spec with run.out = "." (relative to the file: the directory
        it lies in), via a TOML writer; so it resumes this store wherever the store is moved
        or copied (``delaymap survey DIR`` or ``delaymap survey DIR/survey.toml``)."""
        spec = dataclasses.replace(spec, out=".")
        atomic_write(self.root / SPEC_FILE,
                     f"# resumes the survey store this file lies in: delaymap survey <its "
                     f"directory>\n{spec.to_toml()}")

    # -- chunks ---------------------------------------------------------------------------

    def chunk_files(self) -> dict[int, Path]:
        """{k: path} of the files in members/ named like chunks (verified or not)."""
        if not self.members_dir.is_dir():
            return {}
        out = {}
        for p in self.members_dir.iterdir():
            match = _CHUNK_RE.match(p.name)
            if match:
                out[int(match.group(1))] = p
        return out

    def ignored_files(self, n_chunks: int) -> list[str]:
        """Names in members/ that are not chunks 0 ... n_chunks - 1 nor temporary files."""
        if not self.members_dir.is_dir():
            return []
        out = []
        for p in sorted(self.members_dir.iterdir()):
            match = _CHUNK_RE.match(p.name)
            if match and int(match.group(1)) < n_chunks and p.name == chunk_name(
                    int(match.group(1))):
                continue  # a chunk of this survey: check_chunks judges it
            if not is_temp_name(p.name):
                out.append(p.name)
        return out

    def write_chunk(self, k: int, frame: pd.DataFrame, config_hash: str, *, level: int = 0,
                    members_digest: str | None = None) -> dict[str, Any]:
        """Write chunk ``k`` (of refinement level ``level``, 0 = the grid) atomically;
        returns its record for the manifest.

        The Parquet file carries page checksums and, in its metadata, the config hash, the
        chunk index and the member-id digest; a level's chunk also its level and the digest
        of the level's member table (``members_digest``).
        """
        import pyarrow as pa
        import pyarrow.parquet as pq

        path = self.chunk_path(k) if level == 0 else self.level_path(level, k)
        path.parent.mkdir(parents=True, exist_ok=True)
        ids = frame["member_id"].to_numpy()
        provenance = {"config_hash": config_hash, "chunk": int(k), "rows": len(frame),
                      "ids_digest": ids_digest(ids)}
        if level:
            provenance.update(level=int(level), members_digest=members_digest)
        table = pa.Table.from_pandas(frame, preserve_index=False)
        meta = dict(table.schema.metadata or {})
        meta[PARQUET_META_KEY] = json.dumps(provenance, sort_keys=True).encode()
        table = table.replace_schema_metadata(meta)
        with atomic_open(path) as f:
            pq.write_table(table, f, write_page_checksum=True)
        return self._record(path, ids)

    @staticmethod
    def _record(path: Path, ids: np.ndarray) -> dict[str, Any]:
        return {"file": path.name, "rows": int(len(ids)),
                "ids": [int(ids.min()), int(ids.max())] if len(ids) else [],
                "ids_digest": ids_digest(ids), "bytes": path.stat().st_size,
                "sha256": file_sha256(path)}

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
        return ChunkCheck(k, ADOPT, "unrecorded, content verified", self._record(path, ids))


def _survey_dir_error(survey_dir, what: str) -> DelaymapInputError:
    return bad_value("survey_dir", str(survey_dir), what)


def verified_chunk_paths(survey_dir: str | Path) -> tuple[SurveySpec, list[Path], list[int]]:
    """The spec, the paths of the verified chunks (in chunk order) and the missing chunk ids.

    Raises:
        DelaymapInputError: no survey there, or a damaged chunk (naming the file; resuming
            the survey recomputes it).
    """
    store = SurveyStore(survey_dir)
    manifest = store.read_manifest()
    if manifest is None:
        raise _survey_dir_error(survey_dir, f"a survey directory (with {MANIFEST})")
    checks = store.check_chunks(manifest)
    damaged = [c for c in checks if c.state == DAMAGED]
    if damaged:
        c = damaged[0]
        raise bad_value("chunk", str(store.chunk_path(c.k)),
                        f"a verified chunk file: {c.reason} ({len(damaged)} damaged in all); "
                        f"resume the survey to recompute: delaymap survey "
                        f"{store.root}")
    paths = [store.chunk_path(c.k) for c in checks if c.state in (OK, ADOPT)]
    missing = [c.k for c in checks if c.state == MISSING]
    return store.manifest_spec(manifest), paths, missing


def verified_level_paths(survey_dir: str | Path) -> list[tuple[int, Path]]:
    """(level, path) of every recorded chunk of the refinement levels up to the manifest's
    ``refine.rounds``, each verified against its record (byte count, SHA-256), in level and
    chunk order. Chunks not recorded yet (an interrupted refinement) are left out.

    Raises:
        DelaymapInputError: no survey there, or a damaged level chunk (naming the file).
    """
    store = SurveyStore(survey_dir)
    manifest = store.read_manifest()
    if manifest is None:
        raise _survey_dir_error(survey_dir, f"a survey directory (with {MANIFEST})")
    out = []
    for level, checks in store.check_level_records(manifest).items():
        for check in checks:
            path = store.level_path(level, check.k)
            if check.state != OK:
                raise bad_value("chunk", str(path), f"a verified chunk file: {check.reason}; "
                                f"resume the survey to recompute: delaymap survey "
                                f"{store.root}")
            out.append((level, path))
    return out


def load_survey(survey_dir: str | Path, columns: list[str] | None = None, *,
                refined: bool = False) -> pd.DataFrame:
    """Every finished member of a survey, one row each, sorted by member_id.

    Only verified chunk files are read (by name; other files in members/ are ignored).
    With ``refined`` the verified members of the refinement levels follow (ids from
    n_members up, delays between grid points, :mod:`delaymap.refine`) and every row has a
    ``level`` column (0 = the grid); without it the grid members alone, as before.

    Columns: member_id, the member columns (tau, alpha, m, I1, I2, I3, eps, psi), the
    features (final state M1_T..M3_T, win_angle_*, crossing_*, crossing_count, norm_drift,
    energy_final, status, h_member, steps, ...) and the classifier's label, growth_rate,
    amplitude, period, fate, and horizon (the time a member was integrated to, see
    :mod:`delaymap.horizon`); or only ``columns`` (member_id is always included). RangeIndex.

    Raises:
        DelaymapInputError: ``survey_dir`` holds no survey, no finished chunk, or a damaged
            chunk.
    """
    import pyarrow.parquet as pq

    _, paths, _ = verified_chunk_paths(survey_dir)
    if not paths:
        raise _survey_dir_error(survey_dir, "a survey with at least one finished chunk (run "
                                "or resume it first)")
    cols = None if columns is None else list(dict.fromkeys(["member_id", *columns]))
    frames = [pq.read_table(p, columns=cols).to_pandas() for p in paths]
    if refined:
        frames = [f.assign(level=np.int64(0)) for f in frames]
        lcols = None if cols is None else [*cols, "level"]
        frames += [pq.read_table(p, columns=lcols).to_pandas()
                   for _, p in verified_level_paths(survey_dir)]
    frame = pd.concat(frames, ignore_index=True)
    return frame.sort_values("member_id", kind="stable").reset_index(drop=True)


def survey_spec(survey_dir: str | Path) -> SurveySpec:
    """The spec a survey directory was run with (from its verified manifest)."""
    manifest = SurveyStore(survey_dir).read_manifest()
    if manifest is None:
        raise _survey_dir_error(survey_dir, f"a survey directory (with {MANIFEST})")
    return spec_from_dict(manifest["config"])


def load_survey_xarray(survey_dir: str | Path):
    """A survey as an ``xarray.Dataset`` over the grid axes (needs the ``xarray`` extra).

    Dimensions: tau, alpha, m, inertia (an index; coordinates I1, I2, I3 along it), eps, psi,
    each with its grid values (size-1 axes kept); for a Landau-Lifshitz survey those of
    :data:`~delaymap.spec_landau_lifshitz.LL_GRID_AXES`. Every per-member column of
    :func:`load_survey` except the member columns is a data variable; members not yet finished
    hold NaN (numbers) or None (strings).
    """
    try:
        import xarray as xr
    except ModuleNotFoundError:  # pragma: no cover - depends on the environment
        raise ModuleNotFoundError(
            "load_survey_xarray needs xarray: pip install 'delaymap[xarray]'") from None
    spec = survey_spec(survey_dir)
    frame = load_survey(survey_dir)
    shape = spec.shape
    flat = frame["member_id"].to_numpy()
    if spec.model == "rigid_body":
        dims = GRID_AXES
        skip = {"member_id", "tau", "alpha", "m", "I1", "I2", "I3", "eps", "psi"}
        inertia = np.asarray(spec.inertia)
        coords = {
            "tau": list(spec.tau), "alpha": list(spec.alpha), "m": list(spec.m),
            "inertia": np.arange(len(spec.inertia)),
            "I1": ("inertia", inertia[:, 0]), "I2": ("inertia", inertia[:, 1]),
            "I3": ("inertia", inertia[:, 2]),
            "eps": list(spec.eps), "psi": list(spec.psi),
        }
    else:  # a model whose members table holds its grid axes under their own names
        dims = spec.member_axes
        skip = {"member_id", *dims, *spec.members(np.zeros(1, dtype=np.int64)).columns}
        coords = {name: (list(values) if not isinstance(values[0], tuple)
                         else np.arange(len(values)))
                  for name, values in ((n, getattr(spec, a)) for n, a in
                                       zip(dims, spec.grid_axes, strict=True))}
    data_vars = {}
    for col in frame.columns:
        if col in skip:
            continue
        values = frame[col].to_numpy()
        if values.dtype.kind in "fiub":
            full = np.full(int(np.prod(shape)), np.nan)
        else:
            full = np.full(int(np.prod(shape)), None, dtype=object)
            values = values.astype(object)
        full[flat] = values
        data_vars[col] = (dims, full.reshape(shape))
    attrs = {"config_hash": spec.hash(), "T": spec.T, "h": spec.h,
             "dtype": spec.dtype, "arch": spec.arch}
    return xr.Dataset(data_vars, coords=coords, attrs=attrs)


def is_writable_location(path: Path) -> str | None:
    """None if ``path`` (a directory, existing or not) can be created and written here, else
    the reason. Creates nothing: probes the directory (or its nearest existing ancestor) with
    :func:`os.access` and refuses a path with a non-directory component."""
    p = Path(os.path.abspath(path))
    probe = p
    while not probe.exists():
        if probe.is_symlink():
            return f"{probe} is a dangling symbolic link"
        probe = probe.parent
    if not probe.is_dir():
        return f"{probe} is not a directory"
    if not os.access(probe, os.W_OK | os.X_OK):
        return f"{probe} is not writable"
    return None
