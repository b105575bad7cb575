"""Errata: the paper's printed example values and claims (end of section 6) against its own
formulas and against the exact theory, one row per quantity and case, with a verdict."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from .coefficients import characteristic_coefficients, paper_coefficients, paper_thresholds
from .coefficients import tau_c_paper as _tau_c
from .crossings import dlambda_dtau, paper_re_dlambda_dtau, tau_star
from .hopf import hopf_coefficients

# The paper's example (end of section 6).
EXAMPLE_INERTIA = (0.8, 0.5, 0.4)
EXAMPLE_ALPHA = 0.3
PRINTED = {
    1.5: dict(case="6.14", omega0=3.20631, tau0=0.88154, mu2=0.00958, T2=0.00057,
              beta2=-0.00139, direction="supercritical"),
    1.8: dict(case="6.15", omega0=0.68547, tau0=0.88154, mu2=0.00344, T2=0.00050,
              beta2=0.00097, direction="supercritical"),
}
# Printed values are given to 5-6 significant digits; relative agreement to this counts.
PRINTED_RTOL = 2e-4

ERRATA_COLUMNS = ("quantity", "case", "paper_printed", "paper_formula", "exact", "verdict")


def _close(x, y, rtol=PRINTED_RTOL):
    return bool(np.isfinite(x) and np.isfinite(y) and abs(x - y) <= rtol * max(abs(y), 1e-300))


def _numeric_verdict(printed, exact):
    if _close(printed, exact):
        return "agrees"
    return "wrong"


def _hopf_verdict(printed, paper_norm):
    """Scale-dependent Hopf quantities: value in the paper's normalisation, and sign."""
    if _close(printed, paper_norm, 1e-2):
        return "agrees"
    if np.sign(printed) == np.sign(paper_norm):
        return "wrong (sign agrees)"
    return "wrong (sign)"


def errata_table(inertia=EXAMPLE_INERTIA, alpha: float = EXAMPLE_ALPHA) -> pd.DataFrame:
    """The errata table for the paper's two examples (m = 1.5 and m = 1.8).

    Columns: quantity; case ("m=1.5", "m=1.8"); paper_printed (the number or claim printed);
    paper_formula (the paper's own formula evaluated: (6.13)-(6.15) with the printed a for
    thresholds, (6.11) for tau_c, (6.17) at the exact Hopf point, (6.49) in the paper's
    eigenvector normalisation (6.24)/(6.27) at the exact Hopf point); exact (derived a, the
    exact first crossing tau*, the normal form in the "unit" normalisation); verdict
    ("agrees", "wrong", "inconsistent", "wrong (sign agrees)", "wrong (sign)").
    """
    I1, I2, I3 = inertia
    rows = []

    def add(q, case, printed, formula, exact, verdict):
        rows.append(dict(quantity=q, case=case, paper_printed=printed, paper_formula=formula,
                         exact=exact, verdict=verdict))

    for m, pr in PRINTED.items():
        case = f"m={m:g}"
        a, b, c = (float(x) for x in characteristic_coefficients(alpha, m, I1, I2, I3))
        ap, bp, cp = (float(x) for x in paper_coefficients(alpha, m, I1, I2, I3))
        th = paper_thresholds(alpha, m, I1, I2, I3).iloc[0]
        ts, ws = (float(x) for x in tau_star(alpha, m, I1, I2, I3))
        tc = float(_tau_c(alpha, m, I1, I2, I3))
        hu = hopf_coefficients(alpha, m, inertia)
        hp = hopf_coefficients(alpha, m, inertia, normalisation="paper")
        for name, f, e in (("a (6.13)", ap, a), ("b (6.13)", bp, b), ("c (6.13)", cp, c)):
            add(name, case, math.nan, f, e, "agrees" if _close(f, e, 1e-12) else "wrong")
        applies = th["paper_case"]
        add("case of Prop. 6.2", case, pr["case"], applies,
            f"{applies} (|alpha m| = {abs(alpha * m):g})",
            "agrees" if pr["case"] == applies else "wrong")
        # The paper's formulas in the case it says it used, with its printed a.
        said14 = pr["case"] == "6.14"
        disc = ap * ap - 4 * (bp - cp)
        w_said = ((ap if said14 else -ap) + math.sqrt(disc)) / 2 if disc >= 0 else math.nan
        phase = math.pi / 2 if said14 else 3 * math.pi / 2
        t_said = phase / w_said if w_said > 0 else math.nan
        add("omega0", case, pr["omega0"], w_said, ws, _numeric_verdict(pr["omega0"], ws))
        add("tau0", case, pr["tau0"], t_said, ts, _numeric_verdict(pr["tau0"], ts))
        t_own = phase / pr["omega0"]
        add(f"tau0 = {'pi' if said14 else '3 pi'}/(2 omega0), printed omega0", case, pr["tau0"],
            t_own, ts, "agrees" if _close(pr["tau0"], t_own) else "inconsistent")
        add("tau_c (6.11)", case, math.nan, tc, ts,
            "wrong" if ts < tc else "agrees")
        add("claim tau0 > tau_c", case, "true", bool(pr["tau0"] > tc), bool(ts > tc),
            "agrees" if ts > tc else "wrong")
        add("claim stable on [0, tau_c)", case, "true", "true", bool(ts >= tc),
            "agrees" if ts >= tc else "wrong")
        dl = complex(dlambda_dtau(1j * ws, ts, a, b))
        re617 = float(paper_re_dlambda_dtau(ws, ts, a, b))
        add("Re dlambda/dtau (6.17)", case, math.nan, re617, dl.real,
            "agrees" if _close(re617, dl.real, 1e-9) else
            ("wrong (sign agrees)" if np.sign(re617) == np.sign(dl.real) else "wrong (sign)"))
        for name in ("mu2", "T2", "beta2"):
            add(name, case, pr[name], getattr(hp, name), getattr(hu, name),
                _hopf_verdict(pr[name], getattr(hp, name)))
        add("direction", case, pr["direction"], "supercritical" if pr["mu2"] > 0 else
            "subcritical", hu.direction, "agrees" if pr["direction"] == hu.direction else "wrong")
        printed_stable = pr["beta2"] < 0
        add("cycle stable (beta2 < 0)", case, bool(printed_stable), bool(hp.cycle_stable),
            bool(hu.cycle_stable), "agrees" if printed_stable == hu.cycle_stable else "wrong")
        # mu2 beta2 = -2 (Re C1)^2 / Re dlambda/dtau: opposite signs at a destabilising crossing.
        prod = pr["mu2"] * pr["beta2"]
        add("sign(mu2 beta2) = -sign(Re dlambda/dtau)", case, float(np.sign(prod)),
            float(-np.sign(dl.real)), float(np.sign(hu.mu2 * hu.beta2)),
            "agrees" if np.sign(prod) == -np.sign(dl.real) else "inconsistent")
    return pd.DataFrame(rows, columns=list(ERRATA_COLUMNS))
