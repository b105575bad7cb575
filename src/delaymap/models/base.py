"""The contract every model fulfils (see :mod:`delaymap.models`).

Component form: states, delayed states, directions and prepared delayed terms are tuples of
array-likes (numpy arrays, Python floats or Taichi expressions, scalar or lane vectors); the
functions use only ``+ - *``, ``/`` and each other, no branches and no Python float literals
(Taichi's vector code generation rejects a Python float times a lane vector), so one definition
serves numpy and both kernel layouts and gives the same bits in both layouts.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

Components = tuple

# The square root used by component-form code (see :func:`sqrt`): numpy's by default; a kernel
# module binds its own (ti.sqrt) with :func:`bind_sqrt` before it compiles a model that uses it.
_KERNEL_SQRT = [None]


def sqrt(x):
    """Square root in component form: ``np.sqrt`` on numpy values and Python numbers, on anything
    else (a Taichi expression or lane vector while a kernel is being compiled) the function bound
    by :func:`bind_sqrt`.

    The choice is made by the argument's Python type while the code is traced, so it is no branch
    in the generated code; models that need no square root (the rigid body) never call it.
    """
    if isinstance(x, (np.ndarray, np.generic, float, int)):
        return np.sqrt(x)
    fn = _KERNEL_SQRT[0]
    if fn is None:
        raise TypeError(f"no kernel square root bound for {type(x).__name__} (bind_sqrt)")
    return fn(x)


def bind_sqrt(fn) -> None:
    """Bind the square root used on non-numpy values (the kernels: ``bind_sqrt(ti.sqrt)``)."""
    _KERNEL_SQRT[0] = fn


@dataclass(frozen=True)
class Model:
    """A delay equation dM/dt = f(M, M~), M~ = M(t - tau), M in R^3, |M| conserved.

    Attributes:
        name: the model's key (``model = "..."`` in a spec).
        params: names of the per-member kernel parameters, in the order ``kernel_params``
            returns them and the component functions receive them (a tuple ``p``).
        n_prepared: number of components of the prepared delayed term.
        prepare: (yd, p) -> D, the part of f that depends on M~ only, computed once per delayed
            point and shared by the RK stages that use it.
        rate: (y, D, p) -> f(y, M~), 3 components.
        tangent: (y, yd, dy, dyd, p) -> J0 dy + J1 dyd, the Jacobians of f in M and in M~
            applied to directions dy, dyd (3 components).
        kernel_params: members -> array of shape (n, len(params)), float64.
        singular: optional (y, D, p) -> one component whose value <= 0 means the right-hand
            side is singular or past a singularity at (y, M~) (the kernels flag it with their
            own status); None where f is defined everywhere (the rigid body).
        tangent_shared, tangent_apply: optional split of ``tangent`` for the kernels, which
            apply it to two directions at every stage: ``tangent_shared(y, yd, D, p)`` -> S,
            the part that depends on the point only (D: the prepared term of yd), and
            ``tangent_apply(y, yd, S, dy, dyd, p)`` = tangent(y, yd, dy, dyd, p).
    """

    name: str
    params: tuple[str, ...]
    n_prepared: int
    prepare: Callable[..., Components]
    rate: Callable[..., Components]
    tangent: Callable[..., Components]
    kernel_params: Callable[..., np.ndarray]
    singular: Callable[..., object] | None = None
    tangent_shared: Callable[..., Components] | None = None
    tangent_apply: Callable[..., Components] | None = None

    def rhs(self, y: np.ndarray, yd: np.ndarray, p: np.ndarray) -> np.ndarray:
        """f(M, M~) for rows: y, yd of shape (..., 3), p of shape (..., len(params))."""
        pc = tuple(np.moveaxis(np.asarray(p, dtype=float), -1, 0))
        yc, ydc = tuple(np.moveaxis(y, -1, 0)), tuple(np.moveaxis(yd, -1, 0))
        return np.stack(self.rate(yc, self.prepare(ydc, pc), pc), axis=-1)

    def jacobians(self, y: np.ndarray, yd: np.ndarray, p: np.ndarray):
        """J0 = df/dM and J1 = df/dM~ at (y, yd), each of shape (..., 3, 3)."""
        y = np.asarray(y, dtype=float)
        pc = tuple(np.moveaxis(np.asarray(p, dtype=float), -1, 0))
        yc, ydc = tuple(np.moveaxis(y, -1, 0)), tuple(np.moveaxis(yd, -1, 0))
        zero = np.zeros(np.broadcast_shapes(y.shape[:-1], np.shape(yd)[:-1]))
        cols0, cols1 = [], []
        for j in range(3):
            e = tuple(zero + (1.0 if c == j else 0.0) for c in range(3))
            z = (zero, zero, zero)
            cols0.append(np.stack(self.tangent(yc, ydc, e, z, pc), axis=-1))
            cols1.append(np.stack(self.tangent(yc, ydc, z, e, pc), axis=-1))
        return np.stack(cols0, axis=-1), np.stack(cols1, axis=-1)
