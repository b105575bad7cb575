"""The numba loop of the Floquet route's own integrator (:func:`delaymap.floquet.integrate`):
the rigid body's right-hand side (6.6) and the explicit RK4 scheme with delayed stages from the
cubic Lagrange stencils, compiled once and cached on disk (numba's cache beside this module, or
its user-wide one), so a process does not pay the 4 s compilation again."""

import numba
import numpy as np


def _jit(fn):
    """numba.njit with the on-disk cache, or without it where no cache location is writable
    (then every process compiles anew)."""
    try:
        return numba.njit(cache=True)(fn)
    except RuntimeError:  # numba: "cannot cache function ...: no locator available"
        return numba.njit(cache=False)(fn)


@_jit
def rhs(x, xd, alpha, I, out):
    """out (3,) = dM/dt of (6.6) at M = x (3,), M(t - tau) = xd (3,), inertia I (3,)."""
    o0, o1, o2 = x[0] / I[0], x[1] / I[1], x[2] / I[2]
    d0, d1, d2 = xd[0] / I[0], xd[1] / I[1], xd[2] / I[2]
    p0 = xd[1] * d2 - xd[2] * d1
    p1 = xd[2] * d0 - xd[0] * d2
    p2 = xd[0] * d1 - xd[1] * d0
    out[0] = x[1] * o2 - x[2] * o1 + alpha * (x[1] * p2 - x[2] * p1)
    out[1] = x[2] * o0 - x[0] * o2 + alpha * (x[2] * p0 - x[0] * p2)
    out[2] = x[0] * o1 - x[1] * o0 + alpha * (x[0] * p1 - x[1] * p0)


@_jit
def run(buf, start, nsteps, h, offs, wts, alpha, I):
    """RK4 steps of h [time] in place: buf (n, 3) holds the nodes up to ``start``; nodes
    start + 1 ... start + nsteps are written, each stage's delayed state from the stencils
    offs (3, 4) (node offsets) and wts (3, 4) (weights)."""
    k1 = np.empty(3)
    k2 = np.empty(3)
    k3 = np.empty(3)
    k4 = np.empty(3)
    xd = np.empty(3)
    tmp = np.empty(3)
    for n in range(start, start + nsteps):
        x = buf[n]
        for st in range(3):
            for c in range(3):
                acc = 0.0
                for q in range(4):
                    acc += wts[st, q] * buf[n + offs[st, q], c]
                if st == 0:
                    xd[c] = acc
                else:
                    tmp[c] = acc
            if st == 0:
                rhs(x, xd, alpha, I, k1)
            elif st == 1:
                xm = x + 0.5 * h * k1
                rhs(xm, tmp, alpha, I, k2)
                xm = x + 0.5 * h * k2
                rhs(xm, tmp, alpha, I, k3)
            else:
                xe = x + h * k3
                rhs(xe, tmp, alpha, I, k4)
        buf[n + 1] = x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
