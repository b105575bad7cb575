"""Figures: for which (tau, alpha, m, I) does the delay stabilise rotation about the minor axis?

Run ``OPENBLAS_NUM_THREADS=1 python -m delaymap.theory.axes_figures [OUT_DIR]`` (default
``docs/figures``); it writes

- ``theory_minor_axis.png``: the stability map of the minor-axis rotation in the
  (tau |m|, alpha |m|) plane for two bodies, from the spectral abscissa of the tangent-plane
  spectrum on a grid (colour), with the closed-form window edges of ``theory.axes`` drawn over
  it (lines) and the bound alpha |m| = 1 / sqrt(3 rho^2 + 1) (dashed);
- ``theory_minor_axis_universal.png``: the delay-stabilised windows of the reduced equation
  mu^2 + 2 rho sigma mu e^{-mu s} + sigma^2 e^{-2 mu s} + 1 = 0 in (s = omega0 tau,
  -sigma = alpha |m|) for several rho (closed form), valid for every body.

About 40 s on one core (the grid's spectral abscissae dominate).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

from .axes import delay_stabilisation_bound, precession_form, windows_scaled
from .spectrum import spectral_abscissa

BODIES = (((1.0, 0.45, 0.9), 2), ((0.8, 0.5, 0.4), 3))
TAU_M = (0.0, 14.0, 421)     # tau |m| grid: start, stop, num
ALPHA_M = (-0.7, 0.7, 141)   # alpha |m| grid
RHOS = (1.0, 1.1, 1.5, 2.5)
USER_POINT = (8.0, 0.04)     # tau |m|, alpha |m| of the user's case (I = (1, 0.45, 0.9))


def _edges(rho, w0, sign, tau_m_max):
    """Closed-form window edges (tau |m| against alpha |m|) over the alpha |m| range of the
    grid, both signs: a list of (alpha_m, tau_m_lo, tau_m_hi) arrays, one per window index."""
    by_index: dict[tuple[int, int], list[tuple[float, float, float]]] = {}
    for am in np.linspace(*ALPHA_M[:2], 561):
        if am == 0:
            continue
        for n, (lo, hi) in enumerate(windows_scaled(sign * am, rho, tau_m_max * w0)):
            by_index.setdefault((int(np.sign(am)), n), []).append((am, lo / w0, hi / w0))
    return [tuple(np.array(v).T) for v in by_index.values() if len(v) > 1]


def stability_map(inertia, axis):
    """(tau_m, alpha_m, abscissa) on the grid, m = 1: abscissa [1/time] of shape (A, T)."""
    t = np.linspace(*TAU_M)
    a = np.linspace(*ALPHA_M)
    T, A = np.meshgrid(t, a)
    s = spectral_abscissa(T, A, 1.0, *inertia, axis=axis)
    return t, a, s


def figure_minor_axis(path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap

    fig, axes = plt.subplots(1, len(BODIES), figsize=(11, 4.4), sharey=True,
                             constrained_layout=True)
    cmap = ListedColormap(["white", "#9ecae1", "#fdae6b"])
    for axp, (inertia, axis) in zip(axes, BODIES, strict=True):
        f = precession_form(inertia, axis)
        t, a, s = stability_map(inertia, axis)
        stable = s < -1e-12
        stable0 = stable[:, :1]  # tau = 0 column
        cat = np.where(~stable, 0, np.where(stable0, 1, 2))
        axp.pcolormesh(t, a, cat, cmap=cmap, vmin=-0.5, vmax=2.5, shading="nearest")
        for am, lo, hi in _edges(f.rho, f.omega0_per_m, f.sign, TAU_M[1]):
            keep = lo < TAU_M[1]
            axp.plot(lo[keep], am[keep], "k-", lw=0.7)
            axp.plot(np.minimum(hi, TAU_M[1])[keep], am[keep], "k-", lw=0.7)
        if inertia == BODIES[0][0]:
            axp.plot(*USER_POINT, marker="*", color="k", ms=9, ls="none",
                     label="user's case (tau m = 8, alpha m = 0.04)")
        axp.set_xlim(TAU_M[0], TAU_M[1])
        b = delay_stabilisation_bound(f.rho)
        axp.axhline(b, color="k", ls="--", lw=0.8)
        axp.axhline(0, color="0.5", lw=0.5)
        axp.set_title(f"I = {inertia}, minor axis e{axis}\n"
                      f"omega0/|m| = {f.omega0_per_m:.4g}, rho = {f.rho:.4g}, "
                      f"bound = {b:.4f}", fontsize=9)
        axp.set_xlabel("tau |m|")
    axes[0].set_ylabel("alpha |m|")
    handles = [plt.Rectangle((0, 0), 1, 1, color=c) for c in cmap.colors[1:]]
    axes[-1].legend(handles + [plt.Line2D([], [], color="k", lw=0.8),
                               plt.Line2D([], [], color="k", ls="--", lw=0.8)],
                    ["stable, stable at tau = 0", "stabilised by the delay",
                     "closed-form window edges", "1/sqrt(3 rho^2 + 1)"],
                    loc="lower right", fontsize=7, framealpha=0.9)
    axes[0].legend(loc="lower right", fontsize=7, framealpha=0.9)
    fig.suptitle("Rotation about the minor axis: asymptotic stability (spectral abscissa < 0)",
                 fontsize=10)
    fig.savefig(path, dpi=130)
    plt.close(fig)


def figure_universal(path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s_max = 30.0
    fig, ax = plt.subplots(figsize=(7.5, 4.2), constrained_layout=True)
    colours = ("#08519c", "#e6550d", "#31a354", "#756bb1")
    for rho, col in zip(RHOS, colours, strict=True):
        bound = delay_stabilisation_bound(rho)
        by_n: dict[int, list[tuple[float, float, float]]] = {}
        for am in np.linspace(1e-4, bound * (1 - 1e-9), 300):
            for n, (lo, hi) in enumerate(windows_scaled(-am, rho, s_max)):
                by_n.setdefault(n, []).append((am, lo, hi))
        for v in by_n.values():
            am, lo, hi = np.array(v).T
            ax.fill_betweenx(am, lo, hi, color=col, alpha=0.18, lw=0)
            ax.plot(np.r_[lo, hi[::-1]], np.r_[am, am[::-1]], color=col, lw=1.0)
        ax.plot([], [], color=col, lw=3, label=f"rho = {rho:g} (bound {bound:.3f})")
    for n in range(5):
        ax.axvspan((4 * n + 1) * math.pi / 2, (4 * n + 3) * math.pi / 2, color="0.92", zorder=0)
    ax.set_xlabel("s = omega0 tau  (omega0 = |m| sqrt(d_i d_j), the precession frequency)")
    ax.set_ylabel("alpha |m|  (minor axis; = -sigma)")
    ax.set_xlim(0, s_max)
    ax.set_ylim(0, 0.52)
    ax.legend(fontsize=8, loc="upper right")
    ax.set_title("Delay-stabilised windows of the minor-axis rotation, every body "
                 "(grey: s in (pi/2, 3pi/2) mod 2pi)", fontsize=9)
    fig.savefig(path, dpi=130)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    out = Path(argv[0]) if argv else Path("docs/figures")
    out.mkdir(parents=True, exist_ok=True)
    figure_minor_axis(out / "theory_minor_axis.png")
    figure_universal(out / "theory_minor_axis_universal.png")
    print(f"wrote {out / 'theory_minor_axis.png'}, {out / 'theory_minor_axis_universal.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
