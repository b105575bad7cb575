"""An honest error gauge: Richardson estimates of the global error of the final state M(T).

``norm_drift`` (max | |M|/m - 1 |) is an invariant check only: the dissipation is orthogonal to M,
so RK4 keeps |M| to round-off-like levels even where the state itself is off by 1e-3 (measured:
norm_drift 3.5e-9 against a true error of 3.3e-3). The global error of a 4th-order method is
estimated instead by rerunning at half the step: with M_h and M_{h'} the final states at the
member's step h_i and at h'_i = h_i / 2,

    err(h) ~ |M_h - M_{h'}| / (1 - (h'_i / h_i)^4)        (16/15 |M_h - M_{h/2}| for h' = h/2)

[same units as M; Euclidean norm of the 3-vector]. The estimate assumes the asymptotic regime
of the method: it is meaningful while the error is smooth in h. On a chaotic member (positive
Lyapunov exponent, err ~ h^4 e^{lambda T}) it still measures the two runs' distance, but once
that reaches the size of the attractor the error saturates, the h^4 scaling is gone and the
estimate is no more than "the state at T is not determined" (tests show where).
"""

from __future__ import annotations

import warnings

import numpy as np
import pandas as pd

from .integrate import EnsembleResult, integrate_ensemble
from .members import Members, ModelMembers, make_members, make_model_members

# Members sampled per survey by default for the per-survey estimate.
SAMPLE_SIZE = 64


def _half_step_run(members: Members, T: float, h: float, h_member: np.ndarray,
                   limited: np.ndarray, dtype: str, arch: str,
                   model: str = "rigid_body",
                   lyapunov: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Final states (n, dim) and steps (n,) at about half each member's step h_member (n,)
    [time]: unlimited members (step from the scalar h) in one launch at h / 2, the step-limited
    ones each at exactly h_i / 2. ``lyapunov`` picks the kernel variant (with the tangent
    pair or not): the state's bits do not depend on it, so passing the variant the process
    already compiled saves a compilation."""
    n = len(members)
    from .models import MODELS

    state = np.full((n, MODELS[model].geometry.dim), np.nan)
    h_half = np.full(n, np.nan)
    free = np.flatnonzero(~limited)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        if free.size:
            # h_i = tau_i / ceil(tau_i / h): a launch at h / 2 halves the step up to the delay
            # alignment, which the step ratio in the Richardson factor accounts for.
            res = integrate_ensemble(members.take(free), T=T, h=h / 2, dtype=dtype, arch=arch,
                                     n_windows=2, step_control=False, model=model,
                                     lyapunov=lyapunov)
            state[free], h_half[free] = res.final_state, res.plan.h
        for i in np.flatnonzero(limited):  # rare: one launch each at exactly h_i / 2
            sub = members.take(np.array([i]))
            res = integrate_ensemble(sub, T=T, h=float(h_member[i]) / 2, dtype=dtype,
                                     arch=arch, n_windows=2, step_control=False, model=model,
                                     lyapunov=lyapunov)
            state[i], h_half[i] = res.final_state[0], res.plan.h[0]
    return state, h_half


def error_estimate(members: Members | pd.DataFrame, *, T: float, h: float = 0.01,
                   dtype: str = "float64", arch: str = "cpu",
                   base: EnsembleResult | None = None, model: str = "rigid_body",
                   lyapunov: bool = False) -> np.ndarray:
    """Richardson estimate of the global error of the state at T per member, shape (n,)
    [units of the state: M for the rigid body].

    Args:
        members: the members (a :class:`Members` or a DataFrame of its columns).
        T [time], h [time], dtype, arch: as for :func:`delaymap.integrate_ensemble` (with its
            default step control: a member whose step was shrunk is rerun at its own h_i / 2).
        base: the run at h, if already done (its final states and steps are used). The run
            at h / 2 uses its kernel variant (with exponents if it had them), which changes
            no bit of the state and compiles nothing new.
        model: the model's name (:data:`delaymap.models.MODELS`); for another model than the
            rigid body ``members`` is a :class:`~delaymap.members.ModelMembers` or its table.
        lyapunov: without ``base``, run at h with the exponent kernel (a process that
            compiled it for its survey then compiles nothing new; the state's bits are the
            same).

    Returns:
        |M_h(T) - M_{h/2}(T)| / (1 - (h'_i / h_i)^4), NaN where either run is not ok.
    """
    members = _as_members(members, model)
    if base is None:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            base = integrate_ensemble(members, T=T, h=h, dtype=dtype, arch=arch, n_windows=2,
                                      model=model, lyapunov=lyapunov)
    h_i = np.asarray(base.plan.h, dtype=float)
    limited = np.asarray(base.plan.step_limited, dtype=bool)
    half, h_half = _half_step_run(members, T, h, h_i, limited, dtype, arch, model,
                                  lyapunov=base.lyapunov is not None)
    q = (h_half / h_i) ** 4
    diff = np.linalg.norm(np.asarray(base.final_state, dtype=float) - half, axis=1)
    est = diff / (1.0 - q)
    ok = np.asarray(base.status) == 0
    return np.where(ok & np.isfinite(est), est, np.nan)


def survey_error_sample(spec_or_members, *, T: float | None = None, h: float | None = None,
                        dtype: str | None = None, arch: str | None = None,
                        sample: int = SAMPLE_SIZE, seed: int = 0,
                        features: pd.DataFrame | None = None) -> tuple[pd.DataFrame, dict]:
    """The per-survey error gauge: a sample of members rerun at h and h / 2.

    Args:
        spec_or_members: a :class:`~delaymap.spec.SurveySpec` (T, h, dtype, arch, members
            and the exponent kernel variant, :func:`error_estimate`'s ``lyapunov``, taken
            from it) or members (DataFrame / :class:`Members`; then T and h are needed).
        sample: members drawn (without replacement, fixed ``seed``; all if fewer).
        features: optional stored features frame of the survey (rows in member order, with
            columns M1_T, M2_T, M3_T, h_member, status and, if present, step_limited): the
            run at h is then taken from it and only the h / 2 run is done.

    Returns:
        (table, summary): table has one row per sampled member (``member`` = its index, its
        parameters, ``error_estimate`` [units of M] and ``relative`` = error / m); summary is
        {"n": sampled, "n_estimated": those with an estimate (their runs at h and h / 2 ended
        ok at T), "max": largest estimate, "median": median estimate, "max_relative",
        "median_relative", "worst_member": index of the largest, "T", "h"} (NaN-aware).
    """
    model, lyapunov = "rigid_body", False
    if hasattr(spec_or_members, "members") and callable(spec_or_members.members):
        spec = spec_or_members
        model, lyapunov = spec.model, bool(spec.lyapunov)
        frame = spec.members().drop(columns="member_id")
        T = spec.T if T is None else T
        h = spec.h if h is None else h
        dtype = dtype or spec.dtype
        arch = arch or spec.arch
    else:
        frame = spec_or_members
    if T is None or h is None:
        raise ValueError("survey_error_sample: T and h are needed with bare members")
    dtype, arch = dtype or "float64", arch or "cpu"
    members = _as_members(frame, model)
    n = len(members)
    rng = np.random.default_rng(seed)
    idx = np.sort(rng.choice(n, size=min(sample, n), replace=False))
    sub = members.take(idx)
    if features is not None:
        f = features.iloc[idx]
        limited = (f["step_limited"].to_numpy(bool) if "step_limited" in f
                   else np.zeros(idx.size, dtype=bool))
        h_i = f["h_member"].to_numpy(float)
        half, h_half = _half_step_run(sub, T, h, h_i, limited, dtype, arch, model,
                                      lyapunov=lyapunov)
        diff = np.linalg.norm(f[["M1_T", "M2_T", "M3_T"]].to_numpy(float) - half, axis=1)
        est = diff / (1.0 - (h_half / h_i) ** 4)
        est = np.where(f["status"].astype(str).to_numpy() == "ok", est, np.nan)
    else:
        est = error_estimate(sub, T=T, h=h, dtype=dtype, arch=arch, model=model,
                             lyapunov=lyapunov)
    table = sub.to_frame()
    table.insert(0, "member", idx)
    table["error_estimate"] = est
    table["relative"] = est / np.abs(sub.m)
    finite = np.isfinite(est)
    summary = {
        "n": int(idx.size), "n_estimated": int(finite.sum()), "T": float(T), "h": float(h),
        "max": float(np.nanmax(est)) if finite.any() else float("nan"),
        "median": float(np.nanmedian(est)) if finite.any() else float("nan"),
        "max_relative": float(np.nanmax(table["relative"])) if finite.any() else float("nan"),
        "median_relative": (float(np.nanmedian(table["relative"])) if finite.any()
                            else float("nan")),
        "worst_member": int(idx[np.nanargmax(est)]) if finite.any() else None,
    }
    return table, summary


def _as_members(members, model: str):
    """``members`` as the model's members type (a table is validated)."""
    if model == "rigid_body":
        return members if isinstance(members, Members) else make_members(members)
    return members if isinstance(members, ModelMembers) else make_model_members(members)
