"""The tables of a continuation in tau: where followed attractors are lost, and the primary
cycle's loss of stability, from the steps of :func:`delaymap.continuation.continue_in_tau`.

Pure pandas on the steps table (:data:`delaymap.continuation.STEP_COLUMNS`), no integration.

Losses (:data:`LOSS_COLUMNS`): every step of a sweep whose fate family differs from that of
the last step on an attractor before it ("jumped") loses that attractor between the two
delays (steps with an open fate between them are passed over): tau_lo and tau_hi [time] in
sweep order (tau_lo < tau_hi on the way up, tau_lo > tau_hi on the way down),
lambda2_before [1/time] the second exponent of the last member on it, replaced_by the fate
reached. A predecessor without an attractor (an open fate: growing, not settled, neutral) is
lost nowhere.

The primary cycle (:data:`PRIMARY_FAMILY`: the symmetric cycle about +e1 or its mirror image)
on the up sweep of each row (:data:`PRIMARY_COLUMNS`): the first run of steps on it (steps
with an open fate passed over); the loss is bracketed by its last step (tau_loss_lo) and the
next step on another attractor (tau_loss_hi). ``kind`` from what
replaces it, the first final fate from the step after the run on (else that step's fate,
marked "(not final)"): an asymmetric cycle about an axis: "pitchfork" (a multiplier through +1
breaking the half-period symmetry); a period-2 cycle: "period doubling"; quasi-periodic:
"torus"; anything else "fold" where lambda2_before is within LOCAL_LAMBDA2 of 0 (the cycle
was losing stability: a local bifurcation with no nearby successor), else "jump" (a distant
attractor took over while the cycle still attracted as far as the step saw). tau_loss: where
lambda2, extrapolated linearly from the run's last two steps, reaches 0 (a local bifurcation,
lambda2 rising there), kept inside the bracket; else the bracket's midpoint. Rows whose up
sweep never reaches the primary cycle, or stays on it to the end, have NaN delays and kind
"not reached" or "not lost". ``kind_from`` says "successor" (this rule); where the rule says
"fold", :func:`delaymap.continuation.floquet_kinds` may replace it by the Floquet multiplier's
kind ("Floquet").
"""

from __future__ import annotations

import numpy as np
import pandas as pd

# The primary cycle, up to the body's half-turns (delaymap.attractor.fate_family).
PRIMARY_FAMILY = "limit cycle about e1 (symmetric)"
# lambda2 [1/time] above -LOCAL_LAMBDA2 before a loss: the cycle was losing stability.
LOCAL_LAMBDA2 = 0.02
# Fates that name no attractor (a member still on its way).
OPEN_FATES = ("growing", "neutral", "not settled")
ROW_KEYS = ["row", "alpha", "m", "I1", "I2", "I3", "eps", "psi"]
LOSS_COLUMNS = [*ROW_KEYS, "direction", "attractor", "tau_lo", "tau_hi", "lambda2_before",
                "replaced_by", "replaced_final"]
PRIMARY_COLUMNS = ["alpha", "m", "I1", "I2", "I3", "tau_loss", "tau_loss_lo", "tau_loss_hi",
                   "kind", "lambda2_before", "replaced_by", "kind_from"]


def losses_table(steps: pd.DataFrame) -> pd.DataFrame:
    """Every loss of a followed attractor (see the module docstring): :data:`LOSS_COLUMNS`."""
    out = []
    for _, g in steps.groupby(["row", "direction"], sort=True):
        g = g.sort_values("step")
        before = None  # the last step on an attractor
        for _, after in g.iterrows():
            if after["family"] in OPEN_FATES:
                continue
            if (before is not None and after["followed"] == "jumped"
                    and after["family"] != before["family"]):
                out.append({**{k: before[k] for k in ROW_KEYS},
                            "direction": after["direction"], "attractor": before["family"],
                            "tau_lo": before["tau"], "tau_hi": after["tau"],
                            "lambda2_before": before["lambda2"],
                            "replaced_by": after["fate"],
                            "replaced_final": bool(after["final"])})
            before = after
    return pd.DataFrame(out, columns=LOSS_COLUMNS)


def loss_kind(replaced_by: str, lambda2_before: float) -> str:
    """The kind of a loss of the primary cycle from the fate that replaces it and the second
    exponent before it (see the module docstring)."""
    fate = replaced_by.removesuffix(" (not final)")
    if fate.startswith("limit cycle about ") and fate.endswith("(asymmetric)"):
        return "pitchfork"
    if fate.startswith("period-2 "):
        return "period doubling"
    if fate == "quasi-periodic":
        return "torus"
    return "fold" if lambda2_before >= -LOCAL_LAMBDA2 else "jump"


def primary_table(steps: pd.DataFrame) -> pd.DataFrame:
    """The primary cycle's loss of stability on each row's up sweep: :data:`PRIMARY_COLUMNS`
    (no rows without an up sweep)."""
    out = []
    up = steps[steps["direction"] == "up"]
    for _, g in up.groupby("row", sort=True):
        g = g.sort_values("step")
        row = {k: g[k].iloc[0] for k in ("alpha", "m", "I1", "I2", "I3")}
        out.append({**row, **primary_loss(g["tau"].to_numpy(float),
                                          g["family"].astype(str).to_numpy(),
                                          g["fate"].astype(str).to_numpy(),
                                          g["final"].to_numpy(bool),
                                          g["lambda2"].to_numpy(float))})
    return pd.DataFrame(out, columns=PRIMARY_COLUMNS)


def primary_loss(tau: np.ndarray, family: np.ndarray, fate: np.ndarray, final: np.ndarray,
                 lambda2: np.ndarray) -> dict:
    """The primary cycle's loss on one up sweep: tau (n,) increasing [time], the steps'
    family, fate, final and lambda2 [1/time] (each (n,)). Returns the columns of
    :data:`PRIMARY_COLUMNS` from tau_loss on. Steps with an open fate (:data:`OPEN_FATES`:
    no attractor named) are passed over: a run on the cycle with one unsettled step inside
    it is one run, and the bracket ends at the next step that names another attractor."""
    known = ~np.isin(family, OPEN_FATES)
    if not known.all():
        tau, family, fate, final, lambda2 = (a[known] for a in (tau, family, fate, final,
                                                                 lambda2))
    on = family == PRIMARY_FAMILY
    nan = {"tau_loss": np.nan, "tau_loss_lo": np.nan, "tau_loss_hi": np.nan,
           "lambda2_before": np.nan, "replaced_by": ""}
    nan["kind_from"] = "successor"
    if not on.any():
        return {**nan, "kind": "not reached"}
    i = int(np.flatnonzero(on)[0])
    while i + 1 < len(tau) and on[i + 1]:
        i += 1
    if i + 1 >= len(tau):
        return {**nan, "kind": "not lost", "lambda2_before": lambda2[i]}
    later = np.flatnonzero(final[i + 1:])
    replaced = fate[i + 1 + later[0]] if later.size else f"{fate[i + 1]} (not final)"
    kind = loss_kind(replaced, lambda2[i])
    lo, hi = float(tau[i]), float(tau[i + 1])
    estimate = 0.5 * (lo + hi)
    if kind != "jump" and i >= 1 and on[i - 1] and np.isfinite(lambda2[i - 1: i + 1]).all():
        l_prev, l_last = lambda2[i - 1], lambda2[i]
        if l_last > l_prev and l_last < 0:
            zero = tau[i] - l_last * (tau[i] - tau[i - 1]) / (l_last - l_prev)
            estimate = float(np.clip(zero, lo, hi))
    return {"tau_loss": estimate, "tau_loss_lo": lo, "tau_loss_hi": hi, "kind": kind,
            "lambda2_before": float(lambda2[i]), "replaced_by": replaced,
            "kind_from": "successor"}
