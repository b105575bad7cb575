"""Integrate members to their final fates: the run to T, the fate horizon, and step halving.

:func:`run_fates` is what a survey chunk and ``delaymap simulate`` do with their members:

1. integrate every member from t = 0 to T (:func:`delaymap.integrate.integrate_ensemble`);
2. run the members whose fate is not final on, block by block, until two successive blocks
   agree or T_max (:func:`delaymap.horizon.settle_fates`);
3. step control from the orbit: a member whose integration was not a solution of the equation
   (fate "invariant lost": |M| not kept to ``invariant_tol``; "blow-up" or "non-finite" for a
   model without a singularity, where a true solution can do neither) is run again from t = 0
   at half the step, up to MAX_HALVINGS times; its row then carries ``step_limited`` true and
   the step it ran with (``h_member``). The step bound of :mod:`delaymap.stepcontrol` comes
   from the linearisation at the equilibria; the orbit far from them can need less.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .classifier_config import ClassifierConfig
from .classify import classify
from .horizon import settle_fates

# Halvings of the step for members that lost the invariant or failed (h / 8 at most).
MAX_HALVINGS = 3
# Fates that say the integration did not follow a solution (rerun at a smaller step).
UNSOLVED_FATES = ("invariant lost", "blow-up", "non-finite")


@dataclass(frozen=True)
class FateRun:
    """How to integrate: the options of :func:`delaymap.integrate.integrate_ensemble` and the
    fate horizon's T_max [time] (>= T) and classifier config."""

    T: float
    T_max: float
    h: float = 0.01
    dtype: str = "float64"
    arch: str = "cpu"
    n_windows: int = 40
    n_crossings: int = 128
    lyapunov: bool = False
    model: object = "rigid_body"
    config: ClassifierConfig = ClassifierConfig()


def run_fates(members, run: FateRun, *, record=(), record_stride: int = 10,
              make_callback: Callable[[], Callable] | None = None):
    """Integrate ``members`` (a Members / ModelMembers table, n rows) to their final fates.

    Returns (frame, first) or None when a callback stopped a run: frame has one row per member
    in member order (the features of its last block, the classifier's columns, ``horizon``
    [time] and ``fate_converged``, as :func:`delaymap.horizon.settle_fates` gives them, with
    ``step_limited`` and ``h_member`` of the step it last ran with); first is the run from 0
    to T at the first step (its recorded trajectories and warnings are the caller's).
    """
    from .integrate import integrate_ensemble

    def one(subset, h, rec=()):
        res = integrate_ensemble(
            subset, T=run.T, h=h, dtype=run.dtype, arch=run.arch, n_windows=run.n_windows,
            n_crossings=run.n_crossings, lyapunov=run.lyapunov, model=run.model,
            resumable=run.T_max > run.T, record=rec, record_stride=record_stride,
            callback=None if make_callback is None else make_callback())
        if res.stopped_early:
            return None, res
        settled = settle_fates(res, classify(res, run.config), run.config, run.T_max,
                               make_callback)
        if settled is None:
            return None, res
        frame, horizon, converged = settled
        frame["horizon"] = horizon
        frame["fate_converged"] = converged
        return frame, res

    frame, first = one(members, run.h, record)
    if frame is None:
        return None
    h = run.h
    for _ in range(MAX_HALVINGS):
        redo = np.flatnonzero(frame["fate"].isin(UNSOLVED_FATES).to_numpy())
        if not redo.size:
            break
        h /= 2.0
        again, _ = one(members.take(redo), h)
        if again is None:
            return None
        again["step_limited"] = True
        again.index = frame.index[redo]
        frame.loc[frame.index[redo], again.columns] = again
    return frame, first
