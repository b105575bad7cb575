"""The exact stability region of (2.4) at M = +-m B/|B| (docs/figures/ll_stability.png).

Run: ``python -m delaymap.models.landau_lifshitz.theory_figures [out.png]``. Left: the scaled plane
(u, v) = (|gamma| |B| tau, |lambda| |B| tau / m), where the region is a row of diamonds
|u - j pi| + v < pi/2 (j even: the equilibrium stable at tau = 0, M antiparallel to B for
lambda > 0; j odd: the other one), with the rays a member follows as tau grows. Right: the
same in (tau, lambda) for three field strengths (gamma = 1, m = 1, antiparallel branch).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

from . import theory as T

DEFAULT_OUT = Path(__file__).resolve().parents[4] / "docs" / "figures" / "ll_stability.png"


def make_figure(out: Path = DEFAULT_OUT) -> Path:
    """Draw both panels and write the PNG to ``out``; returns the path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11.5, 4.9))
    u = np.linspace(0, 4.2 * math.pi, 1200)
    v = np.linspace(0, 0.6 * math.pi, 400)
    U, V = np.meshgrid(u, v)
    # unit scales (gamma = B = m = 1, tau = 1): u = gamma tau, v = lambda tau
    for branch, colour, label in ((-1, "tab:blue", "antiparallel (stable at tau = 0)"),
                                  (1, "tab:orange", "parallel (delay-stabilised)")):
        S = T.is_stable(1.0, U, V, 1.0, 1.0, branch)
        ax1.contourf(U, V, S.astype(float), levels=[0.5, 1.5], colors=[colour], alpha=0.55)
        ax1.plot([], [], color=colour, lw=6, alpha=0.55, label=label)
    for ratio in (1.4, 5.0, 12.0):
        ax1.plot(u, u / ratio, "k--", lw=0.8)
        x = min(3.9 * math.pi, 0.52 * math.pi * ratio)
        ax1.annotate(f"G/K = {ratio:g}", (x, x / ratio), fontsize=8, xytext=(4, -10),
                     textcoords="offset points")
    ax1.set_xlim(0, 4.2 * math.pi)
    ax1.set_ylim(0, 0.6 * math.pi)
    ax1.set_xticks([k * math.pi / 2 for k in range(9)])
    ax1.set_xticklabels(["0", "pi/2", "pi"] + [f"{k}pi/2" if k % 2 else f"{k // 2}pi"
                                               for k in range(3, 9)])
    ax1.set_xlabel("u = |gamma| |B| tau")
    ax1.set_ylabel("v = |lambda| |B| tau / m")
    ax1.set_title("stable iff v + dist(u - j pi) < pi/2 (lambda > 0)", fontsize=10)
    ax1.legend(loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2, fontsize=8)

    tau = np.linspace(0, 7.5, 900)
    lam = np.linspace(0.005, 1.5, 300)
    TT, LL = np.meshgrid(tau, lam)
    for Bm, colour in ((0.5, "tab:green"), (1.0, "tab:blue"), (2.0, "tab:red")):
        S = T.is_stable(TT, 1.0, LL, Bm, 1.0, -1)
        ax2.contourf(TT, LL, S.astype(float), levels=[0.5, 1.5], colors=[colour], alpha=0.3)
        ax2.contour(TT, LL, S.astype(float), levels=[0.5], colors=[colour], linewidths=1.0)
        ax2.plot([], [], color=colour, lw=6, alpha=0.4, label=f"|B| = {Bm:g}")
        ts = T.tau_star(1.0, lam, Bm, 1.0, -1)
        ax2.plot(ts, lam, color=colour, lw=0.6, ls=":")
    ax2.set_xlabel("tau")
    ax2.set_ylabel("lambda")
    ax2.set_title("antiparallel branch, gamma = 1, m = 1 (dotted: tau*)", fontsize=10)
    ax2.legend(loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=3, fontsize=8)
    fig.tight_layout()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=130)
    plt.close(fig)
    return out


if __name__ == "__main__":  # pragma: no cover
    print(make_figure(Path(sys.argv[1]) if len(sys.argv) > 1 else DEFAULT_OUT))
