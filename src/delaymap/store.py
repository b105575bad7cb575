"""The survey store: one Parquet file per finished chunk and a JSON manifest, all atomic.

Layout of a survey directory ``DIR``::

    DIR/manifest.json            config, its hash, versions, chunk layout, times, status
    DIR/survey.toml              the spec as TOML: ``delaymap survey DIR/survey.toml --out DIR``
    DIR/members/chunk-00012.parquet   one row per member of chunk 12 (tau-sorted order)

A chunk is finished if and only if its file exists: files are written to a temporary name in
the same directory (starting with ".", which pyarrow's dataset reader skips) and renamed with
:func:`os.replace`, so a killed run never leaves a partial chunk. ``pandas.read_parquet(DIR /
"members")`` loads every finished member; :func:`load_survey` does it sorted by member_id and
:func:`load_survey_xarray` returns an ``xarray.Dataset`` over the grid axes.
"""

from __future__ import annotations

import json
import os
import re
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .errors import bad_value
from .spec import GRID_AXES, SurveySpec, spec_from_dict

MANIFEST = "manifest.json"
SPEC_FILE = "survey.toml"
MEMBERS = "members"
_CHUNK_RE = re.compile(r"^chunk-(\d{5,})\.parquet$")


def chunk_name(k: int) -> str:
    """File name of chunk ``k``: ``chunk-00012.parquet``."""
    return f"chunk-{k:05d}.parquet"


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` via a temporary file in the same directory and a rename."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def versions() -> dict[str, str]:
    """Versions of the packages that determine the results."""
    out = {}
    for pkg in ("delaymap", "taichi", "numpy", "pandas", "pyarrow"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = "unknown"
    return out


class SurveyStore:
    """A survey directory: finished chunks, their atomic writes and the manifest."""

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)
        self.members_dir = self.root / MEMBERS
        self.manifest_path = self.root / MANIFEST

    def chunk_path(self, k: int) -> Path:
        return self.members_dir / chunk_name(k)

    def finished_chunks(self) -> set[int]:
        """Ids of the chunks whose final file exists."""
        if not self.members_dir.is_dir():
            return set()
        out = set()
        for p in self.members_dir.iterdir():
            match = _CHUNK_RE.match(p.name)
            if match:
                out.add(int(match.group(1)))
        return out

    def write_chunk(self, k: int, frame: pd.DataFrame) -> Path:
        """Write chunk ``k`` atomically (temporary file, then rename); returns its path."""
        self.members_dir.mkdir(parents=True, exist_ok=True)
        path = self.chunk_path(k)
        tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
        frame.to_parquet(tmp, index=False)
        with open(tmp, "rb") as f:
            os.fsync(f.fileno())
        os.replace(tmp, path)
        return path

    def read_manifest(self) -> dict[str, Any] | None:
        """The manifest, or None when the directory holds none."""
        try:
            return json.loads(self.manifest_path.read_text())
        except FileNotFoundError:
            return None
        except (OSError, json.JSONDecodeError) as exc:
            raise bad_value("out", str(self.root), f"a survey directory with a readable "
                            f"{MANIFEST} ({exc})") from None

    def write_manifest(self, manifest: dict[str, Any]) -> None:
        """Write the manifest atomically."""
        self.root.mkdir(parents=True, exist_ok=True)
        atomic_write_bytes(self.manifest_path, json.dumps(manifest, indent=2).encode())

    def claim(self, spec: SurveySpec) -> dict[str, Any] | None:
        """Check that this directory may hold ``spec``; returns the existing manifest or None.

        Raises:
            DelaymapInputError: the directory holds a survey of a different config, or chunk
                files without a manifest.
        """
        manifest = self.read_manifest()
        if manifest is None:
            if self.finished_chunks():
                raise bad_value("out", str(self.root), f"a survey directory: it has chunk "
                                f"files but no {MANIFEST}; choose another --out or remove it")
            return None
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
        atomic_write_bytes(self.root / SPEC_FILE, spec.to_toml().encode())


def load_survey(survey_dir: str | Path) -> pd.DataFrame:
    """Every finished member of a survey, one row each, sorted by member_id.

    Columns: member_id, the member columns (tau, alpha, m, I1, I2, I3, eps, psi), the
    features (final state M1_T..M3_T, win_angle_*, crossing_*, crossing_count, norm_drift,
    energy_final, status, h_member, steps, ...) and the classifier's label, growth_rate,
    amplitude, period, fate. RangeIndex.

    Raises:
        DelaymapInputError: ``survey_dir`` holds no survey.
    """
    store = SurveyStore(survey_dir)
    if store.read_manifest() is None:
        raise bad_value("survey_dir", str(survey_dir), f"a survey directory (with {MANIFEST})")
    if not store.finished_chunks():
        raise bad_value("survey_dir", str(survey_dir), "a survey with at least one finished "
                        "chunk (run or resume it first)")
    frame = pd.read_parquet(store.members_dir)
    return frame.sort_values("member_id", kind="stable").reset_index(drop=True)


def survey_spec(survey_dir: str | Path) -> SurveySpec:
    """The spec a survey directory was run with (from its manifest)."""
    manifest = SurveyStore(survey_dir).read_manifest()
    if manifest is None:
        raise bad_value("survey_dir", str(survey_dir), f"a survey directory (with {MANIFEST})")
    return spec_from_dict(manifest["config"])


def load_survey_xarray(survey_dir: str | Path):
    """A survey as an ``xarray.Dataset`` over the grid axes (needs the ``xarray`` extra).

    Dimensions: tau, alpha, m, inertia (an index; coordinates I1, I2, I3 along it), eps, psi,
    each with its grid values (size-1 axes kept). Every per-member column of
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
    skip = {"member_id", "tau", "alpha", "m", "I1", "I2", "I3", "eps", "psi"}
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
        data_vars[col] = (GRID_AXES, full.reshape(shape))
    inertia = np.asarray(spec.inertia)
    coords = {
        "tau": list(spec.tau), "alpha": list(spec.alpha), "m": list(spec.m),
        "inertia": np.arange(len(spec.inertia)),
        "I1": ("inertia", inertia[:, 0]), "I2": ("inertia", inertia[:, 1]),
        "I3": ("inertia", inertia[:, 2]),
        "eps": list(spec.eps), "psi": list(spec.psi),
    }
    manifest = SurveyStore(survey_dir).read_manifest() or {}
    attrs = {"config_hash": manifest.get("config_hash", ""), "T": spec.T, "h": spec.h,
             "dtype": spec.dtype, "arch": spec.arch}
    return xr.Dataset(data_vars, coords=coords, attrs=attrs)
