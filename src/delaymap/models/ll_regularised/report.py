"""The report of a survey of the regularised variant, against its exact theory.

The linear theory is (2.4)'s (the equilibria have the same characteristic equation), so the
agreement and the boundaries are computed as for (2.4) (:mod:`delaymap.models.landau_lifshitz.
report`), on the smallest initial tilt. Past the first loss of stability the variant has
precession cones (rotating waves) in closed form (:func:`.theory.cone_solutions`): each member
that settles on a cycle about its axis is compared with the exact cone nearest to its measured
angle (``tables/cones.csv``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from ...atomic import atomic_csv, atomic_write
from ...errors import bad_value
from ...point_fates import multistability_lines, multistability_table
from ...report_agreement import BAND_E_FOLDS, agreement_counts, agreement_from_counts
from ...report_text import error_sample_text, markdown_table
from ...row_boundaries import refinement_line
from ...store import SurveyStore, verified_chunk_paths
from ..landau_lifshitz.digest import digest_ll
from ..landau_lifshitz.figures import plot_ll_maps
from ..landau_lifshitz.report import (
    LL_ROW_KEYS,
    READ_COLUMNS,
    counts_table,
    ll_boundary_row,
    ll_fate_phrase,
    refined_members,
    small_tilt_rows,
    step_text,
)
from . import theory

EQUATION = "the regularised Landau-Lifshitz equation with delay (not the paper's (2.4))"


def cone_table(joined: pd.DataFrame) -> pd.DataFrame:
    """Members on a settled period-1 cycle about +e1 or -e1 (a cone about the equilibrium
    under study, or about the opposite one they flipped to: the other branch's cone; period-k
    cycles are not cones) with their measured cone angle (the classifier's amplitude, from
    that axis [rad]) and the nearest exact cone angle of their (tau, gamma, lambda, |B|, m)
    and branch [rad]; columns as named, plus error_deg."""
    fate = joined["fate"].astype(str)
    settled = joined["fate_converged"].astype(bool)
    rows = []
    for axis, sign in (("+e1", 1.0), ("-e1", -1.0)):
        on = joined[fate.str.startswith(f"limit cycle about {axis}") & settled]
        for r in on.to_dict("records"):  # (lambda is a Python keyword: no itertuples)
            branch = sign * r["branch"]  # the cone about -e1 is the other branch's
            cones = [a for a, _, _ in theory.cone_solutions(r["tau"], r["gamma"], r["lambda"],
                                                             r["B"], r["m"], branch)]
            exact = min(cones, key=lambda a: abs(a - r["amplitude"])) if cones else np.nan
            rows.append({"member_id": r["member_id"], "tau": r["tau"], "lambda": r["lambda"],
                         "branch": r["branch"], "eps": r["eps"], "axis": axis,
                         "measured": r["amplitude"], "exact": exact,
                         "error_deg": np.degrees(abs(r["amplitude"] - exact))})
    return pd.DataFrame(rows, columns=["member_id", "tau", "lambda", "branch", "eps", "axis",
                                       "measured", "exact", "error_deg"])


def write_report(root: Path) -> Path:
    """Write the report of the regularised survey in ``root``; returns the path of report.md."""
    spec, paths, _ = verified_chunk_paths(root)
    if not paths:
        raise bad_value("survey_dir", str(root), "a survey with at least one finished chunk "
                        "(run or resume it first)")
    digest = digest_ll(spec, paths, READ_COLUMNS)
    refined = refined_members(root, spec)
    eps_min = min(spec.eps)
    counts_rows, boundary, fates, cones, multi = [], [], {}, [], []
    for key, ids in digest.rows():
        g = digest.frame(ids)
        counts_rows.append(agreement_counts(g[g["eps"] == eps_min], LL_ROW_KEYS))
        boundary.append(ll_boundary_row(key, small_tilt_rows(g, refined, eps_min)))
        fates[key] = g["fate"].value_counts()
        cones.append(cone_table(g))
        multi.append(multistability_table(g, LL_ROW_KEYS))
    agreement = agreement_from_counts(pd.concat(counts_rows))
    boundary = pd.DataFrame(boundary)
    fates = counts_table(fates, by_count=False)
    cones = pd.concat(cones, ignore_index=True).sort_values(["axis", "member_id"],
                                                            kind="stable", ignore_index=True)
    multi = pd.concat(multi, ignore_index=True)
    tables = root / "tables"
    tables.mkdir(parents=True, exist_ok=True)
    for name, table, index in (("agreement", agreement, True), ("boundary", boundary, False),
                               ("fates", fates, True), ("cones", cones, False),
                               ("multistability", multi, False)):
        atomic_csv(table, tables / f"{name}.csv", index)
    joined = digest.frame(digest.figure_ids())
    figures = root / "figures"
    plot_ll_maps(joined, figures / "stability_map.png", "label", EQUATION)
    plot_ll_maps(joined, figures / "fate_map.png", "fate", EQUATION)
    total = agreement.iloc[-1]
    counts = digest.fate_counts()
    err = cones["error_deg"].to_numpy(dtype=float)
    cone_line = (f"{len(cones)} members settle on a precession cone (a period-1 cycle about "
                 f"+e1, or about -e1 after a flip; period-k cycles and others in the fates "
                 f"table); the "
                 f"measured cone angle agrees with the nearest exact rotating wave within "
                 f"{np.nanmedian(err):.2g} degrees at the median, {np.nanmax(err):.2g} at worst "
                 f"(tables/cones.csv)" if len(cones) else "no member settles on a cone")
    lines = [
        "# delaymap survey report: the regularised Landau-Lifshitz equation with delay", "",
        "dM/dt = gamma M x B + lambda / |M|^2 M x (M~ x B): **not the seed paper's equation "
        "(2.4)**, which has lambda / (|M|^2 cos theta). Without the 1 / cos theta factor the "
        "solutions never end (no singularity), the equilibria keep (2.4)'s linear stability "
        "map, and past the first Hopf point stable precession cones take over (the Hopf "
        "bifurcation is supercritical; (2.4)'s are subcritical). Compare the paper's equation "
        "on the same grid: results/landau-lifshitz/report.md.", "",
        f"{digest.finished} of {spec.n_members} members finished; T = {spec.T:g}, h = {spec.h:g}; "
        f"constant initial history tilted by eps = {', '.join(f'{e:g}' for e in spec.eps)} rad.",
        "",
        "## Summary", "",
        f"- Agreement with the exact linear stability outside the boundary band (smallest "
        f"tilt): **{100 * total['agreement_outside']:.2f}%** of {int(total['outside_band'])} "
        f"members (band: |spectral abscissa| T < {BAND_E_FOLDS:g}, {int(total['band'])} "
        f"members).",
        f"- Every exact stability switch matched within one grid spacing in "
        f"{int(boundary['within_spacing'].sum())} of {len(boundary)} rows.",
        refinement_line(boundary, 0 if refined is None else len(refined), digest.finished,
                        0 if refined is None else int(refined["level"].max())),
        f"- Past the first loss of stability: {cone_line}.",
        step_text(digest, spec.h),
        f"- {error_sample_text(SurveyStore(root).read_run().get('error_sample'))}", "",
        "## Figures", "", "![stability_map](figures/stability_map.png)",
        "![fate_map](figures/fate_map.png)", "",
        "## Fates", "",
        markdown_table(pd.DataFrame({"fate": counts.index, "members": counts.to_numpy(),
                                     "meaning": [ll_fate_phrase(f) for f in counts.index]})),
        "", *multistability_lines(multi, len(spec.eps) * len(spec.psi)),
        "## Boundaries", "", markdown_table(boundary), "",
    ]
    path = root / "report.md"
    atomic_write(path, "\n".join(lines))
    return path
