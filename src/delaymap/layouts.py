"""Kernel layouts: how members are laid out in the kernels' tables, and the launch loop.

- ``"scalar"`` (:func:`run_scalar`): one member per thread (GPU arches), the kernel of
  :mod:`delaymap.kernels.scalar`; ring buffers in one flat table with per-member offsets.
- ``"lanes"`` (:func:`run_lanes`): members in SIMD lanes of 8 (float64) or 16 (float32) per
  thread (arch=cpu), the kernel of :mod:`delaymap.kernels.lanes`; members sorted into groups by
  :func:`lane_layout`, one lane-minor ring buffer per group.

Both take a :class:`LaunchInputs` and return :class:`RawFeatures` in member order; the per-member
float table is built once (:func:`float_table`) for both. Which arch uses which layout by default
is :func:`delaymap.backend.default_layout`; ``integrate_ensemble(layout=...)`` overrides it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .plan import StepPlan
from .status import Status


@dataclass(frozen=True)
class BlockProgress:
    """Passed to the callback after each block: steps done (max over members) and totals."""

    step: int
    max_steps: int
    member_steps_done: int
    member_steps_total: int


@dataclass(frozen=True)
class GridPoint:
    """Where each member's run continues from: the last node on its step grid.

    A run ends exactly at T with a shortened final step; that step started at node k = steps - 1
    (t = k h_i), the last node of the member's grid t = j h_i. node (n,) int64: k; y, f (n, dim):
    y and dy/dt at node k; count (n,) int64: history rows per member, N_i + 1 (0 for tau = 0);
    rows (sum of count, 2 dim): (y, h_i dy/dt) at nodes k - N_i, ..., k, member after member (the
    rows the steps from node k on read; nodes before t = 0 are never read, the constant history
    is). With the Lyapunov exponents also the tangent pair: tangent (n, TANGENT_STATE.size), the
    kernels' tangent state at node k (the ``*_grid`` columns in place of the current ones), and
    tangent_rows (sum of count, TANGENT_ROW.size), the tangent ring at the same nodes. Taken
    after runs with ``resumable``, meaningful for members that ran to T with status ok.
    """

    node: np.ndarray
    y: np.ndarray
    f: np.ndarray
    count: np.ndarray
    rows: np.ndarray
    tangent: np.ndarray | None = None
    tangent_rows: np.ndarray | None = None

    def take(self, index: np.ndarray) -> GridPoint:
        """The grid points of members ``index`` (int array, shape (n_sub,)), in that order."""
        index = np.asarray(index, dtype=np.int64)
        start = np.cumsum(self.count) - self.count
        cnt = self.count[index]
        flat = np.repeat(start[index] - (np.cumsum(cnt) - cnt), cnt) + np.arange(int(cnt.sum()))
        if self.tangent is None:
            return GridPoint(self.node[index], self.y[index], self.f[index], cnt, self.rows[flat])
        return GridPoint(self.node[index], self.y[index], self.f[index], cnt, self.rows[flat],
                         self.tangent[index], self.tangent_rows[flat])


def _history_nodes(node: np.ndarray, delay_steps: np.ndarray):
    """For grid points at ``node`` (n,) with N = ``delay_steps`` (n,), the m history rows
    (N + 1 per member, none for tau = 0): for each its member (m,), its place r in the member's
    rows (m,) and its node index k - N + r (m,)."""
    count = np.where(delay_steps > 0, delay_steps + 1, 0).astype(np.int64)
    member = np.repeat(np.arange(len(node)), count)
    r = np.arange(int(count.sum())) - np.repeat(np.cumsum(count) - count, count)
    return member, r, node[member] - delay_steps[member] + r


@dataclass(frozen=True)
class LaunchInputs:
    """Everything a layout needs, prepared and validated by the orchestration.

    Arrays have one row per member (n): params (n, P) the model's kernel parameters; y0 (n, dim)
    the constant history y(s <= 0); f0 (n, dim) f there; d_hist (n, D) the model's prepared
    delayed term of the history; key0, q0 (n,) the deviation key and the invariant ratio at t = 0.
    With ``lyapunov``: u0 (n, 2, dim) the two orthonormal tangent vectors of the history
    (constant on [-tau, 0], tangent to the invariant's level set) and l0 (n, 2, dim) their
    derivatives at t = 0.
    ``start``: continue every member from its :class:`GridPoint` (state and history ring
    restored, first step = its node; key0, q0 then belong to the state there) instead of from
    t = 0; the features cover [t_start, T] (windows and attractor of that span).
    ``resumable``: read back each member's :class:`GridPoint` at the end (its history ring rows,
    a host copy of the ring), so that the run can be continued; off, nothing is read back.
    """

    model: object
    plan: StepPlan
    T: float
    dtype: str
    params: np.ndarray
    m: np.ndarray
    y0: np.ndarray
    f0: np.ndarray
    d_hist: np.ndarray
    key0: np.ndarray
    q0: np.ndarray
    n_windows: int
    n_crossings: int
    block_steps: int
    callback: Callable[[BlockProgress], bool | None] | None
    record: tuple[int, ...]
    record_stride: int
    lyapunov: bool = False
    u0: np.ndarray | None = None
    l0: np.ndarray | None = None
    t_start: float = 0.0
    start: GridPoint | None = None
    resumable: bool = False

    def first_steps(self) -> np.ndarray:
        """First step each member takes (n,): 0, or its grid node when continued."""
        if self.start is None:
            return np.zeros(self.params.shape[0], dtype=np.int64)
        return self.start.node

    @property
    def tables(self):
        """The kernels' tables whose widths follow the model's state dimension."""
        from .kernels.tables import state_tables

        return state_tables(self.model.geometry.dim)

    def initial_state(self) -> tuple[np.ndarray, np.ndarray]:
        """y and dy/dt (n, dim) at each member's first node."""
        if self.start is None:
            return self.y0, self.f0
        return self.start.y, self.start.f


@dataclass(frozen=True)
class RawFeatures:
    """What a layout hands back, in member order (float64 / int64 arrays).

    state (n, dim): y at the last step taken; win_key (n, K): max deviation key per window;
    last_amp (n, 2): max |a| of the geometry's two amplitudes in the last window; cross_t
    (n, C) ring of crossing times (slot = index mod C), cross_n (n,) their count; qrange (n, 2):
    min, max of the invariant ratio q; status (n,); rec (R, S, dim) recorded samples; stopped:
    the callback stopped the run; bytes_per_member (n,);
    lyap_fit (n, LYAP_FIT.size) with ``lyapunov``: the least-squares sums of the cumulative
    log growth of the two orthonormalised tangent vectors (kernels/tables.py); attractor
    (n, 3 dim + 1): the attractor columns of the current window (see kernels/tables.py); sections
    (n, 5 C): the section table (points at the M2 crossings, times and points at the M3
    crossings); cross3_n (n,) the count of M3 crossings; grid: the :class:`GridPoint` a longer
    horizon continues from.
    """

    state: np.ndarray
    win_key: np.ndarray
    last_amp: np.ndarray
    cross_t: np.ndarray
    cross_n: np.ndarray
    qrange: np.ndarray
    status: np.ndarray
    rec: np.ndarray
    stopped: bool
    bytes_per_member: np.ndarray
    lyap_fit: np.ndarray | None = None
    attractor: np.ndarray | None = None
    sections: np.ndarray | None = None
    cross3_n: np.ndarray | None = None
    grid: GridPoint | None = None


def launch_blocks(launch, plan: StepPlan, block_steps: int, callback,
                  first: np.ndarray) -> bool:
    """Advance block by block from the earliest first step (``first``, (n,)) to the last step;
    returns True when the callback stopped the run early."""
    max_steps = int(plan.steps.max())
    total = int((plan.steps - first).sum())
    for k0 in range(int(first.min()), max_steps, block_steps):
        k1 = min(k0 + block_steps, max_steps)
        launch(k0, k1)
        if callback is not None:
            done = int(np.maximum(np.minimum(plan.steps, k1) - first, 0).sum())
            if callback(BlockProgress(k1, max_steps, done, total)) and k1 < max_steps:
                return True
    return False


def hermite_weights(s: np.ndarray) -> np.ndarray:
    """Cubic Hermite basis at fraction s, multiplying (y_a, h f_a, y_b, h f_b): shape (..., 4)."""
    s2, s3 = s * s, s * s * s
    return np.stack([2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s, 3 * s2 - 2 * s3, s3 - s2], axis=-1)


def float_table(inp: LaunchInputs, columns) -> np.ndarray:
    """The per-member float parameters (n, columns.size), float64, as both kernels read them."""
    n = inp.params.shape[0]
    plan = inp.plan
    fp = np.zeros((n, columns.size))
    fp[:, columns.span("model")] = inp.params
    fp[:, columns.at("h")] = plan.h
    fp[:, columns.at("last")] = plan.last
    fp[:, columns.at("m2inv")] = 1.0 / inp.model.geometry.reference(inp.m)
    fp[:, columns.at("t_att")] = attractor_start(inp.t_start, inp.T)
    fp[:, columns.span("d_hist")] = inp.d_hist
    fp[:, columns.span("y_hist")] = inp.y0
    fp[:, columns.span("w_mid")] = hermite_weights(np.full(n, 0.5))
    theta = plan.last / plan.h
    fp[:, columns.span("w_mid_last")] = hermite_weights(0.5 * theta)
    fp[:, columns.span("w_end_last")] = hermite_weights(theta)
    return fp


def _recording(inp: LaunchInputs) -> np.ndarray:
    """Recording table (R, S, dim), NaN where not reached, sample 0 the initial state."""
    n_samples = int(inp.plan.steps.max() // inp.record_stride) + 1 if inp.record else 1
    rec = np.full((max(len(inp.record), 1), n_samples, inp.model.geometry.dim), np.nan)
    if inp.record:
        rec[: len(inp.record), 0, :] = inp.y0[list(inp.record)]
    return rec


def _decode(inp: LaunchInputs, state, acc, wtrack, win, cross_t, cross_n, status, rec,
            stopped, bpm, lyf, att, sec, cross3_n, history, tstate=None,
            tangent_history=None) -> RawFeatures:
    """Member-order kernel tables (float64 / int64) to RawFeatures; flushes the open window.
    ``history`` (m, 2 dim): the ring rows of the grid points' history (:func:`_history_nodes`), or
    None when the run is not resumable (no :class:`GridPoint` then); with the exponents
    ``tstate`` (n, TANGENT_STATE.size) and ``tangent_history`` (m, TANGENT_ROW.size) the same
    for the tangent pair."""
    from .kernels.tables import ACCUMULATORS as A
    from .kernels.tables import WINDOW_TRACK

    STATE = inp.tables.state
    A_SPAN = inp.tables.attractor.at("span")
    n = state.shape[0]
    cur = wtrack[:, WINDOW_TRACK.at("cur")]
    win = win.copy()
    win[np.arange(n), cur] = acc[:, A.at("key")]
    in_last = (cur == inp.n_windows - 1)[:, None]
    last_amp = np.where(in_last, acc[:, [A.at("amp2"), A.at("amp3")]], 0.0)
    return RawFeatures(
        state=state[:, STATE.span("y")], win_key=win, last_amp=last_amp, cross_t=cross_t,
        cross_n=cross_n, qrange=acc[:, [A.at("qmin"), A.at("qmax")]], status=status, rec=rec,
        stopped=stopped, bytes_per_member=bpm,
        lyap_fit=lyf,
        attractor=np.where(att[:, [A_SPAN]] > 0, att, np.nan), sections=sec, cross3_n=cross3_n,
        grid=None if history is None else GridPoint(
            np.maximum(inp.plan.steps - 1, 0), state[:, STATE.span("y_grid")],
            state[:, STATE.span("f_grid")],
            np.where(inp.plan.delay_steps > 0, inp.plan.delay_steps + 1, 0), history,
            None if tangent_history is None else _grid_tangent(tstate, inp.tables),
            tangent_history),
    )


def _grid_tangent(tstate: np.ndarray, tables) -> np.ndarray:
    """The tangent state at the grid node: the kernels' tangent table (n, TANGENT_STATE.size)
    with the ``*_grid`` columns moved into the current ones (a continuation starts there);
    ``tables``: the :class:`~delaymap.kernels.tables.StateTables` of the run."""
    TS = tables.tangent_state

    out = tstate.copy()
    for name in ("u1", "l1", "u2", "l2"):
        out[:, TS.span(name)] = tstate[:, TS.span(name + "_grid")]
    return out


def _item(dtype: str) -> int:
    return 8 if dtype == "float64" else 4


# The attractor features (mean and range of M, the exponents) cover the late half of a run
# from t = 0 (its first half is the transient), the whole of a continued block [t_start, T].
ATTRACTOR_FRACTION = 0.5


def attractor_start(t_start: float, T: float) -> float:
    """Start [time] of the span the attractor features cover (see ATTRACTOR_FRACTION)."""
    return t_start if t_start > 0 else T * (1.0 - ATTRACTOR_FRACTION)


def _feature_tables(inp: LaunchInputs):
    """Initial attractor table (n, 3 dim + 1) and section table (n, 5 C), member rows."""
    from .kernels.tables import section_columns

    ATTRACTOR = inp.tables.attractor

    n = inp.params.shape[0]
    att = np.zeros((n, ATTRACTOR.size))
    att[:, ATTRACTOR.span("mmin")] = np.inf
    att[:, ATTRACTOR.span("mmax")] = -np.inf
    return att, np.full((n, section_columns(inp.n_crossings).size), np.nan)


def _tangent_tables(inp: LaunchInputs):
    """Initial tangent state (n, TANGENT_STATE.size) and the least-squares sums of the
    exponents (n, LYAP_FIT.size), member rows; one dummy row each without ``lyapunov``. A
    continued run starts from the tangent state of its grid points."""
    from .kernels.tables import LYAP_FIT

    TANGENT_STATE = inp.tables.tangent_state
    n = inp.params.shape[0]
    if not inp.lyapunov:
        return np.zeros((1, TANGENT_STATE.size)), np.zeros((1, LYAP_FIT.size))
    if inp.start is not None:
        return inp.start.tangent.copy(), np.zeros((n, LYAP_FIT.size))
    ts = np.zeros((n, TANGENT_STATE.size))
    for q, (u, l, uh) in enumerate((("u1", "l1", "u1_hist"), ("u2", "l2", "u2_hist"))):
        ts[:, TANGENT_STATE.span(u)] = inp.u0[:, q]
        ts[:, TANGENT_STATE.span(l)] = inp.l0[:, q]
        ts[:, TANGENT_STATE.span(uh)] = inp.u0[:, q]
    return ts, np.zeros((n, LYAP_FIT.size))


def run_scalar(inp: LaunchInputs) -> RawFeatures:
    """One member per thread (GPU arches; also runs on arch=cpu)."""
    import taichi as ti

    from .kernels.scalar import get_scalar_kernel
    from .kernels.tables import ACCUMULATORS, INT_PARAMS, SCALAR_RING, WINDOW_TRACK

    STATE, TANGENT_ROW, width = inp.tables.state, inp.tables.tangent_row, inp.tables.ring_width
    kern = get_scalar_kernel(inp.dtype, inp.model, inp.lyapunov)
    np_dt = np.float64 if inp.dtype == "float64" else np.float32
    ti_dt = ti.f64 if inp.dtype == "float64" else ti.f32
    plan = inp.plan
    n = inp.params.shape[0]
    fp = float_table(inp, kern.float_params)
    rec_slot = np.full(n, -1, dtype=np.int64)
    rec_slot[list(inp.record)] = np.arange(len(inp.record))
    ip = np.zeros((n, INT_PARAMS.size + SCALAR_RING.size), dtype=np.int64)
    ip[:, INT_PARAMS.at("delay")] = plan.delay_steps
    ip[:, INT_PARAMS.at("steps")] = plan.steps
    ip[:, INT_PARAMS.at("rec")] = rec_slot
    first = inp.first_steps()
    ip[:, INT_PARAMS.at("first")] = first
    ip[:, INT_PARAMS.size + SCALAR_RING.at("offset")] = plan.offset
    ip[:, INT_PARAMS.size + SCALAR_RING.at("ring")] = np.maximum(plan.buffer_rows, 1)
    state = _state_table(inp)
    acc = np.zeros((n, ACCUMULATORS.size))
    acc[:, ACCUMULATORS.at("key")] = inp.key0
    acc[:, ACCUMULATORS.at("qmin")] = inp.q0
    acc[:, ACCUMULATORS.at("qmax")] = inp.q0
    total_rows = int(plan.buffer_rows.sum())
    buf = tbuf = None
    if inp.start is not None and total_rows:
        s_member, _, s_node = _history_nodes(inp.start.node, plan.delay_steps)
        s_rows = plan.offset[s_member] + np.mod(s_node, plan.buffer_rows[s_member])
        buf = np.zeros((total_rows, width))
        buf[s_rows] = inp.start.rows
        if inp.lyapunov:
            tbuf = np.zeros((total_rows, TANGENT_ROW.size))
            tbuf[s_rows] = inp.start.tangent_rows
    host = {
        "fp": fp, "ip": ip, "state": state, "buf": buf, "win_key": None, "acc": acc,
        "wtrack": np.zeros((n, WINDOW_TRACK.size), dtype=np.int64),
        "cross_t": np.full((n, inp.n_crossings), np.nan),
        "cross_n": np.zeros(n, dtype=np.int64),
        "status": np.full(n, int(Status.OK), dtype=np.int64), "rec": _recording(inp),
    }
    tstate, lyf = _tangent_tables(inp)
    att, sec = _feature_tables(inp)
    host.update(tstate=tstate, tbuf=tbuf, lyf=lyf, att=att, sec=sec,
                cross3_n=np.zeros(n, dtype=np.int64))  # kernel argument order
    tan_rows = max(total_rows, 1) if inp.lyapunov else 1
    zero_shapes = {"buf": (max(total_rows, 1), width), "win_key": (n, inp.n_windows),
                   "tbuf": (tan_rows, TANGENT_ROW.size)}
    dev = {}
    for name, a in host.items():
        if a is None:  # Taichi ndarrays start zeroed: no host copy of the history
            dev[name] = ti.ndarray(ti_dt, shape=zero_shapes[name])
            continue
        is_int = a.dtype.kind == "i"
        nd = ti.ndarray(ti.i32 if is_int else ti_dt, shape=a.shape)
        nd.from_numpy(np.ascontiguousarray(a, dtype=np.int32 if is_int else np_dt))
        dev[name] = nd
    args = list(dev.values())

    def launch(k0, k1):
        kern.advance(k0, k1, inp.T, inp.t_start, inp.n_windows, inp.record_stride, *args)

    with kern.compiling():
        stopped = launch_blocks(launch, plan, inp.block_steps, inp.callback, first)
    ti.sync()
    out = {k: dev[k].to_numpy() for k in ("state", "acc", "wtrack", "win_key", "cross_t",
                                          "cross_n", "status", "rec", "lyf", "att", "sec",
                                          "cross3_n", "tstate")}
    history = tangent_history = None
    if inp.resumable:
        # Ring row of each grid-point history node (member i's node j: offset_i + j mod L_i)
        h_member, _, h_node = _history_nodes(np.maximum(plan.steps - 1, 0), plan.delay_steps)
        h_rows = plan.offset[h_member] + np.mod(h_node, np.maximum(plan.buffer_rows, 1)[h_member])
        history = dev["buf"].to_numpy()[h_rows].astype(np.float64)
        if inp.lyapunov:
            tangent_history = dev["tbuf"].to_numpy()[h_rows].astype(np.float64)
    item = _item(inp.dtype)
    fixed = item * (fp.shape[1] + STATE.size + ACCUMULATORS.size + inp.n_windows
                    + inp.n_crossings + att.shape[1] + sec.shape[1]) + 4 * (
                        ip.shape[1] + WINDOW_TRACK.size + 3)
    row_values = width + (TANGENT_ROW.size if inp.lyapunov else 0)
    tangent_fixed = item * (host["tstate"].shape[1] + host["lyf"].shape[1]) if inp.lyapunov else 0
    bpm = plan.buffer_rows * row_values * item + fixed + tangent_fixed
    f64, i64 = np.float64, np.int64
    return _decode(inp, out["state"].astype(f64), out["acc"].astype(f64),
                   out["wtrack"].astype(i64), out["win_key"].astype(f64),
                   out["cross_t"].astype(f64), out["cross_n"].astype(i64),
                   out["status"].astype(i64), out["rec"].astype(f64), stopped, bpm,
                   out["lyf"].astype(f64) if inp.lyapunov else None, out["att"].astype(f64),
                   out["sec"].astype(f64), out["cross3_n"].astype(i64), history,
                   out["tstate"].astype(f64), tangent_history)


def _state_table(inp: LaunchInputs) -> np.ndarray:
    """The state columns (n, 4 dim) at each member's first node (the grid columns too)."""
    STATE = inp.tables.state

    y, f = inp.initial_state()
    state = np.zeros((len(y), STATE.size))
    for name, a in (("y", y), ("f", f), ("y_grid", y), ("f_grid", f)):
        state[:, STATE.span(name)] = a
    return state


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
    from .kernels.tables import ACCUMULATORS, GROUP_SCALARS, INT_PARAMS, WINDOW_TRACK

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
    state = by_lane(_state_table(inp))
    acc = np.zeros((inp.params.shape[0], ACCUMULATORS.size))
    acc[:, ACCUMULATORS.at("key")] = inp.key0
    acc[:, ACCUMULATORS.at("qmin")] = inp.q0
    acc[:, ACCUMULATORS.at("qmax")] = inp.q0
    total_rows = int(ring_rows.sum())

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

    def history_rows(node, slots):
        """Ring row, lane and (member, place r) of the grid-point history nodes of the members
        in lane ``slots`` (flat (g, l) indices, (s,)): arrays of shape (m,)."""
        member = mem.ravel()[slots]
        which, r, j = _history_nodes(node[member], plan.delay_steps[member])
        g, lane = np.divmod(slots[which], lanes)
        return offset[g] + np.mod(j, ring[g]), lane, member[which], r

    tbuf_dev = None
    if inp.start is not None and total_rows:  # every lane, part groups' repeats too
        rows, lane, member, r = history_rows(inp.start.node, np.arange(mem.size))
        src = np.cumsum(inp.start.count) - inp.start.count  # member i's first history row
        ring_host = np.zeros((total_rows, width, lanes))
        ring_host[rows, :, lane] = inp.start.rows[src[member] + r]
        buf_dev = to_dev(ring_host, vec)
        if inp.lyapunov:
            ring_host = np.zeros((total_rows, TANGENT_ROW.size, lanes))
            ring_host[rows, :, lane] = inp.start.tangent_rows[src[member] + r]
            tbuf_dev = to_dev(ring_host, vec)
        del ring_host
    else:
        buf_dev = zeros_dev((max(total_rows, 1), width))
    dev = {
        "gsc": to_dev(gsc, None), "gfp": to_dev(gfp, vec), "gip": to_dev(gip, veci),
        "state": to_dev(state, vec), "buf": buf_dev,
        "win_key": zeros_dev((n_groups, inp.n_windows)), "acc": to_dev(by_lane(acc), vec),
        "wtrack": to_dev(np.zeros((n_groups, WINDOW_TRACK.size, lanes), dtype=np.int32), veci),
        "cross_t": to_dev(np.full((n_groups, inp.n_crossings, lanes), np.nan), vec),
        "cross_n": to_dev(np.zeros((n_groups, lanes), dtype=np.int32), veci),
        "status": to_dev(np.full((n_groups, lanes), int(Status.OK), dtype=np.int32), veci),
        "rec": to_dev(_recording(inp), None),
    }
    att, sec = _feature_tables(inp)
    tstate, lyf = _tangent_tables(inp)
    if inp.lyapunov:
        dev["tstate"] = to_dev(by_lane(tstate), vec)
        dev["tbuf"] = (zeros_dev((max(total_rows, 1), TANGENT_ROW.size)) if tbuf_dev is None
                       else tbuf_dev)
        dev["lyf"] = to_dev(by_lane(lyf), vec)
    else:  # one dummy row each
        dev["tstate"] = zeros_dev(tstate.shape)
        dev["tbuf"] = zeros_dev((1, TANGENT_ROW.size))
        dev["lyf"] = zeros_dev(lyf.shape)
    dev["att"] = to_dev(by_lane(att), vec)
    dev["sec"] = to_dev(by_lane(sec), vec)
    dev["cross3_n"] = to_dev(np.zeros((n_groups, lanes), dtype=np.int32), veci)
    args = list(dev.values())

    def launch(k0, k1):
        kern.advance(k0, k1, inp.T, inp.t_start, inp.n_windows, inp.record_stride, *args)

    with kern.compiling():
        stopped = launch_blocks(launch, plan, inp.block_steps, inp.callback, first)
    ti.sync()
    g_of, l_of = lay.group_of, lay.lane_of
    history = tangent_history = None
    if inp.resumable:
        h_rows, h_lane, _, _ = history_rows(np.maximum(plan.steps - 1, 0), g_of * lanes + l_of)
        history = dev["buf"].to_numpy()[h_rows, :, h_lane].astype(np.float64)
        if inp.lyapunov:
            tangent_history = dev["tbuf"].to_numpy()[h_rows, :, h_lane].astype(np.float64)

    def member_rows(name, kind):
        a = dev[name].to_numpy().astype(kind)
        return a[g_of, ..., l_of] if a.ndim == 3 else a[g_of, l_of]

    item = _item(inp.dtype)
    fixed = item * (gfp.shape[1] + STATE.size + ACCUMULATORS.size + inp.n_windows
                    + inp.n_crossings + att.shape[1] + sec.shape[1]) + 4 * (
                        INT_PARAMS.size + WINDOW_TRACK.size + 3)
    row_values = width + (TANGENT_ROW.size if inp.lyapunov else 0)
    if inp.lyapunov:
        fixed += item * (tstate.shape[1] + lyf.shape[1])
    group_bytes = ring_rows * row_values * lanes * item + lanes * fixed + 4 * G.size
    bpm = (group_bytes / lay.live.sum(axis=1))[g_of]
    f64, i64 = np.float64, np.int64
    return _decode(inp, member_rows("state", f64), member_rows("acc", f64),
                   member_rows("wtrack", i64), member_rows("win_key", f64),
                   member_rows("cross_t", f64), member_rows("cross_n", i64),
                   member_rows("status", i64), dev["rec"].to_numpy().astype(f64), stopped, bpm,
                   member_rows("lyf", f64) if inp.lyapunov else None, member_rows("att", f64),
                   member_rows("sec", f64), member_rows("cross3_n", i64), history,
                   member_rows("tstate", f64) if inp.lyapunov else None, tangent_history)


RUNNERS = {"lanes": run_lanes, "scalar": run_scalar}
