"""Kernel layouts: how :func:`delaymap.integrate_ensemble` lays members out and drives launches.

- :func:`run_scalar`: one member per thread (GPU arches), the kernel ``advance``; ring buffers
  in one flat table with per-member offsets.
- :func:`run_lanes`: members in SIMD lanes of 8 (float64) or 16 (float32) per thread (arch=cpu),
  the kernel ``advance_lanes``; members sorted into groups by :func:`lane_layout`, one
  lane-minor ring buffer per group.

Which arch uses which is chosen in :mod:`delaymap.backend` (``BackendLimits.kernel``). Both
return the raw feature arrays in member order, whether the run stopped early, and the bytes per
member; :func:`delaymap.integrate.integrate_ensemble` turns them into an ``EnsembleResult``.
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .plan import StepPlan


@dataclass(frozen=True)
class BlockProgress:
    """Passed to the callback after each block: steps done (max over members) and totals."""

    step: int
    max_steps: int
    member_steps_done: int
    member_steps_total: int


def launch_blocks(launch, plan: StepPlan, block_steps: int, callback) -> bool:
    """Advance block by block; returns True when the callback stopped the run early."""
    max_steps = int(plan.steps.max())
    total = plan.member_steps
    for k0 in range(0, max_steps, block_steps):
        k1 = min(k0 + block_steps, max_steps)
        launch(k0, k1)
        if callback is not None:
            done = int(np.minimum(plan.steps, k1).sum())
            if callback(BlockProgress(k1, max_steps, done, total)) and k1 < max_steps:
                return True
    return False


def run_scalar(members, plan, T, dtype, n_windows, n_crossings, block_steps, callback, record,
                record_stride, m0, d0, f0, key0, q0):
    """One member per thread (GPU arches): the kernel ``advance``."""
    import taichi as ti

    from .kernels.ensemble import N_FP, N_IP, STATUS_OK, get_kernels

    kern = get_kernels(dtype)
    np_dt = np.float64 if dtype == "float64" else np.float32
    ti_dt = ti.f64 if dtype == "float64" else ti.f32
    n = len(members)
    total_rows = int(plan.buffer_rows.sum())

    fp = np.zeros((n, N_FP))
    fp[:, 0] = members.alpha
    fp[:, 1:4] = 1.0 / members.inertia
    fp[:, 4] = plan.h
    fp[:, 5] = plan.last
    fp[:, 6] = 1.0 / members.m**2
    rec_slot = np.full(n, -1, dtype=np.int64)
    rec_slot[record] = np.arange(len(record))
    ip = np.stack(
        [plan.delay_steps, plan.steps, plan.offset, plan.buffer_rows, rec_slot], axis=1
    ).astype(np.int32)
    assert ip.shape[1] == N_IP
    buf = np.zeros((max(total_rows, 1), 6))
    has_buf = plan.buffer_rows > 0
    buf[plan.offset[has_buf], :3] = m0[has_buf]
    buf[plan.offset[has_buf], 3:] = f0[has_buf]
    n_rec_samples = int(plan.steps.max() // record_stride) + 1 if record else 1
    rec = np.full((max(len(record), 1), n_rec_samples, 3), np.nan)
    rec[: len(record), 0, :] = m0[record] if record else 0.0

    win_key = np.zeros((n, n_windows))
    win_key[:, 0] = key0
    arrays = {
        "fp": fp, "ip": ip, "m0": m0, "state": m0.copy(), "deriv": f0, "buf": buf,
        "win_key": win_key, "last_amp": np.zeros((n, 2)),
        "cross_t": np.full((n, n_crossings), np.nan), "cross_n": np.zeros(n, dtype=np.int32),
        "qrange": np.stack([q0, q0], axis=1),
        "status": np.full(n, STATUS_OK, dtype=np.int32), "rec": rec,
    }
    dev = {}
    for name, a in arrays.items():
        is_int = a.dtype.kind == "i"
        nd = ti.ndarray(ti.i32 if is_int else ti_dt, shape=a.shape)
        nd.from_numpy(a.astype(np.int32 if is_int else np_dt))
        dev[name] = nd

    def launch(k0, k1):
        kern.advance(k0, k1, T, n_windows, record_stride, *(dev[name] for name in arrays))

    stopped = launch_blocks(launch, plan, block_steps, callback)
    ti.sync()
    out = {name: dev[name].to_numpy().astype(np.float64 if name not in ("ip", "cross_n", "status")
                                              else np.int64) for name in
           ("state", "win_key", "last_amp", "cross_t", "cross_n", "qrange", "status", "rec")}
    item = 8 if dtype == "float64" else 4
    fixed = item * (7 + 3 * 3 + n_windows + 2 + n_crossings + 2) + 4 * (5 + 2)
    return out, stopped, plan.buffer_rows * 6 * item + fixed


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


def lane_layout(plan: StepPlan, lanes: int) -> LaneLayout:
    """Sort members by (delay steps, steps) and cut the order into groups of ``lanes``.

    Greedy over the sorted order: a new group starts when the current one is full, or when the
    next member's N exceeds the group's first N by more than one (so history stays within
    N + 3 rows per member), or at the boundary between tau = 0 and tau > 0. Deterministic in the
    plan alone. The loop runs over distinct values of N, not over members.
    """
    n_delay = plan.delay_steps
    order = np.lexsort((plan.steps, n_delay))
    values, counts = np.unique(n_delay[order], return_counts=True)
    sizes = []  # members per group, in order
    first, count = -1, 0  # the open group: its first N and its size
    for d, c in zip(values.tolist(), counts.tolist(), strict=True):
        if count and d <= first + 1 and (first == 0) == (d == 0):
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


def _hermite_weights(s: np.ndarray) -> np.ndarray:
    """Cubic Hermite basis at fraction s, multiplying (y_a, h f_a, y_b, h f_b): shape (4, ...)."""
    s2, s3 = s * s, s * s * s
    return np.stack([2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s, 3 * s2 - 2 * s3, s3 - s2])


@contextlib.contextmanager
def _vector_codegen():
    """Compile the lane kernel with Taichi's matrices kept as LLVM vectors, without fast-math.

    ``real_matrix_scalarize=False``: scalarised (Taichi's default) the lane vectors become
    separate scalars that LLVM 15 does not re-vectorise; kept as vectors, each lane operation is
    one SIMD instruction (2 to 2.5x faster). ``fast_math=False``: with reassociation allowed,
    LLVM may compile copies of the same expression differently (after unswitching the loop on a
    group property such as "mixed"), which would make a member's bits depend on its lane-mates;
    without it the same inputs give the same bits on every path (measured: no speed cost).
    Both settings are read at compile time only and restored afterwards.
    """
    import taichi as ti

    cfg = ti.lang.impl.current_cfg()
    old = cfg.real_matrix_scalarize, cfg.fast_math
    cfg.real_matrix_scalarize = False
    cfg.fast_math = False
    try:
        yield
    finally:
        cfg.real_matrix_scalarize, cfg.fast_math = old


def run_lanes(members, plan, T, dtype, n_windows, n_crossings, block_steps, callback, record,
               record_stride, m0, d0, f0, key0, q0):
    """Members in SIMD lanes (arch=cpu): the kernel ``advance_lanes``."""
    import taichi as ti

    from .kernels import ensemble as ke

    kern = ke.get_kernels(dtype)
    lanes = kern.lanes
    np_dt = np.float64 if dtype == "float64" else np.float32
    ti_dt = ti.f64 if dtype == "float64" else ti.f32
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
    for slot, r in enumerate(record):
        rec_slot[lay.group_of[r], lay.lane_of[r]] = slot
        has_rec[lay.group_of[r]] = 1
    gsc = np.stack([offset, ring, n_max, (n_delay.min(axis=1) < n_max).astype(np.int64),
                    is_ode.astype(np.int64), plan.steps[mem].max(axis=1), has_rec], axis=1)
    assert gsc.shape[1] == ke.N_GS

    h_m, last_m = plan.h[mem], plan.last[mem]
    gfp = np.zeros((n_groups, ke.N_LF, lanes))
    gfp[:, ke.LF_ALPHA] = members.alpha[mem]
    inv = 1.0 / members.inertia
    for c in range(3):
        gfp[:, ke.LF_INV1 + c] = inv[mem, c]
        gfp[:, ke.LF_DH1 + c] = d0[mem, c]
    gfp[:, ke.LF_H] = h_m
    gfp[:, ke.LF_LAST] = last_m
    gfp[:, ke.LF_M2INV] = 1.0 / members.m[mem] ** 2
    gfp[:, ke.LF_WMID:ke.LF_WMID + 4] = _hermite_weights(np.full(mem.shape, 0.5)).transpose(1, 0, 2)
    gfp[:, ke.LF_WEND:ke.LF_WEND + 4] = _hermite_weights(np.ones(mem.shape)).transpose(1, 0, 2)
    theta = last_m / h_m
    gfp[:, ke.LF_WMID_LAST:ke.LF_WMID_LAST + 4] = _hermite_weights(0.5 * theta).transpose(1, 0, 2)
    gfp[:, ke.LF_WEND_LAST:ke.LF_WEND_LAST + 4] = _hermite_weights(theta).transpose(1, 0, 2)
    gip = np.stack([n_delay, plan.steps[mem], rec_slot], axis=1)
    assert gip.shape[1] == ke.N_LI

    state = np.concatenate([m0[mem], f0[mem]], axis=2).transpose(0, 2, 1)  # (G, 6, L)
    total_rows = int(ring_rows.sum())
    acc = np.zeros((n_groups, ke.N_AC, lanes))
    acc[:, ke.AC_KEY] = key0[mem]
    acc[:, ke.AC_QMIN] = q0[mem]
    acc[:, ke.AC_QMAX] = q0[mem]
    n_rec_samples = int(plan.steps.max() // record_stride) + 1 if record else 1
    rec = np.full((max(len(record), 1), n_rec_samples, 3), np.nan)
    rec[: len(record), 0, :] = m0[record] if record else 0.0

    vec = ti.types.vector(lanes, ti_dt)
    veci = ti.types.vector(lanes, ti.i32)

    def to_dev(a, elem):
        """(..., lanes) array to an ndarray of lane vectors (elem None: plain, as is)."""
        if elem is None:
            nd = ti.ndarray(ti.i32 if a.dtype.kind == "i" else ti_dt, shape=a.shape)
        else:
            nd = ti.ndarray(elem, shape=a.shape[:-1])
        kind = np.int32 if (elem is veci or a.dtype.kind == "i") else np_dt
        nd.from_numpy(np.ascontiguousarray(a, dtype=kind))
        return nd

    def zeros_dev(shape):
        # Taichi ndarrays start zeroed; the ring needs no host copy (node 0 is written in the
        # kernel), which keeps the peak memory at one copy of the history.
        return ti.ndarray(vec, shape=shape)

    dev = {
        "gsc": to_dev(gsc, None), "gfp": to_dev(gfp, vec), "gip": to_dev(gip, veci),
        "state": to_dev(state, vec), "buf": zeros_dev((max(total_rows, 1), 6)),
        "win_key": zeros_dev((n_groups, n_windows)), "acc": to_dev(acc, vec),
        "wtrack": to_dev(np.zeros((n_groups, ke.N_WT, lanes), dtype=np.int32), veci),
        "cross_t": to_dev(np.full((n_groups, n_crossings, lanes), np.nan), vec),
        "cross_n": to_dev(np.zeros((n_groups, lanes), dtype=np.int32), veci),
        "status": to_dev(np.full((n_groups, lanes), ke.STATUS_OK, dtype=np.int32), veci),
        "rec": to_dev(rec, None),
    }
    args = list(dev.values())

    def launch(k0, k1):
        kern.advance_lanes(k0, k1, T, n_windows, record_stride, *args)

    with _vector_codegen():
        stopped = launch_blocks(launch, plan, block_steps, callback)
    ti.sync()
    g_of, l_of = lay.group_of, lay.lane_of
    st = dev["state"].to_numpy().astype(np.float64)
    accs = dev["acc"].to_numpy().astype(np.float64)
    wt = dev["wtrack"].to_numpy().astype(np.int64)
    win = dev["win_key"].to_numpy().astype(np.float64)  # (G, K, L)
    gg, ll = np.meshgrid(np.arange(n_groups), np.arange(lanes), indexing="ij")
    win[gg, wt[:, ke.WT_CUR], ll] = accs[:, ke.AC_KEY]
    in_last = (wt[:, ke.WT_CUR] == n_windows - 1)[:, None, :]
    last_amp = np.where(in_last, accs[:, [ke.AC_AMP2, ke.AC_AMP3]], 0.0)
    out = {
        "state": st[g_of, :3, l_of],
        "win_key": win[g_of, :, l_of],
        "last_amp": last_amp[g_of, :, l_of],
        "cross_t": dev["cross_t"].to_numpy().astype(np.float64)[g_of, :, l_of],
        "cross_n": dev["cross_n"].to_numpy().astype(np.int64)[g_of, l_of],
        "qrange": accs[:, [ke.AC_QMIN, ke.AC_QMAX]][g_of, :, l_of],
        "status": dev["status"].to_numpy().astype(np.int64)[g_of, l_of],
        "rec": dev["rec"].to_numpy().astype(np.float64),
    }
    item = 8 if dtype == "float64" else 4
    fixed = item * (ke.N_LF + 6 + ke.N_AC + n_windows + n_crossings) + 4 * (ke.N_LI + ke.N_WT + 2)
    group_bytes = ring_rows * 6 * lanes * item + lanes * fixed + 4 * ke.N_GS
    bpm = (group_bytes / lay.live.sum(axis=1))[g_of]
    return out, stopped, bpm
