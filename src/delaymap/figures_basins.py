"""The basin-fraction figure: per delay, the share of sphere-drawn histories reaching each
attractor family (:func:`delaymap.basins.basin_fractions`), stacked bars with error bars."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from .basins import UNSETTLED
from .figures_base import plt, save_figure

# One colour per attractor family, in order of first appearance by basin size; unsettled grey.
PALETTE = ("#3b7dd8", "#d8543b", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#17becf",
           "#e377c2", "#bcbd22", "#1f4e9c")
UNSETTLED_COLOUR = "#bbbbbb"


def basin_figure(fractions: pd.DataFrame, title: str, path: str | Path) -> None:
    """Stacked bars of ``fractions`` (columns tau, family, fraction, stderr) against tau, one
    colour per family; written to ``path`` (PNG)."""
    order = (fractions[fractions["family"] != UNSETTLED].groupby("family")["fraction"].sum()
             .sort_values(ascending=False).index.tolist())
    colours = {f: PALETTE[i % len(PALETTE)] for i, f in enumerate(order)}
    colours[UNSETTLED] = UNSETTLED_COLOUR
    taus = np.sort(fractions["tau"].unique())
    x = np.arange(len(taus))
    fig, ax = plt.subplots(figsize=(max(4.5, 0.9 * len(taus) + 2.5), 3.8))
    bottom = np.zeros(len(taus))
    for family in [*order, UNSETTLED]:
        sub = fractions[fractions["family"] == family].set_index("tau")
        frac = sub["fraction"].reindex(taus, fill_value=0.0).to_numpy()
        err = sub["stderr"].reindex(taus, fill_value=0.0).to_numpy()
        if not frac.any():
            continue
        ax.bar(x, frac, bottom=bottom, color=colours[family], label=family, width=0.7,
               yerr=np.where(frac > 0, err, np.nan), capsize=2, ecolor="k",
               error_kw={"lw": 0.6})
        bottom += frac
    ax.set_xticks(x, [f"{t:g}" for t in taus])
    ax.set_xlabel("tau")
    ax.set_ylabel("fraction of histories")
    ax.set_ylim(0, 1.0)
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.18), ncol=2,
              frameon=False)
    fig.tight_layout()
    save_figure(fig, path)
