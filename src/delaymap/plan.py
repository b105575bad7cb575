"""Step planning and the memory estimate: how many steps each member takes, of what length,
how much history it keeps, and how many bytes that costs.

Step rule (4th order for every tau): member i steps with ``h_i = tau_i / N_i``,
``N_i = ceil(tau_i / h)``, so t = tau (where d2M/dt2 jumps) and every later breaking point is a
step boundary; tau = 0 is the plain ODE with step h; 0 < tau < h steps with h_i = tau; the last
step is shortened so the run ends at T exactly. With a per-member largest step ``max_step``
(the stability bound of :mod:`delaymap.stepcontrol`) the rule is the same with h replaced by
``min(h, max_step_i)``: ``h_i = tau_i / ceil(tau_i / min(h, max_step_i))``; members whose bound
is not below h keep exactly the step they would have had without it.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from .validation import bad_value

# Delays shorter than this fraction of h get h_i = tau (one step per delay) and cost T / tau
# steps; below it we refuse, since such a member is better treated as tau = 0.
MIN_TAU_OVER_H = 1e-3
# Relative slack when counting whole steps in [0, T] (so T = n h exactly is n steps, not n + 1).
STEP_COUNT_SLACK = 1e-9
# Steps and history rows are int32 in the kernels.
MAX_INT32 = 2**31 - 1


@dataclass(frozen=True)
class StepPlan:
    """Per-member step layout, arrays of shape (n,).

    h [time]: step; delay_steps: N = tau / h (0 for tau = 0); steps: number of steps to T;
    last [time]: length of the final step (<= h, so the run ends at t = T exactly);
    buffer_rows: ring-buffer length N + 2 (0 for tau = 0); offset: first row in a flat table.
    limited: bool, True where a per-member largest step below h set the step (``max_step``).
    """

    h: np.ndarray
    delay_steps: np.ndarray
    steps: np.ndarray
    last: np.ndarray
    buffer_rows: np.ndarray
    offset: np.ndarray
    limited: np.ndarray | None = None

    @property
    def step_limited(self) -> np.ndarray:
        """Bool (n,): members whose step was shrunk below h by a per-member largest step."""
        if self.limited is None:
            return np.zeros(self.h.shape, dtype=bool)
        return self.limited

    @property
    def member_steps(self) -> int:
        """Total steps over all members (the cost unit of every benchmark)."""
        return int(self.steps.sum())


def plan_steps(tau: np.ndarray, T: float, h: float,
               max_step: np.ndarray | None = None) -> StepPlan:
    """Per-member steps aligned to the delay: h_i = tau_i / ceil(tau_i / min(h, max_step_i)).

    Args:
        tau: delays [time], shape (n,), finite and >= 0.
        T: final time [time] > 0; h: largest step [time] > 0.
        max_step: optional per-member largest step [time], shape (n,) (or scalar), > 0 (inf for
            none); where it is >= h the member's step is bit for bit the one without it.

    Raises:
        DelaymapInputError: tau in (0, MIN_TAU_OVER_H h), or a delay or run whose step count
            does not fit the kernels' int32 counters.
    """
    tau = np.asarray(tau, dtype=np.float64)
    if max_step is None:
        limited = np.zeros(tau.shape, dtype=bool)
        h_max = np.full(tau.shape, float(h))
    else:
        bound = np.broadcast_to(np.asarray(max_step, dtype=np.float64), tau.shape)
        good = bound > 0  # NaN fails too; +inf means no bound
        if not good.all():
            raise bad_value("max_step", float(bound[~good][0]), "positive steps (inf: no bound)")
        limited = bound < h
        h_max = np.where(limited, bound, float(h))
    tiny = (tau > 0) & (tau < MIN_TAU_OVER_H * h)
    if tiny.any():
        raise bad_value(
            "tau", float(tau[tiny][0]), f"0 or >= {MIN_TAU_OVER_H:g} * h = {MIN_TAU_OVER_H * h:g}"
        )
    too_long = tau / h_max >= MAX_INT32 - 2
    if too_long.any():
        raise bad_value("tau", float(tau[too_long][0]),
                        f"below (2**31 - 3) * h = {(MAX_INT32 - 2) * h:g} (delay steps are int32)")
    delay_steps = np.where(tau > 0, np.ceil(tau / h_max * (1 - STEP_COUNT_SLACK)), 0)
    delay_steps = np.where(tau > 0, np.maximum(delay_steps.astype(np.int64), 1), 0)
    h_member = np.where(delay_steps > 0, tau / np.maximum(delay_steps, 1), h_max)
    if limited.any():  # flag only the members whose step actually changed
        free = plan_steps(tau[limited], T, h)
        limited[limited] = h_member[limited] < free.h
    steps, last = _steps_to(T, h_member)
    rows = np.where(delay_steps > 0, delay_steps + 2, 0)
    offset = np.concatenate([[0], np.cumsum(rows)[:-1]])
    slow = tau[(tau > 0) & (tau < 0.01 * h)]
    if slow.size:
        warnings.warn(
            f"tau = {slow.min():g} < h / 100: these members step with h_i = tau and cost "
            f"{h / slow.min():.0f} times as many steps",
            stacklevel=3,
        )
    return StepPlan(h_member, delay_steps, steps, last, rows, offset, limited)


def _steps_to(T: float, h_member: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Steps (int64) and final step length [time] to reach T exactly with steps h_member (n,)."""
    steps_f = np.maximum(np.ceil(T / h_member * (1 - STEP_COUNT_SLACK)), 1)
    if (steps_f >= MAX_INT32).any():
        raise bad_value("T / h", float(steps_f.max()), "fewer than 2**31 steps per member")
    steps = steps_f.astype(np.int64)
    return steps, T - (steps - 1) * h_member


def extend_plan(plan: StepPlan, index: np.ndarray, T: float) -> StepPlan:
    """The plan of members ``index`` (int array, (n_sub,)) of ``plan`` run to a later T [time]:
    the same steps h_i and delay steps, steps and final step recomputed for T exactly as
    :func:`plan_steps` computes them (so equal to a plan made for T in the first place)."""
    index = np.asarray(index, dtype=np.int64)
    h_member = plan.h[index]
    steps, last = _steps_to(T, h_member)
    rows = plan.buffer_rows[index]
    offset = np.concatenate([[0], np.cumsum(rows)[:-1]])
    return StepPlan(h_member, plan.delay_steps[index], steps, last, rows, offset,
                    plan.step_limited[index])


def bytes_per_member(plan: StepPlan, dtype: str, n_windows: int, n_crossings: int,
                     lyapunov: bool = False) -> np.ndarray:
    """Bytes held on the device per member, shape (n,): the larger of the two kernel layouts
    (an estimate for sizing chunks; ``EnsembleResult.bytes_per_member`` is what a run held).

    History: N + 2 rows of 6 values (one member per thread), at most N + 3 in the CPU lane
    layout (a group shares the ring of its largest N, and lanes differ by at most one step);
    with ``lyapunov`` 12 more values a row (the tangent ring). Fixed: parameters, state and
    features (46 + K + 6 C values and 8 int32; with ``lyapunov`` 18 + 3 K more values).
    """
    item = 8 if dtype == "float64" else 4
    values = 46 + n_windows + 6 * n_crossings + (18 + 3 * n_windows if lyapunov else 0)
    fixed = item * values + 4 * 8
    rows = np.where(plan.buffer_rows > 0, plan.buffer_rows + 1, 0)
    return rows * (18 if lyapunov else 6) * item + fixed
