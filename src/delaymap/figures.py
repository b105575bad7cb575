"""The survey report's figures (:func:`survey_figures`) and its maps over the grid: stability
and fate maps, Lyapunov maps, the collapse plane, drawn as grid cells (:func:`grid_cells`) with
the exact crossings and thresholds over them.

Every function writes the files it is given (PNG, and PDF where asked) and returns nothing.
The Agg backend is used (:mod:`delaymap.figures_base`): no display needed. The figures of one
member, row or grid point are in :mod:`delaymap.figures_members`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.colors import to_rgba_array

from .figures_base import LABEL_COLOURS, fate_colours, fate_legend, plt, save_figure
from .figures_members import plot_basin, plot_bifurcation, plot_examples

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


def survey_maps(members: pd.DataFrame, inertias, out: Path) -> list[Path]:
    """The maps over the grid of :func:`survey_figures`, per inertia (``inertias``, the spec's):
    stability, collapse, and fate and Lyapunov maps where ``members`` has those columns;
    returns the PNG paths written."""
    paths = []
    for k, inertia in enumerate(inertias):
        suffix = "" if len(inertias) == 1 else f"_I{k}"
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
    return paths


def survey_figures(members: pd.DataFrame, spec, out: Path, *, bifurcation=None,
                   examples=(), basin=None, maps=None) -> list[Path]:
    """All figures of a survey report; returns the PNG paths written.

    Args:
        members: finished members for the maps (columns tau, alpha, m, I1, I2, I3, label).
        bifurcation: (alpha, m, inertia, row members with tau, label, last_abs_M2, period)
            or None: the bifurcation diagram of that row.
        examples: one-row frames (member columns and label), None entries skipped.
        With a ``fate`` column in ``members`` the fate maps too, with lyapunov1 and lyapunov2
        columns the Lyapunov maps.
        basin: members of one grid point over (eps, psi) with their fate, or None.
        maps: the maps (:func:`survey_maps`) started in a second process (a
            :class:`~delaymap.figure_helper.Drawing`), waited for after the figures drawn
            here; None: drawn here first.
    """
    out = Path(out)
    paths = survey_maps(members, spec.inertia, out) if maps is None else []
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
    return paths if maps is None else maps.result() + paths
