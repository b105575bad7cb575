"""Synthetic survey stores, written without integrating: for measuring the report's memory
and time at member counts no test can integrate (1e6, 1e7 members).

:func:`write_synthetic_store` lays out the spec's chunks exactly as a survey does and writes
every chunk through :meth:`SurveyStore.write_chunk` (so the manifest records and verifies
them), with the columns the report reads (:data:`delaymap.report_data.REPORT_COLUMNS`, plus
``last_abs_M2`` and ``period`` for the bifurcation figure). Labels are not simulated: a member
is "converging" below a delay that falls with alpha m and "periodic" above it, with a growth
rate of matching sign; the numbers are only as realistic as the memory use needs.

    python -m delaymap.synthetic OUT --members 1e7     # then: delaymap report OUT
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
import pandas as pd

from .chunking import plan_chunks
from .lock import StoreLock
from .outdir import write_marker
from .spec import SurveySpec, spec_from_dict
from .store import SurveyStore

# Members per chunk of a synthetic store (the overnight preset uses 8192).
SYNTHETIC_CHUNK = 65_536


def synthetic_spec(n_members: int) -> SurveySpec:
    """A spec of about ``n_members`` members: 100 delays x 5 alpha x 4 m x eps x psi, so the
    theory has 2000 distinct (tau, alpha, m) points whatever the size (eps and psi carry the
    count; the theory does not depend on them)."""
    rest = max(1, round(n_members / 2000))
    n_eps = max(1, int(math.sqrt(rest)))
    n_psi = max(1, round(rest / n_eps))
    return spec_from_dict({
        "grid": {"tau": {"start": 0.0, "stop": 4.0, "num": 100},
                 "alpha": [0.1, 0.2, 0.3, 0.45, 0.6], "m": [0.5, 1.0, 1.5, 2.0],
                 "inertia": [0.8, 0.5, 0.4]},
        "initial": {"eps": ({"start": 0.01, "stop": 0.1, "num": n_eps} if n_eps > 1
                            else 0.05),
                    "psi": ({"start": 0.0, "stop": 3.0, "num": n_psi} if n_psi > 1 else 0.0)},
        "integration": {"T": 200.0, "h": 0.01},
        "run": {"chunk_size": SYNTHETIC_CHUNK},
        "report": {"enabled": True},
    })


def synthetic_rows(spec: SurveySpec, ids: np.ndarray, rng: np.random.Generator) -> pd.DataFrame:
    """Plausible report columns for the members ``ids`` (see the module docstring)."""
    frame = spec.members(ids)
    am = frame["alpha"].to_numpy() * frame["m"].to_numpy()
    onset = 0.8 / np.maximum(am, 1e-3) / frame["m"].to_numpy()
    unstable = frame["tau"].to_numpy() > onset
    frame["label"] = np.where(unstable, "periodic", "converging")
    frame["fate"] = np.where(unstable, "cycle about e1", "equilibrium +e1")
    frame["growth_rate"] = np.where(unstable, 1.0, -1.0) * rng.uniform(0.01, 0.1, len(ids))
    frame["last_abs_M2"] = np.where(unstable, rng.uniform(0.01, 0.2, len(ids)), 1e-6)
    frame["period"] = np.where(unstable, rng.uniform(2.0, 4.0, len(ids)), np.nan)
    return frame


def write_synthetic_store(spec: SurveySpec, out: str | Path, seed: int = 0,
                          rows=None) -> Path:
    """Write a complete store of ``spec`` (any model's) at ``out`` with the chunk rows
    ``rows(spec, ids, rng)`` gives (None: :func:`synthetic_rows`, the rigid body's)."""
    rows = synthetic_rows if rows is None else rows
    from .manifest import new_manifest

    out = Path(out)
    rng = np.random.default_rng(seed)
    layout = plan_chunks(spec, 2**40)
    store = SurveyStore(out)
    with StoreLock(out):
        write_marker(out)
        manifest = new_manifest(spec, layout)
        for k in range(layout.n_chunks):
            ids = layout.chunk(k)
            manifest["done"][str(k)] = store.write_chunk(k, rows(spec, ids, rng),
                                                         spec.hash())
        manifest.update(status="complete", chunks_done=layout.n_chunks)
        store.write_manifest(manifest)
        store.write_spec(spec)
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("out", type=Path)
    p.add_argument("--members", type=float, default=1e6)
    args = p.parse_args(argv)
    spec = synthetic_spec(int(args.members))
    write_synthetic_store(spec, args.out)
    print(f"{args.out}: {spec.n_members} members")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
