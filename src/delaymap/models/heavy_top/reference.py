"""A plain numpy integrator of the delayed heavy top, for checks only (no kernels, no seam).

Scheme: classical RK4 on steps h = tau / N (N = ceil(tau / h_max)), so every delayed stage time
is a node or an interval midpoint; midpoints from the cubic Hermite interpolant of the
neighbouring nodes (values and right-hand sides); constant history y(s) = y(0) for s <= 0 (the
delayed argument in [-tau, 0) reads y(0) exactly). tau = 0 is RK4 of the ODE f(y, y).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import equations


@dataclass(frozen=True)
class Trajectory:
    """t: sample times, shape (S,); y: states, shape (S, ..., 6) (batch axes of y0); h: step."""

    t: np.ndarray
    y: np.ndarray
    h: float


def integrate(y0: np.ndarray, p: np.ndarray, tau: float, T: float, h_max: float = 0.01,
              stride: int = 10) -> Trajectory:
    """Integrate from the constant history y0 (shape (..., 6)) to time T [time]; parameters p
    (shape (5,) or (..., 5), :func:`equations.params`); samples every ``stride`` steps and at
    the end."""
    y0 = np.asarray(y0, dtype=float)
    n_delay = max(1, math.ceil(tau / h_max)) if tau > 0 else 0
    h = tau / n_delay if tau > 0 else h_max
    steps = int(round(T / h))
    f = equations.rhs
    Y = np.empty((steps + 1,) + y0.shape)
    F = np.empty_like(Y)
    Y[0] = y0
    F[0] = f(y0, y0, p)  # the delayed argument at t = 0 is the history, y0

    def node(j):
        return Y[j] if j >= 0 else y0

    def midpoint(j):  # the state at node j + 1/2 of the past
        if j < 0:
            return y0
        return 0.5 * (Y[j] + Y[j + 1]) + 0.125 * h * (F[j] - F[j + 1])

    samples_t, samples_y = [0.0], [y0]
    for n in range(steps):
        y = Y[n]
        if tau == 0:
            k1 = f(y, y, p)
            a = y + 0.5 * h * k1
            k2 = f(a, a, p)
            b = y + 0.5 * h * k2
            k3 = f(b, b, p)
            c = y + h * k3
            k4 = f(c, c, p)
        else:
            j = n - n_delay
            d0, dm, d1 = node(j), midpoint(j), node(j + 1)
            k1 = f(y, d0, p)
            k2 = f(y + 0.5 * h * k1, dm, p)
            k3 = f(y + 0.5 * h * k2, dm, p)
            k4 = f(y + h * k3, d1, p)
        Y[n + 1] = y + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        j1 = n + 1 - n_delay
        F[n + 1] = f(Y[n + 1], Y[n + 1] if tau == 0 else node(j1), p)
        if (n + 1) % stride == 0 or n + 1 == steps:  # the final state is always sampled
            samples_t.append((n + 1) * h)
            samples_y.append(Y[n + 1])
    return Trajectory(np.array(samples_t), np.array(samples_y), h)


def tilted(m: float, angle: float, upright: bool = True) -> np.ndarray:
    """The sleeping top with its spin and vertical tilted by ``angle`` [rad] about e1 (the same
    rotation for M and Gamma: the Casimirs keep their equilibrium values m and 1)."""
    s, co = math.sin(angle), math.cos(angle)
    g = 1.0 if upright else -1.0
    return np.array([0.0, -m * s, m * co, 0.0, -g * s, g * co])
