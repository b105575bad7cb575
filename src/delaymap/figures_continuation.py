"""The hysteresis figure of a continuation in tau: attractor amplitude against tau, both sweeps.

One panel per row (alpha, m, inertia) of :func:`delaymap.continuation.continue_in_tau`'s steps:
amplitude [rad] (the largest angle between M and the axis the orbit circles) against tau
[time], the up sweep as upward triangles, the down sweep as downward ones, each marker coloured
by its fate group (:data:`delaymap.figures_base.GROUP_COLOURS`, the survey's colours; a fate
that is not final is drawn hollow). Where the two sweeps sit on different attractors at one
delay, the attractors coexist there: the hysteresis loop. The primary cycle's loss (from
``primary``) is a dotted vertical line.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from .attractor import fate_group
from .figures_base import GROUP_COLOURS, plt, save_figure

# Most panels drawn (rows beyond are left out of the figure, not of the tables).
MAX_PANELS = 12
MARKERS = {"up": "^", "down": "v"}


def hysteresis_figure(steps: pd.DataFrame, primary: pd.DataFrame, path: str | Path) -> None:
    """Write the figure (see the module docstring) to ``path`` (PNG)."""
    rows = sorted(steps["row"].unique())[:MAX_PANELS]
    ncol = min(3, len(rows))
    nrow = int(np.ceil(len(rows) / ncol))
    fig, axes = plt.subplots(nrow, ncol, figsize=(5.2 * ncol, 3.8 * nrow), squeeze=False)
    seen: dict[str, str] = {}
    for ax, r in zip(axes.flat, rows, strict=False):
        g = steps[steps["row"] == r]
        for direction, d in g.groupby("direction"):
            groups = d["fate"].map(fate_group)
            for grp, sub in d.groupby(groups):
                colour = GROUP_COLOURS[grp]
                final = sub["final"].to_numpy(bool)
                ax.scatter(sub["tau"][final], sub["amplitude"][final], marker=MARKERS[direction],
                           s=26, color=colour, edgecolor="none")
                ax.scatter(sub["tau"][~final], sub["amplitude"][~final],
                           marker=MARKERS[direction], s=26, facecolor="none", edgecolor=colour)
                seen[grp] = colour
        first = g.iloc[0]
        loss = primary[(primary["alpha"] == first["alpha"]) & (primary["m"] == first["m"])]
        if len(loss) and np.isfinite(loss["tau_loss"].iloc[0]):
            ax.axvline(loss["tau_loss"].iloc[0], color="k", ls=":", lw=1)
        ax.set_title(f"alpha = {first['alpha']:g}, m = {first['m']:g}, I = ({first['I1']:g}, "
                     f"{first['I2']:g}, {first['I3']:g})", fontsize=9)
        ax.set_xlabel("tau")
        ax.set_ylabel("amplitude [rad]")
    for ax in list(axes.flat)[len(rows):]:
        ax.set_visible(False)
    handles = [plt.Line2D([], [], ls="", marker="s", color=c, label=g) for g, c in seen.items()]
    handles += [plt.Line2D([], [], ls="", marker=mk, color="k", label=f"{d} sweep")
                for d, mk in MARKERS.items() if (steps["direction"] == d).any()]
    fig.legend(handles=handles, loc="lower center", ncol=2 if ncol == 1 else 3, fontsize=7,
               frameon=False)
    fig.suptitle("Continuation in tau: attractor amplitude, up and down sweeps\n"
                 "(hollow: not final; dotted: primary cycle lost)", fontsize=9)
    fig.tight_layout(rect=(0, 0.08 + 0.03 * (len(handles) // 3), 1, 0.92))
    save_figure(fig, path)
