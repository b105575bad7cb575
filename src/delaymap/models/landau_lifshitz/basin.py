"""Finite initial tilts of a Landau-Lifshitz survey: where the equilibrium's basin ends.

Every Hopf bifurcation of (2.4) is subcritical (docs/theory.md): below tau* an unstable
precession cone (the exact rotating wave of :func:`delaymap.models.landau_lifshitz.theory.
predicted_cycle`, cone angle delta(tau)) surrounds the stable equilibrium and shrinks onto it
as tau -> tau*. A history tilted by more than about that cone escapes although the equilibrium
is linearly stable, so the linear theory speaks for small tilts only. For each row of the
branch stable at tau = 0 and each tilt eps, :func:`basin_table` gives the first grid delay where
a linearly stable member does not converge (``tau_escape``) and the delay where the unstable
cone's angle equals eps (``tau_cone``): the scale of the basin, not its exact edge (a constant
history is not a point of the cone).
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
from scipy.optimize import brentq

from . import theory as ll

ROW_KEYS = ["gamma", "lambda", "B", "branch", "m"]


def cone_delay(eps: float, gamma: float, lam: float, B: float, m: float, branch: float) -> float:
    """The delay [time] in (0, tau*) where the unstable rotating wave born at tau* has cone
    angle eps [rad] (its angle falls from near pi/2 to 0 as tau rises to tau*); nan where no
    delay below tau* has it."""
    ts = float(ll.tau_star(gamma, lam, B, m, branch))

    def gap(tau):
        wave = ll.predicted_cycle(tau, gamma, lam, B, m, branch)
        return (math.pi / 2 if wave is None else wave.delta) - eps

    lo, hi = 1e-6 * ts, ts * (1 - 1e-9)
    if not (gap(lo) > 0 > gap(hi)):
        return math.nan
    return brentq(gap, lo, hi, xtol=1e-10 * ts)


def basin_table(joined: pd.DataFrame) -> pd.DataFrame:
    """Per row of the branch stable at tau = 0 and tilt eps: tau_star, tau_escape (the first
    grid delay below tau* whose member does not converge; nan: all converge), tau_cone
    (:func:`cone_delay`) [time], and both as fractions of tau*. ``joined``: members with
    predicted_stable and simulated (:func:`delaymap.report_agreement.add_verdicts`)."""
    rows = []
    for key, g in joined.groupby(ROW_KEYS + ["eps"], sort=True):
        gamma, lam, B, branch, m, eps = key
        if branch != float(ll.stable_branch_at_zero(lam)):
            continue
        ts = float(ll.tau_star(gamma, lam, B, m, branch))
        below = g[(g["tau"] < ts) & g["predicted_stable"]].sort_values("tau")
        left = below[below["simulated"] != "stable"]
        t_esc = float(left["tau"].iloc[0]) if len(left) else math.nan
        t_cone = cone_delay(eps, gamma, lam, B, m, branch)
        rows.append({**dict(zip(ROW_KEYS, key[:5], strict=True)), "eps": eps, "tau_star": ts,
                     "tau_escape": t_esc, "tau_cone": t_cone, "escape_fraction": t_esc / ts,
                     "cone_fraction": t_cone / ts})
    return pd.DataFrame(rows)


def basin_text(table: pd.DataFrame) -> str:
    """The report's line on finite tilts: per eps, the median first escape and cone delay as
    fractions of tau*."""
    parts = []
    for eps, g in table.groupby("eps"):
        if eps == table["eps"].min():  # the linear theory's tilt, reported as agreement
            continue
        esc = g["escape_fraction"].to_numpy(dtype=float)
        cone = g["cone_fraction"].to_numpy(dtype=float)
        escaped = np.isfinite(esc)
        where = (f", first at a median {np.nanmedian(esc):.2f} tau*" if escaped.any() else "")
        parts.append(
            f"eps = {eps:g} rad: {int(escaped.sum())} of {len(g)} rows leave the linearly "
            f"stable equilibrium before tau*{where} (the unstable cone's angle is eps at a "
            f"median {np.nanmedian(cone):.2f} tau*)")
    return "; ".join(parts)
