"""Floquet multipliers of a periodic orbit of (6.6), computed apart from the kernels.

An independent route (nothing shared with ``kernels/``, :mod:`delaymap.models` or the
classifier) to where the primary cycle loses stability:

1. the orbit: classical RK4 on a fixed step h with the delayed value M(t + c h - tau) of each
   stage from the cubic Lagrange interpolant through the four stored nodes around it (numba
   compiled; O(h^4) like the scheme), run from a history until it settles; its period T [time]
   from the last upward zero crossings of M2 (cubic Hermite root between nodes);
2. a symmetric cycle (x(t + T/2) = R1 x(t), R1 = diag(1, -1, -1), the half-turn about e1) is
   held on its symmetric subspace by averaging the stored window with its half-period image,
   x(t) <- (x(t) + R1 x(t - T/2)) / 2, every few periods at a step h = T / K (K even): this
   removes the modes that change sign over half a period, so the cycle is found also past the
   symmetry-breaking loss and converges at the rate of the symmetric modes only;
3. the linear variational DDE v' = A(t) v(t) + B(t) v(t - tau) (A = df/dM, B = df/dM~ along
   the orbit, written out as 3 x 3 matrices here) is integrated by the same scheme from every
   unit vector of the discrete state (the stored window of L + 1 nodes, D = 3 (L + 1)
   components) over K steps: the monodromy matrix (D, D), and over K / 2 steps followed by R1
   the half-period map H (D, D), with H^2 the monodromy.

Eigenvalues of H near +1 belong to the trivial directions (the phase, x', and the neighbouring
cycle on a sphere of another |M|: a Jordan pair) and to symmetric modes; an eigenvalue mu of H
through -1 is a Floquet multiplier mu^2 through +1 with an eigenvector that changes sign over
half a period, v(t + T/2) = -R1 v(t): the symmetry-breaking pitchfork. mu through +1 (beside
the trivial pair) is a fold, mu = +-i a period doubling, other complex mu a torus.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

# The half-turn about e1: the symmetry of the primary cycle.
R1 = np.diag([1.0, -1.0, -1.0])
# Trivial eigenvalues of H at +1 (the phase and the |M| Jordan pair) left out of the dominant.
N_TRIVIAL = 2
# Steps per period of the monodromy's grid, even (h = T / K about 0.02 for the periods here).
DEFAULT_K = 400
# Free run [time] before the symmetric rounds: from the constant history, from a cycle.
FRESH_SETTLE = 1500.0
FOLLOW_SETTLE = 150.0


@dataclass(frozen=True)
class FloquetResult:
    """The cycle at one delay and its dominant multipliers.

    period [time]; amplitude [rad], the largest angle between M and e1 on the orbit;
    symmetric (bool), x(t + T/2) = R1 x(t) to 1e-6 |M| on the orbit; mu (complex) the
    dominant eigenvalue of the half-period map H beside its N_TRIVIAL trivial ones (NaN when
    not symmetric); rho (complex) the dominant nontrivial Floquet multiplier (mu^2 for a
    symmetric cycle); kind: "pitchfork" (mu real < 0), "fold" (mu real > 0), "period
    doubling" (mu near +-i), "torus" (other complex mu); parity: Re(w* H w / w* w) / |mu|
    for the eigenvector w of H of mu: -1 where it changes sign over half a period
    (w(t + T/2) = -R1 w(t), antisymmetric), +1 where symmetric; monodromy_gap:
    ||Phi_T w - rho w|| / ||w|| (w is the monodromy's eigenvector of rho, to round-off);
    multipliers (complex array): the monodromy's eigenvalues by decreasing modulus;
    residual: |x(T) - x(0)| / |M| over the window (how periodic the orbit is); history:
    (nodes (N, 3), step, tau) of the orbit, the ``history`` to follow it to another delay.
    """

    tau: float
    period: float
    amplitude: float
    symmetric: bool
    mu: complex
    rho: complex
    kind: str
    parity: float
    monodromy_gap: float
    multipliers: np.ndarray
    residual: float
    history: tuple = ()


def rhs(x: np.ndarray, xd: np.ndarray, alpha: float, inertia: np.ndarray) -> np.ndarray:
    """(6.6): dM/dt = M x Omega + alpha M x (M~ x Omega~), x and xd shape (3,) or (n, 3)."""
    om, omd = x / inertia, xd / inertia
    return _cross(x, om) + alpha * _cross(x, _cross(xd, omd))


def jacobians(x: np.ndarray, xd: np.ndarray, alpha: float, inertia: np.ndarray):
    """(A, B), each (3, 3): df/dM and df/dM~ of :func:`rhs` at (x, xd), shapes (3,)."""
    D = np.diag(1.0 / inertia)
    om, omd = x / inertia, xd / inertia
    p = _cross(xd, omd)
    a = -_skew(om) + _skew(x) @ D - alpha * _skew(p)
    b = alpha * _skew(x) @ (-_skew(omd) + _skew(xd) @ D)
    return a, b


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b along the last axis; for two 3-vectors (shape (3,)) written out, with numpy's
    own products and differences in its order (the same bits as ``np.cross``, without its
    axis handling, which is most of its time on one vector)."""
    if a.ndim != 1 or b.ndim != 1:
        return np.cross(a, b)
    a0, a1, a2 = a
    b0, b1, b2 = b
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def _skew(v: np.ndarray) -> np.ndarray:
    """The matrix [v]x with [v]x w = v x w."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def stencils(s: float):
    """For the three RK4 stage times c = 0, 1/2, 1: node offsets (3, 4) relative to the
    current node n and the cubic Lagrange weights (3, 4) of M(t_n + c h - s h); s = tau / h
    >= 3."""
    offs, wts = np.zeros((3, 4), dtype=np.int64), np.zeros((3, 4))
    for k, c in enumerate((0.0, 0.5, 1.0)):
        q = c - s
        i0 = int(np.floor(q))
        th = q - i0
        offs[k] = (i0 - 1, i0, i0 + 1, i0 + 2)
        wts[k] = (-th * (th - 1) * (th - 2) / 6, (th + 1) * (th - 1) * (th - 2) / 2,
                  -(th + 1) * th * (th - 2) / 2, (th + 1) * th * (th - 1) / 6)
    return offs, wts


def window_nodes(s: float) -> int:
    """L + 1: the stored nodes one step of the scheme reads (delay s steps)."""
    return int(np.ceil(s)) + 3


@functools.cache
def _orbit_kernel():
    from .floquet_kernel import run

    return run


def integrate(window: np.ndarray, nsteps: int, h: float, tau: float, alpha: float,
              inertia) -> np.ndarray:
    """Run the scheme ``nsteps`` steps of h [time] from the stored nodes ``window`` (L + 1, 3),
    oldest first, the last at t = 0: returns the nodes (L + 1 + nsteps, 3)."""
    s = tau / h
    offs, wts = stencils(s)
    L1 = len(window)
    if L1 < window_nodes(s) or s < 3:
        raise ValueError(f"window: {L1} nodes for tau / h = {s:g}: need {window_nodes(s)}, "
                         "and tau >= 3 h")
    buf = np.zeros((L1 + nsteps, 3))
    buf[:L1] = window
    _orbit_kernel()(buf, L1 - 1, nsteps, float(h), offs, wts, float(alpha),
                    np.asarray(inertia, dtype=float))
    return buf


def period_from(x: np.ndarray, h: float, alpha: float, inertia, tau: float,
                count: int = 4) -> float:
    """The mean interval [time] between the last ``count`` upward zero crossings of M2 of the
    nodes x (N, 3) at step h (each crossing by the cubic Hermite interpolant between its
    nodes, slopes from the rhs; NaN when fewer than count + 1 crossings)."""
    s = int(round(tau / h))
    y = x[:, 1]
    up = np.flatnonzero((y[:-1] < 0) & (y[1:] >= 0))
    up = up[up >= s + 1][-(count + 1):]
    if len(up) < count + 1:
        return float("nan")
    inertia = np.asarray(inertia, dtype=float)
    times = []
    for i in up:
        # slopes at the two nodes from the rhs with the delayed node (tau / h nearly integer
        # or not, the node s steps back is within h of the delayed point: ample for a root)
        f0 = rhs(x[i], x[i - s], alpha, inertia)[1] * h
        f1 = rhs(x[i + 1], x[i + 1 - s], alpha, inertia)[1] * h
        y0, y1 = y[i], y[i + 1]
        th = -y0 / (y1 - y0)
        for _ in range(8):  # Newton on the Hermite cubic
            t2, t3 = th * th, th * th * th
            val = (2 * t3 - 3 * t2 + 1) * y0 + (t3 - 2 * t2 + th) * f0 + (
                3 * t2 - 2 * t3) * y1 + (t3 - t2) * f1
            der = (6 * t2 - 6 * th) * y0 + (3 * t2 - 4 * th + 1) * f0 + (
                6 * th - 6 * t2) * y1 + (3 * t2 - 2 * th) * f1
            th -= val / der
        times.append((i + th) * h)
    return float(np.mean(np.diff(times)))


def resample(x: np.ndarray, h_old: float, h_new: float, n_new: int) -> np.ndarray:
    """The last n_new nodes at step h_new (ending at the last node of x) from the nodes x
    (N, 3) at step h_old, by cubic Lagrange interpolation (O(h^4))."""
    t_end = (len(x) - 1) * h_old
    t = t_end - h_new * np.arange(n_new)[::-1]
    q = t / h_old
    i0 = np.clip(np.floor(q).astype(int), 1, len(x) - 3)
    th = (q - i0)[:, None]
    w = (-th * (th - 1) * (th - 2) / 6, (th + 1) * (th - 1) * (th - 2) / 2,
         -(th + 1) * th * (th - 2) / 2, (th + 1) * th * (th - 1) / 6)
    return sum(wk * x[i0 + k - 1] for k, wk in enumerate(w))


def settle_cycle(tau: float, alpha: float, m: float, inertia, *, history=None,
                 t_settle: float | None = None, rounds: int = 10, periods: int = 6,
                 K: int = DEFAULT_K, symmetric: bool = True):
    """Converge onto a cycle at delay tau [time]: from ``history`` (a previous cycle's
    (nodes (N, 3), step [time], delay [time]), its last delay segment stretched in time to
    tau; or None: M = m (cos 0.05, sin 0.05, 0) constant) run t_settle [time] at h = 0.01
    (default FRESH_SETTLE, or FOLLOW_SETTLE from a history: past the loss a long free run
    would leave the cycle), then ``rounds`` times: resample onto h = T / K, (if
    ``symmetric``) average the window with its half-period image, run ``periods`` periods,
    re-measure T. Returns (nodes (N, 3) at step h ending on the cycle, h, T)."""
    inertia = np.asarray(inertia, dtype=float)
    h0 = 0.01
    L1 = window_nodes(tau / h0)
    if t_settle is None:  # a followed cycle is near already: few free periods, then held
        t_settle = FRESH_SETTLE if history is None else FOLLOW_SETTLE
    if history is None:
        start = np.tile(m * np.array([np.cos(0.05), np.sin(0.05), 0.0]), (L1, 1))
    else:
        nodes, h_old, tau_old = history
        start = resample(nodes, h_old * tau / tau_old, h0, L1)
    x = integrate(start, int(t_settle / h0), h0, tau, alpha, inertia)
    T = period_from(x, h0, alpha, inertia, tau)
    if not np.isfinite(T):
        raise RuntimeError(f"no periodic orbit at tau = {tau:g} (no regular M2 crossings)")
    h = h0
    for _ in range(rounds):
        h_new = T / K
        need = window_nodes(tau / h_new) + K // 2
        x = resample(x, h, h_new, need)
        h = h_new
        if symmetric:
            half = K // 2
            sym = 0.5 * (x[half:] + x[:-half] @ R1)
            x = sym
        x = integrate(x, periods * K, h, tau, alpha, inertia)
        T_new = period_from(x, h, alpha, inertia, tau)
        if not np.isfinite(T_new):
            raise RuntimeError(f"the orbit at tau = {tau:g} lost its M2 crossings")
        T = T_new
    return x, h, T


def monodromy(window: np.ndarray, h: float, K: int, tau: float, alpha: float, inertia,
              full: bool = True):
    """The discrete scheme's linearisation over K steps from the nodes ``window`` (L + 1, 3)
    at step h [time] (K h = one period): the half-period map H = R1 Phi_(K/2) and the
    monodromy Phi_K, each (D, D) with D = 3 (L + 1), acting on the window's values stacked
    node after node (oldest first), and the orbit's nodes (L + 1 + K, 3). With ``full`` False
    the linearisation stops at K / 2 steps and the monodromy is None (H and the orbit are the
    same arrays, bit for bit: the orbit's steps never read the linearisation)."""
    inertia = np.asarray(inertia, dtype=float)
    offs, wts = stencils(tau / h)
    L1 = len(window)
    D = 3 * L1
    x = np.zeros((L1 + K, 3))
    x[:L1] = window
    steps = K if full else K // 2
    Z = np.zeros((L1 + steps, 3, D))
    Z[:L1] = np.eye(D).reshape(L1, 3, D)

    def delayed(arr, n, st):
        return np.tensordot(wts[st], arr[n + offs[st]], axes=1)

    for n in range(L1 - 1, L1 - 1 + K):
        xn = x[n]
        d0, dh, d1 = (delayed(x, n, st) for st in range(3))
        k1 = rhs(xn, d0, alpha, inertia)
        if n >= L1 - 1 + steps:  # the orbit alone from here
            k2 = rhs(xn + 0.5 * h * k1, dh, alpha, inertia)
            k3 = rhs(xn + 0.5 * h * k2, dh, alpha, inertia)
            k4 = rhs(xn + h * k3, d1, alpha, inertia)
            x[n + 1] = xn + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
            continue
        V = Z[n]
        V0, Vh, V1 = (delayed(Z, n, st) for st in range(3))
        a, b = jacobians(xn, d0, alpha, inertia)
        l1 = a @ V + b @ V0
        xm = xn + 0.5 * h * k1
        k2 = rhs(xm, dh, alpha, inertia)
        a, b = jacobians(xm, dh, alpha, inertia)
        l2 = a @ (V + 0.5 * h * l1) + b @ Vh
        xm = xn + 0.5 * h * k2
        k3 = rhs(xm, dh, alpha, inertia)
        a, b = jacobians(xm, dh, alpha, inertia)
        l3 = a @ (V + 0.5 * h * l2) + b @ Vh
        xe = xn + h * k3
        k4 = rhs(xe, d1, alpha, inertia)
        a, b = jacobians(xe, d1, alpha, inertia)
        l4 = a @ (V + h * l3) + b @ V1
        x[n + 1] = xn + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        Z[n + 1] = V + h / 6.0 * (l1 + 2 * l2 + 2 * l3 + l4)
    half = K // 2
    H = np.einsum("ij,njd->nid", R1, Z[half:half + L1]).reshape(D, D)
    return H, Z[K:K + L1].reshape(D, D) if full else None, x


def floquet(tau: float, alpha: float, m: float, inertia, *, history=None, K: int = DEFAULT_K,
            t_settle: float | None = None, symmetric: bool = True,
            half_period_only: bool = False) -> FloquetResult:
    """The cycle reached at delay tau [time] (from ``history``, see :func:`settle_cycle`) and
    its dominant multipliers (see :class:`FloquetResult` and the module docstring).

    With ``half_period_only`` only the half-period map H is formed (the linearisation over
    K / 2 steps) and only its eigenvalues are computed: for a cycle held symmetric, mu, rho
    and kind are those of the full computation, bit for bit; multipliers is empty and
    parity and monodromy_gap are NaN. A cycle not held symmetric then gets the kind "not
    symmetric" and mu = rho = NaN (its kind needs the monodromy)."""
    inertia = np.asarray(inertia, dtype=float)
    x, h, T = settle_cycle(tau, alpha, m, inertia, history=history, t_settle=t_settle, K=K,
                           symmetric=symmetric)
    L1 = window_nodes(tau / h)
    H, full, orbit = monodromy(x[-L1:], h, K, tau, alpha, inertia,
                               full=not half_period_only)
    half = K // 2
    sym_gap = np.abs(orbit[half:] - orbit[:-half] @ R1).max() / m
    is_sym = bool(sym_gap < 1e-6)
    residual = float(np.abs(orbit[-L1:] - orbit[:L1]).max() / m)
    amplitude = float(np.arccos(np.clip(orbit[:, 0] / m, -1, 1)).max())
    rho_all = np.empty(0, dtype=complex)
    if full is not None:
        rho_all = np.linalg.eigvals(full)
        rho_all = rho_all[np.argsort(-np.abs(rho_all))]
    if is_sym:
        mu_all = np.linalg.eigvals(H)
        trivial = np.argsort(np.abs(mu_all - 1.0))[:N_TRIVIAL]
        rest = np.delete(mu_all, trivial)
        mu = complex(rest[np.argmax(np.abs(rest))])
        rho = mu * mu
        kind = _kind(mu)
    elif full is None:
        mu = rho = complex("nan")
        kind = "not symmetric"
    else:
        trivial = np.argsort(np.abs(rho_all - 1.0))[:N_TRIVIAL]
        rest = np.delete(rho_all, trivial)
        mu, rho = complex("nan"), complex(rest[np.argmax(np.abs(rest))])
        kind = "fold" if abs(rho.imag) < 1e-9 and rho.real > 0 else (
            "period doubling" if abs(rho.imag) < 1e-9 else "torus")
    if is_sym and full is not None:  # mu's own eigenvector w of H, one of H^2 too
        mus, ws = np.linalg.eig(H)
        w = ws[:, int(np.argmin(np.abs(mus - mu)))]
        parity = float((np.vdot(w, H @ w) / np.vdot(w, w)).real / abs(mu))
        mono_gap = float(np.linalg.norm(full @ w - rho * w) / np.linalg.norm(w))
    else:
        parity, mono_gap = float("nan"), float("nan")
    return FloquetResult(tau=float(tau), period=float(T), amplitude=amplitude,
                         symmetric=is_sym, mu=mu, rho=complex(rho), kind=kind,
                         parity=parity, monodromy_gap=mono_gap, multipliers=rho_all[:8],
                         residual=residual,
                         history=(orbit, h, float(tau)))


def _kind(mu: complex) -> str:
    """The bifurcation a dominant eigenvalue mu of the half-period map would cross with."""
    if abs(mu.imag) < 1e-9 * max(1.0, abs(mu)):
        return "pitchfork" if mu.real < 0 else "fold"
    if abs(abs(mu.real) / abs(mu)) < 0.05:
        return "period doubling"
    return "torus"

