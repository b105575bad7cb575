"""Eq. (6.6) written for JiTCDDE (symbolic right-hand side), shared by the peer benchmarks."""

from __future__ import annotations


def rigid_body_rhs(inertia, alpha, tau):
    """The three components of dM/dt = M x Omega + alpha M x (M~ x Omega~) as JiTCDDE
    expressions; alpha and tau may be numbers or symengine symbols (control parameters)."""
    from jitcdde import t, y

    now = [y(i) for i in range(3)]
    past = [y(i, t - tau) for i in range(3)]

    def cross(a, b):
        return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]

    d = cross(past, [past[i] / inertia[i] for i in range(3)])
    return [a + alpha * b for a, b in zip(cross(now, [now[i] / inertia[i] for i in range(3)]),
                                          cross(now, d), strict=True)]
