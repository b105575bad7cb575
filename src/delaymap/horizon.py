"""The fate horizon: a member runs on until two successive blocks agree on its fate, or T_max.

A fate is a claim about the long run. After the first run, over [0, T], a member is final
only where the small-perturbation picture decides it for good: it decayed to round-off, or it
decayed while every window stayed in the linear regime (``linear_regime``) over a run of at
least LINEAR_FINAL_DELAYS delays, or the integration failed. Every other member (growing,
neutral, and every fate named from the late motion: cycles, equilibria elsewhere, chaos, tori,
not settled) is continued from where it stopped
(:func:`delaymap.integrate.continue_ensemble`: state, history ring and tangent pair kept, no
restart) in blocks with doubling horizons T, 2 T, 4 T, ... (the last capped at T_max): block j
covers [T_j, T_(j+1)], as long as all the time before it, and is classified on its own
features (K windows of that block; sections, attractor and exponents over its late half).

A run that followed no solution (non-finite, blow-up, |M| lost) stops with ``fate_converged``
false (:mod:`delaymap.fates` reruns it at a smaller step). A member's fate is final
(``fate_converged``) when the fates of two successive blocks agree
(:func:`fates_agree`): the same name (kind, axis, symmetry), periods within ``PERIOD_RTOL``,
lambda1 within three combined spreads (or ``lyapunov_tol``), and not a rest on an
equilibrium the model's exact theory calls unstable (:func:`unstable_rest`). A member whose
blocks never agree up to T_max keeps its last block's fate with ``fate_converged`` false: the
report counts those and draws no boundary through them. The growth-rate tolerance of a block
scales with its length, rate_tol * T / (T_(j+1) - T_j) (the scatter of a fitted slope falls
as 1 / span).

A member keeps the features and label of the last block it ran, its |M| drift the largest of
all its blocks, and the growth rate of [0, T] (the small-perturbation rate measured from the
initial perturbation, which later blocks, starting saturated or decayed, cannot measure),
unless [0, T] left it neutral and a later block decided it inside the linear regime (a slow
decay or growth: that block's rate); ``horizon`` records the time it was integrated to.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np
import pandas as pd

from .classifier_config import ClassifierConfig
from .classify import classify
from .layouts import attractor_start
from .registry import declared
from .result import EnsembleResult
from .status import Status

# Periods of two blocks agree within this relative difference.
PERIOD_RTOL = 0.005
# Fates final after one block, without a second one to agree.
FINAL_FATES = ("decayed",)
# A decay in the linear regime is final after one block that spans this many delays.
LINEAR_FINAL_DELAYS = 20.0
# Fates that say the run has not decided yet: never final, however many blocks repeat them.
OPEN_FATES = ("neutral", "growing", "not settled")
# Per model, "module:function" of its unstable-rest hook (contract rule 14, optional).
UNSTABLE_RESTS = {"rigid_body": "delaymap.theory.members:unstable_rests",
                  **declared("UNSTABLE_REST")}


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
    """Bool (n,): members final after this one block (see the module docstring): a linear
    decay only once the run spans LINEAR_FINAL_DELAYS delays (before that the history still
    shapes the motion)."""
    fate = labels["fate"].to_numpy()
    linear_decay = (fate == "decaying") & labels["linear_regime"].to_numpy() & (
        result.T >= LINEAR_FINAL_DELAYS * result.members.tau)
    return (result.status != Status.OK) | np.isin(fate, FINAL_FATES) | linear_decay | (
        fate == "invariant lost")


def unstable_rest(result: EnsembleResult, labels: pd.DataFrame) -> np.ndarray:
    """Bool (n,): members the model's unstable-rest hook (:data:`UNSTABLE_RESTS`, contract
    rule 14) names at rest on an equilibrium its exact theory calls unstable; none for a model
    without the hook. No such rest is final, however many blocks repeat it: it is a slow
    approach along the stable manifold of a saddle, which the member leaves later (the rigid
    body at tau = 1.9, alpha = 0.2, m = 2.5 rested on -e3 through T = 400 and ends on a
    period-3 cycle about it)."""
    from .registry import resolve

    ref = UNSTABLE_RESTS.get(getattr(result.model, "name", None))
    if ref is None:
        return np.zeros(len(labels), dtype=bool)
    return np.asarray(resolve(ref)(result.members, labels["fate"].astype(str).to_numpy()),
                      dtype=bool)


def fates_agree(a: pd.DataFrame, b: pd.DataFrame, config: ClassifierConfig,
                lyap_a=None, lyap_b=None) -> np.ndarray:
    """Bool (n,): the classified blocks ``a`` and ``b`` (frames of the same members) name the
    same fate: equal names (none of OPEN_FATES); where periodic, periods within PERIOD_RTOL
    and (when the frames carry the attractor's extremes, ``last_min_M*``, ``last_max_M*``)
    the orbit's componentwise extremes within ``section_tol`` |M|; and lambda1 within
    max(3 sqrt(s_a^2 + s_b^2), lyapunov_tol) where both carry exponents
    (``lyap_*``: pairs (exponents (n, 2), spreads (n, 2))), for chaos converged to the
    config's ``chaos_rtol`` (see the module docstring)."""
    same = a["fate"].to_numpy() == b["fate"].to_numpy()
    same &= a["label"].to_numpy() == b["label"].to_numpy()
    same &= ~np.isin(b["fate"].to_numpy(), OPEN_FATES)
    pa, pb = a["period"].to_numpy(dtype=float), b["period"].to_numpy(dtype=float)
    periodic = b["label"].to_numpy() == "periodic"
    with np.errstate(invalid="ignore"):
        same &= ~periodic | (np.abs(pa / pb - 1.0) <= PERIOD_RTOL)
    extremes = [f"last_{w}_M{c}" for w in ("min", "max") for c in (1, 2, 3)]
    if all(c in a and c in b for c in extremes) and "m" in b:
        # the same orbit: its componentwise extremes (exact at the step nodes) within
        # section_tol |M| of each other (a cycle still approached by a slow spiral is not)
        with np.errstate(invalid="ignore"):
            gap = np.abs(a[extremes].to_numpy(float) - b[extremes].to_numpy(float)).max(axis=1)
            same &= ~periodic | (gap <= config.section_tol * b["m"].to_numpy(float))
    if lyap_a is not None and lyap_b is not None:
        (la, sa), (lb, sb) = lyap_a, lyap_b
        with np.errstate(invalid="ignore"):
            tol = np.maximum(3 * np.hypot(sa[:, 0], sb[:, 0]), config.lyapunov_tol)
            same &= np.abs(la[:, 0] - lb[:, 0]) <= np.where(np.isfinite(tol), tol, 0.0)
            chaos = b["fate"].to_numpy() == "chaotic"
            rtol = config.chaos_rtol
            sharp = ((np.abs(la[:, 0] - lb[:, 0]) <= rtol * lb[:, 0])
                     & (3 * sb[:, 0] <= rtol * lb[:, 0]))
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

    n = len(result.members)
    blocks = [pd.concat([result.features_frame(), labels], axis=1).assign(_member=np.arange(n))]
    horizon = np.full(n, result.T)
    stop = final_alone(result, labels)
    converged = stop & ~_unsolved(result, labels)
    pending = np.flatnonzero(~stop)
    previous, prev_lyap = blocks[0], _exponents(result)
    prev_span = result.T - attractor_start(result.t_start, result.T)
    current, local = result, pending
    for t_next in horizons(result.T, T_max)[1:]:
        if not pending.size:
            break
        block = continue_ensemble(current, local, T=t_next,
                                  callback=None if callback is None else callback())
        if block.stopped_early:
            return None
        block_labels = classify(block, block_config(config, result.T, t_next - current.T))
        blocks.append(pd.concat([block.features_frame(), block_labels], axis=1)
                      .assign(_member=pending))
        horizon[pending] = t_next
        prev = previous.iloc[local].reset_index(drop=True)
        lyap = _exponents(block)
        agree = fates_agree(prev, blocks[-1], config,
                            None if prev_lyap is None else tuple(x[local] for x in prev_lyap),
                            lyap) & ~unstable_rest(block, block_labels)
        alone = final_alone(block, block_labels)
        done = agree | alone
        converged[pending[done & ~(alone & _unsolved(block, block_labels))]] = True
        span = block.T - attractor_start(block.t_start, block.T)
        chaos = agree & (block_labels["fate"].to_numpy() == "chaotic")
        if lyap is not None and chaos.any():
            _pool_exponents(blocks[-1], chaos, tuple(x[local] for x in prev_lyap), prev_span,
                            lyap, span)
        still = np.flatnonzero(~done & (block.status == Status.OK))
        previous, prev_lyap, prev_span = blocks[-1], lyap, span
        current, local, pending = block, still, pending[still]
    return _last_blocks(blocks, labels), horizon, converged


def _last_blocks(blocks: list[pd.DataFrame], labels: pd.DataFrame) -> pd.DataFrame:
    """Each member's row of the last block it ran (blocks in order, a ``_member`` column
    each), in member order, with norm_drift the largest of its blocks and growth_rate that of
    the first block."""
    rows = pd.concat(blocks, ignore_index=True) if len(blocks) > 1 else blocks[0]
    drift = rows.groupby("_member", sort=True)["norm_drift"].max().to_numpy()
    last = rows.drop_duplicates("_member", keep="last").sort_values("_member")
    last = last.drop(columns="_member").reset_index(drop=True)
    last["norm_drift"] = drift
    # A later block that decided the member inside the linear regime measured its small-
    # perturbation rate better than [0, T] did (a slow decay or growth); any other later
    # block saw a saturated or decayed envelope: the rate of [0, T] stays.
    later_linear = (last["linear_regime"].to_numpy(dtype=bool)
                    & last["fate"].isin(("decaying", "growing")).to_numpy()
                    & (labels["fate"].to_numpy() == "neutral"))
    last["growth_rate"] = np.where(later_linear, last["growth_rate"].to_numpy(float),
                                   labels["growth_rate"].to_numpy(float))
    return last


def _pool_exponents(rows: pd.DataFrame, sel: np.ndarray, prev, prev_span: float, lyap,
                    span: float) -> None:
    """The exponents of the rows ``sel`` of a block's frame as the mean of that block's and
    the previous block's, weighted by the time each was fitted over (both measure the same
    converged chaotic attractor), with their spreads combined the same way."""
    (la, sa), (lb, sb) = prev, lyap
    w = prev_span / (prev_span + span)
    lam = w * la[sel] + (1 - w) * lb[sel]
    spread = np.hypot(w * sa[sel], (1 - w) * sb[sel])
    idx = rows.index[sel]
    for q in (0, 1):
        rows.loc[idx, f"lyapunov{q + 1}"] = lam[:, q]
        rows.loc[idx, f"lyapunov{q + 1}_spread"] = spread[:, q]


def _unsolved(result: EnsembleResult, labels: pd.DataFrame) -> np.ndarray:
    """Bool (n,): the run followed no solution to its end (status non-finite or blow-up, or
    |M| lost): no fate, final or not (the singular status of a model is a true end)."""
    bad = np.isin(result.status, (int(Status.NONFINITE), int(Status.BLOWUP)))
    return bad | (labels["fate"].to_numpy() == "invariant lost")


def _exponents(result: EnsembleResult):
    """(exponents, spreads) of a run, or None without them."""
    if result.lyapunov is None:
        return None
    return result.lyapunov, result.lyapunov_spread
