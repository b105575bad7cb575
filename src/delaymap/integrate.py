"""Integrate an ensemble of delayed rigid bodies (eq. 6.6) in the Taichi kernels.

One entry point, :func:`integrate_ensemble`. It validates everything in Python, lays out the
per-member steps and ring buffers (see ``delaymap.kernels.ensemble`` for the scheme), advances
all members block by block (a callback between blocks drives progress bars and early stopping)
and returns the streaming features as an :class:`EnsembleResult`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from . import backend
from .errors import bad_value
from .layouts import BlockProgress, run_lanes, run_scalar
from .members import Members, make_members
from .plan import StepPlan, plan_steps

STATUS_NAMES = {0: "ok", 1: "non-finite"}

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
    run = run_lanes if lim.kernel == "lanes" else run_scalar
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
