"""The numba loop of the independent long-run integrator (:mod:`delaymap.independent`).

Scheme: RK4 on steps h = tau / N (N = ceil(tau / h_max)), so every delayed stage time is a node
or an interval midpoint; midpoints from the cubic Hermite interpolant of the neighbouring nodes;
constant history M(s) = M(0) for s <= 0. The variational equation U' = J0 U + J1 U(t - tau) of two
tangent vectors (the columns of U, 3 x 2) runs on the state's RK4 stages. Every ``renorm`` steps
(once the segment [t - tau, t] lies after t = 0) the pair is made tangent to the sphere at every
node of the segment (u -> u - c M, u' -> u' - c M', c = M.u / |M|^2), Gram-Schmidt orthonormalised
in the L2 inner product of the segment (trapezoid over its nodes), and the logs of the two norms
summed: the exponents are least-squares slopes of those sums against time.
"""

from __future__ import annotations

import numpy as np


def _numba():
    try:
        import numba
    except ImportError as exc:  # pragma: no cover - the test extra installs it
        raise ImportError("delaymap.independent needs numba: pip install numba") from exc
    return numba


def build_kernel():
    """Compile the loop (numba, cached on disk): ``run(tau, alpha, iI, M0, n_steps, h, N,
    stride, lyap, renorm, u10, u20)`` -> (t, M, sec2, sec3, renorm_t, renorm_log, status), the
    fields of :class:`delaymap.independent.LongRun` (status 0: ok)."""
    nb = _numba()
    jit = nb.njit(cache=True, fastmath=False)

    @jit
    def cross(a, b):
        return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])

    @jit
    def lin(a, x, b, y):
        """a x + b y for 3-tuples x, y."""
        return (a * x[0] + b * y[0], a * x[1] + b * y[1], a * x[2] + b * y[2])

    @jit
    def dot(a, b):
        return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]

    @jit
    def diag(d, a):
        return (d[0] * a[0], d[1] * a[1], d[2] * a[2])

    @jit
    def rhs(M, Md, iI, alpha):
        D = cross(Md, diag(iI, Md))
        return cross(M, lin(1.0, diag(iI, M), alpha, D))

    @jit
    def skew(a):
        return ((0.0, -a[2], a[1]), (a[2], 0.0, -a[0]), (-a[1], a[0], 0.0))

    @jit
    def mm(A, B):
        """A B for 3 x 3 matrices (tuples of rows)."""
        c0, c1, c2 = (B[0][0], B[1][0], B[2][0]), (B[0][1], B[1][1], B[2][1]), (
            B[0][2], B[1][2], B[2][2])
        return ((dot(A[0], c0), dot(A[0], c1), dot(A[0], c2)),
                (dot(A[1], c0), dot(A[1], c1), dot(A[1], c2)),
                (dot(A[2], c0), dot(A[2], c1), dot(A[2], c2)))

    @jit
    def madd(a, A, b, B):
        """a A + b B for 3 x 3 matrices."""
        return (lin(a, A[0], b, B[0]), lin(a, A[1], b, B[1]), lin(a, A[2], b, B[2]))

    @jit
    def mv(A, x):
        return (dot(A[0], x), dot(A[1], x), dot(A[2], x))

    @jit
    def jacobians(M, Md, iI, alpha):
        """J0, J1 of f(M, Md) = M x (I^-1 M + alpha Md x I^-1 Md), as 3 x 3 matrices."""
        Iinv = ((iI[0], 0.0, 0.0), (0.0, iI[1], 0.0), (0.0, 0.0, iI[2]))
        w = lin(1.0, diag(iI, M), alpha, cross(Md, diag(iI, Md)))
        J0 = madd(-1.0, skew(w), 1.0, mm(skew(M), Iinv))
        inner = madd(-1.0, skew(diag(iI, Md)), 1.0, mm(skew(Md), Iinv))
        J1 = madd(alpha, mm(skew(M), inner), 0.0, inner)
        return J0, J1

    @jit
    def herm_mid(ya, fa, yb, fb, h):
        return (0.5 * (ya[0] + yb[0]) + 0.125 * h * (fa[0] - fb[0]),
                0.5 * (ya[1] + yb[1]) + 0.125 * h * (fa[1] - fb[1]),
                0.5 * (ya[2] + yb[2]) + 0.125 * h * (fa[2] - fb[2]))

    @jit
    def cubic_root(p0, p1, q0, q1):
        """Fraction of a step where the Hermite cubic (values p, h-derivatives q) crosses 0."""
        th = p0 / (p0 - p1)
        for _ in range(4):
            t2, t3 = th * th, th * th * th
            p = ((2 * t3 - 3 * t2 + 1) * p0 + (t3 - 2 * t2 + th) * q0
                 + (3 * t2 - 2 * t3) * p1 + (t3 - t2) * q1)
            dp = ((6 * t2 - 6 * th) * (p0 - p1) + (3 * t2 - 4 * th + 1) * q0
                  + (3 * t2 - 2 * th) * q1)
            if dp != 0.0:
                th = min(1.0, max(0.0, th - p / dp))
        return th

    @jit
    def herm_at(p0, p1, q0, q1, th):
        t2, t3 = th * th, th * th * th
        return ((2 * t3 - 3 * t2 + 1) * p0 + (t3 - 2 * t2 + th) * q0
                + (3 * t2 - 2 * t3) * p1 + (t3 - t2) * q1)

    @jit
    def rk4(x, k1, k2, k3, k4, h):
        return (x[0] + h / 6.0 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0]),
                x[1] + h / 6.0 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1]),
                x[2] + h / 6.0 * (k1[2] + 2 * k2[2] + 2 * k3[2] + k4[2]))

    @jit
    def tangent_step(u, l, h, A2, B2, A3, B3, A4, B4, A5, B5, um, ue):
        """RK4 of u' = A u + B u~ on the state's stages (A, B: J0, J1 there)."""
        k2 = lin(1.0, mv(A2, lin(1.0, u, 0.5 * h, l)), 1.0, mv(B2, um))
        k3 = lin(1.0, mv(A3, lin(1.0, u, 0.5 * h, k2)), 1.0, mv(B3, um))
        k4 = lin(1.0, mv(A4, lin(1.0, u, h, k3)), 1.0, mv(B4, ue))
        un = rk4(u, l, k2, k3, k4, h)
        return un, lin(1.0, mv(A5, un), 1.0, mv(B5, ue))

    @jit
    def run(tau, alpha, iI, M0, n_steps, h, N, stride, lyap, renorm, u10, u20):
        R = N + 2
        Y = np.zeros((R, 3))
        Fh = np.zeros((R, 3))
        Ub = np.zeros((R, 2, 3))
        Lb = np.zeros((R, 2, 3))
        M = M0
        F = rhs(M0, M0, iI, alpha)
        J0, J1 = jacobians(M0, M0, iI, alpha)
        JJ = madd(1.0, J0, 1.0, J1)
        u = (u10, u20)
        lt = (mv(JJ, u10), mv(JJ, u20))
        for c in range(3):
            Y[0, c], Fh[0, c] = M[c], F[c]
            for q in range(2):
                Ub[0, q, c], Lb[0, q, c] = u[q][c], lt[q][c]
        n_samp = n_steps // stride + 1
        t_out = np.zeros(n_samp)
        M_out = np.zeros((n_samp, 3))
        for c in range(3):
            M_out[0, c] = M[c]
        sec2 = np.zeros((n_steps // 4 + 2, 3))
        sec3 = np.zeros((n_steps // 4 + 2, 3))
        n2 = 0
        n3 = 0
        n_ren = n_steps // renorm + 1 if lyap else 0
        ren_t = np.zeros(n_ren)
        ren_L = np.zeros((n_ren, 2))
        nr = 0
        cum1 = 0.0
        cum2 = 0.0
        status = 0
        for k in range(n_steps):
            um = (u10, u20)
            ue = (u10, u20)
            if N == 0 or k - N < 0:
                dm = M0
                de = M0
            else:
                ia = (k - N) % R
                ib = (k - N + 1) % R
                ya = (Y[ia, 0], Y[ia, 1], Y[ia, 2])
                yb = (Y[ib, 0], Y[ib, 1], Y[ib, 2])
                dm = herm_mid(ya, (Fh[ia, 0], Fh[ia, 1], Fh[ia, 2]), yb,
                              (Fh[ib, 0], Fh[ib, 1], Fh[ib, 2]), h)
                de = yb
                if lyap:
                    um = (herm_mid((Ub[ia, 0, 0], Ub[ia, 0, 1], Ub[ia, 0, 2]),
                                   (Lb[ia, 0, 0], Lb[ia, 0, 1], Lb[ia, 0, 2]),
                                   (Ub[ib, 0, 0], Ub[ib, 0, 1], Ub[ib, 0, 2]),
                                   (Lb[ib, 0, 0], Lb[ib, 0, 1], Lb[ib, 0, 2]), h),
                          herm_mid((Ub[ia, 1, 0], Ub[ia, 1, 1], Ub[ia, 1, 2]),
                                   (Lb[ia, 1, 0], Lb[ia, 1, 1], Lb[ia, 1, 2]),
                                   (Ub[ib, 1, 0], Ub[ib, 1, 1], Ub[ib, 1, 2]),
                                   (Lb[ib, 1, 0], Lb[ib, 1, 1], Lb[ib, 1, 2]), h))
                    ue = ((Ub[ib, 0, 0], Ub[ib, 0, 1], Ub[ib, 0, 2]),
                          (Ub[ib, 1, 0], Ub[ib, 1, 1], Ub[ib, 1, 2]))
            a2 = lin(1.0, M, 0.5 * h, F)
            k2 = rhs(a2, a2 if N == 0 else dm, iI, alpha)
            a3 = lin(1.0, M, 0.5 * h, k2)
            k3 = rhs(a3, a3 if N == 0 else dm, iI, alpha)
            a4 = lin(1.0, M, h, k3)
            k4 = rhs(a4, a4 if N == 0 else de, iI, alpha)
            Mn = rk4(M, F, k2, k3, k4, h)
            Fn = rhs(Mn, Mn if N == 0 else de, iI, alpha)
            if not (np.isfinite(Mn[0]) and np.isfinite(Mn[1]) and np.isfinite(Mn[2])):
                status = 1
                break
            if lyap:
                if N == 0:
                    A2, B2 = jacobians(a2, a2, iI, alpha)
                    A3, B3 = jacobians(a3, a3, iI, alpha)
                    A4, B4 = jacobians(a4, a4, iI, alpha)
                    A5, B5 = jacobians(Mn, Mn, iI, alpha)
                    A2, A3 = madd(1.0, A2, 1.0, B2), madd(1.0, A3, 1.0, B3)
                    A4, A5 = madd(1.0, A4, 1.0, B4), madd(1.0, A5, 1.0, B5)
                    zero = madd(0.0, A2, 0.0, A2)
                    z3 = (0.0, 0.0, 0.0)
                    r1 = tangent_step(u[0], lt[0], h, A2, zero, A3, zero, A4, zero, A5, zero,
                                      z3, z3)
                    r2 = tangent_step(u[1], lt[1], h, A2, zero, A3, zero, A4, zero, A5, zero,
                                      z3, z3)
                else:
                    A2, B2 = jacobians(a2, dm, iI, alpha)
                    A3, B3 = jacobians(a3, dm, iI, alpha)
                    A4, B4 = jacobians(a4, de, iI, alpha)
                    A5, B5 = jacobians(Mn, de, iI, alpha)
                    r1 = tangent_step(u[0], lt[0], h, A2, B2, A3, B3, A4, B4, A5, B5, um[0],
                                      ue[0])
                    r2 = tangent_step(u[1], lt[1], h, A2, B2, A3, B3, A4, B4, A5, B5, um[1],
                                      ue[1])
                u = (r1[0], r2[0])
                lt = (r1[1], r2[1])
            # sections (upward zero crossings of M2 and M3, refined on the Hermite cubic)
            if M[1] < 0.0 <= Mn[1]:
                th = cubic_root(M[1], Mn[1], h * F[1], h * Fn[1])
                sec2[n2, 0] = (k + th) * h
                sec2[n2, 1] = herm_at(M[0], Mn[0], h * F[0], h * Fn[0], th)
                sec2[n2, 2] = herm_at(M[2], Mn[2], h * F[2], h * Fn[2], th)
                n2 += 1
            if M[2] < 0.0 <= Mn[2]:
                th = cubic_root(M[2], Mn[2], h * F[2], h * Fn[2])
                sec3[n3, 0] = (k + th) * h
                sec3[n3, 1] = herm_at(M[0], Mn[0], h * F[0], h * Fn[0], th)
                sec3[n3, 2] = herm_at(M[1], Mn[1], h * F[1], h * Fn[1], th)
                n3 += 1
            M, F = Mn, Fn
            jw = (k + 1) % R
            for c in range(3):
                Y[jw, c], Fh[jw, c] = M[c], F[c]
                for q in range(2):
                    Ub[jw, q, c], Lb[jw, q, c] = u[q][c], lt[q][c]
            if lyap and (k + 1) % renorm == 0 and k + 1 >= N:
                # tangent at every node of the segment, then the Gram matrix (trapezoid)
                g11 = 0.0
                g12 = 0.0
                g22 = 0.0
                for j in range(k + 1 - N, k + 2):
                    r = j % R
                    yy = Y[r, 0] ** 2 + Y[r, 1] ** 2 + Y[r, 2] ** 2
                    for q in range(2):
                        cq = (Y[r, 0] * Ub[r, q, 0] + Y[r, 1] * Ub[r, q, 1]
                              + Y[r, 2] * Ub[r, q, 2]) / yy
                        for c in range(3):
                            Ub[r, q, c] -= cq * Y[r, c]
                            Lb[r, q, c] -= cq * Fh[r, c]
                    w = 0.5 if (N > 0 and (j == k + 1 - N or j == k + 1)) else 1.0
                    for c in range(3):
                        g11 += w * Ub[r, 0, c] * Ub[r, 0, c]
                        g12 += w * Ub[r, 0, c] * Ub[r, 1, c]
                        g22 += w * Ub[r, 1, c] * Ub[r, 1, c]
                nrm1 = np.sqrt(g11)
                c12 = g12 / g11
                nrm2 = np.sqrt(max(g22 - c12 * g12, 1e-300))
                for j in range(k + 1 - N, k + 2):
                    r = j % R
                    for c in range(3):
                        v1, v2 = Ub[r, 0, c], Ub[r, 1, c]
                        Ub[r, 0, c], Ub[r, 1, c] = v1 / nrm1, (v2 - c12 * v1) / nrm2
                        v1, v2 = Lb[r, 0, c], Lb[r, 1, c]
                        Lb[r, 0, c], Lb[r, 1, c] = v1 / nrm1, (v2 - c12 * v1) / nrm2
                u = ((Ub[jw, 0, 0], Ub[jw, 0, 1], Ub[jw, 0, 2]),
                     (Ub[jw, 1, 0], Ub[jw, 1, 1], Ub[jw, 1, 2]))
                lt = ((Lb[jw, 0, 0], Lb[jw, 0, 1], Lb[jw, 0, 2]),
                      (Lb[jw, 1, 0], Lb[jw, 1, 1], Lb[jw, 1, 2]))
                cum1 += np.log(nrm1)
                cum2 += np.log(nrm2)
                ren_t[nr] = (k + 1) * h
                ren_L[nr, 0] = cum1
                ren_L[nr, 1] = cum2
                nr += 1
            if (k + 1) % stride == 0:
                t_out[(k + 1) // stride] = (k + 1) * h
                for c in range(3):
                    M_out[(k + 1) // stride, c] = M[c]
        ns = (n_steps if status == 0 else 0) // stride + 1
        return (t_out[:ns], M_out[:ns], sec2[:n2], sec3[:n3], ren_t[:nr], ren_L[:nr], status)

    return run
