"""One member, integrated and classified: the library behind ``delaymap simulate``."""

from __future__ import annotations

import inspect
import warnings

import numpy as np

from .classify import suggested_windows
from .errors import bad_value
from .fates import FateRun, run_fates
from .members import make_members
from .models import MODELS
from .registry import declared, resolve

# Samples of a plotted trajectory (the recording stride is chosen to give about this many).
PLOT_SAMPLES = 4000
# The one-member arguments every model's table gets (its own parameters come besides them).
SHARED = ("tau", "m", "eps", "psi")
# The one-member table of each model but the rigid body (its own is make_members), as
# "module:function": ``function(*, tau, m, eps, psi, **model_args)`` returns the members, the
# model's parameters as reported, and the words a plot's title gives them.
MODEL_MEMBERS = declared("MEMBERS")
# A model's own fate names (optional), as "module:function": ``function(frame)`` gives the name
# of each classified member row of ``frame`` in the model's words (the heavy top's tilt).
MODEL_FATES = declared("FATES")


def simulate_member(*, tau: float, alpha: float | None = None, m: float,
                    inertia=None, eps: float = 0.05, psi: float = 0.0,
                    T: float = 200.0, T_max: float | None = None, h: float = 0.01,
                    dtype: str = "float64",
                    arch: str = "cpu", n_windows: int | None = None, plot: str | None = None,
                    error_estimate: bool = True, lyapunov: bool = False,
                    model: str = "rigid_body", **model_args) -> dict:
    """Integrate one member of eq. (6.6) (or of another model) to T and classify it; returns a
    JSON-able summary.

    ``inertia`` defaults to the paper's (0.8, 0.5, 0.4) for the rigid body. Another ``model``
    (one of :data:`MODEL_MEMBERS`) integrates that model instead, with its own parameters as
    ``model_args``, and alpha and inertia where it takes them (its one-member function
    validates them; the Landau-Lifshitz model of eq. (2.4): gamma, ``lam`` (lambda, != 0),
    ``B`` (|B| > 0) and ``branch`` (+1: M parallel to B, -1: antiparallel; default the branch
    stable at tau = 0), keys gamma, lambda, B, branch in the output; the heavy top: alpha,
    inertia and ``c`` = M g l); ``energy_final`` is None where the model has no such integral.
    A model with its own fate names (:data:`MODEL_FATES`) adds ``model_fate``.

    The fate horizon of the survey applies (:mod:`delaymap.horizon`): a member whose fate is
    not final at T runs on in doubling blocks until two successive blocks agree, up to
    ``T_max`` (default 16 T; T_max = T: one run to T). ``horizon`` is the time it ran to,
    ``fate_converged`` whether its fate is final there.

    Keys: the inputs, ``h_member`` [time] and ``steps`` (to the horizon; a member rerun at a
    smaller step, see :mod:`delaymap.fates`, has ``step_limited`` true and that step),
    ``state_names`` (the model's components: M1, M2, M3 for the sphere models),
    ``final_state`` (the state at exactly the horizon, in that order), ``norm_drift`` (max
    | |M|/m - 1 |, for the heavy top | |Gamma| - 1 |: an invariant check of the integration,
    not an error estimate), ``energy_final``, ``status``, ``window_max_angle`` [rad] (K windows
    of the last block), ``crossing_times`` (the first section's upward zero crossings kept,
    [0, T]: M2 for the sphere models), ``crossing_count``, ``last_window_max_abs_<name>`` for
    the model's two amplitude components (M2, M3 for the sphere models), ``bytes_per_member``,
    and the
    classifier's ``label``, ``fate``, ``growth_rate`` [1/time] (of [0, T]), ``amplitude``
    [rad], ``period`` [time] (None where undefined), ``last_window_mean`` (the time mean of the
    state over the late half of the last block, in the order of ``state_names``: the axis the
    motion circles or rests on). With
    ``lyapunov`` also ``lyapunov`` ([lambda1, lambda2], [1/time], over the late half of the
    last block) and ``lyapunov_spread``. With ``plot`` (a path) the trajectory on [0, T] is
    drawn there and ``plot`` returned.
    ``n_windows`` None (default) picks K from the model's exact theory, for every model
    (:func:`delaymap.classify.suggested_windows`) so that the growth fit resolves the linear
    regime; ``n_windows`` in the output is the K used. ``step_limited`` says whether the step
    was shrunk for RK4 stability (:mod:`delaymap.stepcontrol`), ``warnings`` lists the
    integration's warnings (one line each). ``error_estimate`` (with ``error_estimate=True``):
    Richardson estimate of the global error of M(T) [same units as M], from a rerun at h / 2
    (:func:`delaymap.accuracy.error_estimate`); None if not computed.
    """
    rigid = model == "rigid_body"
    if rigid:
        if model_args:
            name, value = next(iter(model_args.items()))
            raise bad_value(name, value, "left out with model = 'rigid_body' (it takes alpha "
                            "and inertia)")
        inertia = (0.8, 0.5, 0.4) if inertia is None else inertia
        members = make_members(tau=tau, alpha=alpha, m=m, inertia=inertia, eps=eps, psi=psi)
    else:
        shared = {k: v for k, v in (("alpha", alpha), ("inertia", inertia)) if v is not None}
        members, model_params, words = _model_members(model, tau=tau, m=m, eps=eps, psi=psi,
                                                      **shared, **model_args)
    geometry = MODELS[model].geometry
    if n_windows is None and h > 0 and 0 < T < 1e300:
        n_windows = int(suggested_windows(members, T, h, model=model)[0])
    elif n_windows is None:
        n_windows = 40  # integrate_ensemble rejects T or h itself
    record = [0] if plot else []
    # integrate_ensemble validates T and h itself; the stride only needs sane values.
    finite = h > 0 and 0 < T < 1e300
    stride = max(1, int(T / h / PLOT_SAMPLES)) if finite else 1
    if not finite:  # integrate_ensemble refuses T or h itself
        T_max = T
    T_max = 16.0 * T if T_max is None else T_max
    if not (isinstance(T_max, (int, float)) and np.isfinite(T_max) and T_max >= T):
        raise bad_value("T_max", T_max, f"a number >= T = {T:g} (T_max = T: one run to T)")
    run = FateRun(T=T, T_max=T_max, h=h, dtype=dtype, arch=arch, n_windows=n_windows,
                  lyapunov=lyapunov, model=model)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        frame, res = run_fates(members, run, record=record, record_stride=stride)
    notes = [str(w.message) for w in caught if issubclass(w.category, UserWarning)]
    cls = frame.iloc[0]
    if rigid:
        params = {"alpha": alpha, "inertia": [float(x) for x in inertia]}
    else:
        params = {"model": model, **model_params}
    out = {
        "tau": tau, **params, "m": m,
        "eps": eps, "psi": psi, "T": T, "T_max": T_max, "h": h,
        "h_member": float(cls["h_member"]), "steps": int(cls["steps"]), "dtype": dtype,
        "arch": arch,
        "horizon": float(cls["horizon"]), "fate_converged": bool(cls["fate_converged"]),
        "state_names": list(geometry.names),
        "final_state": [float(cls[f"{name}_T"]) for name in geometry.names],
        "norm_drift": float(cls["norm_drift"]),
        "energy_final": _num(cls["energy_final"]),
        "status": str(cls["status"]),
        "window_max_angle": [float(cls[f"win_angle_{k}"]) for k in range(n_windows)],
        "crossing_times": [t for t in res.crossings[0].tolist() if np.isfinite(t)],
        "crossing_count": int(res.crossing_count[0]),
        **{f"last_window_max_abs_{name}": float(cls[f"last_abs_{name}"])
           for name in geometry.amplitude_names},
        "bytes_per_member": int(res.bytes_per_member[0]),
        "label": str(cls["label"]), "fate": cls["fate"],
        "growth_rate": _num(cls["growth_rate"]), "amplitude": _num(cls["amplitude"]),
        "period": _num(cls["period"]), "n_windows": n_windows,
        "step_limited": bool(cls["step_limited"]), "warnings": notes,
        "error_estimate": None,
        "last_window_mean": [_num(cls[f"last_mean_{name}"]) for name in geometry.names],
    }
    if model in MODEL_FATES:
        out["model_fate"] = str(resolve(MODEL_FATES[model])(frame)[0])
    if "t_singular" in cls:  # a model whose solutions can end (Landau-Lifshitz)
        out["t_singular"] = _num(cls["t_singular"])
    if lyapunov:
        out["lyapunov"] = [_num(cls["lyapunov1"]), _num(cls["lyapunov2"])]
        out["lyapunov_spread"] = [_num(cls["lyapunov1_spread"]), _num(cls["lyapunov2_spread"])]
    if error_estimate:
        from .accuracy import error_estimate as estimate

        est = estimate(members, T=T, h=h, dtype=dtype, arch=arch, base=res, model=model)
        out["error_estimate"] = _num(est[0])
    if plot:
        from .figures_members import plot_trajectory

        what = f"alpha = {alpha:g}" if rigid else words
        plot_trajectory(res.trajectories[0], members.m[0], plot, geometry,
                        title=f"tau = {tau:g}, {what}, m = {m:g}")
        out["plot"] = plot
    return out


def _num(x) -> float | None:
    x = float(x)
    return x if np.isfinite(x) else None


def _model_members(model: str, **kwargs):
    """The one-member table of a model other than the rigid body (:data:`MODEL_MEMBERS`); an
    argument its one-member function does not take is refused by name."""
    if model not in MODEL_MEMBERS:
        raise bad_value("model", model, " or ".join(repr(name) for name in
                                                   ("rigid_body", *MODEL_MEMBERS)))
    one_member = resolve(MODEL_MEMBERS[model])
    takes = inspect.signature(one_member).parameters
    for name, value in kwargs.items():
        if name not in takes:
            raise bad_value(name, value, f"left out with model = {model!r} (it takes "
                            f"{', '.join(p for p in takes if p not in SHARED)})")
    return one_member(**kwargs)
