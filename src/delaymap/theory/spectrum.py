"""Rightmost characteristic roots by Chebyshev pseudospectral collocation of the generator.

Method (Breda, Maset, Vermiglio, SIAM J. Sci. Comput. 27 (2005); as in TRACE-DDE and
DDE-BIFTOOL): the infinitesimal generator of the solution semigroup of the tangent-plane
system x' = A0 x(t) + A1 x(t - tau), x = (M2, M3), acts on functions on [-tau, 0] as
d/dtheta with the domain condition phi'(0) = A0 phi(0) + A1 phi(-tau). Collocating on the
N + 1 Chebyshev extremal nodes theta_j = tau (cos(j pi / N) - 1) / 2 gives the 2(N + 1) square
matrix [A0 (x) e_0 + A1 (x) e_N ; (2/tau) D[1:, :] (x) I_2] whose eigenvalues approximate the
rightmost roots spectrally in N.

Node count and its convergence check: every root with Re lambda >= s lies in the disk
|lambda| <= R(s) = (|a| q + sqrt(a^2 q^2 + 4 (|c| + |b| q^2))) / 2, q = exp(-s tau) (from
|lambda^2 + c| = |a lambda e + b e^2|). The Chebyshev interpolant of exp(lambda theta) on an
interval of length tau is resolved when N exceeds |lambda| tau / 2 by a margin, so we take
N >= NODE_MARGIN + NODE_FACTOR * R(s) tau / 2. Starting from s = 0 (or from the tau = 0
roots), we compute, set s to the abscissa found, and recompute with more nodes until the
count N satisfies the bound for the s it produced (the disk then contains every root at
least as far right as the abscissa, and they are all resolved). The eigenvalues are then
polished by Newton's method on det(lambda I - A0 - A1 e^{-lambda tau}) (the characteristic
matrix, not the coefficients a, b, c, so the crossings' closed forms stay an independent
route); ``polish=False`` gives the raw collocation values. Tests confirm convergence by
comparing against the discretisation with twice the nodes.

Speed: with the scaling lambda(tau, alpha, m) = |m| lambda'(tau |m|, alpha |m|, |m| = 1),
rows are reduced to (tau |m|, alpha |m|, I1, I2, I3), unique rows computed once (and cached
across calls), grouped by node count and solved as stacked batches by numpy's eigvals.

Axes: ``axis=k`` (keyword, default 1) gives the rotation m e_k; its tangent system is axis 1's
with the moments permuted cyclically (I_k, I_i, I_j) (see ``_model``), so rows are reduced to
that permutation first and share the cache with axis 1.
"""

from __future__ import annotations

import os
from collections import OrderedDict
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from ..errors import bad_value
from ._model import (
    axis_inertia,
    char_det,
    check_axis,
    check_inertia,
    check_params,
    check_scalar,
    check_tau,
)
from ._model import tangent_matrices as _tangent

# Extra Chebyshev nodes above the resolution bound |lambda| tau / 2: the collocation value
# only has to land in Newton's basin, the polish does the rest (checked against 2N in tests).
NODE_MARGIN = 6
# Safety factor on the resolution bound R tau / 2 of the node count.
NODE_FACTOR = 1.0
# Fewest nodes ever used (small tau still needs a polynomial of some degree).
NODE_MIN = 10
# Most nodes used (beyond this the stacked eigenproblem costs too much; a warning-free cap
# reached only for tau |m| R far beyond the paper's range).
NODE_MAX = 160
# Node counts are rounded up to a multiple of this, so rows share batches.
NODE_STEP = 4
# Newton iterations in the polish, and the step below which it stops (relative).
NEWTON_ITERS = 8
NEWTON_RTOL = 1e-15
# A polished root may move at most this much (relative to 1 + |lambda|) from its collocation
# value; farther means Newton left the basin, and the raw value is kept.
POLISH_MAX_MOVE = 1e-2
# Rightmost collocation eigenvalues polished per row.
POLISH_COUNT = 6
# Rows per stacked eigvals call (memory: rows * (2N+2)^2 * 8 bytes).
BATCH_ROWS = 512
# Worker threads for the stacked eigenproblems (numpy's linalg releases the GIL); the
# DELAYMAP_THREADS environment variable, where set to a positive integer, overrides it.
THREADS = 2
if os.environ.get("DELAYMAP_THREADS", "").strip().isdigit():
    THREADS = max(1, int(os.environ["DELAYMAP_THREADS"]))
# Most cached rows kept across calls.
CACHE_SIZE = 2_000_000

# Most distinct rows :func:`compute_ahead` keeps (the default survey's grid has 12,060).
AHEAD_MAX_ROWS = 100_000

_CACHE: OrderedDict[tuple, float] = OrderedDict()
# Rows computed ahead (:func:`compute_ahead`), kept beyond clear_cache.
_AHEAD: dict[tuple, float] = {}


def _cheb_D(N: int) -> np.ndarray:
    """Chebyshev differentiation matrix on x_j = cos(j pi / N), j = 0..N (Trefethen)."""
    x = np.cos(np.pi * np.arange(N + 1) / N)
    cc = np.ones(N + 1)
    cc[0] = cc[-1] = 2.0
    cc *= (-1.0) ** np.arange(N + 1)
    X = x[:, None] - x[None, :]
    D = np.outer(cc, 1.0 / cc) / (X + np.eye(N + 1))
    D -= np.diag(D.sum(axis=1))
    return D


_D_CACHE: dict[int, np.ndarray] = {}


def chebyshev_differentiation(N: int) -> np.ndarray:
    """The Chebyshev differentiation matrix on x_j = cos(j pi / N), j = 0..N, shape
    (N + 1, N + 1), cached per N (shared: do not modify it)."""
    if N not in _D_CACHE:
        _D_CACHE[N] = _cheb_D(N)
    return _D_CACHE[N]


def _generator(tau: np.ndarray, A0: np.ndarray, A1: np.ndarray, N: int) -> np.ndarray:
    """Stacked collocation matrices, shape (n, 2(N+1), 2(N+1)), for tau (n,) > 0."""
    n = tau.shape[0]
    D = chebyshev_differentiation(N)
    K = np.kron(D[1:, :], np.eye(2))  # (2N, 2N+2)
    G = np.empty((n, 2 * N + 2, 2 * N + 2))
    G[:, 2:, :] = K[None, :, :] * (2.0 / tau)[:, None, None]
    G[:, :2, :] = 0.0
    G[:, :2, :2] = A0
    G[:, :2, -2:] += A1
    return G


def _radius(s, tau, a, b, c):
    """R(s): every root with Re lambda >= s has |lambda| <= R(s) (see module docstring)."""
    q = np.exp(np.clip(-s * tau, -50, 50))
    return (np.abs(a) * q + np.sqrt(a * a * q * q + 4 * (np.abs(c) + np.abs(b) * q * q))) / 2


def _nodes_for(R, tau):
    n = NODE_MARGIN + NODE_FACTOR * R * tau / 2
    n = np.ceil(np.maximum(n, NODE_MIN) / NODE_STEP) * NODE_STEP
    return np.minimum(n, NODE_MAX).astype(int)


def _polish(lam, tau, A0, A1):
    """Newton on det Delta(lambda); lam (n, k) complex, tau (n,), A0/A1 (n, 2, 2).

    Each root stops at its own first step below NEWTON_RTOL, so its value depends on its row
    alone, not on the rows computed with it (a batch's or the cache's composition)."""
    z = lam.copy()
    t = tau[:, None]
    B0 = A0[:, None]
    B1 = A1[:, None]
    active = np.ones(z.shape, dtype=bool)
    for _ in range(NEWTON_ITERS):
        f, df = char_det(z, t, B0, B1)
        with np.errstate(divide="ignore", invalid="ignore"):
            step = np.where(df != 0, f / np.where(df != 0, df, 1), 0)
        step = np.where(np.isfinite(step) & active, step, 0)
        z = z - step
        active &= np.abs(step) > NEWTON_RTOL * (1 + np.abs(z))
        if not active.any():
            break
    moved = np.abs(z - lam) > POLISH_MAX_MOVE * (1 + np.abs(lam))
    return np.where(moved | ~np.isfinite(z), lam, z)


def _eig_rows(tau, A0, A1, N):
    """Eigenvalues of the collocation matrices (rows of one node count), shape (n, 2N+2)."""
    out = np.empty((tau.shape[0], 2 * N + 2), dtype=complex)
    starts = list(range(0, tau.shape[0], BATCH_ROWS))

    def work(i0):
        sl = slice(i0, i0 + BATCH_ROWS)
        out[sl] = np.linalg.eigvals(_generator(tau[sl], A0[sl], A1[sl], N))

    if len(starts) > 1 and THREADS > 1:
        with ThreadPoolExecutor(THREADS) as pool:
            list(pool.map(work, starts))
    else:
        for i0 in starts:
            work(i0)
    return out


def _roots_scaled(tau, alpha, I, k, polish=True, nodes=None):
    """Rightmost k roots (sorted by decreasing real part) for |m| = 1 rows.

    tau, alpha (n,), I (n, 3). Returns (roots (n, k) complex, nodes used (n,)).
    """
    n = tau.shape[0]
    A0, A1 = _tangent(alpha, 1.0, I[:, 0], I[:, 1], I[:, 2])
    a = -(A1[:, 0, 0] + A1[:, 1, 1])
    b = A1[:, 0, 0] * A1[:, 1, 1]
    c = -A0[:, 0, 1] * A0[:, 1, 0]
    roots = np.full((n, k), np.nan + 0j)
    used = np.zeros(n, dtype=int)
    zero = tau == 0
    if zero.any():
        # tau = 0: the ODE x' = (A0 + A1) x, two eigenvalues.
        ev = np.linalg.eigvals(A0[zero] + A1[zero])
        ev = _sort_desc(ev)
        kk = min(k, 2)
        roots[zero, :kk] = ev[:, :kk]
    pos = np.flatnonzero(~zero)
    if pos.size == 0:
        return roots, used
    t = tau[pos]
    if nodes is not None:
        N = np.full(pos.size, int(nodes))
    else:
        s0 = np.zeros(pos.size)  # first guess at the abscissa; refined by the loop below
        N = _nodes_for(_radius(s0, t, a[pos], b[pos], c[pos]), t)
    todo = np.ones(pos.size, dtype=bool)
    while todo.any():
        for Nv in np.unique(N[todo]):
            sel = np.flatnonzero(todo & (N == Nv))
            rows = pos[sel]
            ev = _eig_rows(t[sel], A0[rows], A1[rows], int(Nv))
            ev = _sort_desc(ev)
            m_keep = max(k, POLISH_COUNT)
            ev = ev[:, :m_keep]
            if polish:
                head = _polish(ev[:, :POLISH_COUNT], t[sel], A0[rows], A1[rows])
                ev = np.concatenate([head, ev[:, POLISH_COUNT:]], axis=1)
                ev = _sort_desc(ev)
            roots[rows] = _pad(ev, k)
            used[rows] = Nv
            if nodes is not None:
                todo[sel] = False
                continue
            s = ev[:, 0].real
            need = _nodes_for(_radius(s, t[sel], a[rows], b[rows], c[rows]), t[sel])
            done = (need <= Nv) | (Nv >= NODE_MAX)
            todo[sel[done]] = False
            N[sel[~done]] = need[~done]
    return roots, used


def _sort_desc(ev):
    """Sort along the last axis by decreasing real part (rounded, so that the two members of
    a conjugate pair tie), then decreasing imaginary part (+ of a pair first)."""
    key = np.round(ev.real, 10) + 1j * ev.imag
    order = np.argsort(key, axis=-1)[..., ::-1]  # complex sort is lexicographic (re, im)
    return np.take_along_axis(ev, order, axis=-1)


def _pad(ev, k):
    if ev.shape[1] >= k:
        return ev[:, :k]
    return np.concatenate([ev, np.full((ev.shape[0], k - ev.shape[1]), np.nan + 0j)], axis=1)


def spectral_abscissa(tau, alpha, m, I1, I2, I3, *, axis: int = 1, polish: bool = True,
                      nodes=None, use_cache: bool = True) -> np.ndarray:
    """max Re lambda over the characteristic roots on the sphere [1/time], vectorised.

    Args:
        tau [time] >= 0, alpha, m != 0, I1, I2, I3 > 0: arrays (or scalars) broadcast together.
        polish: Newton-polish the collocation eigenvalues on the characteristic matrix.
        nodes: force this Chebyshev node count (for convergence studies); default adaptive.
        use_cache: reuse rows computed in earlier calls (keyed on the scaled row).
        axis: 1, 2 or 3, the steady rotation m e_axis (one axis for all rows; see
            :func:`delaymap.theory.axis_theory` for an axis per row).

    Returns:
        Array of the broadcast shape. Negative: asymptotically stable; the root lambda = 0 of
        the 3-D problem (6.9) is not included. alpha = 0 gives 0 (neutral).
    """
    rows, am, shape = _scaled_rows(tau, alpha, m, I1, I2, I3, axis)
    uniq, inverse = np.unique(rows, axis=0, return_inverse=True)
    inverse = inverse.reshape(-1)
    vals = np.full(uniq.shape[0], np.nan)
    key_ok = use_cache and nodes is None and polish
    missing = []
    if key_ok:
        for i, r in enumerate(map(tuple, uniq)):
            v = _CACHE.get(r)
            if v is None:
                v = _AHEAD.get(r)
            if v is None:
                missing.append(i)
            else:
                vals[i] = v
        missing = np.asarray(missing, dtype=int)
    else:
        missing = np.arange(uniq.shape[0])
    if missing.size:
        sub = uniq[missing]
        r, _ = _roots_scaled(sub[:, 0], sub[:, 1], sub[:, 2:], 1, polish=polish, nodes=nodes)
        vals[missing] = r[:, 0].real
        if key_ok:
            for i in missing:
                _CACHE[tuple(uniq[i])] = float(vals[i])
            while len(_CACHE) > CACHE_SIZE:
                _CACHE.popitem(last=False)
    return (vals[inverse] * am).reshape(shape)


def _scaled_rows(tau, alpha, m, I1, I2, I3, axis: int):
    """Validated rows reduced by the scaling: (rows (n, 5) of (tau |m|, alpha |m|, the axis's
    permuted moments), |m| (n,), the broadcast shape)."""
    tau = check_tau(tau)
    alpha, m, I1, I2, I3 = check_params(alpha, m, I1, I2, I3)
    I1, I2, I3 = axis_inertia(I1, I2, I3, axis)
    tau, alpha, m, I1, I2, I3 = np.broadcast_arrays(tau, alpha, m, I1, I2, I3)
    am = np.abs(m).reshape(-1)
    rows = np.stack(
        [tau.reshape(-1) * am, alpha.reshape(-1) * am, I1.reshape(-1), I2.reshape(-1),
         I3.reshape(-1)], axis=1)
    return rows, am, tau.shape


def compute_ahead(tau, alpha, m, I1, I2, I3, *, axis: int = 1,
                  max_rows: int = AHEAD_MAX_ROWS) -> int:
    """Compute the abscissae of these rows now (arguments as for :func:`spectral_abscissa`)
    and keep them for later calls, beyond :func:`clear_cache`: the report's worker process
    does this for a survey's grid while the survey still runs. The later calls return the
    same bits as computing afresh (a row's roots depend on that row alone: the polish stops
    root by root). Does nothing for more than ``max_rows`` distinct scaled rows (their memory,
    about 200 bytes a row, would be held until the process ends).

    Returns:
        The number of rows computed (0 when over ``max_rows``).
    """
    rows, _, _ = _scaled_rows(tau, alpha, m, I1, I2, I3, axis)
    uniq = np.unique(rows, axis=0)
    uniq = uniq[[tuple(r) not in _AHEAD for r in uniq]] if _AHEAD else uniq
    if uniq.shape[0] == 0 or uniq.shape[0] + len(_AHEAD) > max_rows:
        return 0
    r, _ = _roots_scaled(uniq[:, 0], uniq[:, 1], uniq[:, 2:], 1)
    _AHEAD.update(zip(map(tuple, uniq), map(float, r[:, 0].real), strict=True))
    return int(uniq.shape[0])


def rightmost_roots(tau, alpha, m, inertia, k: int = 6, *, axis: int = 1, polish: bool = True,
                    nodes=None) -> np.ndarray:
    """The k rightmost characteristic roots on the sphere at delay tau [1/time], complex (k,).

    Sorted by decreasing real part (conjugate pairs adjacent); scalars in; at m e_axis. The 3-D
    problem's lambda = 0 is not included. At tau = 0 only two roots exist (the rest are nan).
    """
    tau = float(check_tau(tau))
    alpha = check_scalar(alpha, "alpha")
    m = check_scalar(m, "m")
    I1, I2, I3 = check_inertia(inertia)
    check_params(alpha, m, I1, I2, I3)
    I1, I2, I3 = axis_inertia(I1, I2, I3, axis)
    if not isinstance(k, (int, np.integer)) or k < 1:
        raise bad_value("k", k, "an integer >= 1")
    am = abs(m)
    r, _ = _roots_scaled(np.array([tau * am]), np.array([alpha * am]),
                         np.array([[I1, I2, I3]]), int(k), polish=polish, nodes=nodes)
    return r[0] * am


def node_count(tau, alpha, m, inertia, *, axis: int = 1) -> int:
    """The Chebyshev node count the adaptive rule settles on for one row (diagnostics)."""
    I1, I2, I3 = axis_inertia(*check_inertia(inertia), check_axis(axis))
    am = abs(check_scalar(m, "m"))
    _, used = _roots_scaled(np.array([float(tau) * am]), np.array([float(alpha) * am]),
                            np.array([[I1, I2, I3]]), 1)
    return int(used[0])


def clear_cache() -> None:
    """Forget the rows cached by :func:`spectral_abscissa` (not those computed ahead)."""
    _CACHE.clear()


__all__ = ["clear_cache", "compute_ahead", "node_count", "rightmost_roots",
           "spectral_abscissa"]
