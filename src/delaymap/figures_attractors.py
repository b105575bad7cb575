"""The coexisting-attractor maps of a survey report over the (tau, alpha) plane, one panel per m.

:func:`multistability_map`: how many attractor families each grid point's histories reach
(:func:`delaymap.report_attractors.attractor_tables`, column n_attractors), a discrete colour
per count. :func:`basin_fraction_maps`: for the most common attractor families (rows of
panels), the fraction of the sphere-drawn histories reaching each, from 0 to 1. One figure
per inertia triple; the delay on the x axis [time], alpha on the y axis.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from .basins import UNSETTLED
from .figures_base import plt, save_figure

# Most attractor families drawn in the basin-fraction maps (rows of panels).
MAX_FAMILIES = 3
COUNT_COLOURS = ("#ffffff", "#c6dbef", "#fdae61", "#d7191c", "#7b3294", "#222222")


def _grid(frame: pd.DataFrame, column: str, taus, alphas) -> np.ndarray:
    """``column`` of ``frame`` on the (alpha, tau) grid, NaN where absent, shape
    (len(alphas), len(taus))."""
    table = frame.pivot_table(index="alpha", columns="tau", values=column, aggfunc="first")
    return table.reindex(index=alphas, columns=taus).to_numpy(dtype=float)


def _extent(taus, alphas) -> list[float]:
    dt = (taus[-1] - taus[0]) / max(len(taus) - 1, 1) / 2 or 0.5
    da = (alphas[-1] - alphas[0]) / max(len(alphas) - 1, 1) / 2 or 0.5
    return [taus[0] - dt, taus[-1] + dt, alphas[0] - da, alphas[-1] + da]


def multistability_map(attractors: pd.DataFrame, inertia, path: str | Path) -> None:
    """Attractor families per grid point (tau, alpha), one panel per m, for ``inertia``."""
    from matplotlib.colors import BoundaryNorm, ListedColormap

    sel = attractors[(attractors["I1"] == inertia[0]) & (attractors["I2"] == inertia[1])
                     & (attractors["I3"] == inertia[2])]
    ms = np.sort(sel["m"].unique())
    taus, alphas = np.sort(sel["tau"].unique()), np.sort(sel["alpha"].unique())
    top = int(max(1, sel["n_attractors"].max()))
    cmap = ListedColormap(COUNT_COLOURS[:min(top, len(COUNT_COLOURS) - 1) + 1])
    norm = BoundaryNorm(np.arange(-0.5, cmap.N + 0.5), cmap.N)
    fig, axes = plt.subplots(1, len(ms), figsize=(3.4 * len(ms) + 1.2, 3.2), squeeze=False,
                             sharey=True, layout="constrained")
    im = None
    for ax, m in zip(axes[0], ms, strict=True):
        grid = _grid(sel[sel["m"] == m], "n_attractors", taus, alphas)
        im = ax.imshow(np.minimum(grid, cmap.N - 1), origin="lower", aspect="auto",
                       extent=_extent(taus, alphas), cmap=cmap, norm=norm,
                       interpolation="nearest")
        ax.set_title(f"m = {m:g}", fontsize=9)
        ax.set_xlabel("tau")
    axes[0, 0].set_ylabel("alpha")
    bar = fig.colorbar(im, ax=axes[0].tolist(), ticks=range(cmap.N))
    bar.set_label("attractor families")
    fig.suptitle(f"Coexisting attractor families, I = ({inertia[0]:g}, {inertia[1]:g}, "
                 f"{inertia[2]:g})", fontsize=10)
    save_figure(fig, path)


def basin_fraction_maps(fractions: pd.DataFrame, inertia, path: str | Path) -> list[str]:
    """Fraction of the sphere-drawn histories reaching each of the :data:`MAX_FAMILIES` most
    common families (rows) per grid point (tau, alpha), one column per m; returns the
    families drawn."""
    sel = fractions[(fractions["I1"] == inertia[0]) & (fractions["I2"] == inertia[1])
                    & (fractions["I3"] == inertia[2])]
    ranked = (sel[sel["family"] != UNSETTLED].groupby("family")["histories"].sum()
              .sort_values(ascending=False, kind="stable").index[:MAX_FAMILIES].tolist())
    if not ranked:
        return []
    ms = np.sort(sel["m"].unique())
    taus, alphas = np.sort(sel["tau"].unique()), np.sort(sel["alpha"].unique())
    fig, axes = plt.subplots(len(ranked), len(ms), figsize=(3.4 * len(ms) + 1.2,
                                                            2.6 * len(ranked) + 0.6),
                             squeeze=False, sharex=True, sharey=True, layout="constrained")
    im = None
    for row, family in enumerate(ranked):
        fam = sel[sel["family"] == family]
        for col, m in enumerate(ms):
            ax = axes[row, col]
            grid = np.nan_to_num(_grid(fam[fam["m"] == m], "fraction", taus, alphas))
            im = ax.imshow(grid, origin="lower", aspect="auto", extent=_extent(taus, alphas),
                           cmap="viridis", vmin=0.0, vmax=1.0, interpolation="nearest")
            ax.set_title(f"{family}, m = {m:g}", fontsize=8)
            if row == len(ranked) - 1:
                ax.set_xlabel("tau")
        axes[row, 0].set_ylabel("alpha")
    fig.colorbar(im, ax=axes.ravel().tolist()).set_label(
        "fraction of sphere-drawn histories")
    fig.suptitle(f"Basin fractions, I = ({inertia[0]:g}, {inertia[1]:g}, {inertia[2]:g})",
                 fontsize=10)
    save_figure(fig, path)
    return ranked
