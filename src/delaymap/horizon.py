"""The fate horizon: a member runs on until two successive blocks agree on its fate, or T_max.

A fate is a claim about the long run. After the first run, over [0, T], a member is final
only where the small-perturbation picture decides it for good: it decayed to round-off, or it
decayed while every window stayed in the linear regime (``linear_regime``), or the integration
failed. Every other member (growing, neutral, and every fate named from the late motion:
cycles, equilibria elsewhere, chaos, tori, not settled) is continued from where it stopped
(:func:`delaymap.integrate.continue_ensemble`: state, history ring and tangent pair kept, no
restart) in blocks with doubling horizons T, 2 T, 4 T, ... (the last capped at T_max): block j
covers [T_j, T_(j+1)], as long as all the time before it, and is classified on its own
features (K windows of that block; sections, attractor and exponents over its late half).

A member's fate is final (``fate_converged``) when the fates of two successive blocks agree
(:func:`fates_agree`): the same name (kind, axis, symmetry), periods within ``PERIOD_RTOL``,
lambda1 within three combined spreads (or ``lyapunov_tol``). A member whose blocks never agree
up to T_max keeps its last block's fate with ``fate_converged`` false: the report counts those
and draws no boundary through them. The growth-rate tolerance of a block scales with its
length, rate_tol * T / (T_(j+1) - T_j) (the scatter of a fitted slope falls as 1 / span).

A member keeps the features and label of the last block it ran, its |M| drift the largest of
all its blocks, and the growth rate of [0, T]: the small-perturbation rate measured from the
initial perturbation, which later blocks (starting saturated or decayed) cannot measure;
``horizon`` records the time it was integrated to.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np
import pandas as pd

from .classify import ClassifierConfig, classify
from .result import EnsembleResult
from .status import Status

# Periods of two blocks agree within this relative difference.
PERIOD_RTOL = 0.005
# Fates final after one block, without a second one to agree.
FINAL_FATES = ("decayed",)
# Fates that say the run has not decided yet: never final, however many blocks repeat them.
OPEN_FATES = ("neutral", "growing", "not settled")
# "chaotic" is final when lambda1 has converged: two blocks within this relative difference,
# and three spreads of the later one within it too.
CHAOS_RTOL = 0.1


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


def final_alone(result: EnsembleResult, labels: pd.DataFrame) -> np.ndarray:
    """Bool (n,): members final after this one block (see the module docstring)."""
    fate = labels["fate"].to_numpy()
    linear_decay = (fate == "decaying") & labels["linear_regime"].to_numpy()
    return (result.status != Status.OK) | np.isin(fate, FINAL_FATES) | linear_decay | (
        fate == "invariant lost")


def fates_agree(a: pd.DataFrame, b: pd.DataFrame, config: ClassifierConfig,
                lyap_a=None, lyap_b=None) -> np.ndarray:
    """Bool (n,): the classified blocks ``a`` and ``b`` (frames of the same members) name the
    same fate: equal names (none of OPEN_FATES), periods within PERIOD_RTOL where periodic, and lambda1 within
    max(3 sqrt(s_a^2 + s_b^2), lyapunov_tol) where both carry exponents (``lyap_*``: pairs
    (exponents (n, 2), spreads (n, 2)))."""
    same = a["fate"].to_numpy() == b["fate"].to_numpy()
    same &= a["label"].to_numpy() == b["label"].to_numpy()
    same &= ~np.isin(b["fate"].to_numpy(), OPEN_FATES)
    pa, pb = a["period"].to_numpy(dtype=float), b["period"].to_numpy(dtype=float)
    periodic = b["label"].to_numpy() == "periodic"
    with np.errstate(invalid="ignore"):
        same &= ~periodic | (np.abs(pa / pb - 1.0) <= PERIOD_RTOL)
    if lyap_a is not None and lyap_b is not None:
        (la, sa), (lb, sb) = lyap_a, lyap_b
        with np.errstate(invalid="ignore"):
            tol = np.maximum(3 * np.hypot(sa[:, 0], sb[:, 0]), config.lyapunov_tol)
            same &= np.abs(la[:, 0] - lb[:, 0]) <= np.where(np.isfinite(tol), tol, 0.0)
            chaos = b["fate"].to_numpy() == "chaotic"
            sharp = ((np.abs(la[:, 0] - lb[:, 0]) <= CHAOS_RTOL * lb[:, 0])
                     & (3 * sb[:, 0] <= CHAOS_RTOL * lb[:, 0]))
            same &= ~chaos | sharp
    return same


def settle_fates(
    result: EnsembleResult,
    labels: pd.DataFrame,
    config: ClassifierConfig,
    T_max: float,
    callback: Callable[[], Callable] | None = None,
) -> tuple[pd.DataFrame, np.ndarray, np.ndarray] | None:
    """Run the members of ``result`` on, block by block up to ``T_max``, until their fates are
    final (see the module docstring).

    Args:
        result: the run from 0 to T (``result.T``, ``resumable=True`` when T_max > T);
            labels: its :func:`classify` frame.
        config: the classifier config for T (each block gets :func:`block_config`).
        T_max: last horizon [time], >= result.T (equal: nothing is continued, and only the
            fates final after one block are final).
        callback: makes the kernel callback of each continuation run (see
            :func:`delaymap.integrate.integrate_ensemble`); a run it stops ends this early.

    Returns:
        (frame, horizon, converged): the features (:meth:`EnsembleResult.features_frame`) and
        labels of every member in result order, those of its last block for continued
        members (norm_drift the largest over its blocks, growth_rate that of [0, T]);
        horizon [time] (n,) the time each member was integrated to; converged (n,) bool, the
        fate is final. None when a callback stopped a run.
    """
    from .integrate import continue_ensemble

    frame = pd.concat([result.features_frame(), labels], axis=1)
    n = len(frame)
    horizon = np.full(n, result.T)
    converged = final_alone(result, labels)
    pending = np.flatnonzero(~converged)
    previous, prev_lyap = labels, _exponents(result)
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
        rows["growth_rate"] = labels["growth_rate"].to_numpy()[pending]
        for col in rows.columns:
            frame.loc[frame.index[pending], col] = rows[col].to_numpy()
        horizon[pending] = t_next
        prev = previous.iloc[local].reset_index(drop=True)
        lyap = _exponents(block)
        agree = fates_agree(prev, block_labels, config,
                            None if prev_lyap is None else tuple(x[local] for x in prev_lyap),
                            lyap)
        done = agree | final_alone(block, block_labels)
        converged[pending[done]] = True
        still = np.flatnonzero(~done & (block.status == Status.OK))
        previous, prev_lyap = block_labels, lyap
        current, local, pending = block, still, pending[still]
    return frame, horizon, converged


def _exponents(result: EnsembleResult):
    """(exponents, spreads) of a run, or None without them."""
    if result.lyapunov is None:
        return None
    return result.lyapunov, result.lyapunov_spread
