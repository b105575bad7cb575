"""Survey chunks: which members each chunk holds, what it costs, and computing one.

Members are sorted by tau (stable in member_id) and cut into consecutive chunks of at most
``chunk_size`` members whose estimated memory fits the budget, so chunk k always holds the same
members for a given spec and layout, and short delays share chunks (and small ring buffers)
with short delays. :func:`compute_chunk` integrates and classifies one chunk; the executors
(:mod:`delaymap.executors`) only decide where it runs.

Memory per member (bytes, see :func:`member_bytes`): the kernel's share
(:func:`delaymap.plan.bytes_per_member`: ring buffer of at most ceil(tau/h)+3 rows of 6 values,
state, features) plus the host copies made while a chunk runs.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pandas as pd

from .backend import limits
from .errors import bad_value
from .plan import bytes_per_member, plan_steps
from .spec import SurveySpec

# Host copies of the ring buffer besides the kernel's: the ring read back after the run and its
# float64 gather into the grid point a longer horizon continues from (a continuation's staging
# array and its cast hold only the few continued members; on the CPU the kernel's own copy is
# host memory too, counted in bytes_per_member).
BUFFER_HOST_COPIES = 2
# Copies of a member's result row alive at once: features frame, classifier frame, the joined
# frame and its Arrow table.
ROW_COPIES = 4
# 8-byte values per result row besides the windows and crossings (member columns, state, ...).
ROW_BASE_VALUES = 40
# More values per row with the Lyapunov exponents: lyapunov1, lyapunov2 and their spreads.
LYAPUNOV_ROW_VALUES = 4

Advance = Callable[[int], None]


@dataclass(frozen=True)
class ChunkLayout:
    """Which members each chunk holds.

    order: member ids sorted by tau (stable), shape (n_members,); bounds: chunk k holds
    ``order[bounds[k]:bounds[k + 1]]``, shape (n_chunks + 1,); member_bytes: estimated bytes
    per member in member_id order, shape (n_members,); member_steps: steps per member.
    """

    order: np.ndarray
    bounds: np.ndarray
    member_bytes: np.ndarray
    member_steps: np.ndarray

    @property
    def n_chunks(self) -> int:
        return len(self.bounds) - 1

    def chunk(self, k: int) -> np.ndarray:
        """Member ids of chunk k (int64, tau order), shape (n_k,)."""
        return self.order[self.bounds[k]:self.bounds[k + 1]]

    def chunk_bytes(self) -> np.ndarray:
        """Estimated peak bytes of each chunk, shape (n_chunks,)."""
        cum = np.concatenate([[0], np.cumsum(self.member_bytes[self.order])])
        return np.diff(cum[self.bounds])


def ids_digest(ids: np.ndarray) -> str:
    """16 hex digits of SHA-256 over member ids as little-endian int64 (a chunk's id set)."""
    return hashlib.sha256(np.asarray(ids, dtype="<i8").tobytes()).hexdigest()[:16]


def tau_order(spec: SurveySpec) -> np.ndarray:
    """Member ids sorted by tau, stable in member_id, shape (n_members,) (int64).

    tau is the slowest grid axis, so this is the blocks of the tau values in sorted order:
    no n-sized float array or sort is needed (8 bytes per member in all).
    """
    reps = spec.n_members // len(spec.tau)
    block = np.argsort(np.asarray(spec.tau, dtype=float), kind="stable").astype(np.int64)
    return (block[:, None] * reps + np.arange(reps, dtype=np.int64)).ravel()


def member_bytes(spec: SurveySpec) -> tuple[np.ndarray, np.ndarray]:
    """Estimated bytes and steps per member of ``spec``, in member_id order, shapes (n,).

    Both depend on tau only, so they are computed per tau value and repeated.
    """
    nbytes, steps = tau_bytes(spec, np.asarray(spec.tau, dtype=float))
    reps = spec.n_members // len(spec.tau)
    return np.repeat(nbytes, reps), np.repeat(steps, reps)


def tau_bytes(spec: SurveySpec, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Estimated bytes and steps of one member of ``spec`` at each delay ``tau`` [time],
    shapes (len(tau),) (int64)."""
    plan = plan_steps(tau, spec.T, spec.h)
    device = bytes_per_member(plan, spec.dtype, spec.n_windows, spec.n_crossings,
                              lyapunov=spec.lyapunov)
    host = BUFFER_HOST_COPIES * plan.buffer_rows * 6 * 8
    extra = LYAPUNOV_ROW_VALUES if spec.lyapunov else 0
    rows = ROW_COPIES * 8 * (ROW_BASE_VALUES + spec.n_windows + spec.n_crossings + extra)
    return (device + host + rows).astype(np.int64), plan.steps.astype(np.int64)


def plan_chunks(spec: SurveySpec, max_memory: int) -> ChunkLayout:
    """Cut the tau-sorted members into chunks of <= chunk_size members and <= max_memory bytes.

    Raises:
        DelaymapInputError: a single member needs more than ``max_memory``.
    """
    nbytes, steps = member_bytes(spec)
    if int(nbytes.max()) > max_memory:
        worst = spec.member_tau()[int(np.argmax(nbytes))]
        raise bad_value("max_memory", max_memory, f"at least {int(nbytes.max())} bytes: one "
                        f"member with tau = {worst:g} needs that much (raise --max-memory, "
                        f"or a larger h)")
    order = tau_order(spec)
    rows = np.repeat(plan_steps(np.asarray(spec.tau), spec.T, spec.h).buffer_rows,
                     spec.n_members // len(spec.tau))[order]
    bounds = cut_chunks(nbytes[order], rows, spec.chunk_size, max_memory,
                        limits(spec.arch).max_buffer_entries)
    return ChunkLayout(order, bounds, nbytes, steps)


def cut_chunks(nbytes: np.ndarray, rows: np.ndarray, chunk_size: int, max_memory: int,
               max_rows: int) -> np.ndarray:
    """Bounds (int64, shape (n_chunks + 1,)) cutting members in the given order into
    consecutive chunks of at most ``chunk_size`` members, ``max_memory`` estimated bytes and
    ``max_rows`` ring-buffer rows (one member per chunk at least).

    Args:
        nbytes: estimated bytes per member, shape (n,); rows: ring-buffer rows per member.
    """
    cum_bytes = np.cumsum(nbytes)
    cum_rows = np.cumsum(rows)
    bounds = [0]
    start, n = 0, len(nbytes)
    while start < n:
        base_b = cum_bytes[start - 1] if start else 0
        base_r = cum_rows[start - 1] if start else 0
        stop = min(start + chunk_size,
                   int(np.searchsorted(cum_bytes, base_b + max_memory, side="right")),
                   int(np.searchsorted(cum_rows, base_r + max_rows, side="right")))
        stop = max(stop, start + 1)
        bounds.append(stop)
        start = stop
    return np.asarray(bounds, dtype=np.int64)


def stored_layout(spec: SurveySpec, bounds, *, estimates: bool = True) -> ChunkLayout:
    """The layout of a store from its manifest's ``chunks.bounds``.

    Args:
        estimates: compute the per-member byte and step estimates (16 bytes per member);
            without them (verification, report) those arrays are empty.

    Raises:
        DelaymapInputError: bounds that do not increase from 0 to the member count.
    """
    if estimates:
        nbytes, steps = member_bytes(spec)
    else:
        nbytes = steps = np.zeros(0, dtype=np.int64)
    order = tau_order(spec)
    try:
        b = np.asarray(bounds, dtype=np.int64)
    except (TypeError, ValueError, OverflowError):
        b = np.zeros(0, dtype=np.int64)
    if b.ndim != 1 or len(b) < 2 or b[0] != 0 or b[-1] != len(order) or np.any(np.diff(b) <= 0):
        raise bad_value("manifest chunks.bounds", f"{np.size(b)} bounds",
                        f"integers increasing from 0 to {len(order)}")
    return ChunkLayout(order, b, nbytes, steps)


def compute_chunk(
    spec: SurveySpec,
    member_ids: np.ndarray | pd.DataFrame,
    *,
    should_stop: Callable[[], bool] | None = None,
    on_block: Advance | None = None,
) -> pd.DataFrame | None:
    """Integrate and classify the members ``member_ids`` (int array, shape (n,)) of ``spec``,
    or the members of a table (a DataFrame with member_id and the member columns tau, alpha,
    m, I1, I2, I3, eps, psi: a refinement level's delays between grid points).

    Args:
        should_stop: polled before the chunk starts and after every kernel block; True
            stops the chunk (returns None).
        on_block: called after every block with the member-steps done since the last call.

    Members whose fate is not final at T are continued up to the spec's T_max until two
    successive blocks agree, and members whose run lost the invariant are rerun at smaller
    steps (:func:`delaymap.fates.run_fates`).

    Returns:
        One row per member, in the order of ``member_ids``: member_id, the member columns,
        the features of :meth:`EnsembleResult.features_frame` (with the spec's
        ``lyapunov``: lyapunov1, lyapunov2 and their spreads too), the classifier's columns,
        horizon (the time [time] the member was integrated to) and fate_converged (two
        successive blocks agreed, or one decided for good); for a continued member the
        features and label of its last block; or None when stopped early.
    """
    from .fates import FateRun, run_fates
    from .members import make_members, make_model_members

    if should_stop is not None and should_stop():  # asked before any work: none is started
        return None
    table = (member_ids.reset_index(drop=True) if isinstance(member_ids, pd.DataFrame)
             else spec.members(member_ids))
    rigid = spec.model == "rigid_body"

    def make_callback():
        """A kernel callback for one run: progress by member-steps, stop when asked."""
        done = [0]

        def callback(p) -> bool:
            if on_block is not None:
                on_block(p.member_steps_done - done[0])
                done[0] = p.member_steps_done
            return bool(should_stop is not None and should_stop())

        return callback

    members = make_members(table) if rigid else make_model_members(table.drop(
        columns="member_id"))
    run = FateRun(T=spec.T, T_max=spec.horizon_max, h=spec.h, dtype=spec.dtype, arch=spec.arch,
                  n_windows=spec.n_windows, n_crossings=spec.n_crossings,
                  lyapunov=spec.lyapunov, model=spec.model, config=spec.classifier_config())
    out = run_fates(members, run, make_callback=make_callback)
    if out is None:
        return None
    frame, _ = out
    return pd.concat([table[["member_id"]], frame], axis=1)
