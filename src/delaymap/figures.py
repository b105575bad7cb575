"""Matplotlib figures: trajectories, stability and fate maps, Lyapunov maps, basins, the
collapse plane, bifurcation diagrams.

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
from matplotlib.colors import to_rgba_array  # noqa: E402


def plot_trajectory(traj: pd.DataFrame, m: float, path: str | Path, title: str = "") -> None:
    """Deviation angle [rad] (log scale) and M1, M2, M3 against time, for one member.

    traj: DataFrame with columns t, M1, M2, M3 (as in ``EnsembleResult.trajectories``).
    """
    angle = np.arctan2(np.hypot(traj["M2"], traj["M3"]), traj["M1"])
    fig, (ax0, ax1) = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    ax0.semilogy(traj["t"], np.maximum(angle, 1e-300), lw=0.8, color="k")
    ax0.set_ylabel("deviation angle [rad]")
    ax0.set_title(title)
    for c, col in zip(("M1", "M2", "M3"), ("C0", "C1", "C2"), strict=True):
        ax1.plot(traj["t"], traj[c] / m, lw=0.8, color=col, label=f"{c} / m")
    ax1.set_xlabel("t")
    ax1.set_ylabel("M / m")
    ax1.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    save_figure(fig, path)


def save_figure(fig, path: str | Path, pdf: bool = False) -> None:
    """Write ``fig`` to ``path`` (PNG) and, with ``pdf``, beside it as PDF, each atomically."""
    from .atomic import atomic_open

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        with atomic_open(path) as f:
            fig.savefig(f, format="png", dpi=130)
        if pdf:
            with atomic_open(path.with_suffix(".pdf")) as f:
                fig.savefig(f, format="pdf", metadata={"CreationDate": None})  # reproducible
    finally:
        plt.close(fig)


LABEL_COLOURS = {
    "converging": "#2b83ba",
    "periodic": "#fdae61",
    "divergent": "#d7191c",
    "undetermined": "#bababa",
}
THRESHOLD_STYLE = {
    "tau_star": dict(color="k", lw=1.6, label="exact tau*"),
    "tau0_paper": dict(color="#7b3294", lw=1.2, ls="--", label="tau0 (paper, 6.14/6.15)"),
    "tau_c_paper": dict(color="#008837", lw=1.2, ls=":", label="tau_c (paper, 6.11)"),
}
CROSSING_STYLE = {
    "lost": dict(marker=".", ms=2.5, color="k",
                 label="exact crossing: a root pair moves right"),
    "regained": dict(marker=".", ms=2.5, color="#00bcd4",
                     label="exact crossing: a root pair moves left"),
}
# The normal-form cycle is drawn on [tau*, tau* (1 + NORMAL_FORM_SPAN)].
NORMAL_FORM_SPAN = 0.3
# Points along alpha for the threshold curves drawn over the stability maps.
CURVE_POINTS = 120


def _threshold_curves(alphas: np.ndarray, m: float, inertia) -> dict[str, np.ndarray]:
    from .theory import paper_thresholds, tau_star

    I1, I2, I3 = inertia
    ts, _ = tau_star(alphas, m, I1, I2, I3)
    pt = paper_thresholds(alphas, m, I1, I2, I3)
    return {"tau_star": np.asarray(ts, dtype=float),
            "tau0_paper": pt["tau0_paper"].to_numpy(),
            "tau_c_paper": pt["tau_c_paper"].to_numpy()}


def _crossing_points(alphas: np.ndarray, m: float, inertia, tau_max: float):
    """All exact imaginary-axis crossings up to tau_max: (tau, alpha, direction) arrays."""
    from .theory import crossings

    pts = [(c.tau, a, c.direction) for a in alphas
           for c in crossings(float(a), m, tuple(inertia), tau_max)]
    return np.array(pts).reshape(-1, 3).T


def _draw_crossings(ax, alphas, m, inertia, tau_max, scale: float = 1.0) -> None:
    tau, alpha, direction = _crossing_points(alphas, m, inertia, tau_max)
    for d, style in ((1, CROSSING_STYLE["lost"]), (-1, CROSSING_STYLE["regained"])):
        sel = direction == d
        ax.plot(tau[sel] * scale, alpha[sel] * scale, ls="none", **style)


def _legend_handles():
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    return ([Patch(color=c, label=k) for k, c in LABEL_COLOURS.items()]
            + [Line2D([], [], **s) for s in THRESHOLD_STYLE.values()]
            + [Line2D([], [], ls="none", **s) for s in CROSSING_STYLE.values()])


def grid_cells(ax, x, y, values, **image_kw):
    """Draw ``values`` on the grid of the points (x, y) as cells centred on the points (a
    NonUniformImage, nearest): values per point as RGBA rows, shape (n, 4), or scalars, shape
    (n,), with ``cmap`` and ``norm`` in image_kw; grid points without a value stay
    transparent; of several values at one point the last is drawn (as a scatter shows it).
    Returns the image. One image per panel keeps a PDF's memory at the panel's size: a
    rasterized scatter is painted on a canvas of the whole figure, and the PDF keeps every
    such canvas until the file is written (29 MB a panel for a 50-panel map)."""
    from matplotlib.image import NonUniformImage

    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    values = np.asarray(values, dtype=float)
    xs, ys = np.unique(x), np.unique(y)
    ix, iy = np.searchsorted(xs, x), np.searchsorted(ys, y)
    flat = (iy * len(xs) + ix)[::-1]
    last = len(x) - 1 - np.unique(flat, return_index=True)[1]
    img = np.full((len(ys), len(xs)) + values.shape[1:], np.nan)
    img[iy[last], ix[last]] = values[last]
    img = np.nan_to_num(img, nan=0.0) if img.ndim == 3 else np.ma.masked_invalid(img)
    im = NonUniformImage(ax, interpolation="nearest", extent=(*_cell_span(xs), *_cell_span(ys)),
                         **image_kw)
    im.set_data(xs, ys, img)
    ax.add_image(im)
    return im


def _cell_span(v: np.ndarray) -> tuple[float, float]:
    """The outer edges of cells centred on the sorted values v (half a spacing beyond each
    end; a single value gets a cell of 2% of its size, or 0.02)."""
    if len(v) == 1:
        half = 0.01 * abs(v[0]) or 0.01
        return float(v[0] - half), float(v[0] + half)
    return float(v[0] - 0.5 * (v[1] - v[0])), float(v[-1] + 0.5 * (v[-1] - v[-2]))


def plot_stability_maps(joined: pd.DataFrame, inertia, path: Path) -> None:
    """tau x alpha maps, one panel per m, labels coloured, tau*, tau0, tau_c drawn over."""
    sel = joined[(joined["I1"] == inertia[0]) & (joined["I2"] == inertia[1])
                 & (joined["I3"] == inertia[2])]
    ms = np.sort(sel["m"].unique())
    cols = min(len(ms), 3)
    rows = int(np.ceil(len(ms) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.4 * rows), squeeze=False,
                             sharey=True)
    alphas = np.sort(sel["alpha"].unique())
    lo, hi = alphas.min(), alphas.max()
    pad = 0.5 * (hi - lo) / max(len(alphas) - 1, 1) if len(alphas) > 1 else 0.05
    fine = np.linspace(max(lo - pad, 1e-3), hi + pad, CURVE_POINTS)
    for ax, m in zip(axes.flat, ms, strict=False):
        g = sel[sel["m"] == m]
        grid_cells(ax, g["tau"], g["alpha"],
                   to_rgba_array(g["label"].astype(str).map(LABEL_COLOURS).tolist()))
        _draw_crossings(ax, fine, m, inertia, float(g["tau"].max()))
        for name, curve in _threshold_curves(fine, m, inertia).items():
            ax.plot(np.where(np.isfinite(curve), curve, np.nan), fine, **THRESHOLD_STYLE[name])
        ax.set_xlim(g["tau"].min() - 0.02, g["tau"].max() + 0.02)
        ax.set_ylim(fine[0], fine[-1])
        ax.set_title(f"m = {m:g}")
        ax.set_xlabel("tau")
    for ax in axes[:, 0]:
        ax.set_ylabel("alpha")
    for ax in list(axes.flat)[len(ms):]:
        ax.axis("off")
    fig.legend(handles=_legend_handles(), loc="lower center", ncol=5, fontsize=8,
               bbox_to_anchor=(0.5, 0.0))
    fig.suptitle(f"Stability of M1 = (m, 0, 0), I = {tuple(inertia)}")
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    save_figure(fig, path, pdf=True)


# One fixed colour per fate group (delaymap.attractor.FATE_GROUPS), the same in every figure
# and model, whatever a survey holds.
GROUP_COLOURS = {
    "not final": "#d9d9d9",
    "back to +e1": "#1a9850",
    "primary cycle (symmetric, about +-e1)": "#2166ac",
    "other cycle about an axis": "#67a9cf",
    "cycle crossing the equator": "#01665e",
    "period-k cycle": "#762a83",
    "rest on another axis": "#bf812d",
    "chaotic": "#d73027",
    "quasi-periodic": "#fdae61",
    "singular (the solution ends)": "#e7298a",
    "no solution followed": "#000000",
    "undecided": "#878787",
}


def fate_colours(fates) -> dict[str, str]:
    """The colour of each fate name: its group's (:func:`delaymap.attractor.fate_group`)."""
    from .attractor import fate_group

    return {f: GROUP_COLOURS[fate_group(f)] for f in fates}


def fate_legend(fates) -> list:
    """Legend patches of the groups the fate names fall in, in the groups' order."""
    from matplotlib.patches import Patch

    from .attractor import FATE_GROUPS, fate_group

    present = {fate_group(f) for f in fates}
    return [Patch(color=GROUP_COLOURS[g], label=g) for g, _ in FATE_GROUPS if g in present]


def _row_members(joined: pd.DataFrame, inertia) -> pd.DataFrame:
    return joined[(joined["I1"] == inertia[0]) & (joined["I2"] == inertia[1])
                  & (joined["I3"] == inertia[2])]


def _panels(n: int, width: float = 4.2, height: float = 3.4, extra: float = 0.0,
            layout: str | None = None):
    cols = min(n, 3)
    rows = int(np.ceil(n / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(max(width * cols, 7.5), height * rows + extra),
                             squeeze=False, sharey=True, layout=layout)
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    return fig, axes


def _alpha_span(alphas: np.ndarray) -> np.ndarray:
    lo, hi = alphas.min(), alphas.max()
    pad = 0.5 * (hi - lo) / max(len(alphas) - 1, 1) if len(alphas) > 1 else 0.05
    return np.linspace(max(lo - pad, 1e-3), hi + pad, CURVE_POINTS)


def plot_fate_maps(joined: pd.DataFrame, inertia, path: Path) -> None:
    """tau x alpha maps, one panel per m, each member coloured by its fate (categorical; the
    legend lists the fates present), with the exact crossings of +e1 drawn over. Colours and
    legend are the fate groups' (:data:`delaymap.attractor.FATE_GROUPS`, :data:`GROUP_COLOURS`):
    fixed, the same in every figure; the names themselves are in the report's tables.
    """
    from matplotlib.lines import Line2D

    sel = _row_members(joined, inertia)
    col = "point_fate" if "point_fate" in sel else "fate"
    sel = sel.drop_duplicates(["tau", "alpha", "m"])  # one square per grid point
    colours = fate_colours(set(sel[col]))  # a fixed colour per fate group
    groups = fate_legend(set(sel[col]))
    ms = np.sort(sel["m"].unique())
    n_handles = len(groups) + len(CROSSING_STYLE)
    ncol = min(3, n_handles)
    legend_rows = int(np.ceil(n_handles / ncol))
    fig, axes = _panels(len(ms), extra=0.25 * legend_rows)
    fine = _alpha_span(np.sort(sel["alpha"].unique()))
    for ax, m in zip(axes.flat, ms, strict=False):
        g = sel[sel["m"] == m]
        grid_cells(ax, g["tau"], g["alpha"], to_rgba_array([colours[f] for f in g[col]]))
        _draw_crossings(ax, fine, m, inertia, float(g["tau"].max()))
        ax.set_xlim(g["tau"].min() - 0.02, g["tau"].max() + 0.02)
        ax.set_ylim(fine[0], fine[-1])
        ax.set_title(f"m = {m:g}")
        ax.set_xlabel("tau")
    for ax in axes[:, 0]:
        ax.set_ylabel("alpha")
    handles = groups + [Line2D([], [], ls="none", **s) for s in CROSSING_STYLE.values()]
    fig.legend(handles=handles, loc="lower center", ncol=ncol, fontsize=8,
               bbox_to_anchor=(0.5, 0.0))
    bottom = min(0.5, 0.25 * legend_rows / fig.get_size_inches()[1] + 0.02)
    what = ("the most common fate over (eps, psi) at each point" if col == "point_fate"
            and joined["fate"].ne(joined["point_fate"]).any() else "what the body settles on")
    fig.suptitle(f"Fates ({what}), I = {tuple(inertia)}", fontsize=10)
    fig.tight_layout(rect=(0, bottom, 1, 1))
    save_figure(fig, path, pdf=True)


def plot_lyapunov_maps(joined: pd.DataFrame, inertia, path: Path, column: str) -> None:
    """tau x alpha maps of one Lyapunov exponent (``column``: lyapunov1 or lyapunov2), one
    panel per m, diverging colours centred at 0, the exact first crossing tau* drawn over."""
    from matplotlib.colors import TwoSlopeNorm

    sel = _row_members(joined, inertia)
    values = sel[column].to_numpy(float)
    finite = values[np.isfinite(values)]
    vmax = float(np.quantile(np.abs(finite), 0.98)) if finite.size else 1.0
    vmax = vmax if vmax > 0 else 1.0
    norm = TwoSlopeNorm(vcenter=0.0, vmin=-vmax, vmax=vmax)
    ms = np.sort(sel["m"].unique())
    fig, axes = _panels(len(ms), layout="constrained")
    fine = _alpha_span(np.sort(sel["alpha"].unique()))
    art = None
    for ax, m in zip(axes.flat, ms, strict=False):
        g = sel[sel["m"] == m]
        art = grid_cells(ax, g["tau"], g["alpha"], np.clip(g[column], -vmax, vmax),
                         cmap="RdBu_r", norm=norm)
        curve = _threshold_curves(fine, m, inertia)["tau_star"]
        ax.plot(np.where(np.isfinite(curve), curve, np.nan), fine, **THRESHOLD_STYLE["tau_star"])
        ax.set_xlim(g["tau"].min() - 0.02, g["tau"].max() + 0.02)
        ax.set_ylim(fine[0], fine[-1])
        ax.set_title(f"m = {m:g}")
        ax.set_xlabel("tau")
        ax.legend(loc="upper right", fontsize=7)  # the tau* curve
    for ax in axes[:, 0]:
        ax.set_ylabel("alpha")
    symbol = "lambda1" if column == "lyapunov1" else "lambda2"
    fig.colorbar(art, ax=axes.ravel().tolist(), shrink=0.9,
                 label=f"{symbol} [1/time], colours clipped at +-{vmax:.2g}")
    fig.suptitle(f"{'Largest' if column == 'lyapunov1' else 'Second'} Lyapunov exponent "
                 f"{symbol}, I = {tuple(inertia)}", fontsize=10)
    save_figure(fig, path, pdf=True)


def plot_basin(members: pd.DataFrame, path: Path) -> None:
    """Fates over the initial perturbation (eps, psi) at one grid point (members: eps, psi,
    fate, and the point's tau, alpha, m, I1, I2, I3), coloured by fate group as the fate maps."""

    colours = fate_colours(set(members["fate"]))
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    ax.scatter(members["eps"], members["psi"], c=[colours[f] for f in members["fate"]], s=60,
               marker="s", linewidths=0)
    r = members.iloc[0]
    ax.set_xlabel("eps [rad] (initial angle from +e1)")
    ax.set_ylabel("psi [rad] (initial azimuth)")
    ax.set_title(f"Fates by initial condition: tau = {r.tau:g}, alpha = {r.alpha:g}, "
                 f"m = {r.m:g}, I = ({r.I1:g}, {r.I2:g}, {r.I3:g})", fontsize=9)
    ax.legend(handles=fate_legend(set(members["fate"])), fontsize=8, loc="best")
    fig.tight_layout()
    save_figure(fig, path, pdf=True)


def plot_collapse(joined: pd.DataFrame, inertia, path: Path) -> None:
    """All members in the scaled plane (tau m, alpha m): the maps collapse onto one."""
    from .theory import tau_star

    sel = joined[(joined["I1"] == inertia[0]) & (joined["I2"] == inertia[1])
                 & (joined["I3"] == inertia[2])]
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    ax.scatter(sel["tau"] * sel["m"], sel["alpha"] * sel["m"],
               c=sel["label"].astype(str).map(LABEL_COLOURS), s=8, linewidths=0,
               rasterized=True)
    am = sel["alpha"] * sel["m"]
    s = np.linspace(max(am.min() * 0.8, 1e-3), am.max() * 1.05, CURVE_POINTS)
    ts, _ = tau_star(s, 1.0, *inertia)  # tau*(alpha m, 1) = m tau*(alpha, m)
    ax.plot(ts, s, **THRESHOLD_STYLE["tau_star"])
    _draw_crossings(ax, s, 1.0, inertia, float((sel["tau"] * sel["m"]).max()))
    ax.set_xlim(0, (sel["tau"] * sel["m"]).max() * 1.02)
    ax.set_xlabel("tau m")
    ax.set_ylabel("alpha m")
    ax.set_title("Scaling collapse: every (alpha, m) map on one plane")
    handles = _legend_handles()
    ax.legend(handles=handles[:5] + handles[-2:], fontsize=7, loc="upper right")
    fig.tight_layout()
    save_figure(fig, path, pdf=True)


def plot_bifurcation(joined: pd.DataFrame, alpha: float, m: float, inertia, path: Path) -> None:
    """Cycle amplitude max|Omega2| and period against tau at fixed (alpha, m), with theory."""
    from .theory import hopf_coefficients, predicted_cycle

    g = joined[(joined["alpha"] == alpha) & (joined["m"] == m) & (joined["I1"] == inertia[0])
               & (joined["I2"] == inertia[1]) & (joined["I3"] == inertia[2])].sort_values("tau")
    per = g[g["label"].astype(str) == "periodic"]
    hopf = hopf_coefficients(alpha, m, inertia)
    # The normal form is a local statement: draw it on a neighbourhood of tau* only.
    taus = np.linspace(hopf.tau_star, hopf.tau_star * (1 + NORMAL_FORM_SPAN), 100)[1:]
    pred = [predicted_cycle(alpha, m, inertia, t, hopf=hopf) for t in taus]
    lyap = "lyapunov2" in g and np.isfinite(g["lyapunov2"].to_numpy(float)).any()
    fig, axs = plt.subplots(3 if lyap else 2, 1, figsize=(6.4, 7.8 if lyap else 5.6),
                            sharex=True)
    ax0, ax1 = axs[0], axs[1]
    ax0.plot(g["tau"], g["last_abs_M2"] / inertia[1], "o", ms=3, color="0.6",
             label="simulated, all members")
    ax0.plot(per["tau"], per["last_abs_M2"] / inertia[1], "o", ms=4,
             color=LABEL_COLOURS["periodic"], label="simulated, periodic")
    ax0.plot(taus, [p["amplitude_omega2"] for p in pred], "k-", label="normal form")
    ax0.axvline(hopf.tau_star, color="k", lw=0.6, ls=":")
    ax0.set_ylabel("max |Omega2| on the cycle")
    ax0.legend(fontsize=8)
    ax0.set_title(f"Hopf bifurcation at tau* = {hopf.tau_star:.4f} ({hopf.direction}), "
                  f"alpha = {alpha:g}, m = {m:g}", fontsize=9)
    ax1.plot(per["tau"], per["period"], "o", ms=4, color=LABEL_COLOURS["periodic"],
             label="simulated")
    ax1.plot(taus, [p["period"] for p in pred], "k-", label="normal form")
    axs[-1].set_xlabel("tau")
    ax1.set_ylabel("period")
    ax1.legend(fontsize=8)
    if lyap:
        ax2 = axs[2]
        ax2.plot(g["tau"], g["lyapunov2"], "o", ms=3, color="0.6", label="all members")
        ax2.plot(per["tau"], per["lyapunov2"], "o", ms=4, color=LABEL_COLOURS["periodic"],
                 label="periodic")
        ax2.axhline(0, color="k", lw=0.6)
        ax2.axvline(hopf.tau_star, color="k", lw=0.6, ls=":")
        ax2.set_ylabel("lambda2 [1/time]")
        ax2.legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, path, pdf=True)


def plot_examples(picks: pd.DataFrame, spec, path: Path) -> None:
    """Example trajectories of the members ``picks`` (member columns and label, one row per
    example), re-integrated with recording on the spec's dtype and arch."""
    from .integrate import integrate_ensemble
    from .members import make_members

    frame = picks.reset_index(drop=True)
    if not len(frame):
        return
    mem = make_members(frame)
    # the survey's kernel variant (exponents as the spec says): compiled once per process
    res = integrate_ensemble(mem, T=spec.T, h=spec.h, dtype=spec.dtype, arch=spec.arch,
                             record=list(range(len(frame))), lyapunov=spec.lyapunov,
                             n_windows=spec.n_windows, n_crossings=spec.n_crossings,
                             record_stride=max(1, int(spec.T / spec.h / 2000)))
    fig, axes = plt.subplots(len(frame), 1, figsize=(7, 2.3 * len(frame)), squeeze=False)
    for ax, (i, row) in zip(axes[:, 0], enumerate(frame.itertuples()), strict=True):
        traj = res.trajectories[i]
        ang = np.arctan2(np.hypot(traj["M2"], traj["M3"]), traj["M1"])
        ax.semilogy(traj["t"], np.maximum(ang, 1e-300), lw=0.7,
                    color=LABEL_COLOURS[str(row.label)])
        ax.set_ylabel("angle [rad]")
        ax.set_title(f"{row.label}: tau = {row.tau:g}, alpha = {row.alpha:g}, m = {row.m:g}",
                     fontsize=9)
    axes[-1, 0].set_xlabel("t")
    fig.tight_layout()
    save_figure(fig, path, pdf=True)


def survey_figures(members: pd.DataFrame, spec, out: Path, *, bifurcation=None,
                   examples=(), basin=None) -> list[Path]:
    """All figures of a survey report; returns the PNG paths written.

    Args:
        members: finished members for the maps (columns tau, alpha, m, I1, I2, I3, label).
        bifurcation: (alpha, m, inertia, row members with tau, label, last_abs_M2, period)
            or None: the bifurcation diagram of that row.
        examples: one-row frames (member columns and label), None entries skipped.
        With a ``fate`` column in ``members`` the fate maps too, with lyapunov1 and lyapunov2
        columns the Lyapunov maps.
        basin: members of one grid point over (eps, psi) with their fate, or None.
    """
    out = Path(out)
    paths = []
    for k, inertia in enumerate(spec.inertia):
        suffix = "" if len(spec.inertia) == 1 else f"_I{k}"
        p = out / f"stability_map{suffix}.png"
        plot_stability_maps(members, inertia, p)
        paths.append(p)
        p = out / f"collapse{suffix}.png"
        plot_collapse(members, inertia, p)
        paths.append(p)
        if "fate" in members:
            p = out / f"fate_map{suffix}.png"
            plot_fate_maps(members, inertia, p)
            paths.append(p)
        if "lyapunov1" in members:
            for col, name in (("lyapunov1", "lambda1_map"), ("lyapunov2", "lambda2_map")):
                p = out / f"{name}{suffix}.png"
                plot_lyapunov_maps(members, inertia, p, col)
                paths.append(p)
    if basin is not None and len(basin):
        p = out / "basin.png"
        plot_basin(basin, p)
        paths.append(p)
    if bifurcation is not None:
        alpha, m, inertia, rows = bifurcation
        p = out / "bifurcation.png"
        plot_bifurcation(rows, alpha, m, inertia, p)
        paths.append(p)
    picks = [e for e in examples if e is not None]
    if picks:
        p = out / "examples.png"
        plot_examples(pd.concat(picks, ignore_index=True), spec, p)
        paths.append(p)
    return paths
