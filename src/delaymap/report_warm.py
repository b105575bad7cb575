"""What the report's worker process (:mod:`delaymap.report_worker`) prepares while the survey
still runs its grid: work the report needs that depends on the spec alone.

The survey starts the worker when its grid starts. Until the report begins, the worker imports
the report's modules and computes the spectral abscissae of the grid's rows ahead
(:func:`delaymap.theory.spectrum.compute_ahead`). On 2 cores this fills the core the survey's
single-threaded Python leaves idle between kernel launches, instead of lengthening the wait
for the report at the survey's end. It writes no file, and what it computes gives the same
bits as computing it later.

Not Taichi: the example trajectories' kernel could be compiled here too (about 1 s), but
Taichi adds about 80 MB to the worker, and the survey's own peak memory falls in its grid
stage: the main job's peak (both processes) was 1.22 GB with it, 1.17 GB without (2026-12-22).
"""

from __future__ import annotations

import importlib
from pathlib import Path

import numpy as np


def warm_report(root: str | Path) -> None:
    """Prepare this process for the report of the survey in ``root`` (a store whose manifest
    holds its spec): the model's report module imported and, for the rigid body's report, the
    grid's abscissae computed. Reads the manifest only."""
    from .report import MODEL_REPORTS
    from .store import SurveyStore

    store = SurveyStore(Path(root))
    manifest = store.read_manifest()
    if manifest is None:
        return
    spec = store.manifest_spec(manifest)
    own = MODEL_REPORTS.get(spec.model)
    if own is not None:  # another model's report: its modules only
        importlib.import_module(own.partition(":")[0])
        return
    from . import figures, report_data  # noqa: F401  (the report's modules, imported now)
    from .theory.spectrum import compute_ahead

    tau, alpha, m, inertia = np.meshgrid(np.asarray(spec.tau, dtype=float),
                                         np.asarray(spec.alpha, dtype=float),
                                         np.asarray(spec.m, dtype=float),
                                         np.arange(len(spec.inertia)), indexing="ij")
    moments = np.asarray(spec.inertia, dtype=float)[inertia.reshape(-1)]
    compute_ahead(tau.reshape(-1), alpha.reshape(-1), m.reshape(-1), moments[:, 0],
                  moments[:, 1], moments[:, 2])
