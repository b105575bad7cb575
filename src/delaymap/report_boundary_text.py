"""report.md's words on the boundary table: the paper's claims, secondary boundaries, brackets.

Plain-words verdicts on the paper's tau_c (6.11) and tau0 (6.14)/(6.15)
(:func:`paper_claims_text`), on the secondary boundaries (:func:`secondary_text`) and on the
brackets and refinement (:func:`refinement_text`).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

# tau0 from (6.14)/(6.15) with the derived a "gives tau*" when within this relative error.
FORMULA_MATCH_RTOL = 1e-6


def refinement_text(boundary: pd.DataFrame, boundaries: pd.DataFrame, digest,
                    levels: int) -> list[str]:
    """Words on the brackets of the boundary table: how wide, how far the simulated tau*
    lies from the exact one, and how many refined members it took."""
    rel = (boundary["tau_sim"] / boundary["tau_star"] - 1).abs()
    rel = rel[np.isfinite(rel)]
    n_ref = 0 if digest.refined is None else len(digest.refined)
    head = (f"**Refinement.** {levels} rounds of bisection in tau "
            f"({n_ref} members, {100 * n_ref / max(digest.finished, 1):.1f}% of the grid)"
            if levels else "**Brackets.** No refinement (grid only)")
    kinds = ", ".join(f"{n} {k}" for k, n in boundaries["kind"].value_counts().items())
    lines = [f"{head}: the first loss of stability is bracketed (tau_lo, tau_hi) to a width of "
             f"{boundary['width'].median():.3g} (median; {boundary['width'].max():.3g} at "
             f"most); the simulated tau* (the zero of the measured growth rate in the bracket) "
             f"lies {100 * rel.median():.3f}% (median) and {100 * rel.max():.3f}% (at worst) "
             f"from the exact tau* in {len(rel)} rows. Every boundary with its bracket "
             f"({len(boundaries)}: {kinds}) is in tables/boundaries.csv."]
    return [*lines, ""]


# lambda2 of the last member on the primary cycle above this: the cycle was losing stability
# there (a local bifurcation); below it, still attracting.
LOCAL_LAMBDA2 = -0.02


def secondary_text(boundary: pd.DataFrame) -> list[str]:
    """Words on the secondary boundaries of the boundary table (columns tau_secondary...)."""
    if "tau_secondary" not in boundary:
        return []
    b = boundary[np.isfinite(boundary["tau_secondary"])]
    n_open = int((boundary["secondary"] == "open").sum())
    if not len(b) and not n_open:
        return ["**Secondary boundaries.** In no row does the primary cycle (the limit cycle "
                "about +e1 born at the first loss of stability) give way to another final "
                "fate within the grid's delays.", ""]
    counts = b["replaced_by"].value_counts()
    kinds = ", ".join(f"{name} ({n})" for name, n in counts.items()) or "none"
    lines = [f"**Secondary boundaries.** In {len(b)} of {len(boundary)} rows the primary "
             f"cycle (the limit cycle about +e1 born at the first loss of stability; its mirror "
             f"image about -e1 counts as the same attractor) gives way, between two final "
             f"fates, to another attractor (columns tau_secondary, bracketed by "
             f"tau_secondary_lo and tau_secondary_hi): {kinds}."]
    if n_open:
        lines.append(f"In {n_open} more rows the member after the cycle's run has no final "
                     f"fate at T_max, so no boundary is drawn there (secondary = open).")
    if "secondary_check" in b and (b["secondary_check"] != "").any():
        v = b["secondary_check"].value_counts()
        lines.append(
            f"Checked by continuation (the member above each bracket restarted from the "
            f"orbit of the member below, tables/secondary_check.csv): the primary cycle is "
            f"replaced in {int(v.get('replaced', 0))}, still attracting above the bracket in "
            f"{int(v.get('coexists', 0))} (coexists: the survey's initial history reaches "
            f"another attractor there, a multistable delay range), undecided in "
            f"{int(v.get('open', 0))}.")
    if len(b) and np.isfinite(b["lambda2_before"]).any():
        local = int((b["lambda2_before"] > LOCAL_LAMBDA2).sum())
        lines.append(f"In {local} of them lambda2 of the last member on the cycle is above "
                     f"{LOCAL_LAMBDA2:g} (the cycle was losing stability: a local "
                     f"bifurcation); in the other {len(b) - local} it was still clearly "
                     f"attracting there.")
    return [" ".join(lines), ""]


def paper_claims_text(boundary: pd.DataFrame) -> list[str]:
    """Plain-words verdicts on the paper's tau_c (6.11) and tau_0 (6.14)/(6.15) claims."""
    b = boundary[np.isfinite(boundary["tau_star"])]
    n = len(b)
    above = int((b["tau_c_paper"] > b["tau_star"]).sum())
    rel0 = (b["tau0_paper"] / b["tau_star"] - 1).abs()
    relf = (b["tau0_formula"] / b["tau_star"] - 1).abs()
    exact_f = int((relf < FORMULA_MATCH_RTOL).sum())
    case15 = b["alpha"].abs() * b["m"].abs() > 1
    n_case15 = int(case15.sum())
    n_case15_nan = int((case15 & b["tau0_formula"].isna()).sum())
    exact_14 = int((np.abs(_tau0_614(b) / b["tau_star"] - 1) < FORMULA_MATCH_RTOL).sum())
    lines = [
        f"- **tau_c (6.11)**, claimed to bound a delay range [0, tau_c) of asymptotic "
        f"stability: in {above} of {n} (alpha, m) rows tau_c lies *above* the exact critical "
        f"delay tau*, so the claim fails there (the equilibrium is already unstable on "
        f"(tau*, tau_c)); it holds in the other {n - above}.",
        f"- **tau_0 (6.14)/(6.15)** with the printed a of (6.13) misses the critical delay: "
        f"it differs from tau* by {100 * rel0.median():.1f}% (median; {100 * rel0.max():.1f}% "
        f"at worst).",
        f"- With the derived a in place of the printed one, the same formulas give tau* to "
        f"{FORMULA_MATCH_RTOL:g} in {exact_f} of {n} rows: the printed coefficient a is "
        f"wrong, not the crossing condition, for the first loss of stability.",
        f"- In {n_case15} rows |alpha m| > 1, where the paper switches to (6.15); in "
        f"{n_case15_nan} of them (6.15) has no positive root (tau0 = nan). Formula (6.14) with "
        f"the derived a, whatever the case split, gives tau* in {exact_14} of {n} rows.",
        "- The simulated critical delays side with the exact tau* (boundary table below); the "
        "paper's own examples are checked one by one in the errata table.",
    ]
    return lines


def _tau0_614(rows: pd.DataFrame) -> np.ndarray:
    """tau0 of (6.14), pi / (2 omega0), with the derived a, whatever the paper's case split."""
    from .theory import characteristic_coefficients

    a, b, c = characteristic_coefficients(rows["alpha"].to_numpy(), rows["m"].to_numpy(),
                                          rows["I1"].to_numpy(), rows["I2"].to_numpy(),
                                          rows["I3"].to_numpy())
    with np.errstate(invalid="ignore"):
        omega0 = 0.5 * (a + np.sqrt(a * a - 4 * (b - c)))
    return np.pi / (2 * omega0)
