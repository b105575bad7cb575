"""Basins over initial histories: which attractors of eq. (6.6) coexist at a parameter point,
and what share of the sphere of constant histories reaches each.

For every delay tau of one row (alpha, m, inertia), N constant histories M(s) = m u, s <= 0,
with u drawn uniformly on the unit sphere (:func:`sphere_histories`: seeded; the first n of N
draws are the n draws, so a larger N only adds histories), are integrated to their final fates
by the survey's path (:func:`delaymap.fates.run_fates`: the fate horizon runs a member on until
two successive blocks agree, up to T_max) and named by the classifier. Attractors are counted
up to the body's half-turns (:func:`delaymap.attractor.fate_family`): a cycle about +e1 and its
mirror image about -e1 are one attractor family, so a history that lands on the mirror image is
counted in that family's basin. A history whose fate is not final, or names no attractor
(undecided; no solution followed), is counted apart as "unsettled".

The fraction of the N histories reaching a family estimates the share of the sphere of
constant histories in its basin, with standard error sqrt(p (1 - p) / N) (independent
uniform draws); ``benchmarks/basin_convergence.py`` prints the fractions against N.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from .errors import bad_value
from .validation import MIN_EPS

# The family name of histories whose fate names no attractor (or is not final).
UNSETTLED = "unsettled"
# Groups of delaymap.attractor.fate_group that name no attractor.
NO_ATTRACTOR_GROUPS = ("not final", "undecided", "no solution followed")
# Most histories per delay (one ensemble holds len(tau) x N members).
MAX_HISTORIES = 100_000


@dataclass(frozen=True)
class BasinResult:
    """``members``: one row per (tau, history): tau, history (index), eps, psi [rad], fate,
    fate_converged, family; ``fractions``: per tau and family (UNSETTLED included): histories
    (count), fraction, stderr; ``attractors``: per tau, the number of attractor families found
    and their names ("; "-joined, largest basin first)."""

    members: pd.DataFrame
    fractions: pd.DataFrame
    attractors: pd.DataFrame


def sphere_histories(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(eps, psi) [rad], shapes (n,), of ``n`` directions u = (cos eps, sin eps cos psi,
    sin eps sin psi) uniform on the unit sphere (normalised Gaussian triples from
    ``numpy.random.default_rng(seed)``); eps is kept in [MIN_EPS, pi - MIN_EPS]."""
    u = np.random.default_rng(seed).normal(size=(n, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    eps = np.clip(np.arccos(np.clip(u[:, 0], -1.0, 1.0)), MIN_EPS, math.pi - MIN_EPS)
    psi = np.arctan2(u[:, 2], u[:, 1])
    return eps, psi


def attractor_family(fate: str, final: bool) -> str:
    """The attractor family of a fate up to the body's half-turns, or UNSETTLED when the fate
    is not final or names no attractor."""
    from .attractor import fate_family, fate_group

    if not final or fate_group(fate) in NO_ATTRACTOR_GROUPS:
        return UNSETTLED
    return fate_family(fate)


def basin_fractions(*, tau: Sequence[float], alpha: float, m: float,
                    inertia: Sequence[float] = (0.8, 0.5, 0.4), histories: int = 64,
                    seed: int = 0, T: float = 200.0, T_max: float | None = None,
                    h: float = 0.01, arch: str = "cpu", config=None) -> BasinResult:
    """The basins of one row at the delays ``tau`` [time] from ``histories`` sphere-drawn
    constant histories each (see the module). T, T_max (default 16 T), h [time] as for a
    survey; ``config`` a :class:`~delaymap.classify.ClassifierConfig`.

    Raises:
        DelaymapInputError: naming the parameter, before anything runs.
    """
    from .classify import ClassifierConfig
    from .fates import FateRun, run_fates
    from .members import make_members

    if isinstance(histories, bool) or not isinstance(histories, (int, np.integer)) or \
            not 1 <= histories <= MAX_HISTORIES:
        raise bad_value("histories", histories, f"an integer in [1, {MAX_HISTORIES}]")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise bad_value("seed", seed, "an integer >= 0")
    taus = np.atleast_1d(np.asarray(tau, dtype=float))
    if taus.ndim != 1 or taus.size == 0 or len(np.unique(taus)) != taus.size:
        raise bad_value("tau", list(np.ravel(tau)), "one or more distinct delays")
    T_max = 16.0 * T if T_max is None else T_max
    eps, psi = sphere_histories(int(histories), int(seed))
    n = int(histories)
    table = pd.DataFrame({
        "tau": np.repeat(taus, n), "alpha": alpha, "m": m, "I1": inertia[0],
        "I2": inertia[1], "I3": inertia[2], "eps": np.tile(eps, taus.size),
        "psi": np.tile(psi, taus.size)})
    members = make_members(table)  # validates tau, alpha, m, inertia, eps
    if not (isinstance(T_max, (int, float)) and math.isfinite(T_max) and T_max >= T):
        raise bad_value("T_max", T_max, f"a number >= T = {T:g}")
    run = FateRun(T=T, T_max=T_max, h=h, arch=arch, config=config or ClassifierConfig())
    frame, _ = run_fates(members, run)
    out = table[["tau", "eps", "psi"]].copy()
    out.insert(1, "history", np.tile(np.arange(n), taus.size))
    out["fate"] = frame["fate"].astype(str).to_numpy()
    out["fate_converged"] = frame["fate_converged"].to_numpy(dtype=bool)
    out["family"] = [attractor_family(f, c) for f, c in
                     zip(out["fate"], out["fate_converged"], strict=True)]
    return BasinResult(out, _fractions(out, n), _attractors(out))


def _fractions(members: pd.DataFrame, n: int) -> pd.DataFrame:
    """Per tau and family: histories, fraction, stderr (sqrt(p (1 - p) / n))."""
    counts = members.groupby(["tau", "family"]).size().rename("histories").reset_index()
    counts["fraction"] = counts["histories"] / n
    p = counts["fraction"].to_numpy()
    counts["stderr"] = np.sqrt(p * (1.0 - p) / n)
    return counts.sort_values(["tau", "histories", "family"], ascending=[True, False, True],
                              kind="stable", ignore_index=True)


def _attractors(members: pd.DataFrame) -> pd.DataFrame:
    """Per tau: n_attractors (families other than UNSETTLED) and their names, largest first."""
    rows = []
    for t, g in members.groupby("tau", sort=True):
        counts = g.loc[g["family"] != UNSETTLED, "family"].value_counts()
        rows.append({"tau": t, "n_attractors": int(len(counts)),
                     "attractors": "; ".join(counts.index),
                     "unsettled": int((g["family"] == UNSETTLED).sum())})
    return pd.DataFrame(rows)
