"""The report's coexisting attractors: which attractor families each grid point's histories
reach, the share of the sphere-drawn histories in each basin, and what continuation adds.

A grid point (tau, alpha, m, inertia) holds H histories (``spec.histories_per_point``): the
(eps, psi) cone first, then the sphere-drawn ones. Every finished member has an attractor
family (``SurveyDigest.family_codes``: :func:`delaymap.basins.attractor_family`, the fate up to
the body's half-turns, so a member on the mirror image of a cycle counts in that cycle's
basin; an open fate or none is "unsettled"). With the survey's continuation stage
(:mod:`delaymap.survey_continuation`), the attractor each sweep follows at a grid delay is a
family found at that point too, from a history taken from another member's attractor.

Tables: ``attractors.csv``, one row per grid point with a finished member (:data:`COLUMNS`);
``basin_fractions.csv`` with sphere-drawn histories, one row per (point, family): histories,
fraction of the point's finished sphere-drawn histories, stderr sqrt(p (1 - p) / N)
(independent uniform draws). Memory: a few integers per (point, family) pair reached, and
the tables' own rows.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from .basins import UNSETTLED, attractor_family
from .report_fates import MD_MAX_ROWS
from .report_text import markdown_table

POINT_KEYS = ["tau", "alpha", "m", "I1", "I2", "I3"]
COLUMNS = [*POINT_KEYS, "histories", "unsettled", "n_attractors", "attractors",
           "only_continuation"]
FRACTION_COLUMNS = [*POINT_KEYS, "family", "histories", "fraction", "stderr"]


def family_pairs(digest, columns: slice) -> tuple[np.ndarray, np.ndarray]:
    """The (grid point, family) pairs reached over the history columns ``columns`` of every
    point, sparse: (keys, members), keys = point * len(digest.families) + family code,
    ascending (int64), members per pair (int64); unfinished members not counted. Memory grows
    with the members, not with points x families (a dense table of a million points and 60
    families is 480 MB)."""
    codes = digest.family_codes.reshape(-1, digest.spec.histories_per_point)[:, columns]
    ok = codes >= 0
    point = np.nonzero(ok)[0].astype(np.int64)
    keys = point * max(len(digest.families), 1) + codes[ok].astype(np.int64)
    return np.unique(keys, return_counts=True)


def continuation_families(spec, steps: pd.DataFrame | None) -> dict[int, set[str]]:
    """Per grid point (flat index over tau, alpha, m, inertia), the attractor families the
    continuation sweeps sat on there (final fates only, mirror images alike)."""
    if steps is None or not len(steps):
        return {}
    out: dict[int, set[str]] = {}
    tau = {t: k for k, t in enumerate(spec.tau)}
    alpha = {a: k for k, a in enumerate(spec.alpha)}
    m = {v: k for k, v in enumerate(spec.m)}
    inertia = {tuple(i): k for k, i in enumerate(spec.inertia)}
    for r in steps.itertuples(index=False):
        family = attractor_family(str(r.fate), bool(r.final))
        key = (tau.get(r.tau), alpha.get(r.alpha), m.get(r.m), inertia.get((r.I1, r.I2, r.I3)))
        if family == UNSETTLED or None in key:
            continue
        out.setdefault(int(np.ravel_multi_index(key, spec.point_shape)), set()).add(family)
    return out


def _reached(digest):
    """((keys, members) of the (point, family) pairs reached over all histories, the same over
    the sphere-drawn ones (:func:`family_pairs`), the points with a finished member (ascending
    flat indices), those points' frame of :data:`POINT_KEYS`)."""
    spec = digest.spec
    keys, total = family_pairs(digest, slice(None))
    s_keys, s_count = family_pairs(digest, slice(spec.cone_histories, None))
    points = np.unique(keys // max(len(digest.families), 1))  # points with a finished member
    idx = np.unravel_index(points, spec.point_shape)
    inertia = np.asarray(spec.inertia, dtype=float)[idx[3]]
    frame = pd.DataFrame({"tau": np.asarray(spec.tau)[idx[0]],
                          "alpha": np.asarray(spec.alpha)[idx[1]],
                          "m": np.asarray(spec.m)[idx[2]],
                          "I1": inertia[:, 0], "I2": inertia[:, 1], "I3": inertia[:, 2]})
    return (keys, total), (s_keys, s_count), points, frame


def attractor_table(digest, steps: pd.DataFrame | None = None) -> pd.DataFrame:
    """``attractors.csv`` (see the module docstring): one row per grid point with a finished
    member. ``steps``: the continuation stage's steps table, or None."""
    names = np.asarray(digest.families, dtype=object)
    n_f = max(len(names), 1)
    (keys, total), (s_keys, s_count), points, frame = _reached(digest)
    sphere = np.zeros_like(total)
    sphere[np.searchsorted(keys, s_keys)] = s_count  # every sphere pair is a pair of all
    point, family = np.divmod(keys, n_f)
    row = np.searchsorted(points, point)
    finished = np.bincount(row, weights=total, minlength=len(points)).astype(np.int64)
    unsettled = names[family] == UNSETTLED
    found = continuation_families(digest.spec, steps)
    # per point: families by sphere basin, then by all members, largest first (ties: code)
    order = np.lexsort((family, -total, -sphere, point))
    seen: list[list[str]] = [[] for _ in points]
    for j in order[~unsettled[order]]:
        seen[row[j]].append(str(names[family[j]]))
    lists, extra, n_att = [], [], np.zeros(len(points), dtype=np.int64)
    for k, p in enumerate(points):
        more = sorted(found.get(int(p), set()) - set(seen[k]))
        lists.append("; ".join(seen[k] + more))
        extra.append("; ".join(more))
        n_att[k] = len(seen[k]) + len(more)
    attractors = frame.assign(
        histories=finished,
        unsettled=np.bincount(row[unsettled], weights=total[unsettled],
                              minlength=len(points)).astype(np.int64),
        n_attractors=n_att, attractors=lists, only_continuation=extra)
    return attractors[COLUMNS]


def basin_fraction_table(digest) -> pd.DataFrame:
    """``basin_fractions.csv`` (see the module docstring): one row per (point, family) reached
    by a sphere-drawn history; empty without sphere-drawn histories. It needs no continuation
    (the report draws its figure while the continuation stage runs)."""
    if not digest.spec.sphere_histories:
        return pd.DataFrame(columns=FRACTION_COLUMNS)
    names = np.asarray(digest.families, dtype=object)
    n_f = max(len(names), 1)
    _, (s_keys, s_count), points, frame = _reached(digest)
    pi = np.searchsorted(points, s_keys // n_f)
    n_sphere = np.bincount(pi, weights=s_count, minlength=len(points))
    p = s_count / n_sphere[pi]
    fractions = frame.iloc[pi].reset_index(drop=True).assign(
        family=names[s_keys % n_f], histories=s_count, fraction=p,
        stderr=np.sqrt(p * (1 - p) / n_sphere[pi]))
    return fractions[FRACTION_COLUMNS]


def hysteresis_rows(steps: pd.DataFrame) -> pd.DataFrame:
    """Per continuation row: the delays where the up and down sweeps both sit on an attractor
    (final fates) of different families, their number and the range (columns alpha, m, I1,
    I2, I3, row, delays, tau_from, tau_to); empty without both sweeps."""
    cols = ["row", "alpha", "m", "I1", "I2", "I3", "delays", "tau_from", "tau_to"]
    if steps is None or set(steps["direction"]) != {"up", "down"}:
        return pd.DataFrame(columns=cols)
    fam = [attractor_family(str(f), bool(c)) for f, c in zip(steps["fate"], steps["final"],
                                                             strict=True)]
    s = steps.assign(af=fam)
    up = s[s["direction"] == "up"].set_index(["row", "tau"])
    down = s[s["direction"] == "down"].set_index(["row", "tau"])
    both = up[["alpha", "m", "I1", "I2", "I3", "af"]].join(
        down[["af"]].rename(columns={"af": "af_down"}), how="inner")
    diff = both[(both["af"] != both["af_down"]) & (both["af"] != UNSETTLED)
                & (both["af_down"] != UNSETTLED)].reset_index()
    rows = [{"row": r, **g.iloc[0][["alpha", "m", "I1", "I2", "I3"]].to_dict(),
             "delays": int(len(g)), "tau_from": float(g["tau"].min()),
             "tau_to": float(g["tau"].max())} for r, g in diff.groupby("row")]
    return pd.DataFrame(rows, columns=cols)


def attractor_lines(digest, attractors: pd.DataFrame, fractions: pd.DataFrame,
                    continuation, figures: list[str]) -> list[str]:
    """report.md's section "Coexisting attractors" (``continuation``: the verified
    :class:`~delaymap.continuation.ContinuationResult` or None; ``figures``: its figure
    files under figures/)."""
    spec = digest.spec
    lines = ["## Coexisting attractors", ""]
    sphere = (f" and {spec.sphere_histories} constant histories drawn uniformly on the sphere "
              f"(seed {spec.history_seed})" if spec.sphere_histories else "")
    cont = (f"; the continuation sweeps ({spec.continuation}) add the attractor they follow "
            f"at each delay they visit (a history taken from the attractor reached at the "
            f"previous delay)" if continuation is not None else "")
    lines += [
        f"Every grid point starts {spec.cone_histories} "
        f"{'history' if spec.cone_histories == 1 else 'histories'} from the (eps, psi) cone"
        f"{sphere}{cont}. Attractors are counted up to the body's half-turns: a cycle and "
        f"its mirror image are one family, and a member that lands on the mirror image is "
        f"counted in that family's basin. Histories with an open fate are unsettled, not an "
        f"attractor. Per point in tables/attractors.csv"
        + (", basin fractions in tables/basin_fractions.csv." if spec.sphere_histories
           else "."), ""]
    if not len(attractors):
        return lines + ["No finished members.", ""]
    hist = attractors["n_attractors"].value_counts().sort_index()
    lines += [markdown_table(pd.DataFrame({"attractor families": hist.index,
                                           "grid points": hist.to_numpy()})), ""]
    multi = attractors[attractors["n_attractors"] > 1]
    if len(multi):
        combos = multi["attractors"].map(lambda a: "; ".join(sorted(a.split("; "))))
        combos = combos.value_counts().head(MD_MAX_ROWS)
        lines += [f"{len(multi)} of {len(attractors)} grid points hold more than one attractor "
                  f"family. The combinations (names in alphabetical order), most common "
                  f"first:", "",
                  markdown_table(pd.DataFrame({"attractors": combos.index,
                                               "grid points": combos.to_numpy()})), ""]
        if len(fractions):
            top = multi.sort_values(["n_attractors", "tau"], ascending=[False, True],
                                    kind="stable").head(min(5, len(multi)))
            sel = fractions.merge(top[POINT_KEYS], on=POINT_KEYS)
            lines += ["Basin fractions (share of the sphere-drawn histories, with standard "
                      "error) at the points with the most families:", "",
                      markdown_table(sel), ""]
    else:
        lines += ["At every grid point all histories reach one attractor family.", ""]
    if continuation is not None:
        lines += _continuation_lines(continuation)
    lines += [f"![{f.rsplit('.', 1)[0]}](figures/{f})" for f in figures]
    return lines + [""]


def _continuation_lines(continuation) -> list[str]:
    """The continuation part: the primary cycle's loss in words, the hysteresis rows."""
    primary, steps = continuation.primary, continuation.steps
    lines = ["### The primary cycle's loss of stability (continuation, up sweep)", ""]
    lost = primary[np.isfinite(primary["tau_loss"].to_numpy(dtype=float))]
    for r in lost.head(MD_MAX_ROWS).itertuples(index=False):
        how = (" (the half-period map's Floquet multiplier)"
               if getattr(r, "kind_from", "") == "Floquet" else "")
        lines.append(f"- alpha = {r.alpha:g}, m = {r.m:g}: lost at tau = {r.tau_loss:.4g} "
                     f"(between {r.tau_loss_lo:.4g} and {r.tau_loss_hi:.4g}), {r.kind}{how}, "
                     f"replaced by {r.replaced_by}; lambda2 before {r.lambda2_before:.3g}.")
    other = primary["kind"].value_counts()
    kinds = ", ".join(f"{k}: {n}" for k, n in other.items())
    lines += ["", f"Rows by kind ({len(primary)} rows; all in continuation/primary_cycle.csv): "
              f"{kinds}. A pitchfork is a Floquet multiplier through +1 that breaks the cycle's "
              f"half-period symmetry (an asymmetric cycle takes over); a fold or a jump "
              f"leaves for a distant attractor.", ""]
    hyst = hysteresis_rows(steps)
    if len(hyst):
        lines += [f"Hysteresis: in {len(hyst)} rows the up and down sweeps sit on different "
                  f"attractors at the same delay (coexistence found by continuation):", "",
                  markdown_table(hyst.drop(columns="row").head(MD_MAX_ROWS)), ""]
    elif set(steps["direction"]) == {"up", "down"}:
        lines += ["The up and down sweeps agree at every delay (no hysteresis seen).", ""]
    return lines
