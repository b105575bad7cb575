"""Figures of a Landau-Lifshitz survey: tau x lambda maps, exact boundaries drawn over.

Every panel is one (|B|, branch) of the survey, or (eps, branch) when it has one |B| and
several initial tilts (gamma and m: the first of each); members are coloured by label
(stability map), fate (fate map) or the time their solution ends (singular map), and the exact
stability intervals of :func:`delaymap.models.landau_lifshitz.theory.stability_intervals` are drawn
over them on a fine lambda grid: solid where stability is lost, dashed where it is regained.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from ...figures_base import (  # figures_base selects the Agg backend
    LABEL_COLOURS,
    fate_colours,
    fate_legend,
    plt,
    save_figure,
)
from . import theory as ll

# Points of the exact boundary curves along lambda.
CURVE_POINTS = 200
BRANCH_NAME = {1.0: "M parallel to B", -1.0: "M antiparallel to B"}


def exact_switches(gamma: float, lam: np.ndarray, B: float, m: float, branch: float,
                   tau_max: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact delays where stability is lost and regained, per lambda (shape (len(lam), J),
    NaN-padded) [time], up to ``tau_max``."""
    lost, gained = [], []
    for x in lam:
        iv = ll.stability_intervals(gamma, x, B, m, branch, tau_max)
        lost.append([hi for _, hi in iv if hi <= tau_max])
        gained.append([lo for lo, _ in iv if 0 < lo <= tau_max])

    def pad(rows):
        width = max([len(r) for r in rows] + [1])
        return np.array([r + [np.nan] * (width - len(r)) for r in rows], dtype=float)

    return pad(lost), pad(gained)


def _panels(members: pd.DataFrame):
    """The members drawn, the panel column's name and values (|B| when the survey has several,
    else the initial tilt eps), the branches (panel rows), and the gamma, m drawn at (the first
    of each); with several |B| only the first eps is drawn."""
    gamma = float(np.sort(members["gamma"].unique())[0])
    m = float(np.sort(members["m"].unique())[0])
    sel = members[(members["gamma"] == gamma) & (members["m"] == m)]
    column = "B" if sel["B"].nunique() > 1 or sel["eps"].nunique() == 1 else "eps"
    if column == "B":
        sel = sel[sel["eps"] == sel["eps"].min()]
    values = np.sort(sel[column].unique())
    branches = np.sort(sel["branch"].unique())[::-1]
    return sel, column, values, branches, gamma, m


def _panel_title(column: str, value: float, branch: float) -> str:
    """'|B| = 1, M parallel to B' or 'eps = 0.5 rad, M parallel to B'."""
    what = f"|B| = {value:g}" if column == "B" else f"initial tilt eps = {value:g} rad"
    return f"{what}, {BRANCH_NAME[float(branch)]}"


def plot_ll_maps(members: pd.DataFrame, path: Path, column: str = "label",
                 equation: str = "Landau-Lifshitz with delay (2.4)") -> None:
    """tau x lambda maps, one panel per (|B|, branch), coloured by ``column`` ("label" or
    "fate": coloured by fate group, as in :func:`delaymap.figures.plot_fate_maps`), exact
    boundaries drawn over."""
    sel, column_p, values, branches, gamma, m = _panels(members)
    B_of = {v: (v if column_p == "B" else float(sel["B"].iloc[0])) for v in values}
    colours = LABEL_COLOURS if column == "label" else fate_colours(set(sel[column]))
    fig, axes = plt.subplots(len(branches), len(values), figsize=(4.2 * len(values),
                             3.3 * len(branches) + 0.9), squeeze=False, sharey=True)
    lams = np.sort(sel["lambda"].unique())
    lo, hi = lams.min(), lams.max()
    pad = 0.5 * (hi - lo) / max(len(lams) - 1, 1) if len(lams) > 1 else 0.05 * abs(lo)
    fine = np.linspace(lo - pad, hi + pad, CURVE_POINTS)
    fine = fine[fine != 0]
    for r, branch in enumerate(branches):
        for c, value in enumerate(values):
            ax = axes[r, c]
            g = sel[(sel[column_p] == value) & (sel["branch"] == branch)]
            ax.scatter(g["tau"], g["lambda"], c=g[column].astype(str).map(colours).tolist(),
                       marker="s", s=10, linewidths=0)
            tau_max = float(g["tau"].max())
            lost, gained = exact_switches(gamma, fine, B_of[value], m, branch, tau_max)
            for curves, ls in ((lost, "-"), (gained, "--")):
                for j in range(curves.shape[1]):
                    ax.plot(curves[:, j], fine, color="k", ls=ls, lw=1.0)
            ax.set_xlim(g["tau"].min() - 0.02, tau_max + 0.02)
            ax.set_ylim(fine[0], fine[-1])
            ax.set_title(_panel_title(column_p, value, branch), fontsize=9)
            ax.set_xlabel("tau")
        axes[r, 0].set_ylabel("lambda")
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    if column == "label":
        shown = set(sel[column].astype(str))
        handles = [Patch(color=colours[k], label=k) for k in colours if k in shown]
    else:  # the fate groups, in their fixed order (as the rigid body's fate maps)
        handles = fate_legend(set(sel[column]))
    handles += [Line2D([], [], color="k", ls="-", label="exact: stability lost"),
                Line2D([], [], color="k", ls="--", label="exact: stability regained")]
    fig.legend(handles=handles, loc="lower center", ncol=4, fontsize=8)
    what = "Stability" if column == "label" else "Fates"
    fig.suptitle(f"{what} of the equilibria of {equation}, gamma = "
                 f"{gamma:g}, |M| = {m:g}")
    rows_legend = int(np.ceil(len(handles) / 4))
    fig.tight_layout(rect=(0, 0.03 + 0.035 * rows_legend, 1, 1))
    save_figure(fig, path, pdf=column == "label")


def plot_singular_map(members: pd.DataFrame, path: Path) -> bool:
    """tau x lambda maps per (|B|, branch) of the time the solution ends, t_singular [time]
    (log colour scale), for the members whose run ended singular (others light grey); the
    exact stability switches drawn over. Returns False (nothing drawn) when no member
    ended singular."""
    sel, column_p, values, branches, gamma, m = _panels(members)
    t_s = sel["t_singular"].to_numpy(dtype=float)
    if not np.isfinite(t_s).any():
        return False
    from matplotlib.colors import LogNorm

    norm = LogNorm(vmin=np.nanmin(t_s), vmax=np.nanmax(t_s))
    fig, axes = plt.subplots(len(branches), len(values), figsize=(4.2 * len(values),
                             3.3 * len(branches) + 0.6), squeeze=False, sharey=True)
    lams = np.sort(sel["lambda"].unique())
    fine = np.linspace(lams.min(), lams.max(), CURVE_POINTS)
    fine = fine[fine != 0]
    mappable = None
    for r, branch in enumerate(branches):
        for c, value in enumerate(values):
            ax = axes[r, c]
            g = sel[(sel[column_p] == value) & (sel["branch"] == branch)]
            B = value if column_p == "B" else float(g["B"].iloc[0])
            ends = np.isfinite(g["t_singular"].to_numpy(dtype=float))
            ax.scatter(g["tau"][~ends], g["lambda"][~ends], color="#dddddd", marker="s", s=10,
                       linewidths=0)
            mappable = ax.scatter(g["tau"][ends], g["lambda"][ends], c=g["t_singular"][ends],
                                  norm=norm, cmap="viridis", marker="s", s=10, linewidths=0)
            lost, gained = exact_switches(gamma, fine, B, m, branch, float(g["tau"].max()))
            for curves, ls in ((lost, "-"), (gained, "--")):
                for j in range(curves.shape[1]):
                    ax.plot(curves[:, j], fine, color="k", ls=ls, lw=1.0)
            ax.set_title(_panel_title(column_p, value, branch), fontsize=9)
            ax.set_xlabel("tau")
        axes[r, 0].set_ylabel("lambda")
    fig.subplots_adjust(hspace=0.4)
    fig.colorbar(mappable, ax=axes, label="t_singular: the time the solution of (2.4) ends")
    fig.suptitle(f"Where and when the solution of (2.4) ends (cos theta = 0), gamma = "
                 f"{gamma:g}, |M| = {m:g}; grey: it does not within its horizon; exact "
                 f"stability lost (solid), regained (dashed)", fontsize=10)
    save_figure(fig, path)
    return True


def ll_survey_figures(members: pd.DataFrame, out: Path) -> list[Path]:
    """The stability map, the fate map and (when some member's solution ends) the t_singular
    map of a Landau-Lifshitz survey; returns the PNG paths."""
    out = Path(out)
    paths = [out / "stability_map.png", out / "fate_map.png"]
    plot_ll_maps(members, paths[0], "label")
    plot_ll_maps(members, paths[1], "fate")
    if "t_singular" in members and plot_singular_map(members, out / "singular_map.png"):
        paths.append(out / "singular_map.png")
    return paths
