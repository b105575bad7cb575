"""An independent integrator for any seam model: scipy's DOP853 with the method of steps.

Used to check models by simulation: the Landau-Lifshitz theory and that of its regularised
variant, and the kernels of every registered model (``tests/test_model_contract.py``). It
shares no scheme code with the kernels or with :mod:`delaymap.reference`; the right-hand side
is the model's (``Model.rhs``). On [k tau, (k + 1) tau] the delayed state is the history
(k = 0) or the dense output of the previous interval, so each interval is an ODE and every
breaking point k tau is an interval end.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.integrate import solve_ivp

from .errors import bad_value


def solve_model(model, p, history, tau: float, T: float, *, t_eval=None, rtol: float = 1e-10,
                atol: float = 1e-12, singular_at: float = 1e-3, return_stop: bool = False):
    """One trajectory of dy/dt = f(y, y(t - tau)): returns (t, y), y of shape (len(t), dim).

    Where the model has a ``singular`` observable (Landau-Lifshitz: cos theta), the run stops
    when it falls to ``singular_at``; rows of M after that time are nan and, with
    ``return_stop``, (t, M, t_stop) is returned (t_stop = nan when it never stopped).

    Args:
        model: a :class:`delaymap.models.Model`; p: its kernel parameters, shape (len(params),).
        history: y(s) for s <= 0: a constant (dim,) or a callable s -> (dim,) (s a float <= 0).
        tau [time] >= 0 (0: the ODE M' = f(M, M)); T [time] > 0.
        t_eval: output times in [0, T] (default 201 equally spaced).
        rtol, atol: DOP853 tolerances.
    """
    p = np.asarray(p, dtype=float)
    if p.shape != (len(model.params),):
        raise bad_value("p", p.shape, f"shape ({len(model.params)},) for {model.name}")
    if not (np.isfinite(tau) and tau >= 0 and np.isfinite(T) and T > 0):
        raise bad_value("tau, T", (tau, T), "tau >= 0 and T > 0, finite")
    if callable(history):
        phi: Callable = history
    else:
        const = np.asarray(history, dtype=float).reshape(model.geometry.dim)

        def phi(s, const=const):
            return const
    t_eval = np.linspace(0.0, T, 201) if t_eval is None else np.asarray(t_eval, dtype=float)
    y0 = np.asarray(phi(0.0), dtype=float)

    def f(y, yd):
        return model.rhs(y, yd, p)

    events = None
    if model.singular is not None:
        pc = tuple(p)

        def observable(y, yd):
            return float(model.singular(tuple(y), model.prepare(tuple(yd), pc), pc)) - singular_at

    if tau == 0:
        sol = solve_ivp(lambda t, y: f(y, y), (0.0, T), y0, method="DOP853", rtol=rtol,
                        atol=atol, t_eval=t_eval)
        return (sol.t, sol.y.T, np.nan) if return_stop else (sol.t, sol.y.T)
    pieces = []
    previous = None
    start, y = 0.0, y0
    t_stop = np.nan
    while start < T - 1e-14 * T:
        end = min(start + tau, T)

        def rhs(t, yy, prev=previous):
            s = t - tau
            yd = phi(min(s, 0.0)) if prev is None else prev(s)
            return f(yy, np.asarray(yd, dtype=float))

        if model.singular is not None:
            def event(t, yy, prev=previous):
                s = t - tau
                yd = phi(min(s, 0.0)) if prev is None else prev(s)
                return observable(yy, np.asarray(yd, dtype=float))

            event.terminal = True
            events = [event]
        sol = solve_ivp(rhs, (start, end), y, method="DOP853", rtol=rtol, atol=atol,
                        dense_output=True, events=events)
        if sol.status == 1:  # the singular observable reached singular_at
            t_stop = float(sol.t[-1])
            pieces.append((start, t_stop, sol.sol))
            break
        if sol.status != 0:
            raise RuntimeError(f"solve_ivp failed on [{start}, {end}]: {sol.message}")
        pieces.append((start, end, sol.sol))
        previous, start, y = sol.sol, end, sol.y[:, -1]
    out = np.empty((t_eval.size, model.geometry.dim))
    starts = np.array([a for a, _, _ in pieces])
    for idx, t in enumerate(t_eval):
        j = min(max(int(np.searchsorted(starts, t, side="right")) - 1, 0), len(pieces) - 1)
        out[idx] = pieces[j][2](t) if (np.isnan(t_stop) or t <= t_stop) else np.nan
    return (t_eval, out, t_stop) if return_stop else (t_eval, out)


__all__ = ["solve_model"]
