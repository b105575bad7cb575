"""Delay segments of one run as the initial histories of another (continuation in tau).

:func:`seed_segments` gathers the last delay segments of members of one or several resumable
runs, :func:`stretched_history` resamples segments onto the new members' step grids, and
:func:`with_fresh_tangents` gives the new members a fresh tangent pair; the launch itself is
:func:`delaymap.integrate.integrate_from_orbits`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .grid_point import GridPoint
from .result import EnsembleResult
from .validation import bad_value


def seed_segments(seeds: Sequence[tuple[EnsembleResult, int]]) -> tuple[GridPoint, np.ndarray]:
    """The grid points (history rows only; no tangents) of the seeds' members, in seed order,
    and their sources' delay steps N_s (n,), after checking every run can seed (resumable, ran
    to its T, delay > 0, status ok) and that all share one kernel."""
    groups: dict[int, tuple[EnsembleResult, list[int], list[int]]] = {}
    for pos, (res, i) in enumerate(seeds):
        groups.setdefault(id(res), (res, [], []))
        groups[id(res)][1].append(pos)
        groups[id(res)][2].append(int(i))
    first = seeds[0][0]
    parts, steps, order = [], [], []
    for res, pos, idx in groups.values():
        if res.grid is None or res.stopped_early:
            raise bad_value("source", "stopped early" if res.stopped_early else "no grid point",
                            "a result that ran to its T with resumable=True")
        kernel = (res.model, res.dtype, res.arch, res.layout, res.window_angle.shape[1],
                  res.crossings.shape[1])
        if kernel != (first.model, first.dtype, first.arch, first.layout,
                      first.window_angle.shape[1], first.crossings.shape[1]):
            raise bad_value("source", f"{res.dtype} {res.arch} {res.layout}",
                            "runs with one model, dtype, arch, layout, windows and crossings")
        idx = np.asarray(idx, dtype=np.int64)
        n = len(res.members)
        if ((idx < 0) | (idx >= n)).any():
            raise bad_value("index", int(idx[(idx < 0) | (idx >= n)][0]),
                            f"member indices in [0, {n})")
        if (res.members.tau[idx] <= 0).any():
            raise bad_value("tau", 0.0, "delays > 0 on both sides (a segment to stretch)")
        if (res.status[idx] != 0).any():
            raise bad_value("index", int(idx[res.status[idx] != 0][0]),
                            "members whose run has status ok")
        g = res.grid.take(idx)
        parts.append(GridPoint(g.node, g.y, g.f, g.count, g.rows))
        steps.append(res.plan.delay_steps[idx])
        order.extend(pos)
    joined = GridPoint(*(np.concatenate([getattr(g, k) for g in parts])
                         for k in ("node", "y", "f", "count", "rows")))
    back = np.argsort(np.asarray(order, dtype=np.int64), kind="stable")
    return joined.take(back), np.concatenate(steps)[back]


def stretched_history(rows: np.ndarray, n_source: np.ndarray, n_new: np.ndarray):
    """Delay segments resampled onto new step grids: ``rows`` ((sum of n_source + 1), 6), the
    (M, h dM/dt) rows of each source segment (nodes 0..N_s of it, member after member), to
    (sum of n_new + 1, 6) rows of segments of N_new steps, by the source's cubic Hermite
    interpolant at the same fraction of the segment (slopes scaled by N_s / N_new: h_new
    dM/dt_new = h_new (tau_s / tau_new) dM/dt_s). Also the end states (n, 3) and the start
    states (n, 3) of the segments."""
    n_source = np.asarray(n_source, dtype=np.int64)
    n_new = np.asarray(n_new, dtype=np.int64)
    first_src = np.cumsum(n_source + 1) - (n_source + 1)
    member = np.repeat(np.arange(len(n_new)), n_new + 1)
    j = np.arange(int((n_new + 1).sum())) - np.repeat(np.cumsum(n_new + 1) - (n_new + 1),
                                                      n_new + 1)
    x = j * n_source[member] / n_new[member]
    a = np.minimum(np.floor(x).astype(np.int64), n_source[member] - 1)
    th = (x - a)[:, None]
    ra, rb = rows[first_src[member] + a], rows[first_src[member] + a + 1]
    dim = rows.shape[1] // 2  # a row is (y, h dy/dt)
    ya, fa, yb, fb = ra[:, :dim], ra[:, dim:], rb[:, :dim], rb[:, dim:]
    t2, t3 = th * th, th * th * th
    value = (2 * t3 - 3 * t2 + 1) * ya + (t3 - 2 * t2 + th) * fa + (3 * t2 - 2 * t3) * yb + (
        t3 - t2) * fb
    slope = ((6 * t2 - 6 * th) * ya + (3 * t2 - 4 * th + 1) * fa + (6 * th - 6 * t2) * yb
             + (3 * t2 - 2 * th) * fb) * (n_source[member] / n_new[member])[:, None]
    out = np.hstack([value, slope])
    end = rows[first_src + n_source, :dim]
    return out, end, rows[first_src, :dim]


def with_fresh_tangents(start: GridPoint, u0: np.ndarray, l0: np.ndarray) -> GridPoint:
    """``start`` with a tangent pair: the directions u0 (n, 2, dim) constant over each
    history (slopes 0), derivatives l0 (n, 2, dim) at the node."""
    from .kernels.tables import state_tables

    tables = state_tables(u0.shape[2])
    TANGENT_ROW, TANGENT_STATE = tables.tangent_row, tables.tangent_state

    n = len(start.node)
    ts = np.zeros((n, TANGENT_STATE.size))
    for q, names in enumerate((("u1", "l1", "u1_hist", "u1_grid", "l1_grid"),
                               ("u2", "l2", "u2_hist", "u2_grid", "l2_grid"))):
        u, l, uh, ug, lg = names
        for name in (u, uh, ug):
            ts[:, TANGENT_STATE.span(name)] = u0[:, q]
        for name in (l, lg):
            ts[:, TANGENT_STATE.span(name)] = l0[:, q]
    member = np.repeat(np.arange(n), start.count)
    tr = np.zeros((len(member), TANGENT_ROW.size))
    tr[:, TANGENT_ROW.span("u1")] = u0[member, 0]
    tr[:, TANGENT_ROW.span("u2")] = u0[member, 1]
    return GridPoint(start.node, start.y, start.f, start.count, start.rows, ts, tr)
