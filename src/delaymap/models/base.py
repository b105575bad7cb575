"""The model contract: what a model provides, and what the engine may assume of it.

A model is a delay equation dy/dt = f(y, y(t - tau)), y in R^n, with what the engine needs to
integrate it, measure it, survey it and report it. The rules, in three parts.

*Equations* (:class:`Model` and its :class:`~delaymap.models.geometry.Geometry`; checked for
every registered model by ``tests/test_model_contract.py``):

1. The state has ``geometry.dim`` = n components, named by ``geometry.names``.
2. f is given split as ``rate(y, prepare(y~, p), p)``: ``prepare`` holds every term that
   depends on the delayed state only (computed once per delayed point, shared by the stages).
3. ``tangent(y, y~, dy, dy~, p)`` is J0 dy + J1 dy~, the derivative of f (exactly: the tests
   compare it with central differences of f); ``tangent_shared`` / ``tangent_apply``
   optionally split it into the point's part and its application to a direction.
4. Everything in rules 2, 3 and the geometry's hooks is in *component form*: plain arithmetic
   on tuples, :func:`where` for a select and :func:`sqrt` for a root, no branches, no Python
   float literals; so one definition runs in numpy and in both kernel layouts, with the same
   bits in both layouts (tested).
5. ``geometry.invariant`` is conserved by the flow (the kernels track its ratio to
   ``geometry.reference``: an invariant check, and a blow-up test); ``geometry.tangential``
   removes the directions normal to its level sets (and those of any other conserved
   quantity), so that the two Lyapunov exponents exclude the conservation laws' neutral zeros.
6. ``geometry.deviation_key`` measures the angle from the reference equilibrium, monotone on
   [0, pi] (``result.key_to_angle`` inverts it); ``geometry.sections`` are two Poincare
   sections (a component's upward zero crossing, two components kept there);
   ``geometry.amplitudes`` two components whose window maxima are kept;
   ``geometry.observed`` three components forming a vector on a sphere of radius
   ``geometry.observed_radius(m)``, which the attractor analysis reads.
7. ``singular`` (optional): an observable <= 0 where f is undefined; the kernels check it at
   every RK stage (with the stage's delayed partner) and stop a member there with status
   singular, the crossing located inside the step. ``failure_is_singular``: f is bounded
   wherever the observable is positive and the invariant is conserved exactly, so a step that
   fails otherwise (|y| blown up, non-finite) can only have met the singularity inside the
   step; the kernels then call it singular too.

*Grid* (the model's spec module, declared as the package's ``SPEC``):

8. ``GRID_KEYS``: the grid section's allowed keys, required keys and defaults;
   ``build_spec(tables, settings)`` validates the grid (every error names the field, the value
   and what is allowed) and returns a spec built on :class:`delaymap.spec.GridSpecMethods`
   whose ``members(member_id)`` table has member_id, tau, m, eps, psi and the columns
   ``kernel_params`` reads, and whose ``member_axes`` name its grid axes there.
9. ``geometry.initial_state(m, eps, psi)`` is the constant initial history of a member.

*Model* (the package's declarations, read by the one registry
:data:`delaymap.registry.MODEL_PACKAGES`: its name, kernel model, spec module, report writer,
presets, command-line flags):

10. ``kernel_params(members)`` gives the per-member parameters in the order of ``params``.
11. The model's report writer reads the verified chunks of a store and writes report.md, its
    tables and figures, comparing each member with the model's own theory (its exact
    stability switches in tau) and naming its fates in the model's words.
12. ``STEP``: "module:function" of the step bound, ``max_step(members)`` -> the largest
    step of each member [time], shape (n,) (members: a
    :class:`~delaymap.members.ModelMembers`), from the member's fastest linear rate rho_i: a
    bound on the modulus of every characteristic root with Re >= 0 and of every root at
    tau = 0 (|A0| + |A1| of its Jacobians at the equilibrium under study, in spectral norms)
    that also covers the time scales the member meets away from it; the model states the
    bound, its h_i rho_i and why. ``integrate_ensemble`` applies it (step control,
    :mod:`delaymap.stepcontrol`, the rigid body's built in there): a member whose bound is
    below h steps at it (aligned to its delay, at most 100 times below h), is flagged
    ``step_limited`` and warned about; every other member keeps its step bit for bit.
13. ``ABSCISSA``: "module:function" of the exact linear theory, ``member_abscissa(members)``
    -> the spectral abscissa [1/time] of each member's equilibrium under study at its delay,
    shape (n,) (NaN where the theory does not apply); ``delaymap simulate`` chooses its
    window count K from it (:func:`delaymap.classify.suggested_windows`; the rigid body's
    built in there).
14. ``UNSTABLE_REST`` (optional): "module:function" of ``unstable_rests(members, fate)`` ->
    bool (n,), the members whose fate (strings (n,), the classifier's) names a rest on an
    equilibrium the model's exact theory calls unstable. The fate horizon never calls such a
    rest final (a slow approach along a saddle's stable manifold; :mod:`delaymap.horizon`).
    Without it no rest is held open (the rigid body's, on the axes other than +e1, is built in
    there).

Component form in detail: states, delayed states, directions and prepared delayed terms are
tuples of array-likes (numpy arrays, Python floats or Taichi expressions, scalar or lane
vectors); the functions use only ``+ - *``, ``/`` and each other, no branches and no Python
float literals (Taichi's vector code generation rejects a Python float times a lane vector).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .geometry import Geometry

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


# The select used by component-form code (see :func:`where`), bound by the kernel modules.
_KERNEL_SELECT = [None]


def where(mask, a, b):
    """a where ``mask``, else b, in component form: ``np.where`` on numpy values, on anything
    else the function bound by :func:`bind_select` (``ti.select`` in the kernels; chosen by the
    argument's Python type while the code is traced, so no branch in the generated code)."""
    if isinstance(mask, (np.ndarray, np.generic, bool)):
        return np.where(mask, a, b)
    fn = _KERNEL_SELECT[0]
    if fn is None:
        raise TypeError(f"no kernel select bound for {type(mask).__name__} (bind_select)")
    return fn(mask, a, b)


def bind_select(fn) -> None:
    """Bind the select used on non-numpy values (the kernels: ``bind_select(ti.select)``)."""
    _KERNEL_SELECT[0] = fn


@dataclass(frozen=True)
class Model:
    """A delay equation dy/dt = f(y, y~), y~ = y(t - tau), y in R^n (n = geometry.dim).

    Attributes:
        name: the model's key (``model = "..."`` in a spec).
        params: names of the per-member kernel parameters, in the order ``kernel_params``
            returns them and the component functions receive them (a tuple ``p``).
        n_prepared: number of components of the prepared delayed term.
        prepare: (yd, p) -> D, the part of f that depends on M~ only, computed once per delayed
            point and shared by the RK stages that use it.
        rate: (y, D, p) -> f(y, y~), n components.
        tangent: (y, yd, dy, dyd, p) -> J0 dy + J1 dyd, the Jacobians of f in y and in y~
            applied to directions dy, dyd (n components).
        kernel_params: members -> array of shape (k, len(params)), float64.
        geometry: the state's :class:`~delaymap.models.geometry.Geometry` (dimension,
            invariant, deviation from the reference equilibrium, sections, tangent projection).
        singular: optional (y, D, p) -> one component whose value <= 0 means the right-hand
            side is singular or past a singularity at (y, M~) (the kernels flag it with their
            own status); None where f is defined everywhere (the rigid body).
        tangent_shared, tangent_apply: optional split of ``tangent`` for the kernels, which
            apply it to two directions at every stage: ``tangent_shared(y, yd, D, p)`` -> S,
            the part that depends on the point only (D: the prepared term of yd), and
            ``tangent_apply(y, yd, S, dy, dyd, p)`` = tangent(y, yd, dy, dyd, p).
        failure_is_singular: every failed step is the singularity (rule 7 of the contract).
    """

    name: str
    params: tuple[str, ...]
    n_prepared: int
    prepare: Callable[..., Components]
    rate: Callable[..., Components]
    tangent: Callable[..., Components]
    kernel_params: Callable[..., np.ndarray]
    geometry: Geometry
    singular: Callable[..., object] | None = None
    tangent_shared: Callable[..., Components] | None = None
    tangent_apply: Callable[..., Components] | None = None
    failure_is_singular: bool = False

    def rhs(self, y: np.ndarray, yd: np.ndarray, p: np.ndarray) -> np.ndarray:
        """f(y, y~) for rows: y, yd of shape (..., n), p of shape (..., len(params))."""
        pc = tuple(np.moveaxis(np.asarray(p, dtype=float), -1, 0))
        yc, ydc = tuple(np.moveaxis(y, -1, 0)), tuple(np.moveaxis(yd, -1, 0))
        return np.stack(self.rate(yc, self.prepare(ydc, pc), pc), axis=-1)

    def jacobians(self, y: np.ndarray, yd: np.ndarray, p: np.ndarray):
        """J0 = df/dy and J1 = df/dy~ at (y, yd), each of shape (..., n, n)."""
        y = np.asarray(y, dtype=float)
        pc = tuple(np.moveaxis(np.asarray(p, dtype=float), -1, 0))
        yc, ydc = tuple(np.moveaxis(y, -1, 0)), tuple(np.moveaxis(yd, -1, 0))
        zero = np.zeros(np.broadcast_shapes(y.shape[:-1], np.shape(yd)[:-1]))
        cols0, cols1 = [], []
        n = self.geometry.dim
        for j in range(n):
            e = tuple(zero + (1.0 if c == j else 0.0) for c in range(n))
            z = (zero,) * n
            cols0.append(np.stack(self.tangent(yc, ydc, e, z, pc), axis=-1))
            cols1.append(np.stack(self.tangent(yc, ydc, z, e, pc), axis=-1))
        return np.stack(cols0, axis=-1), np.stack(cols1, axis=-1)
