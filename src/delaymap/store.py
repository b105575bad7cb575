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

:class:`SurveyStore` is the directory; what is verified, and how, is in
:mod:`delaymap.manifest` (the manifest and its journal: :meth:`SurveyStore.read_manifest`) and
:mod:`delaymap.chunk_checks` (every chunk file against its record:
:meth:`SurveyStore.check_chunks`). This module owns the layout, the chunk files' writing,
run.json and survey.toml, and the readers of a survey (:func:`load_survey`,
:func:`load_survey_xarray`).

Files in ``members/`` other than ``chunk-<k>.parquet`` for k below the chunk count are ignored
(:func:`load_survey` reads the verified chunk files by name). Every file is written through
:mod:`delaymap.atomic` (mkstemp in the target directory, fsync, rename, fsync directory).
"""

from __future__ import annotations

import dataclasses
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
from .chunk_checks import ADOPT, DAMAGED, MISSING, OK, PARQUET_META_KEY, ChunkVerifier, chunk_record
from .chunking import ChunkLayout, ids_digest, stored_layout
from .errors import DelaymapInputError, bad_value
from .manifest import MANIFEST, ManifestFile
from .outdir import regular_or_absent
from .spec import GRID_AXES, SurveySpec, spec_from_dict

QUARANTINE = "quarantine"
RUN_FILE = "run.json"
SPEC_FILE = "survey.toml"
MEMBERS = "members"
REFINED = "refined"
_CHUNK_RE = re.compile(r"^chunk-(\d{5,})\.parquet$")


def chunk_name(k: int) -> str:
    """File name of chunk ``k``: ``chunk-00012.parquet``."""
    return f"chunk-{k:05d}.parquet"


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


class SurveyStore(ManifestFile, ChunkVerifier):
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
        return chunk_record(path, ids)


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
    each with its grid values (size-1 axes kept); for another model's survey the axes its spec
    names (``spec.member_axes``). Every per-member column of :func:`load_survey` except the
    member columns is a data variable; members not yet finished hold NaN (numbers) or None
    (strings).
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
        skip = {"member_id", "tau", "alpha", "m", "I1", "I2", "I3", "eps", "psi"}
        inertia = np.asarray(spec.inertia)
        coords = {
            "tau": list(spec.tau), "alpha": list(spec.alpha), "m": list(spec.m),
            "inertia": np.arange(len(spec.inertia)),
            "I1": ("inertia", inertia[:, 0]), "I2": ("inertia", inertia[:, 1]),
            "I3": ("inertia", inertia[:, 2]),
        }
        if spec.sphere_histories:  # one history axis: the cone, then the sphere draws
            dims = (*GRID_AXES[:4], "history")
            eps, psi = spec.history_angles()
            coords.update(history=np.arange(len(eps)), eps=("history", eps),
                          psi=("history", psi))
        else:
            dims = GRID_AXES
            coords.update(eps=list(spec.eps), psi=list(spec.psi))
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


