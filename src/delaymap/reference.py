"""Independent reference integrators (numpy and scipy), sharing no scheme code with the kernels.

Both take the right-hand side from the model seam (:data:`delaymap.models.RIGID_BODY`), the one
definition of (6.6) that the kernels also use; the discretisations are written here again.

- :func:`integrate_reference`: the same discretisation as the Taichi kernel (RK4 on steps
  aligned to the delay, cubic Hermite history), written again in numpy and vectorised over
  members. Used to check the kernels to round-off and as the numpy baseline in benchmarks.
- :func:`solve_method_of_steps`: scipy's ``solve_ivp`` (DOP853) on the intervals
  [k tau, (k + 1) tau], the delayed term taken from the dense output of the previous interval.
  An independent route at tight tolerance for convergence and accuracy tests.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from .members import Members
from .models import RIGID_BODY


def integrate_reference(members: Members, *, T: float, h: float) -> np.ndarray:
    """M(T) for every member, shape (n, 3), by RK4 with delay-aligned steps in numpy.

    Member i steps with ``h_i = tau_i / ceil(tau_i / h)`` (tau = 0: h), the last step shortened
    so that the run ends at T exactly. Delayed states at the stage times come from the constant
    history (t - tau < 0) or from cubic Hermite interpolation between stored nodes.
    """
    n = len(members)
    params = RIGID_BODY.kernel_params(members)
    tau = members.tau
    y0 = members.initial_state()
    lag = np.where(tau > 0, np.maximum(np.ceil(tau / h - 1e-9), 1), 0).astype(np.int64)
    step = np.where(lag > 0, tau / np.maximum(lag, 1), h)
    n_steps = np.maximum(np.ceil(T / step - 1e-9), 1).astype(np.int64)
    final_len = T - (n_steps - 1) * step
    # History: full node arrays, index = node number (memory n x (max steps + 1) x 6 is fine
    # for the test and benchmark sizes this is meant for).
    hist_len = int(lag.max()) + 2
    nodes_y = np.zeros((n, hist_len, 3))
    nodes_f = np.zeros((n, hist_len, 3))
    rows = np.arange(n)
    y = y0.copy()
    f = RIGID_BODY.rhs(y0, y0, params)
    nodes_y[:, 0], nodes_f[:, 0] = y, f
    ring = np.maximum(lag + 2, 1)
    for k in range(int(n_steps.max())):
        active = k < n_steps
        hk = np.where(k == n_steps - 1, final_len, step)
        theta = hk / step
        j0 = (k - lag) % ring
        j1 = (k - lag + 1) % ring
        ya, fa = nodes_y[rows, j0], nodes_f[rows, j0]
        yb, fb = nodes_y[rows, j1], nodes_f[rows, j1]
        in_history = (k < lag)[:, None]

        def delayed(frac, ya=ya, fa=fa, yb=yb, fb=fb, in_history=in_history):
            s = frac[:, None]
            s2, s3 = s * s, s * s * s
            hs = step[:, None]
            val = ((2 * s3 - 3 * s2 + 1) * ya + (s3 - 2 * s2 + s) * hs * fa
                   + (-2 * s3 + 3 * s2) * yb + (s3 - s2) * hs * fb)
            return np.where(in_history, y0, val)

        ode = (lag == 0)[:, None]
        hh = hk[:, None]
        d_mid = delayed(0.5 * theta)
        d_end = delayed(theta)
        s1 = f
        ys = y + 0.5 * hh * s1
        s2 = RIGID_BODY.rhs(ys, np.where(ode, ys, d_mid), params)
        ys = y + 0.5 * hh * s2
        s3 = RIGID_BODY.rhs(ys, np.where(ode, ys, d_mid), params)
        ys = y + hh * s3
        s4 = RIGID_BODY.rhs(ys, np.where(ode, ys, d_end), params)
        y_next = y + hh / 6.0 * (s1 + 2 * s2 + 2 * s3 + s4)
        f_next = RIGID_BODY.rhs(y_next, np.where(ode, y_next, d_end), params)
        y = np.where(active[:, None], y_next, y)
        f = np.where(active[:, None], f_next, f)
        jw = (k + 1) % ring
        nodes_y[rows[active], jw[active]] = y[active]
        nodes_f[rows[active], jw[active]] = f[active]
    return y


def solve_method_of_steps(
    tau: float, alpha: float, m: float, inertia, *, T: float, eps: float = 0.05, psi: float = 0.0,
    rtol: float = 1e-12, atol: float = 1e-13, t_eval: np.ndarray | None = None,
):
    """One member by scipy's DOP853 and the method of steps: (t, M), M of shape (len(t), 3).

    On [k tau, (k + 1) tau] the delayed state is the dense output of the previous interval
    (the constant history for k = 0), so the problem is an ODE on each interval and every
    breaking point k tau is an interval end. ``t_eval`` defaults to [0, T].
    """
    params = np.concatenate([[alpha], 1.0 / np.asarray(inertia, dtype=float)])
    se = np.sin(eps)
    y0 = m * np.array([np.cos(eps), se * np.cos(psi), se * np.sin(psi)])
    t_eval = np.array([0.0, T]) if t_eval is None else np.asarray(t_eval, dtype=float)

    def f(y, yd):
        return RIGID_BODY.rhs(y, yd, params)

    if tau == 0:
        sol = solve_ivp(lambda t, y: f(y, y), (0.0, T), y0, method="DOP853", rtol=rtol,
                        atol=atol, t_eval=t_eval)
        return sol.t, sol.y.T
    pieces = []
    previous = None
    start, y = 0.0, y0
    while start < T:
        end = min(start + tau, T)
        prev = previous

        def rhs(t, yy, prev=prev):
            yd = y0 if prev is None else prev(t - tau)
            return f(yy, yd)

        sol = solve_ivp(rhs, (start, end), y, method="DOP853", rtol=rtol, atol=atol,
                        dense_output=True)
        pieces.append((start, end, sol.sol))
        previous, start, y = sol.sol, end, sol.y[:, -1]
    out = np.empty((t_eval.size, 3))
    for idx, t in enumerate(t_eval):
        for a, b, dense in pieces:
            if a <= t <= b:
                out[idx] = dense(t)
                break
    return t_eval, out
