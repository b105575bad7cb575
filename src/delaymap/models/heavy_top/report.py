"""The report of a heavy-top survey: every member against the exact linear theory of the
sleeping top (:mod:`.theory`), and what the top does past its first loss of stability.

:func:`write_report` is what :func:`delaymap.report.write_report` runs for a store whose spec
has ``model = "heavy_top"``. It reads the verified chunks, joins each member with the theory
(stable: tau inside a stability interval of route 1, the characteristic equation; the band
from the spectral abscissa of route 2, the collocated generator), names the fates
(:mod:`.fates`) and writes ``DIR/report.md``, ``DIR/tables/{agreement,boundary,fates,
fate_runs}.csv`` and two maps. Rows are (alpha, I1, I2, I3, c, m); agreement and the band
(|spectral abscissa| T < BAND_E_FOLDS) as for the other models.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from ...atomic import atomic_csv, atomic_write
from ...errors import bad_value
from ...figures_base import plt, save_figure
from ...point_fates import multistability_lines, multistability_table
from ...report_agreement import BAND_E_FOLDS, add_verdicts, agreement_counts, agreement_from_counts
from ...report_fates import fate_runs as runs_along_tau
from ...report_members import read_joined, read_refined_joined, with_refined
from ...report_text import error_sample_text, markdown_table, step_control_text
from ...row_boundaries import boundary_row, refinement_line
from ...store import SurveyStore, verified_chunk_paths, verified_level_paths
from . import theory
from .fates import MEANINGS, top_fates

ROW_KEYS = ["alpha", "I1", "I2", "I3", "c", "m"]
READ_COLUMNS = ["member_id", "tau", *ROW_KEYS, "eps", "psi", "label", "growth_rate", "fate",
                "fate_converged", "status", "last_min_G3", "last_max_G3", "step_limited",
                "h_member"]
# One colour per verdict and per fate, the same in every figure.
VERDICT_COLOURS = {"stable": "#3b7dd8", "unstable": "#d8543b", "undetermined": "#bbbbbb"}
FATE_COLOURS = {"sleeping": "#3b7dd8", "hanging spin": "#1f4e9c", "steady spin": "#5fa0e8",
                "precessing": "#2ca02c", "nutating": "#98df8a", "tumbling": "#ff7f0e",
                "fallen over to hanging": "#8c2d04", "turned over": "#9467bd"}


def row_switches(key: tuple, tau_max: float) -> list[tuple[float, int]]:
    """The exact stability switches of row ``key`` (ROW_KEYS order) in (0, tau_max]."""
    alpha, i1, i2, i3, c, m = key
    out = []
    for lo, hi in theory.stability_intervals(alpha, (i1, i2, i3), m, c, tau_max):
        if 0 < lo <= tau_max:
            out.append((lo, -1))
        if hi < tau_max:
            out.append((hi, +1))
    return sorted(out)


def join_theory(df: pd.DataFrame, T: float) -> pd.DataFrame:
    """Members with spectral_abscissa [1/time] (route 2), predicted_stable (route 1) and the
    verdicts of :func:`delaymap.report.add_verdicts`."""
    out = df.copy()
    stable = np.zeros(len(out), dtype=bool)
    for key, g in out.groupby(ROW_KEYS, sort=False):
        alpha, i1, i2, i3, c, m = key
        tau_max = float(g["tau"].max()) * 1.01 + 1e-9
        for lo, hi in theory.stability_intervals(alpha, (i1, i2, i3), m, c, tau_max):
            idx = g.index[(g["tau"] >= lo) & (g["tau"] < hi)]
            stable[out.index.get_indexer(idx)] = True
    out["predicted_stable"] = stable
    out["spectral_abscissa"] = [
        theory.spectral_abscissa(r.tau, r.alpha, (r.I1, r.I2, r.I3), r.m, r.c)
        for r in out.itertuples()]
    return add_verdicts(out, T)


def write_report(root: Path) -> Path:
    """Write the report of the heavy-top survey in ``root`` (see the module); returns the path
    of report.md."""
    spec, paths, _ = verified_chunk_paths(root)
    if not paths:
        raise bad_value("survey_dir", str(root), "a survey with at least one finished chunk "
                        "(run or resume it first)")
    def join(chunk: pd.DataFrame) -> pd.DataFrame:
        out = join_theory(chunk, spec.T)
        out["top_fate"] = top_fates(out)
        return out

    joined = read_joined(paths, READ_COLUMNS, join)
    refined = read_refined_joined(verified_level_paths(root), READ_COLUMNS, join)
    agreement = agreement_from_counts(agreement_counts(joined, ROW_KEYS))
    boundary = pd.DataFrame([
        {**dict(zip(ROW_KEYS, key, strict=True)),
         **boundary_row(g, row_switches(key, float(g["tau"].max())))}
        for key, g in with_refined(joined, refined).groupby(ROW_KEYS, sort=True)])
    fates = joined.groupby(ROW_KEYS)["top_fate"].value_counts().unstack(fill_value=0)
    runs = []
    for key, g in joined.groupby(ROW_KEYS, sort=True):
        per_tau = g.groupby("tau")["top_fate"].agg(lambda f: f.value_counts().index[0])
        for fate, t0, t1 in runs_along_tau(per_tau.index.to_numpy(), per_tau.to_numpy()):
            runs.append({**dict(zip(ROW_KEYS, key, strict=True)), "fate": fate,
                         "tau_from": t0, "tau_to": t1})
    runs = pd.DataFrame(runs)
    multi = multistability_table(joined, ROW_KEYS, fate="top_fate")
    tables = root / "tables"
    tables.mkdir(parents=True, exist_ok=True)
    for name, table, index in (("agreement", agreement, True), ("boundary", boundary, False),
                               ("fates", fates, True), ("fate_runs", runs, False),
                               ("multistability", multi, False)):
        atomic_csv(table, tables / f"{name}.csv", index)
    figs = survey_figures(joined, boundary, root / "figures")
    total = agreement.iloc[-1]
    counts = joined["top_fate"].value_counts()
    first_ok = boundary["first_error"].abs() <= boundary["spacing"]
    limited = joined["step_limited"].to_numpy(dtype=bool)
    lines = [
        "# delaymap survey report: the heavy top with delayed dissipation", "",
        f"{len(joined)} of {spec.n_members} members finished; T = {spec.T:g}, h = {spec.h:g}, "
        f"{spec.dtype} on {spec.arch}; the history is the spinning top tilted by "
        f"eps = {', '.join(f'{e:g}' for e in spec.eps)} rad, constant on [-tau, 0].", "",
        "M' = M x (Omega + eta1) + Gamma x (c e3 + eta2), Gamma' = Gamma x (Omega + eta1), "
        "eta1 = alpha (M~ x Omega~ + c Gamma~ x e3), eta2 = alpha Gamma~ x Omega~ "
        "(the seed's delayed dissipation (5.13) on se(3)*; c = M g l, the centre of mass on "
        "the figure axis e3). The equilibrium: the top spinning about its vertical figure "
        "axis, standing up (c > 0, the sleeping top) or hanging straight down (c < 0). "
        "Theory: its linear stability by the characteristic equation and by Chebyshev "
        "collocation of the generator (README, the heavy top).", "",
        "## Summary", "",
        f"- Agreement with the exact linear stability outside the boundary band: "
        f"**{100 * total['agreement_outside']:.2f}%** of {int(total['outside_band'])} members "
        f"({'meets' if total['agreement_outside'] >= 0.99 else 'misses'} the 99% target).",
        f"- Boundary band (|spectral abscissa| T < {BAND_E_FOLDS:g}): {int(total['band'])} "
        f"members (not counted above).",
        f"- First loss of stability within one grid spacing of the exact tau* in "
        f"{int(first_ok.sum())} of {len(boundary)} rows (alpha, inertia, c, m); every exact "
        f"switch matched within one spacing in {int(boundary['within_spacing'].sum())} rows.",
        refinement_line(boundary, 0 if refined is None else len(refined), len(joined),
                        0 if refined is None else int(refined["level"].max())),
        f"- Past the first loss of stability: {_past_text(joined, boundary)}.",
        step_control_text(int(limited.sum()), float(joined.loc[limited, "h_member"].min())
                          if limited.any() else np.inf, spec.h,
                          "its fastest linear rate: the spin m / I_min and pendulum "
                          "sqrt(|c| / I_min) time scales and the norms of its Jacobians"),
        f"- {_error_text(root, joined)}", "",
        "## Figures", "", *[f"![{p.stem}](figures/{p.name})" for p in figs], "",
        "## Fates", "",
        markdown_table(pd.DataFrame({"fate": counts.index, "members": counts.to_numpy(),
                                     "meaning": [MEANINGS.get(f, f) for f in counts.index]})),
        "",
        *multistability_lines(multi, len(spec.eps) * len(spec.psi)),
        "## Boundaries: simulated stability switches against theory", "",
        markdown_table(boundary), "",
        "## Agreement per row", "", markdown_table(agreement.reset_index()), "",
    ]
    path = root / "report.md"
    atomic_write(path, "\n".join(lines))
    return path


# Fates on which the state at T depends sensitively on every rounding (no regular attractor).
IRREGULAR = ("aperiodic", "chaotic", "quasi-periodic", "not settled", "tumbling")


def _error_text(root: Path, joined: pd.DataFrame) -> str:
    """The error-sample line, in the top's words, with the largest estimate over the members at
    rest or on a cycle apart (on irregular motion the estimate measures sensitivity)."""
    summary = SurveyStore(root).read_run().get("error_sample")
    text = error_sample_text(summary, state="the state (M, Gamma) at T",
                             invariant="|Gamma| = 1 is conserved")
    path = root / "tables" / "error_sample.csv"
    if not summary or not path.exists():
        return text
    sample = pd.read_csv(path).merge(joined[["member_id", "top_fate"]], left_on="member",
                                     right_on="member_id")
    regular = sample[~sample["top_fate"].isin(IRREGULAR)]["error_estimate"]
    if regular.notna().any():
        text += (f" Over the {int(regular.notna().sum())} sampled members at rest or on a "
                 f"precession or nutation the largest estimate is {regular.max():.3g}; the "
                 f"larger ones are on members that tumble or move without repeating, where the "
                 f"state at T depends sensitively on every rounding, so there the estimate "
                 f"measures that sensitivity, not the error.")
    return text


def _past_text(joined: pd.DataFrame, boundary: pd.DataFrame) -> str:
    """The fates of the members at the first grid delay beyond each row's tau*, in words."""
    picks = []
    for row in boundary.itertuples():
        g = joined[(joined[ROW_KEYS] == [getattr(row, k) for k in ROW_KEYS]).all(axis=1)]
        beyond = g[g["tau"] > row.tau_first_exact]
        if np.isfinite(row.tau_first_exact) and len(beyond):
            picks.append(beyond[beyond["tau"] == beyond["tau"].min()])
    if not picks:
        return "no member lies beyond a first loss of stability"
    fates = pd.concat(picks)["top_fate"].value_counts()
    return "of the members at the first grid delay beyond tau*, " + "; ".join(
        f"{n} {MEANINGS.get(f, f)}" for f, n in fates.items())


def survey_figures(joined: pd.DataFrame, boundary: pd.DataFrame, out_dir: Path) -> list[Path]:
    """The stability map (simulated verdict per member, exact switches as ticks) and the fate
    map, one line per row along tau; returns the PNG paths."""
    out_dir.mkdir(parents=True, exist_ok=True)
    keys = sorted(joined.groupby(ROW_KEYS).groups)
    labels = [f"a={a:g} I=({i1:g},{i2:g},{i3:g}) c={c:g} m={m:g}"
              for a, i1, i2, i3, c, m in keys]
    paths = []
    for name, column, colours, title in (
            ("stability_map", "simulated", VERDICT_COLOURS,
             "Simulated stability (dots) and exact switches (black ticks)"),
            ("fate_map", "top_fate", FATE_COLOURS, "Fates along tau")):
        fig, ax = plt.subplots(figsize=(10, 0.45 * len(keys) + 2.4))
        for j, key in enumerate(keys):
            g = joined[(joined[ROW_KEYS] == list(key)).all(axis=1)]
            for value, part in g.groupby(column):
                ax.scatter(part["tau"], np.full(len(part), j), s=14, marker="s",
                           color=colours.get(value, "#000000"), label=value)
            for x, _ in row_switches(key, float(g["tau"].max())):
                ax.plot([x, x], [j - 0.4, j + 0.4], color="black", lw=1.5)
        handles, names = ax.get_legend_handles_labels()
        unique = dict(zip(names, handles, strict=True))
        ax.legend(unique.values(), unique.keys(), loc="upper center", fontsize=7,
                  bbox_to_anchor=(0.5, -0.12), ncol=4)
        fig.subplots_adjust(left=0.3, bottom=0.28, right=0.97)
        ax.set_yticks(range(len(keys)), labels, fontsize=7)
        ax.set_xlabel("delay tau [time]")
        ax.set_title(title)
        path = out_dir / f"{name}.png"
        save_figure(fig, path)  # (closes the figure)
        paths.append(path)
    return paths
