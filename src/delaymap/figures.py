"""Matplotlib figures: trajectories, stability maps, collapse plane, bifurcation diagrams.

Every function writes the files it is given (PNG, and PDF where asked) and returns nothing.
The Agg backend is used: no display needed.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402


def plot_trajectory(traj: pd.DataFrame, m: float, path: str | Path, title: str = "") -> None:
    """Deviation angle [rad] (log scale) and M1, M2, M3 against time, for one member.

    traj: DataFrame with columns t, M1, M2, M3 (as in ``EnsembleResult.trajectories``).
    """
    angle = np.arctan2(np.hypot(traj["M2"], traj["M3"]), traj["M1"])
    fig, (ax0, ax1) = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    ax0.semilogy(traj["t"], np.maximum(angle, 1e-300), lw=0.8, color="k")
    ax0.set_ylabel("deviation angle [rad]")
    ax0.set_title(title)
    for c, col in zip(("M1", "M2", "M3"), ("C0", "C1", "C2")):
        ax1.plot(traj["t"], traj[c] / m, lw=0.8, color=col, label=f"{c} / m")
    ax1.set_xlabel("t")
    ax1.set_ylabel("M / m")
    ax1.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    _save(fig, path)


def _save(fig, path: str | Path, pdf: bool = False) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130)
    if pdf:
        fig.savefig(path.with_suffix(".pdf"))
    plt.close(fig)
