"""The survey's continuation stage: every row of the grid followed along tau, up and down.

With ``run.continuation`` = "up", "down" or "both" (rigid body), after the grid and its
refinement :func:`write_continuation` runs :func:`delaymap.continuation.continue_in_tau` on
every row (alpha, m, inertia) of the survey at once (one lane per row and direction), along
the grid's delays tau > 0, every ``run.continuation_stride``-th of them, each sweep starting
from the cone's first history (eps[0], psi[0]): every later member starts from the last delay
segment of the attractor its predecessor reached (a history taken from another member's
attractor). Blocks are T long, at most :func:`max_blocks` of them per step (the survey's
T_max / T, capped at :data:`delaymap.continuation.MAX_BLOCKS`); h, n_windows, n_crossings,
arch and the classifier are the survey's.

The stage writes DIR/continuation/steps.csv, losses.csv and primary_cycle.csv (the tables of
:mod:`delaymap.continuation_tables`), each atomically, and records them in run.json's
``continuation`` (config hash, direction, stride and every file's SHA-256).
:func:`verified_continuation` gives the report the tables only when that record matches the
spec and every file its digest. A resumed survey whose record matches skips the stage; an
interrupted stage is run again whole (the grid's chunks are never touched by it).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from .continuation import MAX_BLOCKS, ContinuationResult
from .store import SurveyStore

# Where the stage writes, inside the store, and its files (name -> ContinuationResult field).
FOLDER = "continuation"
FILES = {"steps.csv": "steps", "losses.csv": "losses", "primary_cycle.csv": "primary"}


def continuation_delays(spec) -> np.ndarray:
    """The delays [time] the sweeps visit: the grid's tau > 0, every
    ``spec.continuation_stride``-th from the first, and the largest always; shape (n,)."""
    taus = np.asarray([t for t in spec.tau if t > 0], dtype=float)
    picked = taus[::spec.continuation_stride]
    if len(taus) and picked[-1] != taus[-1]:
        picked = np.r_[picked, taus[-1]]
    return picked


def max_blocks(spec) -> int:
    """Most blocks of length T per step: T_max / T rounded up, at least 2, at most
    :data:`~delaymap.continuation.MAX_BLOCKS`."""
    return int(min(MAX_BLOCKS, max(2, math.ceil(spec.horizon_max / spec.T - 1e-9))))


def _record_key(spec) -> dict:
    return {"config_hash": spec.hash(), "direction": spec.continuation,
            "stride": spec.continuation_stride}


def continuation_asked(spec) -> bool:
    """Whether ``spec`` has a continuation stage: the rigid body, ``run.continuation`` not
    "off" and at least two positive delays to follow."""
    return (spec.model == "rigid_body" and spec.continuation != "off"
            and len(continuation_delays(spec)) >= 2)


def continuation_pending(spec, store: SurveyStore) -> bool:
    """Whether :func:`write_continuation` would run the stage now (asked for, and run.json
    holds no verified record of it for this spec)."""
    return continuation_asked(spec) and verified_continuation(store.root, spec) is None


def write_continuation(spec, store: SurveyStore, progress: bool = True) -> dict | None:
    """Run the stage (see the module docstring) unless run.json already holds it for this
    spec; returns run.json's record, or None when the spec asks for no continuation (or has
    fewer than two positive delays to follow)."""
    from .atomic import atomic_csv
    from .chunk_checks import file_sha256
    from .continuation import continue_in_tau

    if not continuation_asked(spec):
        return None
    if verified_continuation(store.root, spec) is not None:
        return store.read_run()["continuation"]
    taus = continuation_delays(spec)
    rows = pd.DataFrame([(a, m, *i) for a in spec.alpha for m in spec.m for i in spec.inertia],
                        columns=["alpha", "m", "I1", "I2", "I3"])
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=len(taus), unit=" delays", desc=f"continuation ({len(rows)} rows, "
                   f"{spec.continuation})", dynamic_ncols=True)
    try:
        res = continue_in_tau(
            tau=taus, alpha=rows["alpha"].to_numpy(), m=rows["m"].to_numpy(),
            inertia=rows[["I1", "I2", "I3"]].to_numpy(), eps=spec.eps[0], psi=spec.psi[0],
            direction=spec.continuation, span=spec.T, max_blocks=max_blocks(spec), h=spec.h,
            n_windows=spec.n_windows, n_crossings=spec.n_crossings, arch=spec.arch,
            config=spec.classifier_config(),
            on_step=None if bar is None else lambda j, n: bar.update(1))
    finally:
        if bar is not None:
            bar.close()
    folder = store.root / FOLDER
    folder.mkdir(exist_ok=True)
    digests = {}
    for name, attr in FILES.items():
        atomic_csv(getattr(res, attr), folder / name)
        digests[name] = file_sha256(folder / name)
    run = store.read_run()
    run["continuation"] = {**_record_key(spec), "rows": int(len(rows)),
                           "delays": int(len(taus)), "max_blocks": max_blocks(spec),
                           "files": digests}
    store.write_run(run)
    return run["continuation"]


def verified_continuation(root: str | Path, spec) -> ContinuationResult | None:
    """The stage's tables when run.json's record matches ``spec`` (hash, direction, stride)
    and every file its SHA-256; else None (never a table that was not verified)."""
    from .chunk_checks import file_sha256
    from .outdir import regular_or_absent

    if getattr(spec, "continuation", "off") == "off":
        return None
    root = Path(root)
    held = SurveyStore(root).read_run().get("continuation")
    if not (isinstance(held, dict) and all(held.get(k) == v for k, v in
                                           _record_key(spec).items())):
        return None
    files = held.get("files")
    if not isinstance(files, dict) or set(files) != set(FILES):
        return None
    tables = {}
    for name, attr in FILES.items():
        path = root / FOLDER / name
        if not (regular_or_absent(path, name) and path.is_file()
                and file_sha256(path) == files[name]):
            return None
        tables[attr] = pd.read_csv(path)
    return ContinuationResult(**tables)
