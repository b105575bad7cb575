"""Figures of single members, one row and one grid point: a trajectory, example trajectories
re-integrated with recording, the bifurcation diagram of a row against the normal form, the
basin of fates over (eps, psi).

Every function writes the files it is given (PNG, and PDF where asked) and returns nothing.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from .figures_base import LABEL_COLOURS, fate_colours, fate_legend, plt, save_figure


def plot_trajectory(traj: pd.DataFrame, m: float, path: str | Path, geometry,
                    title: str = "") -> None:
    """The deviation angle [rad] (log scale; the model's: from e1 for the sphere models, the
    figure axis's tilt for the heavy top) and the observed components over their sphere's
    radius against time, for one member.

    traj: DataFrame with columns t and the geometry's names (as in
    ``EnsembleResult.trajectories``); m: the member's m; geometry: its model's
    :class:`~delaymap.models.geometry.Geometry`.
    """
    from .result import key_to_angle

    y = tuple(traj[name].to_numpy() for name in geometry.names)
    angle = key_to_angle(geometry.deviation_key(y, 2.0, 0.0))
    radius = float(geometry.observed_radius(np.asarray(m, dtype=float)))
    fig, (ax0, ax1) = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    ax0.semilogy(traj["t"], np.maximum(angle, 1e-300), lw=0.8, color="k")
    ax0.set_ylabel("deviation angle [rad]")
    ax0.set_title(title)
    observed = [geometry.names[k] for k in geometry.observed]
    for name, col in zip(observed, ("C0", "C1", "C2"), strict=True):
        ax1.plot(traj["t"], traj[name] / radius, lw=0.8, color=col,
                 label=name if radius == 1.0 else f"{name} / {radius:g}")
    ax1.set_xlabel("t")
    ax1.set_ylabel("on the unit sphere")
    ax1.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    save_figure(fig, path)


# The normal-form cycle is drawn on [tau*, tau* (1 + NORMAL_FORM_SPAN)].
NORMAL_FORM_SPAN = 0.3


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
    example), re-integrated with recording on the spec's dtype and arch, without exponents:
    the state has the same bits with them, and the plain variant is the cheapest to compile
    in the report's worker process, which starts Taichi for these alone (a handful of members
    run on the scalar layout, the same bits again)."""
    from .integrate import integrate_ensemble
    from .members import make_members

    frame = picks.reset_index(drop=True)
    if not len(frame):
        return
    mem = make_members(frame)
    res = integrate_ensemble(mem, T=spec.T, h=spec.h, dtype=spec.dtype, arch=spec.arch,
                             record=list(range(len(frame))), lyapunov=False,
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
