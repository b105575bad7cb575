"""Boundary refinement: K rounds of bisection in tau of every boundary of every survey row.

A *row* is the set of members with equal values in every member column but tau
(:attr:`SurveySpec.row_columns <delaymap.spec.GridSpecMethods.row_columns>`: for the rigid
body (alpha, m, I1, I2, I3, eps, psi); for another model its own grid axes and the initial
history). Members of one grid point with different eps or psi belong to different rows and are
refined on their own (their fates may differ: multistability).

Two tau-neighbours of a row *differ* (:func:`differs`) when the simulated stability of their
labels differs (converging: stable; periodic, divergent: unstable; undetermined), or when both
measured growth rates are finite and of opposite sign (the linear boundary inside a band of
undetermined members), or, for a spec with ``refines_primary_cycle`` (the rigid body), where
the primary cycle starts or stops (one fate is the primary cycle's family, the other not: the
secondary boundary of the report).
Level L >= 1 is one member at the midpoint of every differing pair of neighbours among the
members of levels 0 ... L - 1 (level 0 = the grid). By induction every such pair is the child
of a pair refined before, so after K levels every boundary is bracketed by two neighbours
spacing / 2**K apart (spacing: the grid spacing there); a midpoint that differs from both
ends leaves two brackets.

A level's member table (:func:`level_members`) is a deterministic function of the results of
the earlier levels: a resumed survey recomputes it from the verified files and checks it
against the digest the manifest records (:func:`members_digest`). Its members have ids from
``n_members`` on (after those of the earlier levels), in tau order, and are stored by
:mod:`delaymap.survey` as chunks ``DIR/refined/level-LL-chunk-KKKKK.parquet`` with a ``level``
column. Every model runs the same path (:func:`delaymap.chunking.compute_chunk` integrates a
member table of any model).
"""

from __future__ import annotations

import hashlib

import numpy as np
import pandas as pd

from .chunking import cut_chunks, tau_bytes
from .plan import plan_steps
from .spec import SurveySpec

# The columns that name a rigid-body row (every grid axis except tau; SurveySpec.row_columns).
ROW_COLUMNS = ["alpha", "m", "I1", "I2", "I3", "eps", "psi"]
# What level_members reads of earlier levels besides the member columns.
OUTCOME_COLUMNS = ["label", "fate", "growth_rate"]
# The primary cycle, up to the body's half-turns (see delaymap.attractor.fate_family).
PRIMARY_FAMILY = "limit cycle about e1 (symmetric)"
# The simulated stability each label stands for (what the linear boundaries are made of).
STABILITY = {"converging": "stable", "periodic": "unstable", "divergent": "unstable",
             "undetermined": "undetermined"}


def primary(fate) -> np.ndarray:
    """Bool array: the fates that are the primary cycle (the family of the cycle about +e1
    born at the first loss of stability, either end of the axis, :data:`PRIMARY_FAMILY`)."""
    from .attractor import fate_family

    return np.array([fate_family(str(f)) == PRIMARY_FAMILY for f in np.asarray(fate)],
                    dtype=bool)


def result_columns(spec: SurveySpec) -> list[str]:
    """The chunk columns :func:`level_members` reads: member_id, tau, the spec's row columns
    and :data:`OUTCOME_COLUMNS`."""
    return ["member_id", "tau", *spec.row_columns, *OUTCOME_COLUMNS]


def differs(label: np.ndarray, fate: np.ndarray, growth: np.ndarray,
            primary_cycle: bool = True) -> np.ndarray:
    """Whether each member differs from the next one (same row, sorted by tau), shape
    (n - 1,): the simulated stability of its label, the sign of finite growth rates, or
    (with ``primary_cycle``) whether the fate is the primary cycle (where it starts or
    stops: the secondary boundary). Other changes of fate (a chaotic sea with periodic
    windows) are not bisected: no boundary of the report is made of them."""
    stab = np.array([STABILITY.get(str(x), str(x)) for x in np.asarray(label)], dtype=object)
    g = np.asarray(growth, dtype=float)
    with np.errstate(invalid="ignore"):
        flip = np.isfinite(g[1:]) & np.isfinite(g[:-1]) & (g[1:] * g[:-1] < 0)
    out = (stab[1:] != stab[:-1]) | flip
    if primary_cycle:
        on = primary(fate)
        out |= on[1:] != on[:-1]
    return out


def level_members(known: pd.DataFrame, first_id: int, spec: SurveySpec) -> pd.DataFrame:
    """The member table of the next refinement level.

    Args:
        known: the members of every earlier level (grid included), columns
            :func:`result_columns` of ``spec``.
        first_id: the id of the level's first member (n_members + members of earlier levels).
        spec: the survey (its row columns, and whether the primary cycle is bisected).

    Returns:
        Columns member_id, tau, the row columns (member_id consecutive from ``first_id``), one
        row per differing pair of tau-neighbours of a row, tau [time] the pair's midpoint;
        sorted by tau, then by row. Empty when nothing differs.
    """
    row = spec.row_columns
    known = known[spec.in_cone(known["member_id"].to_numpy())]  # no sphere-drawn histories
    s = known.sort_values([*row, "tau"], kind="stable").reset_index(drop=True)
    rows = s[row].to_numpy(dtype=float)
    same = np.all(rows[1:] == rows[:-1], axis=1)
    j = np.flatnonzero(same & differs(s["label"], s["fate"], s["growth_rate"],
                                      spec.refines_primary_cycle))
    tau = s["tau"].to_numpy(dtype=float)
    out = s.loc[j, row].reset_index(drop=True)
    out.insert(0, "tau", 0.5 * (tau[j] + tau[j + 1]))
    out = out.sort_values(["tau", *row], kind="stable").reset_index(drop=True)
    out.insert(0, "member_id", np.arange(first_id, first_id + len(out), dtype=np.int64))
    return out[["member_id", "tau", *row]]


def members_digest(table: pd.DataFrame) -> str:
    """16 hex digits of SHA-256 over a member table's ids (int64) and member columns
    (float64, in the table's column order), little-endian: what a level integrates."""
    h = hashlib.sha256(np.asarray(table["member_id"], dtype="<i8").tobytes())
    for col in table.columns.drop("member_id"):
        h.update(np.asarray(table[col], dtype="<f8").tobytes())
    return h.hexdigest()[:16]


def level_bounds(spec: SurveySpec, table: pd.DataFrame, max_memory: int) -> np.ndarray:
    """Chunk bounds into a level's (tau-sorted) member table: at most ``spec.chunk_size``
    members and ``max_memory`` estimated bytes per chunk, shape (n_chunks + 1,)."""
    from .backend import limits

    tau = table["tau"].to_numpy(dtype=float)
    if len(tau) == 0:
        return np.zeros(1, dtype=np.int64)
    nbytes, _ = tau_bytes(spec, tau)
    rows = plan_steps(tau, spec.T, spec.h).buffer_rows
    return cut_chunks(nbytes, rows, spec.chunk_size, max_memory,
                      limits(spec.arch).max_buffer_entries)


def linear_boundaries(tau: np.ndarray, simulated: np.ndarray,
                      growth: np.ndarray) -> list[dict]:
    """Every change of simulated stability along one row's members sorted by tau.

    Undetermined members are skipped for the change itself (stable next to unstable); its
    bracket is then the closest pair of neighbours between those two (undetermined ones
    included) whose measured growth rates have the signs of the change (negative then
    positive for a loss), with ``tau_zero`` the zero of the growth rate interpolated
    linearly between them; without such a pair the bracket is the stable / unstable pair
    and ``tau_zero`` NaN.

    Args:
        tau: delays [time], increasing, shape (n,); simulated: "stable", "unstable" or
            "undetermined", shape (n,); growth: measured growth rates [1/time], shape (n,).

    Returns:
        One dict per change: direction (+1 lost, -1 regained), lo, hi [time] (the bracket),
        tau_zero [time] (NaN where unknown), estimate [time] (tau_zero, else the bracket's
        midpoint).
    """
    tau, sim, g = np.asarray(tau, float), np.asarray(simulated), np.asarray(growth, float)
    known = np.flatnonzero(sim != "undetermined")
    out = []
    for a, b in zip(known[:-1], known[1:], strict=True):
        if sim[a] == sim[b]:
            continue
        direction = 1 if sim[b] == "unstable" else -1
        lo, hi, zero = float(tau[a]), float(tau[b]), np.nan
        with np.errstate(invalid="ignore"):
            pairs = [j for j in range(a, b) if np.isfinite(g[j]) and np.isfinite(g[j + 1])
                     and direction * g[j] < 0 < direction * g[j + 1]]
        if pairs:
            j = pairs[0]
            lo, hi = float(tau[j]), float(tau[j + 1])
            zero = float(tau[j] - g[j] * (tau[j + 1] - tau[j]) / (g[j + 1] - g[j]))
        out.append({"direction": direction, "lo": lo, "hi": hi, "tau_zero": zero,
                    "estimate": zero if np.isfinite(zero) else 0.5 * (lo + hi)})
    return out
