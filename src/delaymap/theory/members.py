"""Per-member theory for surveys: the exact spectral abscissa, tau*, the paper's thresholds, and
the theory of the rotation about any axis per member (:func:`axis_theory`)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from ..errors import bad_value
from .coefficients import paper_thresholds
from .crossings import tau_star
from .spectrum import spectral_abscissa

# Abscissa (relative to |m|) below which a member counts as asymptotically stable; the
# polished abscissa is exact to ~1e-15, and alpha = 0 (neutral, abscissa 0) must not pass.
STABLE_TOL = 1e-12

MEMBER_THEORY_COLUMNS = ("spectral_abscissa", "predicted_stable", "tau_star", "omega_star",
                         "tau_c_paper", "tau0_paper", "tau0_formula")


def member_abscissa(members) -> np.ndarray:
    """The spectral abscissa [1/time] of each member's rotation m e1 at its delay, shape (n,),
    of a :class:`~delaymap.members.Members` (the rigid body's abscissa hook, contract rule 13)."""
    return np.asarray(spectral_abscissa(members.tau, members.alpha, members.m, members.I1,
                                        members.I2, members.I3), dtype=float)


def unstable_rests(members, fate: np.ndarray) -> np.ndarray:
    """Bool (n,): members of a :class:`~delaymap.members.Members` named at rest on a principal
    axis other than +e1 (``fate``, strings (n,): "equilibrium -e3", ...) whose rotation there
    the exact linear theory (:func:`axis_theory`) calls unstable: a slow approach along the
    stable manifold of a saddle, which the member leaves later (the rigid body's unstable-rest
    hook, contract rule 14)."""
    fate = np.asarray(fate, dtype=str)
    out = np.zeros(len(fate), dtype=bool)
    rest = np.flatnonzero(np.char.startswith(fate, "equilibrium ") & (fate != "equilibrium +e1")
                          & np.isin(np.char.rpartition(fate, "e")[:, 2], ("1", "2", "3")))
    if rest.size:
        th = axis_theory(members.tau[rest], members.alpha[rest], members.m[rest],
                         members.I1[rest], members.I2[rest], members.I3[rest],
                         np.array([int(f[-1]) for f in fate[rest]]))
        out[rest] = ~th["predicted_stable"].to_numpy(dtype=bool)
    return out


def member_theory(df: pd.DataFrame) -> pd.DataFrame:
    """The theory for every member row: a DataFrame aligned with ``df`` (same index).

    Args:
        df: columns tau [time], alpha, m, I1, I2, I3 (other columns are ignored).

    Returns:
        DataFrame with columns spectral_abscissa [1/time], predicted_stable (abscissa
        < -STABLE_TOL |m|), tau_star, omega_star (see :func:`tau_star`), tau_c_paper,
        tau0_paper, tau0_formula (see :func:`paper_thresholds`). Rows are reduced by the
        (tau |m|, alpha |m|) scaling and unique rows are computed once; 1e5 rows take about
        a minute on 2 cores.
    """
    missing = [c for c in ("tau", "alpha", "m", "I1", "I2", "I3") if c not in df]
    if missing:
        raise bad_value("df", f"columns {list(df.columns)}", f"a table with {missing}")
    tau, alpha, m, I1, I2, I3 = (df[c].to_numpy(dtype=float) for c in
                                 ("tau", "alpha", "m", "I1", "I2", "I3"))
    s = spectral_abscissa(tau, alpha, m, I1, I2, I3)
    ts, ws = tau_star(alpha, m, I1, I2, I3)
    pt = paper_thresholds(alpha, m, I1, I2, I3)
    return pd.DataFrame(
        {
            "spectral_abscissa": s,
            "predicted_stable": s < -STABLE_TOL * np.abs(m),
            "tau_star": ts,
            "omega_star": ws,
            "tau_c_paper": pt["tau_c_paper"].to_numpy(),
            "tau0_paper": pt["tau0_paper"].to_numpy(),
            "tau0_formula": pt["tau0_formula"].to_numpy(),
        },
        index=df.index,
    )


AXIS_THEORY_COLUMNS = ("axis", "spectral_abscissa", "predicted_stable", "tau_star", "omega_star")


def axis_theory(tau, alpha, m, I1, I2, I3, axis) -> pd.DataFrame:
    """The linear theory of the rotation about a given axis, per member (vectorised).

    For joining members that settled on another equilibrium (fate +-e1, +-e2, +-e3) with the
    theory of that equilibrium.

    Args:
        tau [time] >= 0, alpha, m != 0, I1, I2, I3 > 0: arrays or scalars, broadcast together.
        axis: 1, 2 or 3 per member (broadcast too; integers, or floats equal to them), or 0 for
            "no axis" (a member that settled on no equilibrium): its outputs are nan / False.

    Returns:
        DataFrame with one row per broadcast element (flattened in C order, RangeIndex):
        axis (int); spectral_abscissa [1/time] of the rotation m e_axis at the member's tau
        (the tangent-plane spectrum, without the trivial lambda = 0 of |M|); predicted_stable
        (abscissa < -STABLE_TOL |m|); tau_star, omega_star of that axis (see
        :func:`tau_star`; on the minor axis, stable windows may start after tau* = 0, which
        the abscissa shows). Uses the (tau |m|, alpha |m|) scaling and the cache of
        :func:`spectral_abscissa`.
    """
    from ._model import check_params, check_tau

    tau = check_tau(tau)
    alpha, m, I1, I2, I3 = check_params(alpha, m, I1, I2, I3)
    try:
        ax = np.asarray(axis, dtype=float)
    except (TypeError, ValueError):
        raise bad_value("axis", axis, "0, 1, 2 or 3 per member") from None
    bad = ~np.isin(ax, (0.0, 1.0, 2.0, 3.0))
    if bad.any():
        raise bad_value("axis", ax[bad].flat[0].item(), "0 (none), 1, 2 or 3 per member")
    try:
        arrs = np.broadcast_arrays(tau, alpha, m, I1, I2, I3, ax.astype(int))
    except ValueError:
        raise bad_value("tau, alpha, m, I1, I2, I3, axis",
                        [np.shape(x) for x in (tau, alpha, m, I1, I2, I3, ax)],
                        "broadcastable shapes") from None
    tau, alpha, m, I1, I2, I3, ax = (x.reshape(-1) for x in arrs)
    n = tau.shape[0]
    s = np.full(n, np.nan)
    ts = np.full(n, np.nan)
    ws = np.full(n, np.nan)
    for k in (1, 2, 3):
        sel = ax == k
        if sel.any():
            s[sel] = spectral_abscissa(tau[sel], alpha[sel], m[sel], I1[sel], I2[sel], I3[sel],
                                       axis=k)
            ts[sel], ws[sel] = tau_star(alpha[sel], m[sel], I1[sel], I2[sel], I3[sel], axis=k)
    with np.errstate(invalid="ignore"):
        stable = s < -STABLE_TOL * np.abs(m)
    return pd.DataFrame({"axis": ax, "spectral_abscissa": s, "predicted_stable": stable,
                         "tau_star": ts, "omega_star": ws})
