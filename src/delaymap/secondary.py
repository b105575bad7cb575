"""Secondary boundaries: where the primary cycle stops being the attractor along tau, checked.

The primary cycle is the limit cycle about +e1 born at the first loss of stability (symmetric
under the half-turn about e1; its mirror image about -e1 is the same attractor up to the
body's symmetry, :func:`delaymap.attractor.fate_family`). Along a row sorted by tau, the
secondary boundary lies between the last member of the first run of primary-cycle members past
tau* and the next member, when both fates are final (``fate_converged``) and the next one's
family differs: a change of name (amplitude past 90 degrees, a landing on the mirror image)
is no boundary, and a member whose fate is not final leaves the row without one ("open").

Whether the primary cycle is lost there or only no longer reached from the survey's initial
history is checked by continuation (:func:`check_rows`): the member above the bracket is
started again from the last delay segment of the orbit of the member below
(:func:`delaymap.integrate.integrate_from_orbit`, the segment stretched to the new delay) and
run to its final fate. If it stays on the primary cycle, the cycle still attracts above the
bracket: the row says "coexists" (multistability: the survey's history reaches another
attractor there); if it leaves, "replaced".
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from .attractor import fate_family

# The primary cycle, up to the body's half-turns.
PRIMARY_FAMILY = "limit cycle about e1 (symmetric)"
# Columns of the check table (tables/secondary_check.csv).
CHECK_COLUMNS = ["alpha", "m", "I1", "I2", "I3", "eps", "psi", "tau_lo", "tau_hi", "below",
                 "above", "restarted", "restarted_final", "verdict"]


def is_primary(fates) -> np.ndarray:
    """Bool array: the fates (final names) that are the primary cycle's family."""
    return np.array([fate_family(str(f)) == PRIMARY_FAMILY for f in np.asarray(fates)],
                    dtype=bool)


def row_secondary(tau: np.ndarray, fate: np.ndarray, final: np.ndarray,
                  tau_first: float) -> tuple[int, int, str] | None:
    """The secondary boundary of one row: (i, j, status) with i the last member of the first
    primary-cycle run past ``tau_first`` and j = i + 1, status "boundary" (both final, j of
    another family) or "open" (j not final); None where the row has no primary run past
    tau_first or it lasts to the row's end.

    Args: tau (n,) sorted, fate (n,) the stored names, final (n,) bool, tau_first [time].
    """
    if not np.isfinite(tau_first):
        return None
    on = is_primary(fate) & final
    start = np.flatnonzero((tau > tau_first) & on)
    if start.size == 0:
        return None
    i = int(start[0])
    while i + 1 < len(tau) and on[i + 1]:
        i += 1
    if i + 1 >= len(tau):
        return None
    return i, i + 1, "boundary" if final[i + 1] else "open"


def candidates(frame: pd.DataFrame) -> pd.DataFrame:
    """The secondary boundary of every row of a survey's members (grid and refinement levels:
    columns tau, alpha, m, I1, I2, I3, eps, psi, label, growth_rate, fate, fate_converged):
    one row per row with a "boundary" (columns of :data:`CHECK_COLUMNS` up to ``above``, plus
    the member ids below and above)."""
    from .refine import ROW_COLUMNS, STABILITY, linear_boundaries

    out = []
    for key, g in frame.groupby(ROW_COLUMNS, sort=True):
        g = g.sort_values("tau", kind="stable")
        tau = g["tau"].to_numpy(float)
        sim = g["label"].astype(str).map(STABILITY).to_numpy()
        loss = next((b for b in linear_boundaries(tau, sim, g["growth_rate"].to_numpy(float))
                     if b["direction"] > 0), None)
        found = row_secondary(tau, g["fate"].astype(str).to_numpy(),
                              g["fate_converged"].to_numpy(bool),
                              loss["estimate"] if loss else np.nan)
        if found is None or found[2] != "boundary":
            continue
        i, j, _ = found
        out.append({**dict(zip(ROW_COLUMNS, key, strict=True)), "tau_lo": tau[i],
                    "tau_hi": tau[j], "below": g["fate"].iloc[i], "above": g["fate"].iloc[j],
                    "id_lo": int(g["member_id"].iloc[i]), "id_hi": int(g["member_id"].iloc[j]),
                    "horizon_lo": float(g["horizon"].iloc[i])})
    return pd.DataFrame(out)


def check_rows(spec, cand: pd.DataFrame) -> pd.DataFrame:
    """Run the continuation check of every candidate (see the module docstring): the member
    above each bracket restarted from the orbit of the member below at its horizon, run to its
    final fate with the spec's settings. Returns :data:`CHECK_COLUMNS`."""
    from .classify import classify
    from .horizon import settle_fates
    from .integrate import continue_ensemble, integrate_ensemble, integrate_from_orbit
    from .members import make_members

    if not len(cand):
        return pd.DataFrame(columns=CHECK_COLUMNS)
    cols = ["alpha", "m", "I1", "I2", "I3", "eps", "psi"]
    below = make_members(cand.assign(tau=cand["tau_lo"])[["tau", *cols]])
    above = make_members(cand.assign(tau=cand["tau_hi"])[["tau", *cols]])
    config = spec.classifier_config()
    kw = dict(h=spec.h, dtype=spec.dtype, arch=spec.arch, n_windows=spec.n_windows,
              n_crossings=spec.n_crossings, lyapunov=spec.lyapunov)
    first = integrate_ensemble(below, T=spec.T, resumable=True, **kw)
    restarted = np.empty(len(cand), dtype=object)
    final = np.zeros(len(cand), dtype=bool)
    horizon = cand["horizon_lo"].to_numpy(float)
    for t_end in np.unique(horizon):
        idx = np.flatnonzero(horizon == t_end)
        source = first if t_end <= spec.T else continue_ensemble(first, idx, T=t_end)
        where = idx if t_end <= spec.T else np.arange(len(idx))
        start = integrate_from_orbit(source, where, above.take(idx), span=spec.T, h=spec.h)
        frame, _, converged = settle_fates(start, classify(start, config), config,
                                           start.T + spec.horizon_max - spec.T)
        restarted[idx] = frame["fate"].to_numpy()
        final[idx] = converged
    stays = is_primary(restarted) & final
    verdict = np.where(stays, "coexists", np.where(final, "replaced", "open"))
    out = cand.drop(columns=["id_lo", "id_hi", "horizon_lo"]).assign(
        restarted=restarted, restarted_final=final, verdict=verdict)
    return out[CHECK_COLUMNS]
