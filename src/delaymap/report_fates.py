"""The report's fates in words: what the body settles on, region by region along tau.

Owns the grouping of fates into classes (:func:`fate_class`), their phrases, the runs of equal
fates along a row (:func:`fate_runs`), the paragraphs per (m, inertia) (:func:`fate_words`) and
report.md's sections on fates, other-axis equilibria, multistability and step control
(:func:`fate_section`).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from .report_text import markdown_table

# Rows of a list table shown in report.md (the CSV under tables/ has all that were kept).
MD_MAX_ROWS = 20
# Distinct fate sequences (alpha groups) described per m, and regions per sequence.
WORDS_MAX_GROUPS = 3
WORDS_MAX_REGIONS = 6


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
    dominant = digest.dominant_fates().reshape(spec.point_shape)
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


def fate_section(digest, fates: pd.DataFrame, words: list[str], multi: pd.DataFrame,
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
    if spec.cone_histories < 2:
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

