"""What both kernel layouts share: their inputs and outputs, the tables they fill, the launch
loop.

- ``"scalar"`` (:func:`delaymap.layout_scalar.run_scalar`): one member per thread (GPU
  arches), the kernel of :mod:`delaymap.kernels.scalar`; ring buffers in one flat table with
  per-member offsets.
- ``"lanes"`` (:func:`delaymap.layout_lanes.run_lanes`): members in SIMD lanes of 8 (float64)
  or 16 (float32) per thread (arch=cpu), the kernel of :mod:`delaymap.kernels.lanes`; members
  sorted into groups by :func:`~delaymap.layout_lanes.lane_layout`, one lane-minor ring buffer
  per group.

Both take a :class:`LaunchInputs` and return :class:`RawFeatures` in member order; the per-member
float table is built once (:func:`float_table`) for both. Which arch uses which layout by default
is :func:`delaymap.backend.default_layout`; ``integrate_ensemble(layout=...)`` overrides it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .grid_point import GridPoint, GridPointSelection
from .plan import StepPlan


@dataclass(frozen=True)
class BlockProgress:
    """Passed to the callback after each block: steps done (max over members) and totals."""

    step: int
    max_steps: int
    member_steps_done: int
    member_steps_total: int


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
    start: GridPoint | GridPointSelection | None = None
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
    """What a layout hands back, in member order (float64 / int64 arrays; the two crossing
    rings, cross_t and sections, may come in the kernel's dtype: :func:`~delaymap.result.
    unroll_ring` converts them, exactly, as it unrolls them).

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
    horizon continues from; t_stop (n,) [time]: when a failed member stopped (NaN: it did not;
    singular: the located crossing of the singular observable).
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
    t_stop: np.ndarray | None = None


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


def recording_table(inp: LaunchInputs) -> np.ndarray:
    """Recording table (R, S, dim), NaN where not reached, sample 0 the initial state."""
    n_samples = int(inp.plan.steps.max() // inp.record_stride) + 1 if inp.record else 1
    rec = np.full((max(len(inp.record), 1), n_samples, inp.model.geometry.dim), np.nan)
    if inp.record:
        rec[: len(inp.record), 0, :] = inp.y0[list(inp.record)]
    return rec


def decode(inp: LaunchInputs, state, acc, wtrack, win, cross_t, cross_n, status, rec,
            stopped, bpm, lyf, att, sec, cross3_n, history, tstate=None,
            tangent_history=None) -> RawFeatures:
    """Member-order kernel tables (float64 / int64) to RawFeatures; flushes the open window.
    ``history`` (m, 2 dim): the ring rows of the grid points' history
    (:func:`delaymap.grid_point.history_nodes`), or None when the run is not resumable (no
    :class:`GridPoint` then); with the exponents ``tstate`` (n, TANGENT_STATE.size) and
    ``tangent_history`` (m, TANGENT_ROW.size) the same for the tangent pair."""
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
        t_stop=acc[:, A.at("t_stop")],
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


def item_size(dtype: str) -> int:
    return 8 if dtype == "float64" else 4


# The attractor features (mean and range of M, the exponents) cover the late half of a run
# from t = 0 (its first half is the transient), the whole of a continued block [t_start, T].
ATTRACTOR_FRACTION = 0.5


def attractor_start(t_start: float, T: float) -> float:
    """Start [time] of the span the attractor features cover (see ATTRACTOR_FRACTION)."""
    return t_start if t_start > 0 else T * (1.0 - ATTRACTOR_FRACTION)


def feature_tables(inp: LaunchInputs):
    """Initial attractor table (n, 3 dim + 1) and section table (n, 5 C), member rows."""
    from .kernels.tables import section_columns

    n = inp.params.shape[0]
    return attractor_table(inp), np.full((n, section_columns(inp.n_crossings).size), np.nan)


def attractor_table(inp: LaunchInputs):
    """Initial attractor table (n, 3 dim + 1), member rows (the section table starts as NaN
    throughout, see :func:`feature_tables`)."""
    ATTRACTOR = inp.tables.attractor

    att = np.zeros((inp.params.shape[0], ATTRACTOR.size))
    att[:, ATTRACTOR.span("mmin")] = np.inf
    att[:, ATTRACTOR.span("mmax")] = -np.inf
    return att


def tangent_tables(inp: LaunchInputs):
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


def state_table(inp: LaunchInputs) -> np.ndarray:
    """The state columns (n, 4 dim) at each member's first node (the grid columns too)."""
    STATE = inp.tables.state

    y, f = inp.initial_state()
    state = np.zeros((len(y), STATE.size))
    for name, a in (("y", y), ("f", f), ("y_grid", y), ("f_grid", f)):
        state[:, STATE.span(name)] = a
    return state
