"""Integrate an ensemble of delayed rigid bodies (eq. 6.6) in the Taichi kernels.

One entry point, :func:`integrate_ensemble`: it validates the options, plans the steps
(:mod:`delaymap.plan`), prepares the launch inputs from the model (:mod:`delaymap.models`), runs
the kernel layout (:mod:`delaymap.layouts`) block by block, a callback between blocks driving
progress bars and early stopping, and decodes the features (:mod:`delaymap.result`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import pandas as pd

from . import backend
from .choices import LAYOUTS
from .grid_point import GridPoint
from .layout_lanes import run_lanes
from .layout_scalar import run_scalar
from .layouts import BlockProgress, LaunchInputs
from .members import Members, ModelMembers, make_members, make_model_members
from .models import MODELS, RIGID_BODY
from .orbit_segments import seed_segments, stretched_history, with_fresh_tangents
from .plan import StepPlan, extend_plan, plan_steps
from .result import EnsembleResult, build_result
from .stepcontrol import controlled_plan, model_step_bound
from .validation import (
    MAX_FEATURES,
    bad_value,
    choice,
    int_at_least,
    int_in,
    positive_finite,
)

# The kernel layouts' drivers, by name (delaymap.choices.LAYOUTS).
RUNNERS = {"lanes": run_lanes, "scalar": run_scalar}
# The most members recorded at once (each keeps its whole trajectory on the host).
MAX_RECORDED = 1000


def integrate_ensemble(
    members: Members | pd.DataFrame,
    *,
    T: float,
    h: float = 0.01,
    dtype: str = "float64",
    arch: str = "cpu",
    layout: str | None = None,
    n_windows: int = 20,
    n_crossings: int = 128,
    block_steps: int | None = None,
    callback: Callable[[BlockProgress], bool | None] | None = None,
    record: Sequence[int] = (),
    record_stride: int = 10,
    step_control: bool = True,
    lyapunov: bool = False,
    model=RIGID_BODY,
    resumable: bool = False,
) -> EnsembleResult:
    """Integrate every member of the ensemble from t = 0 to t = T.

    Args:
        members: a :class:`Members` (see :func:`make_members`) or a DataFrame of its columns.
        T: final time > 0 [time].
        h: largest step > 0 [time]; member i steps with h_i = tau_i / ceil(tau_i / h).
        dtype: "float64" (default) or "float32".
        arch: "cpu" (default), "cuda", "vulkan" or "metal".
        layout: kernel layout, "lanes" (SIMD lanes, arch="cpu" only) or "scalar" (one member
            per thread); default per arch and size (:func:`delaymap.backend.default_layout`:
            scalar for a handful of members). Both give a member the same bits.
        n_windows: K, number of equal windows of [0, T] for the deviation maxima (>= 2).
        n_crossings: C, how many of the last upward zero crossings of M2 and of M3 (the two
            Poincare sections) to keep (>= 2; period-k orbits are named up to k = C / 2).
        block_steps: steps per kernel launch (default: per arch, see ``delaymap.backend``).
        callback: called after every block with a :class:`BlockProgress`; returning True stops
            the integration early (``stopped_early`` is then set and states are not at T).
        record: member indices whose trajectory is kept every ``record_stride`` steps.
        model: the model (a :class:`~delaymap.models.Model` or its name in
            ``delaymap.models.MODELS``); the rigid body (6.6) by default. For another model
            ``members`` is a table with tau, m, eps, psi and the model's parameter columns
            (:func:`delaymap.members.make_model_members`).
        lyapunov: also integrate the variational equation of two tangent vectors and return
            the two largest Lyapunov exponents (``EnsembleResult.lyapunov``); float64 only.
        resumable: keep each member's last grid node and history ring in the result
            (``EnsembleResult.grid``, a host copy of the ring) so that
            :func:`continue_ensemble` can take it further; off (default) nothing is read back.
        step_control: bound each member's step by the model's step hook (contract rule 12:
            the RK4 step its fastest linear rate allows, :mod:`delaymap.stepcontrol`); members
            whose step shrank are flagged in ``plan.step_limited`` /
            ``EnsembleResult.step_limited`` and a warning names the first. Members that need
            no bound keep their step bit for bit.

    Returns:
        EnsembleResult with shapes documented there.
    """
    if isinstance(model, str):
        model = MODELS.get(model) or _unknown_model(model)
    if model is RIGID_BODY:
        if not isinstance(members, Members):
            members = make_members(members)
    elif not isinstance(members, ModelMembers):
        members = make_model_members(members)
    T = positive_finite(T, "T")
    h = positive_finite(h, "h")
    backend.check_dtype(dtype)
    backend.check_arch(arch)
    layout = (backend.default_layout(arch, len(members)) if layout is None
              else choice(layout, "layout", LAYOUTS))
    if layout == "lanes" and arch != "cpu":
        raise bad_value("layout", layout, "'scalar', or 'lanes' on arch='cpu'")
    if not isinstance(resumable, bool):
        raise bad_value("resumable", resumable, "True or False")
    if not isinstance(lyapunov, bool):
        raise bad_value("lyapunov", lyapunov, "True or False")
    if lyapunov and dtype != "float64":
        raise bad_value("lyapunov", lyapunov, "used with dtype='float64' only (float32 "
                        "round-off swamps the renormalised tangent growth)")
    n_windows = int_in(n_windows, "n_windows", 2, MAX_FEATURES)
    n_crossings = int_in(n_crossings, "n_crossings", 2, MAX_FEATURES)
    record_stride = int_at_least(record_stride, "record_stride", 1)
    n = len(members)
    block_steps = int_at_least(backend.launch_steps(arch, n) if block_steps is None
                               else block_steps, "block_steps", 1)
    record = tuple(record)
    if len(record) > MAX_RECORDED:
        raise bad_value("record", f"{len(record)} members", f"at most {MAX_RECORDED} recorded")
    for r in record:
        if isinstance(r, bool) or not isinstance(r, (int, np.integer)) or not 0 <= r < n:
            raise bad_value("record", r, f"member indices (integers) in [0, {n})")
    record = tuple(int(r) for r in record)
    plan = controlled_plan(model, members, T, h, step_control)
    _check_rows(plan, arch)
    backend.ensure_backend(arch)
    if dtype == "float64":
        backend.check_float64(arch)

    params = model.kernel_params(members if model is RIGID_BODY else members.table)
    y0 = _initial_state(model, members)
    u0 = l0 = None
    if lyapunov:
        u0, l0 = _initial_tangents(model, y0, params)
    inp = LaunchInputs(
        model=model, plan=plan, T=T, dtype=dtype, params=params, m=members.m, y0=y0,
        f0=model.rhs(y0, y0, params), d_hist=_prepared(model, y0, params),
        key0=_deviation_key(model, y0), q0=_invariant_ratio(model, y0, members.m),
        n_windows=n_windows,
        n_crossings=n_crossings, block_steps=block_steps, callback=callback, record=record,
        record_stride=record_stride, lyapunov=lyapunov, u0=u0, l0=l0, resumable=resumable,
    )
    raw = RUNNERS[layout](inp)
    return build_result(members, inp, raw, arch=arch, layout=layout)


def continue_ensemble(
    result: EnsembleResult,
    index: Sequence[int] | np.ndarray,
    *,
    T: float,
    block_steps: int | None = None,
    callback: Callable[[BlockProgress], bool | None] | None = None,
) -> EnsembleResult:
    """Continue members ``index`` of ``result`` from where they stopped to a later horizon T.

    No restart from t = 0: each member resumes at the last node of its step grid before
    ``result.T`` (:class:`~delaymap.layouts.GridPoint`: its state there and its history ring),
    re-takes as a full step the final step that was shortened to end at ``result.T``, and runs
    on to T (its final step again shortened to end at T exactly). Its state, status and
    crossing times are then those of one run from 0 to T (bit for bit, both layouts); the
    features (windows, attractor, sections, |M| drift) cover [result.T, T] (``t_start``). With
    the exponents the tangent pair is continued too (its state and ring at the grid node), so
    the tangent vectors are those of one run as well, and the exponents are measured over the
    late half of [result.T, T].

    Args:
        result: a run that reached its T (not stopped early) with ``resumable=True`` (a
            continuation is resumable itself), with the same kernels as here
            (dtype, arch, layout, windows, crossings of ``result``).
        index: members of ``result`` to continue (ints, each with status ok), shape (n_sub,).
        T: the new horizon [time], > result.T.
        block_steps, callback: as for :func:`integrate_ensemble`.

    Returns:
        EnsembleResult of the n_sub members, in the order of ``index``.
    """
    if result.grid is None or result.stopped_early:
        raise bad_value("result", "stopped early" if result.stopped_early else "no grid point",
                        "a result that ran to its T with resumable=True")
    T = positive_finite(T, "T")
    if not T > result.T:
        raise bad_value("T", T, f"a horizon later than the result's T = {result.T:g}")
    index = np.asarray(index, dtype=np.int64).reshape(-1)
    n = len(result.members)
    bad = (index < 0) | (index >= n)
    if bad.any():
        raise bad_value("index", int(index[bad][0]), f"member indices in [0, {n})")
    failed = result.status[index] != 0
    if failed.any():
        raise bad_value("index", int(index[failed][0]), "members whose run has status ok")
    block_steps = int_at_least(backend.launch_steps(result.arch, len(index))
                               if block_steps is None else block_steps, "block_steps", 1)
    model, members = result.model, result.members.take(index)
    plan = extend_plan(result.plan, index, T)
    _check_rows(plan, result.arch)
    params = model.kernel_params(members if model is RIGID_BODY else members.table)
    y0 = _initial_state(model, members)
    grid = result.grid.select(index)
    inp = LaunchInputs(
        model=model, plan=plan, T=T, dtype=result.dtype, params=params, m=members.m, y0=y0,
        f0=model.rhs(y0, y0, params), d_hist=_prepared(model, y0, params),
        key0=_deviation_key(model, grid.y), q0=_invariant_ratio(model, grid.y, members.m),
        n_windows=result.window_angle.shape[1], n_crossings=result.crossings.shape[1],
        block_steps=block_steps, callback=callback, record=(), record_stride=1,
        t_start=result.T, start=grid, resumable=True, lyapunov=grid.tangent is not None,
    )
    raw = RUNNERS[result.layout](inp)
    return build_result(members, inp, raw, arch=result.arch, layout=result.layout)


def integrate_from_orbit(
    source: EnsembleResult,
    index: Sequence[int] | np.ndarray,
    members: Members,
    *,
    span: float,
    h: float,
    lyapunov: bool | None = None,
    callback: Callable[[BlockProgress], bool | None] | None = None,
) -> EnsembleResult:
    """Start new members from where members of another run stopped: the last delay segment of
    source member ``index[i]`` (its history at the grid node it would continue from) becomes
    the initial history of ``members[i]``, stretched in time to the new member's delay
    (tau_new / tau_source; the segment is resampled on the new step grid by the source's cubic
    Hermite interpolant, its slopes scaled by tau_source / tau_new). So an attractor found at
    one delay is followed to a nearby one (continuation in tau).

    The new member's run starts at t0 = tau_new (its node N, after its history nodes 0..N) and
    ends at t0 + span; its features cover [t0, t0 + span] (``t_start`` = t0), as a continued
    block's do, and it can be continued itself (``resumable``). With ``lyapunov`` (default: as
    the source) the tangent pair starts as two orthonormal directions tangent to the sphere at
    the segment's end, constant over the history.

    Args:
        source: a resumable run (``resumable=True``) with the same dtype, arch, layout,
            windows and crossings as wanted here; index: its members (status ok), (n,).
        members: n members of the same model with delays > 0 (the parameters are theirs).
        span: length [time] of the new runs, > 0: every member runs to max(tau) + span (a
            launch has one end), the features cover [min(tau), max(tau) + span].
        h: largest step [time], as for :func:`integrate_ensemble` (with its step control).
    """
    index = np.asarray(index, dtype=np.int64).reshape(-1)
    return integrate_from_orbits([(source, int(i)) for i in index], members, span=span, h=h,
                                 lyapunov=lyapunov, callback=callback)


def integrate_from_orbits(
    seeds: Sequence[tuple[EnsembleResult, int]],
    members: Members,
    *,
    span: float,
    h: float,
    lyapunov: bool | None = None,
    callback: Callable[[BlockProgress], bool | None] | None = None,
) -> EnsembleResult:
    """:func:`integrate_from_orbit` with each new member's segment from its own run: member i
    starts from the last delay segment of member ``seeds[i][1]`` of run ``seeds[i][0]``, all
    in one launch. The runs must agree in model, dtype, arch, layout, windows and crossings
    (one kernel); ``lyapunov`` defaults to that of the first seed's run.

    Args:
        seeds: n pairs (a resumable run, one of its members with status ok).
        members, span, h, lyapunov, callback: as for :func:`integrate_from_orbit`.
    """
    if len(seeds) != len(members):
        raise bad_value("index", len(seeds), f"one source member per new member ({len(members)})")
    source = seeds[0][0]
    grid, n_source = seed_segments(seeds)
    if (members.tau <= 0).any():
        raise bad_value("tau", 0.0, "delays > 0 on both sides (a segment to stretch)")
    span = positive_finite(span, "span")
    lyapunov = source.lyapunov is not None if lyapunov is None else bool(lyapunov)
    model = source.model
    h = positive_finite(h, "h")
    bound = model_step_bound(model, members, h)
    n_new = plan_steps(members.tau, 1.0, h, max_step=bound).delay_steps
    t0 = members.tau  # each member starts at its node N, t = N h_i = tau
    plan = plan_steps(members.tau, float(t0.max() + span), h, max_step=bound)
    _check_rows(plan, source.arch)
    params = model.kernel_params(members if model is RIGID_BODY else members.table)
    rows, y_end, y_start = stretched_history(grid.rows, n_source, n_new)
    start = GridPoint(n_new.astype(np.int64), y_end, model.rhs(y_end, y_start, params),
                      n_new.astype(np.int64) + 1, rows)
    u0 = l0 = None
    if lyapunov:
        u0, l0 = _initial_tangents(model, y_end, params)
        start = with_fresh_tangents(start, u0, l0)
    y0 = _initial_state(model, members)
    inp = LaunchInputs(
        model=model, plan=plan, T=float(t0.max() + span), dtype=source.dtype, params=params,
        m=members.m, y0=y0, f0=model.rhs(y0, y0, params), d_hist=_prepared(model, y0, params),
        key0=_deviation_key(model, y_end), q0=_invariant_ratio(model, y_end, members.m),
        n_windows=source.window_angle.shape[1], n_crossings=source.crossings.shape[1],
        block_steps=backend.launch_steps(source.arch, len(members)), callback=callback,
        record=(),
        record_stride=1, t_start=float(t0.min()), start=start, resumable=True,
        lyapunov=lyapunov, u0=u0, l0=l0,
    )
    raw = RUNNERS[source.layout](inp)
    return build_result(members, inp, raw, arch=source.arch, layout=source.layout)


def _check_rows(plan: StepPlan, arch: str) -> None:
    """Refuse a launch whose history rows exceed the arch's limit."""
    lim = backend.limits(arch)
    total_rows = int(plan.buffer_rows.sum())
    if total_rows > lim.max_buffer_entries:
        raise bad_value(
            "members", f"{total_rows} history rows",
            f"at most {lim.max_buffer_entries} per launch on arch={arch}: use smaller chunks",
        )


def _prepared(model, y: np.ndarray, params: np.ndarray) -> np.ndarray:
    """The model's prepared delayed term at states y (n, dim): shape (n, model.n_prepared)."""
    return np.stack(model.prepare(tuple(y.T), tuple(params.T)), axis=1)


def _initial_state(model, members) -> np.ndarray:
    """The members' constant initial history (n, dim), from the model's geometry."""
    return model.geometry.initial_state(members.m, members.eps, members.psi)


def _deviation_key(model, y: np.ndarray) -> np.ndarray:
    """The geometry's deviation key at states y (n, dim), as the kernels compute it."""
    return np.asarray(model.geometry.deviation_key(tuple(y.T), 2.0, 0.0))


def _invariant_ratio(model, y: np.ndarray, m: np.ndarray) -> np.ndarray:
    """q = invariant(y) / its reference value on the initial history, (n,)."""
    geo = model.geometry
    return geo.invariant(tuple(y.T)) / geo.reference(m)


def _initial_tangents(model, y0: np.ndarray, params: np.ndarray):
    """Two orthonormal directions tangent to the invariant's level set at y0 (n, dim),
    constant over the history, and their derivatives J0 u + J1 u at t = 0: arrays of shape
    (n, 2, dim)."""
    u = model.geometry.initial_tangents(y0)
    j0, j1 = model.jacobians(y0, y0, params)
    l0 = np.einsum("nij,nqj->nqi", j0 + j1, u)
    return u, l0


def _unknown_model(name: str):
    raise bad_value("model", name, f"one of {', '.join(MODELS)}")
