"""The lane kernel layout's driver (arch=cpu): members sorted into groups of SIMD lanes
(:func:`lane_layout`), one lane-minor ring buffer per group (:mod:`delaymap.kernels.lanes`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import ndarray_pool
from .grid_point import history_counts
from .host_view import host_view
from .layouts import (
    LaunchInputs,
    RawFeatures,
    attractor_table,
    decode,
    float_table,
    item_size,
    launch_blocks,
    recording_table,
    state_table,
    tangent_tables,
)
from .plan import StepPlan
from .ring_rows import RingRows
from .status import Status


@dataclass(frozen=True)
class LaneLayout:
    """Members grouped into SIMD lanes for the CPU kernel (arrays of shape (G, lanes)).

    member: the member in each lane; groups not filled by members repeat their last member
    (its result is discarded), so every lane of every group computes. live: the lane whose
    result is kept (the first occurrence of each member). lane_of / group_of, shape (n,): where
    member i lives. A group holds tau = 0 members only, or members with N_max - 1 or N_max delay
    steps (ring of N_max + 2 nodes, shared row by row by the lanes).
    """

    member: np.ndarray
    live: np.ndarray
    group_of: np.ndarray
    lane_of: np.ndarray

    @property
    def groups(self) -> int:
        return int(self.member.shape[0])


# Largest difference of delay steps N within one lane group.
MAX_SPREAD = 32


def lane_layout(plan: StepPlan, lanes: int) -> LaneLayout:
    """Sort members by (delay steps, steps) and cut the order into groups of ``lanes``.

    Greedy over the sorted order: a new group starts when the current one is full, or when the
    next member's N exceeds the group's first N by more than MAX_SPREAD, or at the boundary
    between tau = 0 and tau > 0. Deterministic in the plan alone. The loop runs over distinct
    values of N, not over members. A group of N and N - 1 reads shared ring rows with
    per-lane selects; a wider one (sparse delays: refinement levels, continued subsets)
    gathers each lane's rows (kernels/lanes.py), so its lanes stay filled.
    """
    n_delay = plan.delay_steps
    order = np.lexsort((plan.steps, n_delay))
    values, counts = np.unique(n_delay[order], return_counts=True)
    sizes = []  # members per group, in order
    first, count = -1, 0  # the open group: its first N and its size
    for d, c in zip(values.tolist(), counts.tolist(), strict=True):
        if count and d <= first + MAX_SPREAD and (first == 0) == (d == 0):
            take = min(c, lanes - count)
            count += take
            c -= take
        if c:
            if count:
                sizes.append(count)
            full, rest = divmod(c, lanes)
            sizes.extend([lanes] * full)
            first, count = d, rest
            if rest == 0:
                first, count = -1, 0
        if count == lanes:
            sizes.append(count)
            first, count = -1, 0
    if count:
        sizes.append(count)
    sizes = np.array(sizes, dtype=np.int64)
    starts = np.concatenate([[0], np.cumsum(sizes)[:-1]])
    lane = np.arange(lanes)
    pos = starts[:, None] + np.minimum(lane[None, :], sizes[:, None] - 1)
    member = order[pos]
    live = lane[None, :] < sizes[:, None]
    group_of = np.empty(len(order), dtype=np.int64)
    lane_of = np.empty(len(order), dtype=np.int64)
    gg, ll = np.nonzero(live)
    group_of[member[gg, ll]] = gg
    lane_of[member[gg, ll]] = ll
    return LaneLayout(member, live, group_of, lane_of)


def run_lanes(inp: LaunchInputs) -> RawFeatures:
    """Members in SIMD lanes (arch=cpu)."""
    import taichi as ti

    from .kernels.lanes import get_lane_kernel
    from .kernels.ring_copy import get_ring_to_ring_kernel
    from .kernels.tables import (
        ACCUMULATORS,
        GROUP_SCALARS,
        INT_PARAMS,
        WINDOW_TRACK,
        section_columns,
    )

    STATE, TANGENT_ROW, width = inp.tables.state, inp.tables.tangent_row, inp.tables.ring_width
    kern = get_lane_kernel(inp.dtype, inp.model, inp.lyapunov)
    lanes = kern.lanes
    np_dt = np.float64 if inp.dtype == "float64" else np.float32
    ti_dt = ti.f64 if inp.dtype == "float64" else ti.f32
    plan = inp.plan
    lay = lane_layout(plan, lanes)
    mem = lay.member
    n_groups = lay.groups
    n_delay = plan.delay_steps[mem]
    n_max = n_delay.max(axis=1)
    is_ode = n_max == 0
    ring = np.where(is_ode, 1, n_max + 2)
    ring_rows = np.where(is_ode, 0, ring)
    offset = np.concatenate([[0], np.cumsum(ring_rows)[:-1]])
    has_rec = np.zeros(n_groups, dtype=np.int64)
    rec_slot = np.full(mem.shape, -1, dtype=np.int64)
    for slot, r in enumerate(inp.record):
        rec_slot[lay.group_of[r], lay.lane_of[r]] = slot
        has_rec[lay.group_of[r]] = 1
    G = GROUP_SCALARS
    gsc = np.zeros((n_groups, G.size), dtype=np.int64)
    gsc[:, G.at("offset")] = offset
    gsc[:, G.at("ring")] = ring
    gsc[:, G.at("n_max")] = n_max
    gsc[:, G.at("mixed")] = n_max - n_delay.min(axis=1)  # the group's spread of N
    gsc[:, G.at("ode")] = is_ode
    gsc[:, G.at("steps")] = plan.steps[mem].max(axis=1)
    gsc[:, G.at("rec")] = has_rec
    first = inp.first_steps()
    gsc[:, G.at("first")] = first[mem].min(axis=1)

    def by_lane(a):
        """Member rows (n, c) to group tables (G, c, lanes)."""
        return a[mem].transpose(0, 2, 1)

    gfp = by_lane(float_table(inp, kern.float_params))
    gip = np.zeros((n_groups, INT_PARAMS.size, lanes), dtype=np.int64)
    gip[:, INT_PARAMS.at("delay")] = n_delay
    gip[:, INT_PARAMS.at("steps")] = plan.steps[mem]
    gip[:, INT_PARAMS.at("rec")] = rec_slot
    gip[:, INT_PARAMS.at("first")] = first[mem]
    state = by_lane(state_table(inp))
    acc = np.zeros((inp.params.shape[0], ACCUMULATORS.size))
    acc[:, ACCUMULATORS.at("key")] = inp.key0
    acc[:, ACCUMULATORS.at("qmin")] = inp.q0
    acc[:, ACCUMULATORS.at("qmax")] = inp.q0
    acc[:, ACCUMULATORS.at("t_stop")] = np.nan
    total_rows = int(ring_rows.sum())

    vec = ti.types.vector(lanes, ti_dt)
    veci = ti.types.vector(lanes, ti.i32)

    tables = ndarray_pool.pool()  # tables of earlier runs, reused (see there)

    def to_dev(a, elem):
        """(..., lanes) array to an ndarray of lane vectors (elem None: plain, as is)."""
        if elem is None:
            nd = ti.ndarray(ti.i32 if a.dtype.kind == "i" else ti_dt, shape=a.shape)
        else:
            nd = tables.table(elem, a.shape[:-1])
        np.copyto(host_view(nd), a, casting="same_kind")  # in the table's dtype
        return nd

    def nan_dev(shape):
        # Tables that start as NaN throughout, filled in place (no host table of n rows).
        return tables.filled(vec, shape, np.nan)

    def zeros_dev(shape):
        return tables.filled(vec, shape, 0.0)

    def ring_zeros(columns):
        # A zeroed ring needs no host copy (node 0 is written in the kernel), which keeps the
        # peak memory at one copy of the history.
        return tables.ring(vec, max(total_rows, 1), columns)

    def history_rows(node, slots):
        """Ring row, lane and (member, place r) of the grid-point history nodes of the members
        in lane ``slots`` (flat (g, l) indices, (s,)): arrays of shape (m,)."""
        member = mem.ravel()[slots]
        n_s = plan.delay_steps[member]
        count = history_counts(n_s)
        g_s, lane_s = np.divmod(slots, lanes)  # per slot: no division per row
        ring_s = ring[g_s]
        # (k - N + r) mod ring, from the slot's first node: r <= N < ring, one wrap at most;
        # per-slot values repeated over the slot's rows (one pass each, no gathers)
        r = np.arange(int(count.sum())) - np.repeat(np.cumsum(count) - count, count)
        place = np.repeat(np.mod(node[member] - n_s, ring_s), count) + r
        ring_w = np.repeat(ring_s, count)
        place -= ring_w * (place >= ring_w)
        return (np.repeat(offset[g_s], count) + place, np.repeat(lane_s, count),
                np.repeat(member, count), r)

    copy_rows = get_ring_to_ring_kernel(inp.dtype)

    def ring_dev(columns, rows, lane, j, tangent):
        """A zeroed ring of ``columns`` values a row, with the start's history rows j (its
        tangent rows with ``tangent``) written at ring ``rows`` and ``lane`` (m,): copied on
        the device from the earlier run's ring where they are still there, else from the
        host."""
        nd = ring_zeros(columns)
        if not rows.size:
            return nd
        src = inp.start.history_in_ring(j, tangent)
        if src is not None and src[0].dtype == nd.dtype and src[0].n == nd.n:
            # The source of each destination (row, lane), -1 where none (the pairs are
            # distinct), for a copy parallel over the destination's rows.
            src_row = np.full((total_rows, lanes), -1, dtype=np.int32)
            src_lane = np.zeros((total_rows, lanes), dtype=np.int32)
            src_row[rows, lane], src_lane[rows, lane] = src[1], src[2]
            copy_rows(src[0], src_row, src_lane, nd)
        else:  # the (row, lane) pairs are distinct (ring[g] > N + 1 rows a group)
            values = inp.start.tangent_history(j) if tangent else inp.start.history(j)
            host_view(nd)[rows, :, lane] = np.asarray(values, dtype=np_dt)
        return nd

    tbuf_dev = None
    if inp.start is not None and total_rows:  # every lane, part groups' repeats too
        rows, lane, member, r = history_rows(inp.start.node, np.arange(mem.size))
        src = np.cumsum(inp.start.count) - inp.start.count  # member i's first history row
        j = src[member] + r
        buf_dev = ring_dev(width, rows, lane, j, False)
        if inp.lyapunov:
            tbuf_dev = ring_dev(TANGENT_ROW.size, rows, lane, j, True)
    else:
        buf_dev = ring_zeros(width)
    dev = {
        "gsc": to_dev(gsc, None), "gfp": to_dev(gfp, vec), "gip": to_dev(gip, veci),
        "state": to_dev(state, vec), "buf": buf_dev,
        "win_key": zeros_dev((n_groups, inp.n_windows)), "acc": to_dev(by_lane(acc), vec),
        "wtrack": to_dev(np.zeros((n_groups, WINDOW_TRACK.size, lanes), dtype=np.int32), veci),
        "cross_t": nan_dev((n_groups, inp.n_crossings)),
        "cross_n": to_dev(np.zeros((n_groups, lanes), dtype=np.int32), veci),
        "status": to_dev(np.full((n_groups, lanes), int(Status.OK), dtype=np.int32), veci),
        "rec": to_dev(recording_table(inp), None),
    }
    att = attractor_table(inp)
    sec_columns = section_columns(inp.n_crossings).size
    tstate, lyf = tangent_tables(inp)
    if inp.lyapunov:
        dev["tstate"] = to_dev(by_lane(tstate), vec)
        dev["tbuf"] = ring_zeros(TANGENT_ROW.size) if tbuf_dev is None else tbuf_dev
        dev["lyf"] = to_dev(by_lane(lyf), vec)
    else:  # one dummy row each
        dev["tstate"] = zeros_dev(tstate.shape)
        dev["tbuf"] = zeros_dev((1, TANGENT_ROW.size))
        dev["lyf"] = zeros_dev(lyf.shape)
    dev["att"] = to_dev(by_lane(att), vec)
    dev["sec"] = nan_dev((n_groups, sec_columns))
    dev["cross3_n"] = to_dev(np.zeros((n_groups, lanes), dtype=np.int32), veci)
    args = list(dev.values())

    def launch(k0, k1):
        kern.advance(k0, k1, inp.T, inp.t_start, inp.n_windows, inp.record_stride, *args)

    with kern.compiling():
        stopped = launch_blocks(launch, plan, inp.block_steps, inp.callback, first)
    ti.sync()
    g_of, l_of = lay.group_of, lay.lane_of
    history = tangent_history = None
    held = set()  # rings left to the result's history rows (read where asked: RingRows)
    if inp.resumable:
        h_rows, h_lane, _, _ = history_rows(np.maximum(plan.steps - 1, 0), g_of * lanes + l_of)
        history = RingRows(dev["buf"], h_rows, h_lane)
        held.add("buf")
        if inp.lyapunov:
            tangent_history = RingRows(dev["tbuf"], h_rows, h_lane)
            held.add("tbuf")

    def member_rows(name, kind):
        # The members' rows taken from the table in place, then the (exact) conversion.
        a = host_view(dev[name])
        if a.ndim == 3:  # (G, c, lanes)
            return a[g_of, :, l_of].astype(kind)
        return a[g_of, l_of].astype(kind)

    item = item_size(inp.dtype)
    fixed = item * (gfp.shape[1] + STATE.size + ACCUMULATORS.size + inp.n_windows
                    + inp.n_crossings + att.shape[1] + sec_columns) + 4 * (
                        INT_PARAMS.size + WINDOW_TRACK.size + 3)
    row_values = width + (TANGENT_ROW.size if inp.lyapunov else 0)
    if inp.lyapunov:
        fixed += item * (tstate.shape[1] + lyf.shape[1])
    group_bytes = ring_rows * row_values * lanes * item + lanes * fixed + 4 * G.size
    bpm = (group_bytes / lay.live.sum(axis=1))[g_of]
    f64, i64 = np.float64, np.int64
    try:
        return decode(inp, member_rows("state", f64), member_rows("acc", f64),
                      member_rows("wtrack", i64), member_rows("win_key", f64),
                      member_rows("cross_t", np_dt), member_rows("cross_n", i64),
                      member_rows("status", i64), host_view(dev["rec"]).astype(f64), stopped,
                      bpm, member_rows("lyf", f64) if inp.lyapunov else None,
                      member_rows("att", f64), member_rows("sec", np_dt),
                      member_rows("cross3_n", i64), history,
                      member_rows("tstate", f64) if inp.lyapunov else None, tangent_history)
    finally:
        tables.give_back(v for k, v in dev.items() if k not in held)
