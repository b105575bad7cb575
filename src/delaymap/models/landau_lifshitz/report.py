"""The report of a Landau-Lifshitz survey: every member against this model's exact theory.

:func:`write_ll_report` is what :func:`delaymap.report.write_report` runs for a store whose
spec has ``model = "landau_lifshitz"`` (same lock, same pending/written states). It reads the
verified chunks once into per-member arrays (:mod:`.digest`, 28 bytes a member), then builds
each row's members from them, joined with the closed-form theory of :mod:`.theory`
(stability, spectral abscissa, stability intervals; :mod:`.verdicts`), and writes
``DIR/report.md``, ``DIR/tables/{agreement,boundary,fates,fate_runs,basin,multistability}.csv``
and the maps of :mod:`.figures`. The refinement levels' members (a few per boundary) are read
whole and join the boundary table. There is no errata table: the seed paper states (2.4) and
names its analysis as future work (section 7) without thresholds to check.

Rows are (gamma, lambda, |B|, branch, m); agreement and the band are as for the rigid body
(:data:`delaymap.report_agreement.BAND_E_FOLDS`). A row's boundaries are all the exact stability
switches within its tau range; each must be matched by a simulated switch of the same
direction within one grid spacing.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from ...atomic import atomic_csv, atomic_write
from ...errors import bad_value
from ...point_fates import multistability_lines, multistability_table
from ...report_agreement import (
    BAND_E_FOLDS,
    agreement_counts,
    agreement_from_counts,
)
from ...report_fates import fate_runs
from ...report_members import read_refined_joined, with_refined
from ...report_text import error_sample_text, markdown_table, step_control_text
from ...row_boundaries import boundary_row, refinement_line
from ...store import SurveyStore, verified_chunk_paths, verified_level_paths
from . import theory as ll
from .basin import basin_table, basin_text
from .verdicts import join_ll_theory, settled_fates

LL_ROW_KEYS = ["gamma", "lambda", "B", "branch", "m"]
# Columns the report reads from the chunks (and t_singular where a chunk has it: stores
# written before it was kept lack it).
READ_COLUMNS = ["member_id", "tau", *LL_ROW_KEYS, "eps", "psi", "label", "growth_rate", "fate",
                "status", "norm_drift", "fate_converged"]
OPTIONAL_COLUMNS = ["t_singular"]


def exact_row_switches(key: tuple, tau_max: float) -> list[tuple[float, int]]:
    """The exact stability switches of row ``key`` (LL_ROW_KEYS order) in (0, tau_max]:
    [(tau, +1 lost / -1 regained)], sorted."""
    gamma, lam, B, branch, m = key
    out = []
    for lo, hi in ll.stability_intervals(gamma, lam, B, m, branch, tau_max):
        if 0 < lo <= tau_max:
            out.append((lo, -1))
        if hi <= tau_max:
            out.append((hi, +1))
    return sorted(out)


def ll_boundary_row(key: tuple, g: pd.DataFrame) -> dict:
    """One row's boundaries against its exact switches (:func:`delaymap.row_boundaries.
    boundary_row`)."""
    exact = exact_row_switches(key, float(g["tau"].max()))
    return {**dict(zip(LL_ROW_KEYS, key, strict=True)), **boundary_row(g, exact)}


def ll_fate_runs(joined: pd.DataFrame) -> pd.DataFrame:
    """Per row, the runs of equal (most common over eps, psi) fates along tau: row keys, fate,
    tau_from, tau_to."""
    rows = []
    for key, g in joined.groupby(LL_ROW_KEYS, sort=True):
        per_tau = g.groupby("tau")["fate"].agg(lambda f: f.value_counts().index[0])
        for fate, t0, t1 in fate_runs(per_tau.index.to_numpy(), per_tau.to_numpy()):
            rows.append({**dict(zip(LL_ROW_KEYS, key, strict=True)), "fate": fate,
                         "tau_from": t0, "tau_to": t1})
    return pd.DataFrame(rows)


def ll_fate_phrase(fate: str) -> str:
    """A fate of a Landau-Lifshitz member in words (the members convention: the equilibrium
    under study is +e1, the other one -e1)."""
    if fate in ("decaying", "decayed"):
        return "returns to its equilibrium"
    if fate == "equilibrium -e1":
        return "settles on the opposite equilibrium"
    if fate == "singular":
        return "reaches M perpendicular to M(t - tau), where (2.4) is undefined"
    if fate == "invariant lost":
        return "the integration lost |M| near the singularity: no solution from there on"
    if fate in ("blow-up", "non-finite"):
        return "the integration failed (|M| or the state ran away near the singularity)"
    if fate == "aperiodic":
        return ("leaves its equilibrium and moves without repeating within its horizon "
                "(without the Lyapunov exponents, chaos is not told apart)")
    if fate == "neutral":
        return "undecided within T"
    if fate == "growing":
        return "leaves its equilibrium, still small and growing at T"
    if fate == "not settled":
        return "leaves its equilibrium and settles on nothing within its horizon"
    if fate == "precession not settled":
        return ("precesses on a cone that still widens or narrows at the horizon (a cycle in "
                "one block, not the same in the next)")
    if "cycle" in fate:
        return f"precesses periodically ({fate})"
    return fate


def refined_members(root: Path, spec) -> pd.DataFrame | None:
    """The members of the verified refinement levels (a few per boundary), read whole and
    joined with the exact theory; None without any."""
    def join(chunk: pd.DataFrame) -> pd.DataFrame:
        out = join_ll_theory(chunk, spec.T)
        out["fate"] = settled_fates(out)
        return out

    return read_refined_joined(verified_level_paths(root), READ_COLUMNS, join,
                               OPTIONAL_COLUMNS)


def small_tilt_rows(g: pd.DataFrame, refined: pd.DataFrame | None, eps: float) -> pd.DataFrame:
    """A row's members on the smallest initial tilt ``eps`` (where the linear theory speaks),
    with its refined members there (a ``level`` column) when there are any."""
    small = g[g["eps"] == eps]
    if refined is not None:
        key = small[LL_ROW_KEYS].iloc[0].to_numpy(dtype=float)
        mine = (refined[LL_ROW_KEYS].to_numpy(dtype=float) == key).all(axis=1)
        refined = refined[mine & (refined["eps"] == eps).to_numpy()]
    return with_refined(small, refined)


def counts_table(per_row: dict[tuple, pd.Series], by_count: bool = True) -> pd.DataFrame:
    """Members per fate (columns, most common first; by name without ``by_count``) per row
    (index LL_ROW_KEYS) from each row's fate value counts."""
    s = pd.concat([pd.Series(vc.to_numpy(), index=pd.MultiIndex.from_tuples(
        [(*key, f) for f in vc.index], names=[*LL_ROW_KEYS, "fate"]))
        for key, vc in per_row.items()])
    table = s.unstack("fate", fill_value=0)
    return table[table.sum().sort_values(ascending=False).index] if by_count else table


def write_ll_report(root: Path) -> Path:
    """Write the report of the Landau-Lifshitz survey in ``root`` (see the module); returns
    the path of report.md. One pass over the chunks (:func:`.digest.digest_ll`), then one
    row at a time."""
    from .digest import digest_ll
    from .figures import ll_survey_figures

    spec, paths, _ = verified_chunk_paths(root)
    if not paths:
        raise bad_value("survey_dir", str(root), "a survey with at least one finished chunk "
                        "(run or resume it first)")
    digest = digest_ll(spec, paths, READ_COLUMNS)
    refined = refined_members(root, spec)
    # The linear theory speaks for small tilts: agreement and boundaries on the smallest eps;
    # larger tilts show where the basin ends below tau* (basin.py).
    eps_min = min(spec.eps)
    counts_rows, boundary, basin, fates, runs, multi, picks = [], [], [], {}, [], [], []
    singular = []
    for key, ids in digest.rows():
        g = digest.frame(ids)
        small = g[g["eps"] == eps_min]
        counts_rows.append(agreement_counts(small, LL_ROW_KEYS))
        boundary.append(ll_boundary_row(key, small_tilt_rows(g, refined, eps_min)))
        if len(spec.eps) > 1:
            basin.append(basin_table(g))
        fates[key] = g["fate"].value_counts()
        runs.append(ll_fate_runs(g))
        multi.append(multistability_table(g, LL_ROW_KEYS))
        picks.append(_first_beyond(key, small))
        singular.append(g.loc[g["fate"] == "singular", ["eps", "t_singular",
                                                          "spectral_abscissa"]])
    agreement = agreement_from_counts(pd.concat(counts_rows))
    boundary = pd.DataFrame(boundary)
    basin = pd.concat(basin, ignore_index=True) if basin else None
    fates = counts_table(fates)
    runs = pd.concat(runs, ignore_index=True)
    multi = pd.concat(multi, ignore_index=True)
    tables = root / "tables"
    tables.mkdir(parents=True, exist_ok=True)
    for name, table, index in (("agreement", agreement, True), ("boundary", boundary, False),
                               ("fates", fates, True), ("fate_runs", runs, False),
                               ("basin", basin, False), ("multistability", multi, False)):
        if table is not None:
            atomic_csv(table, tables / f"{name}.csv", index)
    figs = ll_survey_figures(digest.frame(digest.figure_ids()), root / "figures")
    n_finished = digest.finished
    counts = digest.fate_counts()
    past = _past_first_loss(picks)
    total = agreement.iloc[-1]
    ok_agree = total["agreement_outside"] >= 0.99
    lines = [
        "# delaymap survey report: Landau-Lifshitz with delay (2.4)", "",
        f"{n_finished} of {spec.n_members} members finished; T = {spec.T:g}, h = {spec.h:g}, "
        f"{spec.dtype} on {spec.arch}; the initial history is constant, M(s) = |M| (cos eps, "
        f"sin eps cos psi, sin eps sin psi) for s <= 0, with eps = "
        f"{', '.join(f'{e:g}' for e in spec.eps)} rad.", "",
        "dM/dt = gamma M x B + lambda / (|M|^2 cos theta) M x (M~ x B), M~ = M(t - tau); "
        "branch +1: the equilibrium M parallel to B, -1: antiparallel. Theory: "
        "docs/theory.md (closed-form stability intervals, exact rotating waves).", "",
        _scaling_text(spec), "",
        "Beside it: the regularised variant (lambda / |M|^2 without 1 / cos theta, not the "
        "paper's equation), same linear map, no singularity, stable precession cones past the "
        "first Hopf point: `delaymap survey --preset landau-lifshitz-regularised` "
        "(results/landau-lifshitz-regularised/report.md).", "",
        "## Summary", "",
        f"- Agreement with the exact linear stability outside the boundary band"
        f"{_small_tilt_words(spec)}: "
        f"**{100 * total['agreement_outside']:.2f}%** of {int(total['outside_band'])} members "
        f"({'meets' if ok_agree else 'misses'} the 99% target).",
        f"- Boundary band (|spectral abscissa| T < {BAND_E_FOLDS:g}): {int(total['band'])} "
        f"members, agreement there {100 * np.nan_to_num(total['agreement_band']):.1f}% "
        f"(not counted above).",
        f"- Every exact stability switch matched by the simulation within one grid spacing in "
        f"{int(boundary['within_spacing'].sum())} of {len(boundary)} (gamma, lambda, |B|, "
        f"branch, m) rows ({int(boundary['n_exact'].sum())} exact switches in all, "
        f"{int(boundary['n_unresolved'].sum())} of them with a boundary band running into the "
        f"end of the tau range, not counted){_missed_text(boundary)}.",
        refinement_line(boundary, 0 if refined is None else len(refined), n_finished,
                        0 if refined is None else int(refined["level"].max())),
        *([f"- Finite tilts (tables/basin.csv): {basin_text(basin)}. Every Hopf "
           f"bifurcation of (2.4) is subcritical: below tau* an unstable precession cone "
           f"surrounds the equilibrium and shrinks onto it at tau*, and a history tilted "
           f"beyond about that cone escapes although the equilibrium is linearly stable."]
          if basin is not None else []),
        _singular_text(pd.concat(singular, ignore_index=True), eps_min),
        step_text(digest, spec.h),
        f"- Invariant lost (|M| drifted by more than the classifier's invariant_tol while no "
        f"stage met cos theta <= 0): {int(counts.get('invariant lost', 0))} members.",
        f"- Just past the first loss of stability (the first grid delay beyond tau* in each "
        f"row of the branch stable at tau = 0), {past}: every Hopf bifurcation of (2.4) is "
        f"subcritical (docs/theory.md), so no small stable precession cone takes over.",
        f"- {_error_text(root, digest)}",
        "- There is no paper errata table for this model: the seed paper states (2.4) and "
        "names its analysis as future work, with no thresholds to check. The comparison is with "
        "the exact theory derived here.", "",
        "## Figures", "", *[f"![{p.stem}](figures/{p.name})" for p in figs], "",
        "## Fates", "", "Members per fate (per row in tables/fates.csv, runs along tau in "
        "tables/fate_runs.csv):", "",
        markdown_table(pd.DataFrame({"fate": counts.index, "members": counts.to_numpy(),
                          "meaning": [ll_fate_phrase(f) for f in counts.index]})), "",
        *multistability_lines(multi, len(spec.eps) * len(spec.psi)),
        "## Boundaries: simulated stability switches against theory", "",
        markdown_table(boundary), "",
        "## Agreement per row", "", markdown_table(agreement.reset_index()), "",
    ]
    path = root / "report.md"
    atomic_write(path, "\n".join(lines))
    return path


def _scaling_text(spec) -> str:
    """The exact scaling of (2.4) with constant B, and what the survey's axes are in it."""
    text = ("With constant B, (2.4) has an exact scaling: in units of time 1 / (gamma |B|) and "
            "of |M|, a member is fixed by the delay gamma |B| tau and the damping "
            "lambda / (gamma |M|) (and the branch and the initial history), so members with the "
            "same two numbers are one system (tested bit for bit).")
    if all(tuple(getattr(spec, k)) == (1.0,) for k in ("gamma", "B", "m")):
        text += (" Here gamma = |B| = |M| = 1: tau is the dimensionless delay and lambda the "
                 "dimensionless damping.")
    return text


def _small_tilt_words(spec) -> str:
    """' (on the smallest initial tilt, eps = ...)' when the survey has several."""
    if len(spec.eps) == 1:
        return ""
    return f" (on the smallest initial tilt, eps = {min(spec.eps):g} rad)"


def _singular_text(s: pd.DataFrame, eps_min: float) -> str:
    """What the singular members ``s`` (columns eps, t_singular, spectral_abscissa) mean, with
    the measured times and e-folds from the smallest tilt ``eps_min``."""
    t_s = s["t_singular"].to_numpy(dtype=float)
    known = np.isfinite(t_s)
    text = (f"- Singular: {len(s)} members. Their solutions of (2.4) end in finite time: M "
            f"turns perpendicular to M(t - tau), where the factor 1 / cos theta is infinite "
            f"and (2.4) is undefined (checked at every Runge-Kutta stage; the time the solution "
            f"ends, t_singular, is located inside the step: figures/singular_map.png).")
    small = known & (s["eps"].to_numpy(dtype=float) == eps_min)
    if small.any():  # e-folds from a small tilt (a large one starts near order one)
        efolds = t_s[small] * s["spectral_abscissa"].to_numpy(dtype=float)[small]
        q1, med, q3 = np.nanquantile(efolds, [0.25, 0.5, 0.75])
        eps = float(eps_min)
        text += (f" t_singular ranges from {np.min(t_s[known]):.4g} to {np.max(t_s[known]):.4g}"
                 f" (median {np.median(t_s[known]):.4g}); from the tilt eps = {eps:g}, measured "
                 f"in e-folds of the linear growth (t_singular x spectral abscissa), it is "
                 f"{med:.2g} at the median (middle half {q1:.2g} to {q3:.2g}): the solution ends "
                 f"about when the linear growth would have taken the tilt to order one "
                 f"(ln(1 / eps) = {np.log(1.0 / eps):.2g}).")
    return text


def _error_text(root: Path, digest) -> str:
    """The error-sample line (members whose run ended singular have no estimate), with the
    fate of the member that gave the largest estimate (``digest``: the survey's
    :class:`.digest.LLDigest`)."""
    summary = SurveyStore(root).read_run().get("error_sample")
    text = error_sample_text(summary)
    worst = (summary or {}).get("worst_member")
    if worst is not None and 0 <= worst < len(digest.fate_codes) and \
            digest.fate_codes[worst] >= 0:
        fate = digest.fate_of(np.array([worst]))[0]
        text = text.rstrip(".") + f"; the largest on member {worst} ({fate})."
    return text


def step_text(digest, h: float) -> str:
    """The step control's line: how many members ran at a step below h, and the smallest."""
    return step_control_text(digest.step_limited, digest.smallest_step, h,
                             "its fastest linear rate, |gamma| |B| + |lambda| |B| / m")


def _missed_text(boundary: pd.DataFrame) -> str:
    """Why the rows that miss the one-spacing target miss it, in words."""
    missed = boundary[~boundary["within_spacing"]]
    if missed.empty:
        return ""
    extra = int((missed["n_extra"] > 0).sum())
    far = len(missed) - extra
    parts = []
    if extra:
        parts.append(f"{extra} with a simulated switch that has no exact one within a spacing")
    if far:
        wide = int(((missed["n_extra"] == 0) & (missed["widest_band"] > missed["spacing"]))
                   .sum())
        parts.append(f"{far} with an exact switch missed by more than a spacing ({wide} of "
                     f"them in a boundary band wider than the spacing: a slow crossing, T too "
                     f"short to decide the members there)")
    return f"; of the {len(missed)} others, " + " and ".join(parts)


def _first_beyond(key: tuple, small: pd.DataFrame) -> pd.DataFrame | None:
    """A row's members (smallest tilt) at the first grid delay beyond its tau*; None where
    tau* is 0 or beyond the grid."""
    gamma, lam, B, branch, m = key
    ts = float(ll.tau_star(gamma, lam, B, m, branch))
    beyond = small[small["tau"] > ts]
    if ts > 0 and len(beyond):
        return beyond[beyond["tau"] == beyond["tau"].min()]
    return None


def _past_first_loss(picks: list[pd.DataFrame | None]) -> str:
    """What the members at the first grid delay beyond tau* (``picks``, one frame per row,
    :func:`_first_beyond`) do, in words."""
    picks = [p for p in picks if p is not None]
    if not picks:
        return "no member lies beyond a first loss of stability"
    fates = pd.concat(picks)["fate"].value_counts()
    parts = "; ".join(f"{n} {f} ({ll_fate_phrase(f)})" for f, n in fates.items())
    return f"of {int(fates.sum())} members: {parts}"
