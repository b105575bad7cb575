"""A row's simulated stability switches along tau against its exact ones (any model).

A row is a set of members that differ in tau (and the initial history) only; its exact
switches come from the model's theory, its simulated ones from the members' verdicts
(``simulated``, ``growth_rate``, ``in_band`` of :func:`delaymap.report.add_verdicts`).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from .refine import linear_boundaries
from .report_text import format_switches


def boundary_row(g: pd.DataFrame, exact: list[tuple[float, int]]) -> dict:
    """One row's boundaries: every exact switch matched to the nearest simulated switch of the
    same direction; within_spacing when every resolvable one is within the local tau spacing
    and the simulation has no switch the theory lacks.

    Args:
        g: the row's members (columns tau, simulated, growth_rate, in_band; with refinement
            levels a ``level`` column, 0 = grid: the switches are located on every member,
            the spacing and the band are the grid's).
        exact: the exact switches in the row's tau range, [(tau, +1 lost / -1 regained)],
            sorted.

    Returns columns tau_first_exact / tau_first_sim (the first switch: the loss of stability
    tau* of an equilibrium stable at tau = 0, the first gain of one unstable there),
    first_error, spacing, worst_error (largest |sim - exact| over the resolvable switches),
    n_exact, n_sim, n_unresolved, n_extra (simulated switches with no exact one of their
    direction within a spacing), within_spacing (every resolvable exact switch matched within
    a spacing, and no extra one), widest_band (the longest tau run of band
    members [time]: a switch whose band is wider than the spacing is placed by the growth-rate
    interpolation only), widest_bracket (the widest tau bracket of a simulated switch [time]:
    the grid spacing or less, spacing / 2**K after K refinement levels), switches_exact,
    switches_sim ("+" lost, "-" regained).
    """
    g = g.sort_values("tau", kind="stable")
    tau = g["tau"].to_numpy()
    on_grid = np.ones(len(g), bool) if "level" not in g else g["level"].to_numpy() == 0
    switches = linear_boundaries(tau, g["simulated"].to_numpy(), g["growth_rate"].to_numpy())
    sim = [(b["estimate"], b["direction"]) for b in switches]
    grid = tau[on_grid]
    spacing = float(np.min(np.diff(grid))) if len(grid) > 1 else np.nan
    # A switch is resolvable when members outside the band lie on both sides of it; one
    # whose band runs into the end of the tau range cannot be located by the grid.
    decided = tau[~g["in_band"].to_numpy()]
    resolvable = [(x, d) for x, d in exact
                  if (decided < x).any() and (decided > x).any()]
    errors = []
    for x, d in resolvable:
        same = [s for s, e in sim if e == d]
        errors.append(min((abs(s - x) for s in same), default=np.inf))
    # A simulated switch with no exact one of its direction within a spacing (resolvable or
    # not: the grid may still catch a switch whose band runs into the end of the range).
    extra = sum(1 for s, e in sim
                if not any(d == e and abs(s - x) <= spacing for x, d in exact))
    within = extra == 0 and all(e <= spacing for e in errors)
    in_band = tau[g["in_band"].to_numpy() & on_grid]
    first_exact = exact[0][0] if exact else np.nan
    first_sim = sim[0][0] if sim else np.nan
    return {
        "tau_first_exact": first_exact, "tau_first_sim": first_sim,
        "first_error": first_sim - first_exact, "spacing": spacing,
        "worst_error": max(errors, default=0.0), "n_exact": len(exact), "n_sim": len(sim),
        "n_unresolved": len(exact) - len(resolvable), "n_extra": extra,
        "within_spacing": bool(within),
        "widest_band": widest_run(in_band, spacing),
        "widest_bracket": max((b["hi"] - b["lo"] for b in switches), default=np.nan),
        "switches_exact": format_switches(exact), "switches_sim": format_switches(sim),
    }


def widest_run(values: np.ndarray, spacing: float) -> float:
    """Length [time] of the longest run of consecutive grid delays in sorted ``values``."""
    if values.size == 0:
        return 0.0
    values = np.unique(values)
    breaks = np.flatnonzero(np.diff(values) > 1.5 * spacing)
    starts = np.concatenate([[0], breaks + 1])
    ends = np.concatenate([breaks, [values.size - 1]])
    return float((values[ends] - values[starts]).max())


def refinement_line(boundary: pd.DataFrame, n_refined: int, n_grid: int, levels: int) -> str:
    """Words on the brackets of a boundary table of :func:`boundary_row` rows: how many
    rounds of bisection (``levels``, :mod:`delaymap.refine`) with how many members
    (``n_refined`` beside the ``n_grid`` of the grid), how wide the brackets are against the
    grid spacing, and how far the simulated switches lie from the exact ones."""
    width = boundary["widest_bracket"].to_numpy(dtype=float)
    width = width[np.isfinite(width)]
    err = boundary["worst_error"].to_numpy(dtype=float)
    err = err[np.isfinite(err) & (boundary["n_exact"].to_numpy() > 0)]
    if width.size == 0:
        return "- Brackets: no simulated stability switch in any row."
    head = (f"Refinement: {levels} rounds of bisection in tau ({n_refined} members, "
            f"{100 * n_refined / max(n_grid, 1):.1f}% of the grid)" if levels
            else "Brackets: no refinement (grid only)")
    return (f"- {head}: every simulated switch bracketed to at most {width.max():.3g} "
            f"(median {np.median(width):.3g}) against a grid spacing of "
            f"{np.nanmin(boundary['spacing']):.3g}; the farthest simulated switch of a row lies "
            f"{np.max(err, initial=0.0):.3g} from its exact one (median over rows "
            f"{np.median(err) if err.size else 0.0:.3g}).")
