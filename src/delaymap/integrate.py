"""Integrate an ensemble of delayed rigid bodies (eq. 6.6) in the Taichi kernels.

One entry point, :func:`integrate_ensemble`. It validates everything in Python, lays out the
per-member steps and ring buffers (see ``delaymap.kernels.ensemble`` for the scheme), advances
all members block by block (a callback between blocks drives progress bars and early stopping)
and returns the streaming features as an :class:`EnsembleResult`.
"""

from __future__ import annotations

import contextlib
import math
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from . import backend
from .errors import bad_value
from .members import Members, make_members

STATUS_NAMES = {0: "ok", 1: "non-finite"}

# Delays shorter than this fraction of h get h_i = tau (one step per delay) and cost T / tau
# steps; below it we refuse, since such a member is better treated as tau = 0.
MIN_TAU_OVER_H = 1e-3
# Relative slack when counting whole steps in [0, T] (so T = n h exactly is n steps, not n + 1).
STEP_COUNT_SLACK = 1e-9


@dataclass(frozen=True)
class StepPlan:
    """Per-member step layout, arrays of shape (n,).

    h [time]: step; delay_steps: N = tau / h (0 for tau = 0); steps: number of steps to T;
    last [time]: length of the final step (<= h, so the run ends at t = T exactly);
    buffer_rows: ring-buffer length N + 2 (0 for tau = 0); offset: first row in the flat table.
    """

    h: np.ndarray
    delay_steps: np.ndarray
    steps: np.ndarray
    last: np.ndarray
    buffer_rows: np.ndarray
    offset: np.ndarray

    @property
    def member_steps(self) -> int:
        return int(self.steps.sum())


@dataclass
class EnsembleResult:
    """Streaming features of an integrated ensemble.

    Attributes:
        members: the member parameters.
        T: final time; every member's state is at exactly t = T.
        final_state: M(T), shape (n, 3).
        window_angle: max deviation angle [rad] from e1 in each of K equal windows of [0, T],
            shape (n, K).
        initial_angle: deviation angle at t = 0 [rad] (= |eps| folded to [0, pi]), shape (n,).
        last_window_max_abs: max |M2| and |M3| over the last window, shape (n, 2).
        crossings: times of the last C upward zero crossings of M2, oldest first, NaN-padded,
            shape (n, C); crossing_count: how many there were in all, shape (n,).
        norm_drift: max_t | |M(t)| / m - 1 |, shape (n,).
        energy_final: sum M_i^2 / (2 I_i) at T, shape (n,).
        status: 0 ok, 1 non-finite (the member stopped there), shape (n,).
        plan: the step layout; bytes_per_member: memory held per member during the run.
        trajectories: for recorded members, {member index: DataFrame(t, M1, M2, M3)}.
    """

    members: Members
    T: float
    final_state: np.ndarray
    window_angle: np.ndarray
    initial_angle: np.ndarray
    last_window_max_abs: np.ndarray
    crossings: np.ndarray
    crossing_count: np.ndarray
    norm_drift: np.ndarray
    energy_final: np.ndarray
    status: np.ndarray
    plan: StepPlan
    bytes_per_member: np.ndarray
    dtype: str
    arch: str
    stopped_early: bool = False
    trajectories: dict[int, pd.DataFrame] = field(default_factory=dict)

    @property
    def status_name(self) -> np.ndarray:
        return np.array([STATUS_NAMES[int(s)] for s in self.status])

    def features_frame(self) -> pd.DataFrame:
        """The features as one flat DataFrame, one row per member (members' columns first)."""
        df = self.members.to_frame()
        df["M1_T"], df["M2_T"], df["M3_T"] = self.final_state.T
        for k in range(self.window_angle.shape[1]):
            df[f"win_angle_{k}"] = self.window_angle[:, k]
        df["initial_angle"] = self.initial_angle
        df["last_abs_M2"], df["last_abs_M3"] = self.last_window_max_abs.T
        for c in range(self.crossings.shape[1]):
            df[f"crossing_{c}"] = self.crossings[:, c]
        df["crossing_count"] = self.crossing_count
        df["norm_drift"] = self.norm_drift
        df["energy_final"] = self.energy_final
        df["status"] = self.status_name
        df["h_member"] = self.plan.h
        df["steps"] = self.plan.steps
        return df


@dataclass(frozen=True)
class BlockProgress:
    """Passed to the callback after each block: steps done (max over members) and totals."""

    step: int
    max_steps: int
    member_steps_done: int
    member_steps_total: int


def plan_steps(tau: np.ndarray, T: float, h: float) -> StepPlan:
    """Per-member steps aligned to the delay: h_i = tau_i / ceil(tau_i / h).

    Rules: tau = 0 steps with h (plain ODE, no buffer); 0 < tau < h steps with h_i = tau (one
    step per delay, so cost grows as T / tau); tau < MIN_TAU_OVER_H * h is refused.
    """
    tau = np.asarray(tau, dtype=np.float64)
    tiny = (tau > 0) & (tau < MIN_TAU_OVER_H * h)
    if tiny.any():
        raise bad_value(
            "tau", float(tau[tiny][0]), f"0 or >= {MIN_TAU_OVER_H:g} * h = {MIN_TAU_OVER_H * h:g}"
        )
    delay_steps = np.where(tau > 0, np.ceil(tau / h * (1 - STEP_COUNT_SLACK)), 0).astype(np.int64)
    delay_steps = np.where(tau > 0, np.maximum(delay_steps, 1), 0)
    h_member = np.where(delay_steps > 0, tau / np.maximum(delay_steps, 1), h)
    steps = np.maximum(np.ceil(T / h_member * (1 - STEP_COUNT_SLACK)), 1).astype(np.int64)
    last = T - (steps - 1) * h_member
    rows = np.where(delay_steps > 0, delay_steps + 2, 0)
    offset = np.concatenate([[0], np.cumsum(rows)[:-1]])
    if (tau > 0).any() and (tau[tau > 0] < h).any():
        slow = tau[(tau > 0) & (tau < h)]
        if (slow < 0.01 * h).any():
            warnings.warn(
                f"tau = {slow.min():g} < h / 100: these members step with h_i = tau and cost "
                f"{h / slow.min():.0f} times as many steps",
                stacklevel=3,
            )
    return StepPlan(h_member, delay_steps, steps, last, rows, offset)


def bytes_per_member(plan: StepPlan, dtype: str, n_windows: int, n_crossings: int) -> np.ndarray:
    """Bytes held on the device per member, the larger of the two kernels' layouts (an estimate
    for sizing chunks; ``EnsembleResult.bytes_per_member`` is what a run actually held).

    History: N + 2 rows of 6 values (one member per thread), at most N + 3 in the CPU lane
    layout (a group shares the ring of its largest N, and lanes differ by at most one step);
    lanes left empty in a group's last slots add to this for small ensembles. Fixed: state,
    parameters and features (lane layout: 26 + 6 + 5 + K + C values and 7 int32).
    """
    item = 8 if dtype == "float64" else 4
    fixed = item * (26 + 6 + 5 + n_windows + n_crossings) + 4 * 7
    rows = np.where(plan.buffer_rows > 0, plan.buffer_rows + 1, 0)
    return rows * 6 * item + fixed


def integrate_ensemble(
    members: Members | pd.DataFrame,
    *,
    T: float,
    h: float = 0.01,
    dtype: str = "float64",
    arch: str = "cpu",
    n_windows: int = 20,
    n_crossings: int = 8,
    block_steps: int | None = None,
    callback: Callable[[BlockProgress], bool | None] | None = None,
    record: Sequence[int] = (),
    record_stride: int = 10,
) -> EnsembleResult:
    """Integrate every member of the ensemble from t = 0 to t = T.

    Args:
        members: a :class:`Members` (see :func:`make_members`) or a DataFrame of its columns.
        T: final time > 0 [time].
        h: largest step > 0 [time]; member i steps with h_i = tau_i / ceil(tau_i / h).
        dtype: "float64" (default) or "float32".
        arch: "cpu" (default), "cuda", "vulkan" or "metal".
        n_windows: K, number of equal windows of [0, T] for the deviation maxima (>= 2).
        n_crossings: C, how many of the last upward M2 zero crossings to keep (>= 2).
        block_steps: steps per kernel launch (default: per arch, see ``delaymap.backend``).
        callback: called after every block with a :class:`BlockProgress`; returning True stops
            the integration early (``stopped_early`` is then set and states are not at T).
        record: member indices whose trajectory is kept every ``record_stride`` steps.

    Returns:
        EnsembleResult with shapes documented there.
    """
    if not isinstance(members, Members):
        members = make_members(members)
    T = _positive_finite(T, "T")
    h = _positive_finite(h, "h")
    backend.check_dtype(dtype)
    backend.check_arch(arch)
    n_windows = _int_at_least(n_windows, "n_windows", 2)
    n_crossings = _int_at_least(n_crossings, "n_crossings", 2)
    record_stride = _int_at_least(record_stride, "record_stride", 1)
    lim = backend.limits(arch)
    block_steps = _int_at_least(lim.block_steps if block_steps is None else block_steps,
                                "block_steps", 1)
    n = len(members)
    record = [int(r) for r in record]
    for r in record:
        if not 0 <= r < n:
            raise bad_value("record", r, f"member indices in [0, {n})")
    plan = plan_steps(members.tau, T, h)
    total_rows = int(plan.buffer_rows.sum())
    if total_rows > lim.max_buffer_entries:
        raise bad_value(
            "members", f"{total_rows} history rows",
            f"at most {lim.max_buffer_entries} per launch on arch={arch}: use smaller chunks",
        )
    if int(plan.steps.max()) >= 2**31 - 1:
        raise bad_value("T / h", float(plan.steps.max()), "fewer than 2**31 steps per member")

    backend.ensure_backend(arch)

    inertia = members.inertia
    m0 = members.initial_state()
    d0 = np.cross(m0, m0 / inertia)
    f0 = np.cross(m0, m0 / inertia) + members.alpha[:, None] * np.cross(m0, d0)
    key0 = _angle_key(m0)
    q0 = np.sum(m0 * m0, axis=1) / members.m**2
    run = _run_lanes if lim.kernel == "lanes" else _run_scalar
    out, stopped, bpm = run(members, plan, T, dtype, n_windows, n_crossings, block_steps,
                            callback, record, record_stride, m0, d0, f0, key0, q0)

    final_state = out["state"]
    crossings = _unroll_ring(out["cross_t"], out["cross_n"])
    qmin, qmax = out["qrange"][:, 0], out["qrange"][:, 1]
    drift = np.maximum(np.abs(np.sqrt(qmax) - 1.0), np.abs(1.0 - np.sqrt(np.maximum(qmin, 0))))
    energy = 0.5 * np.sum(final_state**2 / inertia, axis=1)
    window_angle = _key_to_angle(out["win_key"])
    window_angle[:, 0] = np.maximum(window_angle[:, 0], _key_to_angle(key0))
    trajectories = {}
    for slot, r in enumerate(record):
        samples = out["rec"][slot]
        t = np.arange(samples.shape[0]) * record_stride * plan.h[r]
        keep = np.isfinite(samples[:, 0]) & (t <= T * (1 + 1e-12))
        trajectories[r] = pd.DataFrame(
            {"t": t[keep], "M1": samples[keep, 0], "M2": samples[keep, 1], "M3": samples[keep, 2]}
        )
    return EnsembleResult(
        members=members, T=T, final_state=final_state, window_angle=window_angle,
        initial_angle=_key_to_angle(key0), last_window_max_abs=out["last_amp"],
        crossings=crossings, crossing_count=out["cross_n"], norm_drift=drift,
        energy_final=energy, status=out["status"], plan=plan, bytes_per_member=bpm,
        dtype=dtype, arch=arch, stopped_early=stopped, trajectories=trajectories,
    )


def _launch_blocks(launch, plan: StepPlan, block_steps: int, callback) -> bool:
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


def _run_scalar(members, plan, T, dtype, n_windows, n_crossings, block_steps, callback, record,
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

    stopped = _launch_blocks(launch, plan, block_steps, callback)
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


def _run_lanes(members, plan, T, dtype, n_windows, n_crossings, block_steps, callback, record,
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
        stopped = _launch_blocks(launch, plan, block_steps, callback)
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


def _angle_key(y: np.ndarray) -> np.ndarray:
    rho2 = y[:, 1] ** 2 + y[:, 2] ** 2
    s = rho2 / (rho2 + y[:, 0] ** 2)
    return np.where(y[:, 0] < 0, 2.0 - s, s)


def _key_to_angle(key: np.ndarray) -> np.ndarray:
    key = np.clip(key, 0.0, 2.0)
    low = np.arcsin(np.sqrt(np.minimum(key, 1.0)))
    high = np.pi - np.arcsin(np.sqrt(np.clip(2.0 - key, 0.0, 1.0)))
    return np.where(key <= 1.0, low, high)


def _unroll_ring(ring: np.ndarray, count: np.ndarray) -> np.ndarray:
    """Ring of the last C values (slot = index mod C) to oldest-first rows, NaN-padded."""
    n, c = ring.shape
    out = np.full((n, c), np.nan)
    for j in range(c):
        # j-th oldest of the kept ones: index count - kept + j
        kept = np.minimum(count, c)
        idx = count - kept + j
        valid = j < kept
        out[valid, j] = ring[valid, idx[valid] % c]
    return out


def _positive_finite(x, name: str) -> float:
    try:
        v = float(x)
    except (TypeError, ValueError):
        raise bad_value(name, x, "a positive finite number") from None
    if not (math.isfinite(v) and v > 0):
        raise bad_value(name, x, "a positive finite number")
    return v


def _int_at_least(x, name: str, lo: int) -> int:
    if isinstance(x, bool) or not isinstance(x, (int, np.integer)) or x < lo:
        raise bad_value(name, x, f"an integer >= {lo}")
    return int(x)
