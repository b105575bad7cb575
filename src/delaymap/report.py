"""Survey reports: every member set against the exact theory and the paper's thresholds.

:func:`write_report` reads a survey directory (Parquet chunks and manifest), joins each member
with :func:`delaymap.theory.member_theory`, and writes ``DIR/report.md``, CSV tables
(agreement, confusion, boundary, boundaries, errata, fates, fate_runs, other_axis,
multistability, step_limited) and the figures under ``DIR/figures/``. The boundary tables use
the members of the refinement levels too (:mod:`delaymap.refine`); everything else the grid.

Agreement is about linear stability: a member predicted stable (spectral abscissa < 0) should be
labelled converging; one predicted unstable, periodic or divergent. Members whose perturbation
changes by less than ``exp(BAND_E_FOLDS)`` over the run (|abscissa| T < BAND_E_FOLDS) are too
close to the boundary to be decided within T: they are counted apart (the "band").
"""

from __future__ import annotations

import contextlib
import importlib
from pathlib import Path

import numpy as np
import pandas as pd

from .atomic import atomic_csv, atomic_open, atomic_write
from .errors import bad_value
from .report_text import error_sample_text, format_switches, markdown_table
from .store import SurveyStore, verified_chunk_paths, verified_level_paths

# |spectral abscissa| * T below this: the run is too short to decide (e^2 ~ 7x change).
BAND_E_FOLDS = 2.0
# The report writer of each model but the rigid body (its own is here).
MODEL_REPORTS = {"landau_lifshitz": "delaymap.report_landau_lifshitz:write_ll_report",
                 "heavy_top": "delaymap.models.heavy_top.report:write_report"}
ROW_KEYS = ["alpha", "m", "I1", "I2", "I3"]
# Every member with its theory and verdict (Parquet: a survey can hold 1e6 members).
MEMBERS_THEORY = "members_theory.parquet"
UNSTABLE_LABELS = ("periodic", "divergent")
# tau0 from (6.14)/(6.15) with the derived a "gives tau*" when within this relative error.
FORMULA_MATCH_RTOL = 1e-6
# Rows of a list table shown in report.md (the CSV under tables/ has all that were kept).
MD_MAX_ROWS = 20
# Distinct fate sequences (alpha groups) described per m, and regions per sequence.
WORDS_MAX_GROUPS = 3
WORDS_MAX_REGIONS = 6
# Most members of the bifurcation diagram's row read back (beyond: the first eps, psi only).
BIFURCATION_MAX_MEMBERS = 100_000


def fate_class(fate: str) -> str:
    """The fate as the words group it: decayed and decaying are one (back to +e1), the two
    ends of an axis are one (+e3 and -e3 are mirror images under the body's symmetry), and
    every fate not final at T_max is one ("... (not final)")."""
    if fate in ("decaying", "decayed"):
        return "decaying"
    if fate.endswith(" (not final)"):
        return "open (not final)"
    return fate.replace("+e", "±e").replace("-e", "±e")


def fate_phrase(fate: str, names=()) -> str:
    """A fate class (:func:`fate_class`) in words, the fate names it stands for in brackets
    (``names``; default the class itself)."""
    which = ", ".join(sorted(set(names))) or fate
    if fate.endswith(" (not final)"):
        return f"no final fate by T_max ({which})"
    if fate == "decaying":
        return f"returns to the steady rotation about +e1 ({which})"
    if fate.startswith("equilibrium "):
        return f"settles on a steady rotation about {fate.split()[-1]} ({which})"
    if "cycle" in fate:
        return f"periodic ({which})"
    if fate == "growing":
        return "leaves +e1, still small and growing at T (growing)"
    if fate == "not settled":
        return "leaves +e1 and has settled on nothing within T (not settled)"
    if fate == "neutral":
        return "undecided within T (neutral)"
    if fate in ("non-finite", "blow-up"):
        return f"the integration failed ({fate})"
    if fate == "invariant lost":
        return "the integration lost |M| (invariant lost; not a solution)"
    return fate


def fate_runs(tau: np.ndarray, fates: np.ndarray) -> list[tuple[str, float, float]]:
    """Consecutive runs of equal fates along sorted ``tau``: (fate, first tau, last tau)."""
    runs: list[list] = []
    for t, f in zip(tau, fates, strict=True):
        if runs and runs[-1][0] == f:
            runs[-1][2] = float(t)
        else:
            runs.append([str(f), float(t), float(t)])
    return [tuple(r) for r in runs]


def _between(runs, j) -> float:
    """The switch between run j - 1 and run j: the midpoint of the grid points."""
    return 0.5 * (runs[j - 1][2] + runs[j][1])


def _fmt_range(values) -> str:
    lo, hi = min(values), max(values)
    return f"{lo:.3g}" if f"{lo:.3g}" == f"{hi:.3g}" else f"{lo:.3g}..{hi:.3g}"


def _regions_text(fates: tuple[str, ...], switches: list[list[float]], names) -> str:
    """"tau < b1: F1; b1 - b2: F2; ...; tau > bk: Fk", boundaries as ranges over alpha;
    ``names[j]``: the fate names met in region j."""
    if len(fates) == 1:
        return f"all tau: {fate_phrase(fates[0], names[0])}"
    bounds = [_fmt_range(b) for b in switches]
    parts = [f"tau < {bounds[0]}: {fate_phrase(fates[0], names[0])}"]
    shown = min(len(fates), WORDS_MAX_REGIONS)
    for j in range(1, shown):
        where = f"tau > {bounds[j - 1]}" if j == len(fates) - 1 else (
            f"{bounds[j - 1]} - {bounds[j]}")
        parts.append(f"{where}: {fate_phrase(fates[j], names[j])}")
    if shown < len(fates):
        parts.append(f"... and {len(fates) - shown} more regions (tables/fate_runs.csv)")
    return "; ".join(parts)


def fate_words(digest) -> tuple[list[str], pd.DataFrame]:
    """One paragraph per (m, inertia) saying what the body does region by region along tau,
    from the runs of the dominant fate (over eps, psi) along each (alpha, m, inertia) row;
    rows with the same sequence of fates are merged (boundaries given as ranges over their
    alpha). Returns (paragraphs, the runs of every row as a table)."""
    spec = digest.spec
    dominant = digest.dominant_fates().reshape(spec.shape[:4])
    tau = np.asarray(spec.tau, dtype=float)
    order = np.argsort(tau)
    paragraphs, records = [], []
    for ii, inertia in enumerate(spec.inertia):
        for im, m in enumerate(spec.m):
            groups: dict[tuple, list] = {}
            for ia, alpha in enumerate(spec.alpha):
                codes = dominant[order, ia, im, ii]
                done = codes >= 0
                if not done.any():
                    continue
                exact = digest.fate_of(codes[done])
                for f, t0, t1 in fate_runs(tau[order][done], exact):
                    records.append({"alpha": alpha, "m": m, "I1": inertia[0], "I2": inertia[1],
                                    "I3": inertia[2], "tau_from": t0, "tau_to": t1, "fate": f})
                cls = np.array([fate_class(f) for f in exact], dtype=object)
                runs = fate_runs(tau[order][done], cls)
                key = tuple(r[0] for r in runs)
                g = groups.setdefault(key, [[], [[] for _ in range(len(runs) - 1)],
                                            [set() for _ in runs]])
                g[0].append(alpha)
                for j in range(1, len(runs)):
                    g[1][j - 1].append(_between(runs, j))
                starts = np.r_[0, np.flatnonzero(cls[1:] != cls[:-1]) + 1, len(cls)]
                for j in range(len(runs)):
                    g[2][j].update(exact[starts[j]:starts[j + 1]])
            if not groups:
                continue
            head = f"**m = {m:g}**" + (f", I = {tuple(inertia)}" if len(spec.inertia) > 1
                                       else "")
            ranked = sorted(groups.items(), key=lambda kv: (-len(kv[1][0]), min(kv[1][0])))
            if len(ranked) == 1:
                text = f"{head}, every alpha ({_fmt_range(spec.alpha)}): " + _regions_text(
                    ranked[0][0], ranked[0][1][1], ranked[0][1][2]) + "."
            else:
                parts = []
                for fates, (alphas, switches, names) in ranked[:WORDS_MAX_GROUPS]:
                    which = (f"alpha = {alphas[0]:g}" if len(alphas) == 1 else
                             f"alpha in {{{', '.join(f'{a:g}' for a in sorted(alphas))}}}")
                    parts.append(f"{which}: {_regions_text(fates, switches, names)}")
                if len(ranked) > WORDS_MAX_GROUPS:
                    rest = sum(len(v[0]) for _, v in ranked[WORDS_MAX_GROUPS:])
                    parts.append(f"{rest} more alpha rows with other sequences "
                                 f"(tables/fate_runs.csv)")
                text = f"{head}: " + ". ".join(parts) + "."
            paragraphs.append(text)
    return paragraphs, pd.DataFrame(records, columns=["alpha", "m", "I1", "I2", "I3",
                                                      "tau_from", "tau_to", "fate"])


def join_theory(df: pd.DataFrame, T: float) -> pd.DataFrame:
    """Members with the theory columns, ``predicted``/``simulated`` stability and the band.

    Adds: the columns of :func:`delaymap.theory.member_theory`; predicted ("stable" or
    "unstable"); simulated ("stable", "unstable" or "undetermined", from the label);
    in_band (|abscissa| T < BAND_E_FOLDS); agrees (predicted == simulated).
    """
    from .theory import member_theory

    return add_verdicts(df.join(member_theory(df)), T)


def add_verdicts(out: pd.DataFrame, T: float) -> pd.DataFrame:
    """Adds predicted, simulated, in_band and agrees (see :func:`join_theory`) to members with
    predicted_stable, spectral_abscissa [1/time] and label columns; returns ``out``."""
    out["predicted"] = np.where(out["predicted_stable"], "stable", "unstable")
    label = out["label"].astype(str)
    out["simulated"] = np.select(
        [label == "converging", label.isin(UNSTABLE_LABELS)], ["stable", "unstable"],
        "undetermined")
    out["in_band"] = np.abs(out["spectral_abscissa"]) * T < BAND_E_FOLDS
    out["agrees"] = out["predicted"] == out["simulated"]
    return out


AGREEMENT_COUNTS = ["members", "outside_band", "agree_outside", "band", "agree_band",
                    "undetermined", "periodic"]


def agreement_counts(joined: pd.DataFrame, keys: list[str] = ROW_KEYS) -> pd.DataFrame:
    """Per row (default (alpha, m, inertia)): integer counts that add up over chunks (index
    ``keys``, default ROW_KEYS).

    Columns :data:`AGREEMENT_COUNTS`: members, outside_band, agree_outside (agreeing members
    outside the band), band, agree_band, undetermined, periodic (labelled periodic).
    """
    frame = pd.DataFrame({
        **{k: joined[k] for k in keys},
        "members": 1,
        "outside_band": ~joined["in_band"],
        "agree_outside": ~joined["in_band"] & joined["agrees"],
        "band": joined["in_band"],
        "agree_band": joined["in_band"] & joined["agrees"],
        "undetermined": joined["simulated"] == "undetermined",
        "periodic": joined["label"].astype(str) == "periodic",
    })
    return frame.groupby(keys, sort=True)[AGREEMENT_COUNTS].sum().astype(np.int64)


def agreement_from_counts(counts: pd.DataFrame) -> pd.DataFrame:
    """The agreement table from (summed) :func:`agreement_counts`: per row and overall
    ("all"), members, outside_band, agreement_outside (fraction), band, agreement_band,
    undetermined."""
    counts = counts.sort_index().astype(np.int64)
    total = counts.sum().to_frame().T
    keys = list(counts.index.names)
    total.index = pd.MultiIndex.from_tuples([("all",) * len(keys)], names=keys)
    c = pd.concat([counts, total])
    with np.errstate(invalid="ignore", divide="ignore"):
        table = pd.DataFrame({
            "members": c["members"], "outside_band": c["outside_band"],
            "agreement_outside": np.where(c["outside_band"] > 0,
                                          c["agree_outside"] / c["outside_band"], np.nan),
            "band": c["band"],
            "agreement_band": np.where(c["band"] > 0, c["agree_band"] / c["band"], np.nan),
            "undetermined": c["undetermined"],
        }, index=c.index)
    return table


def agreement_table(joined: pd.DataFrame) -> pd.DataFrame:
    """Per (alpha, m, inertia) row and overall: counts and agreement outside and inside the band."""
    return agreement_from_counts(agreement_counts(joined))


def confusion_table(joined: pd.DataFrame) -> pd.DataFrame:
    """Predicted stability x label, outside the band and in it (columns: the four labels)."""
    from .classify import LABELS

    where = np.where(joined["in_band"], "band", "outside band")
    return pd.crosstab([pd.Series(where, name="region", index=joined.index), joined["predicted"]],
                       joined["label"].astype(str)).reindex(columns=list(LABELS), fill_value=0)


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
    from .report_data import NO_FATE, NOT_FINAL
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
    """``df`` with its float ``columns`` rounded to CSV_DIGITS significant digits."""
    from .atomic import CSV_DIGITS

    df = df.copy()
    for c in columns:
        if pd.api.types.is_float_dtype(df[c]):
            df[c] = [float(f"{v:.{CSV_DIGITS}g}") for v in df[c]]
    return df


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


class ReportInterrupted(KeyboardInterrupt):
    """A signal stopped the report; the manifest says the report is pending (message: how to
    write it)."""


def write_report(survey_dir: str | Path, *, locked: bool = False) -> Path:
    """Write DIR/report.md, DIR/tables/*.csv, DIR/members_theory.parquet and DIR/figures/*.

    Takes the store lock (unless the caller holds it: ``locked=True``), reads only verified
    chunks, marks the manifest's ``report`` "pending" while it works and "written" at the
    end. SIGINT/SIGTERM stop it with :class:`ReportInterrupted` (the report stays "pending").

    Returns:
        The report's path.

    Raises:
        DelaymapInputError: no survey there, a damaged chunk, or a locked store.
        ReportInterrupted: stopped by a signal.
    """
    from .atomic import remove_orphans
    from .lock import StoreLock
    from .outdir import TEMP_DIRS, check_out_dir, probe_writable
    from .signals import raise_on_signals

    root = Path(survey_dir)
    store = SurveyStore(root)
    manifest = store.read_manifest()
    if manifest is None:
        raise bad_value("survey_dir", str(root), "a survey directory (with manifest.json)")
    check_out_dir(root, "survey_dir")  # its own subdirectories, no links
    write = MODEL_REPORTS.get(store.manifest_spec(manifest).model)
    if write is None:
        write = _write_report
    else:  # "module:function", imported when used (those modules import this one)
        module, _, name = write.partition(":")
        write = getattr(importlib.import_module(module), name)
    with contextlib.ExitStack() as stack:
        if not locked:
            stack.enter_context(StoreLock(root, name="survey_dir"))
            probe_writable(root, "survey_dir")
            for sub in TEMP_DIRS:  # what a killed report left (this tool's names only)
                remove_orphans(root / sub)
        _set_report_state(store, "pending")
        try:
            with raise_on_signals():
                path = write(root)
        except KeyboardInterrupt:
            raise ReportInterrupted(
                f"report interrupted: {root} holds the survey, its manifest says the report "
                f"is pending; write it with: delaymap report {root} (or resume: delaymap "
                f"survey {root})") from None
        _set_report_state(store, "written")
    return path


def _set_report_state(store: SurveyStore, state: str) -> None:
    manifest = store.read_manifest()
    manifest["report"] = state
    store.write_manifest(manifest)


def _write_report(root: Path) -> Path:
    from . import figures
    from .classify import LABELS
    from .report_data import digest_survey, read_refined
    from .theory import errata_table

    spec, paths, _ = verified_chunk_paths(root)
    level_paths = verified_level_paths(root)
    if not paths:
        raise bad_value("survey_dir", str(root), "a survey with at least one finished chunk "
                        "(run or resume it first)")
    with atomic_open(root / MEMBERS_THEORY) as f:
        digest = digest_survey(spec, paths, f)
    digest.refined = read_refined(level_paths)
    agreement = agreement_from_counts(digest.counts)
    confusion = digest.confusion.reindex(columns=list(LABELS), fill_value=0).fillna(0)
    confusion = confusion.astype(np.int64)
    rows, lists = [], []
    for key in digest.row_keys():  # one row's members at a time (they are ~100 B a member)
        g = digest.row_frame(key)
        rows.append(boundary_row(key, g))
        lists.append(boundary_list(key, g))
        del g
    boundary = join_secondary_check(pd.DataFrame(rows), _secondary_check(root, spec))
    boundaries = pd.concat(lists, ignore_index=True)
    errata = errata_table()
    fates = digest.fate_table()
    words, runs = fate_words(digest)
    multi = digest.multistable()
    other_axis = (pd.concat(digest.axis_rows, ignore_index=True) if digest.axis_rows
                  else pd.DataFrame())
    limited = (pd.concat(digest.step_limited_rows, ignore_index=True)
               if digest.step_limited_rows else pd.DataFrame())
    tables = root / "tables"
    tables.mkdir(parents=True, exist_ok=True)
    for name, table, index in (("agreement", agreement, True), ("confusion", confusion, True),
                               ("boundary", boundary, False),
                               ("boundaries", boundaries, False), ("errata", errata, False),
                               ("fates", fates, True), ("fate_runs", runs, False),
                               ("other_axis", other_axis, False),
                               ("multistability", multi, False),
                               ("step_limited", limited, False)):
        atomic_csv(table, tables / f"{name}.csv", index)
    basin = None
    if len(multi):
        basin = digest.basin_frame(int(multi.loc[multi["n_fates"].idxmax(), "point"]))
    figs = figures.survey_figures(digest.figure_frame(), spec, root / "figures",
                                  bifurcation=_bifurcation_row(digest, paths),
                                  examples=[digest.member_of_label(lab) for lab in
                                            ("converging", "periodic", "divergent")],
                                  basin=basin)

    total = agreement.iloc[-1]
    ok_agree = total["agreement_outside"] >= 0.99
    ok_bound = bool(boundary["within_spacing"].all())
    lines = [
        "# delaymap survey report", "",
        f"{digest.finished} of {spec.n_members} members finished; T = {spec.T:g}, h = {spec.h:g}, "
        f"{spec.dtype} on {spec.arch}; eps = {', '.join(f'{e:g}' for e in spec.eps)}.", "",
        "## Summary", "",
        f"- Agreement with the exact linear stability outside the boundary band: "
        f"**{100 * total['agreement_outside']:.2f}%** of {int(total['outside_band'])} members "
        f"({'meets' if ok_agree else 'misses'} the 99% target).",
        f"- Boundary band (|spectral abscissa| T < {BAND_E_FOLDS:g}): {int(total['band'])} "
        f"members, agreement there {100 * np.nan_to_num(total['agreement_band']):.1f}% "
        f"(not counted above).",
        f"- Simulated critical delay within one grid spacing of the exact tau* in "
        f"{int(boundary['within_spacing'].sum())} of {len(boundary)} (alpha, m, inertia) rows"
        f"{'' if ok_bound else ' (NOT all)'}.",
        f"- {error_sample_text(SurveyStore(root).read_run().get('error_sample'), digest)}",
        f"- Step control: {digest.step_limited} members had their step shrunk below h "
        f"(column step_limited; section below).",
        f"- {horizon_text(spec, paths)}", "",
        "## What becomes of the paper's claims", "", *paper_claims_text(boundary), "",
        *_fate_section(digest, fates, words, multi, other_axis, limited),
        "## Figures", "", *[f"![{p.stem}](figures/{p.name})" for p in figs], "",
        "## Boundary: simulated critical delay against theory", "",
        markdown_table(boundary.drop(columns=["I1", "I2", "I3"]) if boundary[["I1", "I2", "I3"]]
            .nunique().max() == 1 else boundary), "",
        *secondary_text(boundary),
        *refinement_text(boundary, boundaries, digest, max(lv for lv, _ in level_paths)
                         if level_paths else 0),
        "## Agreement per (alpha, m, inertia)", "", markdown_table(agreement.reset_index()), "",
        "## Confusion matrix (predicted stability x label)", "",
        markdown_table(confusion.reset_index()),
        "", "## Errata: the paper's section 6 against its own formulas and the exact values", "",
        markdown_table(errata), "",
        "Exact values: crossings of the characteristic equation (6.10) with the derived a, "
        "confirmed by the pseudospectral abscissa; Hopf coefficients from the normal form on "
        "the invariant sphere (see docs/theory.md).", "",
    ]
    path = root / "report.md"
    atomic_write(path, "\n".join(lines))
    return path


def horizon_text(spec, paths: list[Path]) -> str:
    """The undetermined share (overall, and outside the members too slow to decide even at
    T_max: |spectral abscissa| T_max < BAND_E_FOLDS), how many members ran past T, and how
    many fates are final (one pass over the chunks' label, horizon and fate_converged
    columns; stores written before those columns count none). Per chunk, in memory that does
    not grow with the survey: counts, and the horizons as value counts (a member's horizon is
    one of T, 2 T, 4 T, ..., T_max), from which median and mean are exact."""
    import pyarrow.parquet as pq

    from .theory import spectral_abscissa
    from .theory.spectrum import clear_cache

    n = longer = final = undecided = decidable = 0
    horizons: dict[float, int] = {}
    member_cols = ["tau", "alpha", "m", "I1", "I2", "I3"]
    for path in paths:
        names = pq.read_schema(path).names
        cols = ["label", *member_cols] + [c for c in ("horizon", "fate_converged")
                                          if c in names]
        chunk = pq.read_table(path, columns=cols).to_pandas()
        n += len(chunk)
        rows = chunk.loc[chunk["label"] == "undetermined", member_cols]
        if len(rows):
            s = spectral_abscissa(*(rows[c].to_numpy() for c in member_cols))
            undecided += len(rows)
            decidable += int((np.abs(s) * spec.horizon_max >= BAND_E_FOLDS).sum())
            clear_cache()  # chunks hold disjoint delays (as in the digest)
        if "horizon" in chunk:
            hz = chunk["horizon"].to_numpy(float)
            longer += int((hz > spec.T).sum())
            for v, k in zip(*np.unique(hz, return_counts=True), strict=True):
                horizons[float(v)] = horizons.get(float(v), 0) + int(k)
        if "fate_converged" in chunk:
            final += int(chunk["fate_converged"].sum())
    span = ""
    if horizons:
        median, mean = median_and_mean(horizons)
        span = f" (median horizon {median:g}, mean {mean:.4g}; column horizon)"
    return (f"Undetermined: **{100 * undecided / max(n, 1):.2f}%** ({undecided} of {n} "
            f"members); outside the members too slow to decide even at T_max "
            f"(|spectral abscissa| T_max < {BAND_E_FOLDS:g}): **{100 * decidable / max(n, 1):.2f}"
            f"%** ({decidable}). Fates final (two successive blocks agreed, or the linear "
            f"regime decided): **{100 * final / max(n, 1):.2f}%** ({final}); the others are "
            f"shown \"(not final)\" and no boundary is drawn through them. {longer} members "
            f"ran past T = {spec.T:g} in doubling blocks until their fate was final, up to "
            f"T_max = {spec.horizon_max:g}{span}.")


def median_and_mean(counts: dict[float, int]) -> tuple[float, float]:
    """Median (as numpy's: the mean of the two middle values for an even count) and mean of
    the values ``counts`` holds with their multiplicities."""
    values = np.array(sorted(counts))
    cum = np.cumsum([counts[v] for v in values])
    total = int(cum[-1])

    def kth(k: int) -> float:  # the k-th smallest value, 0-based
        return float(values[np.searchsorted(cum, k, side="right")])

    median = kth(total // 2) if total % 2 else 0.5 * (kth(total // 2 - 1) + kth(total // 2))
    return median, float(sum(v * k for v, k in counts.items()) / total)


def _bifurcation_row(digest, paths) -> tuple | None:
    """(alpha, m, inertia, members) of the row with the most periodic members (first such
    row in sorted order), its members read from the chunks alone; None without any. A row
    of more than :data:`BIFURCATION_MAX_MEMBERS` members (many eps, psi) is read for the first
    (eps, psi) values only, so the figure's memory is bounded (a diagram has fewer pixels)."""
    import pyarrow.parquet as pq

    periodic = digest.counts.sort_index()["periodic"]
    if not (periodic > 0).any():
        return None
    alpha, m, I1, I2, I3 = periodic.idxmax()
    cols = ["member_id", "tau", "alpha", "m", "I1", "I2", "I3", "label", "last_abs_M2",
            "period"]
    if "lyapunov2" in pq.read_schema(paths[0]).names:
        cols.append("lyapunov2")
    filters = [("alpha", "==", alpha), ("m", "==", m), ("I1", "==", I1), ("I2", "==", I2),
               ("I3", "==", I3), *bifurcation_subset(digest.spec)]
    parts = [pq.read_table(p, columns=cols, filters=filters).to_pandas() for p in paths]
    rows = pd.concat(parts, ignore_index=True).sort_values("member_id", kind="stable")
    return alpha, m, (I1, I2, I3), rows.reset_index(drop=True)


def bifurcation_subset(spec) -> list[tuple]:
    """Parquet filters keeping at most BIFURCATION_MAX_MEMBERS members of a row: the first
    eps and psi values (none when the whole row fits)."""
    n_eps, n_psi = len(spec.eps), len(spec.psi)
    room = max(1, BIFURCATION_MAX_MEMBERS // len(spec.tau))
    if n_eps * n_psi <= room:
        return []
    k_psi = min(n_psi, room)
    k_eps = max(1, min(n_eps, room // k_psi))
    return [("eps", "in", list(spec.eps[:k_eps])), ("psi", "in", list(spec.psi[:k_psi]))]


def _secondary_check(root: Path, spec) -> pd.DataFrame | None:
    """The survey's continuation check of its secondary boundaries (tables/
    secondary_check.csv, written by the survey for this config), or None."""
    held = SurveyStore(root).read_run().get("secondary_check")
    path = root / "tables" / "secondary_check.csv"
    if not (isinstance(held, dict) and held.get("config_hash") == spec.hash()
            and path.is_file()):
        return None
    return pd.read_csv(path)


def _fate_section(digest, fates: pd.DataFrame, words: list[str], multi: pd.DataFrame,
                  other_axis: pd.DataFrame, limited: pd.DataFrame) -> list[str]:
    """report.md's sections on fates, other-axis equilibria, multistability, step control."""
    lines = ["## What the body does (fates)", ""]
    if not len(fates):
        return lines + ["No finished members.", ""]
    total = fates.iloc[-1]
    overall = pd.DataFrame({"fate": total.index, "members": total.to_numpy(),
                            "fraction": total.to_numpy() / max(int(total.sum()), 1)})
    lines += [
        "Where each member ends up (the classifier's `fate`; per (alpha, m, inertia) row in "
        "tables/fates.csv). Along tau, region by region (the most common fate over eps and "
        "psi at each grid point; switches at the midpoint between grid points; every row's "
        "runs in tables/fate_runs.csv):", "", *[f"{w}\n" for w in words],
        markdown_table(overall[overall["members"] > 0]), "",
        "## Members at rest on another axis, against that axis's linear theory", ""]
    table = digest.axis_table()
    if len(table):
        n_all, n_ok = int(table["members"].sum()), int(table["predicted_stable"].sum())
        lines += [
            f"{n_all} members labelled divergent settled on a steady rotation other than "
            f"+e1. The exact linear stability of that rotation (delaymap.theory.axis_theory, "
            f"same tau, alpha, m) predicts it stable for {n_ok} of them "
            f"({'all agree' if n_ok == n_all else f'{n_all - n_ok} disagree'}: a member "
            f"can only settle on a rotation that is stable).", "", markdown_table(table), "",
            f"First {min(len(other_axis), MD_MAX_ROWS)} of them (tables/other_axis.csv):", "",
            markdown_table(other_axis.head(MD_MAX_ROWS)), ""]
    else:
        lines += ["No member settled on a steady rotation other than +e1.", ""]
    lines += ["## Multistability: one parameter point, several fates", ""]
    spec = digest.spec
    if len(spec.eps) * len(spec.psi) < 2:
        lines += ["The grid has one initial condition (eps, psi) per point: multistability "
                  "cannot be seen.", ""]
    elif len(multi):
        lines += [f"{len(multi)} grid points (tau, alpha, m, inertia) whose members, started "
                  f"from different (eps, psi), reach different fates (first "
                  f"{min(len(multi), MD_MAX_ROWS)}; all in tables/multistability.csv; the "
                  f"basin figure shows the point with the most fates):", "",
                  markdown_table(multi.drop(columns="point").head(MD_MAX_ROWS)), ""]
    else:
        lines += ["At every grid point all (eps, psi) reach the same fate.", ""]
    lines += ["## Step control", ""]
    if digest.step_limited:
        lines += [f"{digest.step_limited} members had their step shrunk below h by the step "
                  f"control (h_member < h; first {min(len(limited), MD_MAX_ROWS)}, more in "
                  f"tables/step_limited.csv):", "", markdown_table(limited.head(MD_MAX_ROWS)), ""]
    else:
        lines += ["No member's step was shrunk by the step control (step_limited false "
                  "everywhere, or not stored).", ""]
    return lines
