"""Adaptive horizon: members still undetermined at T are continued until decided or T_max.

A member is undetermined when its deviation changes too slowly to decide within [0, T]. Such
members are continued from where they stopped (:func:`delaymap.integrate.continue_ensemble`:
state and history ring kept, no restart from t = 0) in further blocks with doubling horizons
T, 2 T, 4 T, ... (the last capped at T_max): block j covers [T_j, T_(j+1)], as long as all the
time before it. Each block is classified on its own features (K windows of that block, so
the windows cover the latest stretch; crossing times are absolute); the growth-rate tolerance
scales with the block's length, rate_tol * T / (T_(j+1) - T_j), because the scatter of a
fitted slope over K windows falls as 1 / (span fitted) (the default 0.004 is sized for spans
of T = 200, see :class:`delaymap.classify.ClassifierConfig`). A member keeps the features and
label of the last block it ran (a member still undetermined at T_max keeps the growth rate of
[0, T]: its later blocks saw a saturated or floor-level envelope); ``horizon`` records the time
it was integrated to.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np
import pandas as pd

from .classify import ClassifierConfig, classify
from .result import EnsembleResult
from .status import Status


def horizons(T: float, T_max: float) -> list[float]:
    """The block horizons [time]: T, 2 T, 4 T, ..., the last one T_max (>= T); [T] if equal."""
    out = [float(T)]
    while out[-1] < T_max:
        out.append(min(2.0 * out[-1], float(T_max)))
    return out


def block_config(config: ClassifierConfig, T: float, span: float) -> ClassifierConfig:
    """The classifier config for a block of length ``span`` [time] of a survey with horizon T:
    rate_tol scaled by T / span (the slope's scatter falls as 1 / span)."""
    return dataclasses.replace(config, rate_tol=config.rate_tol * T / span)


def continue_undetermined(
    result: EnsembleResult,
    labels: pd.DataFrame,
    config: ClassifierConfig,
    T_max: float,
    callback: Callable[[], Callable] | None = None,
) -> tuple[pd.DataFrame, np.ndarray] | None:
    """Continue the undetermined members of ``result`` block by block up to ``T_max``.

    Args:
        result: the run from 0 to T (``result.T``); labels: its :func:`classify` frame.
        config: the classifier config for T (each block gets :func:`block_config`).
        T_max: last horizon [time], >= result.T (equal: nothing is continued).
        callback: makes the kernel callback of each continuation run (see
            :func:`delaymap.integrate.integrate_ensemble`); a run it stops ends this early.

    Returns:
        (frame, horizon): the features (:meth:`EnsembleResult.features_frame`) and labels of
        every member in result order, those of its last block for continued members, with
        norm_drift the largest over all its blocks (and, for members still undetermined at
        T_max, the growth rate of [0, T]); horizon [time] (n,) the time each member was
        integrated to. None when a callback stopped a run.
    """
    from .integrate import continue_ensemble

    frame = pd.concat([result.features_frame(), labels], axis=1)
    horizon = np.full(len(frame), result.T)
    pending = np.flatnonzero((labels["label"].to_numpy() == "undetermined")
                             & (result.status == Status.OK))
    current, local = result, pending
    for t_next in horizons(result.T, T_max)[1:]:
        if not pending.size:
            break
        block = continue_ensemble(current, local, T=t_next,
                                  callback=None if callback is None else callback())
        if block.stopped_early:
            return None
        block_labels = classify(block, block_config(config, result.T, t_next - current.T))
        rows = pd.concat([block.features_frame(), block_labels], axis=1)
        rows["norm_drift"] = np.maximum(rows["norm_drift"].to_numpy(),
                                        frame["norm_drift"].to_numpy()[pending])
        for col in rows.columns:
            frame.loc[frame.index[pending], col] = rows[col].to_numpy()
        horizon[pending] = t_next
        still = np.flatnonzero((block_labels["label"].to_numpy() == "undetermined")
                               & (block.status == Status.OK))
        current, local, pending = block, still, pending[still]
    # Still undetermined at T_max: the later blocks saw a saturated (a small cycle near a
    # Hopf boundary) or floor-level envelope, so the growth rate stays that of [0, T], the
    # linear-regime estimate the boundary interpolation needs.
    frame.loc[frame.index[pending], "growth_rate"] = labels["growth_rate"].to_numpy()[pending]
    return frame, horizon
