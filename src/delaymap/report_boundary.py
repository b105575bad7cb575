"""The report's boundary tables: where stability and fate change along tau, row by row.

Owns the boundary table (one row per (alpha, m, inertia): the simulated critical delay against
tau*, tau0 and tau_c, :func:`boundary_row`), the list of every boundary with its bracket
(:func:`boundary_list`), the primary cycle's secondary boundary (:func:`secondary_boundary`)
and the join of the survey's continuation check (:func:`join_secondary_check`).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from .report_agreement import ROW_KEYS
from .report_text import format_switches


def boundary_table(joined: pd.DataFrame) -> pd.DataFrame:
    """Per (alpha, m, inertia): simulated critical delay against tau*, tau0 and tau_c.

    Columns: tau_sim (first loss of stability in the simulations: the zero of the measured
    growth rate interpolated in its bracket, else the bracket's midpoint), tau_lo, tau_hi
    (the bracket: :func:`delaymap.refine.linear_boundaries`), width (tau_hi - tau_lo),
    spacing (the tau grid spacing there), tau_star (exact), tau0_paper, tau0_formula,
    tau_c_paper, error (tau_sim - tau_star), rel_error (error / tau_star), within_spacing
    (|error| <= spacing), switches_sim and switches_exact (all stability changes within the
    grid's tau range, "+" lost, "-" regained); with fates: tau_secondary, the delay where the
    primary cycle (the limit cycle about +e1 born at the first loss) stops being the attractor
    (midway between the last member on it and the next, bracketed by tau_secondary_lo,
    tau_secondary_hi), replaced_by (the next member's fate), lambda2_before (lambda2 of the
    last member on the primary cycle, with exponents: it tends to 0 where the cycle loses
    stability). With refinement levels in ``joined`` (a ``level`` column, 0 = grid) the
    brackets use every member; ``spacing`` is the grid's.
    """
    return pd.DataFrame([boundary_row(key, g) for key, g in
                         joined.groupby(ROW_KEYS, sort=True)])


def _exact_switches(key: tuple, tau_max: float) -> list[tuple[float, int]]:
    """The exact stability changes of row ``key`` up to ``tau_max``: [(tau, +1 lost /
    -1 regained)], sorted."""
    from .theory import stability_intervals

    alpha, m, I1, I2, I3 = key
    intervals = stability_intervals(alpha, m, (I1, I2, I3), tau_max)
    exact = [(lo, -1) for lo, _ in intervals if lo > 0]
    exact += [(hi, +1) for _, hi in intervals if hi is not None and hi <= tau_max]
    return sorted(exact)


def boundary_row(key: tuple, g: pd.DataFrame) -> dict:
    """One row of :func:`boundary_table` from the members ``g`` of row ``key`` (columns tau,
    simulated, growth_rate, tau_star, tau0_paper, tau0_formula, tau_c_paper; optional level,
    fate, lyapunov2)."""
    from .refine import linear_boundaries
    from .theory import crossings

    g = g.sort_values("tau", kind="stable")
    tau = g["tau"].to_numpy()
    grid = tau if "level" not in g else tau[g["level"].to_numpy() == 0]
    sw = linear_boundaries(tau, g["simulated"].to_numpy(), g["growth_rate"].to_numpy())
    loss = next((b for b in sw if b["direction"] > 0), None)
    first = loss["estimate"] if loss else np.nan
    spacing = np.nan
    if np.isfinite(first):
        j = np.searchsorted(grid, first)
        spacing = float(grid[min(j, len(grid) - 1)] - grid[max(j - 1, 0)])
    alpha, m, I1, I2, I3 = key
    exact = _exact_switches(key, float(grid.max()))
    ts = float(g["tau_star"].iloc[0])
    return {
        **dict(zip(ROW_KEYS, key, strict=True)), "tau_sim": first,
        "tau_lo": loss["lo"] if loss else np.nan, "tau_hi": loss["hi"] if loss else np.nan,
        "width": loss["hi"] - loss["lo"] if loss else np.nan, "spacing": spacing,
        "tau_star": ts,
        "tau0_paper": g["tau0_paper"].iloc[0], "tau0_formula": g["tau0_formula"].iloc[0],
        "tau_c_paper": g["tau_c_paper"].iloc[0], "error": first - ts,
        "rel_error": (first - ts) / ts,
        "within_spacing": bool(abs(first - ts) <= spacing) if np.isfinite(first) else
        bool(not np.isfinite(ts) or ts > grid.max()),
        "switches_sim": format_switches([(b["estimate"], b["direction"]) for b in sw]),
        "switches_exact": format_switches(exact),
        "n_crossings_exact": len(crossings(alpha, m, (I1, I2, I3), float(grid.max()))),
        **secondary_boundary(g, first),
    }


BOUNDARY_LIST_COLUMNS = ["alpha", "m", "I1", "I2", "I3", "kind", "tau_lo", "tau_hi", "width",
                         "below", "above", "tau_zero", "tau_exact", "rel_error"]


def boundary_list(key: tuple, g: pd.DataFrame) -> pd.DataFrame:
    """Every boundary of row ``key`` with its bracket, from its members ``g`` (all levels).

    kind "loss" / "regain": a change of simulated stability (:func:`delaymap.refine.
    linear_boundaries`), with tau_zero (the interpolated zero of the measured growth rate),
    tau_exact (the nearest exact change of the same direction) and rel_error
    ((tau_zero, else the midpoint) / tau_exact - 1); kind "fate": two tau-neighbours that
    differ (:func:`delaymap.refine.differs`: label, fate class or sign of the growth rate),
    below / above their fates. Columns :data:`BOUNDARY_LIST_COLUMNS`; tau in [time].
    """
    from .refine import differs, linear_boundaries

    g = g.sort_values("tau", kind="stable")
    tau = g["tau"].to_numpy(dtype=float)
    base = dict(zip(ROW_KEYS, key, strict=True))
    exact = _exact_switches(key, float(tau.max()))
    rows = []
    for b in linear_boundaries(tau, g["simulated"].to_numpy(), g["growth_rate"].to_numpy()):
        near = [x for x, d in exact if d == b["direction"]]
        te = min(near, key=lambda x: abs(x - b["estimate"])) if near else np.nan
        rows.append({**base, "kind": "loss" if b["direction"] > 0 else "regain",
                     "tau_lo": b["lo"], "tau_hi": b["hi"], "width": b["hi"] - b["lo"],
                     "below": "stable" if b["direction"] > 0 else "unstable",
                     "above": "unstable" if b["direction"] > 0 else "stable",
                     "tau_zero": b["tau_zero"], "tau_exact": te,
                     "rel_error": b["estimate"] / te - 1})
    if "fate" in g:
        fate = g["fate"].astype(str).to_numpy()
        for j in np.flatnonzero(differs(g["label"], fate, g["growth_rate"])):
            rows.append({**base, "kind": "fate", "tau_lo": tau[j], "tau_hi": tau[j + 1],
                         "width": tau[j + 1] - tau[j], "below": fate[j], "above": fate[j + 1],
                         "tau_zero": np.nan, "tau_exact": np.nan, "rel_error": np.nan})
    return pd.DataFrame(rows, columns=BOUNDARY_LIST_COLUMNS)


def secondary_boundary(g: pd.DataFrame, tau_first: float) -> dict:
    """Where the primary cycle stops being the attractor along tau, in a row sorted by tau
    (:func:`delaymap.secondary.row_secondary`: final fates only, mirror images one family).

    Columns tau_secondary (the bracket's midpoint), tau_secondary_lo, tau_secondary_hi,
    replaced_by (the fate above), lambda2_before (lambda2 of the last member on the cycle),
    secondary ("" none, "boundary", or "open": the member above is not final, no boundary is
    drawn); the continuation check's verdict is joined later (:func:`join_secondary_check`).
    """
    from .report_chunk import NOT_FINAL
    from .report_data import NO_FATE
    from .secondary import row_secondary

    out = {"tau_secondary": np.nan, "tau_secondary_lo": np.nan, "tau_secondary_hi": np.nan,
           "replaced_by": "", "lambda2_before": np.nan, "secondary": ""}
    if "fate" not in g:
        return out
    tau = g["tau"].to_numpy()
    fate = g["fate"].astype(str).to_numpy()
    final = ~(np.char.endswith(fate.astype(str), NOT_FINAL) | np.isin(fate, NO_FATE))
    found = row_secondary(tau, fate, final, tau_first)
    if found is None:
        return out
    i, j, status = found
    out["secondary"] = status
    if status == "open":
        return out
    lo, hi = float(tau[i]), float(tau[j])
    out.update(tau_secondary=0.5 * (lo + hi), tau_secondary_lo=lo, tau_secondary_hi=hi,
               replaced_by=str(fate[j]))
    if "lyapunov2" in g:
        out["lambda2_before"] = float(g["lyapunov2"].to_numpy()[i])
    return out


def join_secondary_check(boundary: pd.DataFrame, check: pd.DataFrame | None) -> pd.DataFrame:
    """The boundary table with the continuation check's verdict per secondary boundary
    (column secondary_check: coexists, replaced, open; "" where not checked)."""
    out = boundary.copy()
    out["secondary_check"] = ""
    if check is None or not len(check) or not len(out):
        return out
    keys = [*ROW_KEYS, "tau_secondary_lo", "tau_secondary_hi"]
    c = check.rename(columns={"tau_lo": "tau_secondary_lo", "tau_hi": "tau_secondary_hi"})
    # the check is read back from its CSV, whose floats have CSV_DIGITS significant digits:
    # join on the keys at that precision (grid values differ far above it)
    c = _at_csv_precision(c, keys).drop_duplicates(keys)[[*keys, "verdict"]]
    merged = _at_csv_precision(out.drop(columns="secondary_check"), keys).merge(
        c, on=keys, how="left")
    out["secondary_check"] = merged["verdict"].fillna("").to_numpy()
    return out


def _at_csv_precision(df: pd.DataFrame, columns: list[str]) -> pd.DataFrame:
    """``df`` with its numeric ``columns`` as floats rounded to CSV_DIGITS significant digits
    (a CSV column of whole numbers, m = 2 say, reads back as integers: as floats both sides
    of a join compare alike)."""
    from .atomic import CSV_DIGITS

    df = df.copy()
    for c in columns:
        if pd.api.types.is_numeric_dtype(df[c]) and not pd.api.types.is_bool_dtype(df[c]):
            df[c] = [float(f"{float(v):.{CSV_DIGITS}g}") for v in df[c]]
    return df
