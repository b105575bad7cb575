"""The scheme's building blocks, written once and used by both kernel layouts.

Scheme (4th order for every tau): RK4 on steps aligned to the delay, ``h_i = tau_i / N_i``,
``N_i = ceil(tau_i / h)``, so t = tau (where d2M/dt2 jumps) and every later breaking point is a
step boundary, and the delayed times of the RK stages fall on stored nodes (stages 1, 4) or on
interval midpoints (stages 2, 3). Midpoints come from cubic Hermite interpolation of the stored
nodes (M, h dM/dt); the final step may be shorter (t = T exactly), its delayed points at fractions
r / (2 h), r / h. For steps k < N_i every delayed value lies in the constant history. The
derivative at the new node is stored for the interpolation and reused as k1 of the next step
(4 evaluations of f per step); the model's prepared delayed term is computed twice per step
(midpoint, end) and shared by the stages that use it. tau = 0 (N_i = 0): the plain ODE.

Two kinds of blocks:

- Arithmetic in component form (plain functions on 3-tuples, inlined by Taichi at compile time):
  the same definitions run on scalars (one member per thread) and on lane vectors (members in
  SIMD lanes), in the same operation order, so both layouts give a member the same bits. No
  Python float literals: constants come in as arguments of the layout's own type.
- Per-member bookkeeping as ``ti.func`` on scalars (:func:`scalar_funcs`): window index, next
  window change, M2 zero-crossing refinement, node time, failure status. The lane layout calls
  them lane by lane in its rare-event branch, the scalar layout per member.
"""

from __future__ import annotations

import contextlib
import functools
import warnings
from types import SimpleNamespace

import taichi as ti
from taichi.lang.impl import expr_init

from ..status import BLOWUP_NORM2, Status

STATUS_OK = int(Status.OK)
STATUS_NONFINITE = int(Status.NONFINITE)
STATUS_BLOWUP = int(Status.BLOWUP)

ANGLE_KEY_DOC = (
    "key = s if M1 >= 0 else 2 - s with s = (M2^2 + M3^2) / |M|^2: increasing in the angle "
    "between M and the axis e1 on [0, pi]"
)

# Sentinel step index: no window change to look for.
NEVER = 2**30
# Steps up from the estimate of the next window change (it is within 1 or 2 of it).
SWITCH_TRIES = 5


def let(values):
    """New Taichi variables holding ``values`` (a tuple of expressions).

    Inlined arithmetic builds expression trees; a tree used twice is emitted twice, so results
    that later stages reuse are stored in variables, as ``k2 = ...`` in a kernel would
    (``expr_init``, what Taichi's own first assignment calls).
    """
    return tuple(expr_init(v) for v in values)


@contextlib.contextmanager
def compile_settings(**settings):
    """Within the block, Taichi's config has ``settings`` (restored after; Taichi reads them
    when it compiles, at a kernel's first launch), and Taichi's warning about kernels calling
    plain Python functions is silenced: the component-form arithmetic and the models'
    right-hand sides are such functions on purpose (pure arithmetic, inlined)."""
    cfg = ti.lang.impl.current_cfg()
    old = {k: getattr(cfg, k) for k in settings}
    for k, v in settings.items():
        setattr(cfg, k, v)
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=".*Calling non-taichi function",
                                    category=SyntaxWarning)
            yield
    finally:
        for k, v in old.items():
            setattr(cfg, k, v)


def axpy(a, x, y):
    """y + a x, componentwise."""
    return (y[0] + a * x[0], y[1] + a * x[1], y[2] + a * x[2])


def hermite_point(w, ya, fa, yb, fb):
    """Cubic Hermite value from weights w (4) on (y_a, h f_a, y_b, h f_b)."""
    return tuple(w[0] * ya[c] + w[1] * fa[c] + w[2] * yb[c] + w[3] * fb[c] for c in range(3))


def rk4_combine(y, k1, k2, k3, k4, h6, two):
    """y + h/6 (k1 + 2 k2 + 2 k3 + k4); h6 = h / 6."""
    return tuple(y[c] + h6 * (k1[c] + two * (k2[c] + k3[c]) + k4[c]) for c in range(3))


def rk4_delayed(model, y, f, h, hh, h6, two, d_mid, d_end, p):
    """One RK4 step with the prepared delayed terms at the midpoint and the end given.

    Returns (y_new, f_new): the new node and f there (the next step's k1). hh = h / 2.
    """
    k2 = let(model.rate(let(axpy(hh, f, y)), d_mid, p))
    k3 = let(model.rate(let(axpy(hh, k2, y)), d_mid, p))
    k4 = let(model.rate(let(axpy(h, k3, y)), d_end, p))
    y_new = let(rk4_combine(y, f, k2, k3, k4, h6, two))
    return y_new, let(model.rate(y_new, d_end, p))


def rk4_ode(model, y, f, h, hh, h6, two, p):
    """One RK4 step of the plain ODE (tau = 0: M~ = M at every stage)."""
    a = let(axpy(hh, f, y))
    k2 = let(model.rate(a, let(model.prepare(a, p)), p))
    a = let(axpy(hh, k2, y))
    k3 = let(model.rate(a, let(model.prepare(a, p)), p))
    a = let(axpy(h, k3, y))
    k4 = let(model.rate(a, let(model.prepare(a, p)), p))
    y_new = let(rk4_combine(y, f, k2, k3, k4, h6, two))
    return y_new, let(model.rate(y_new, let(model.prepare(y_new, p)), p))


def norm2(y):
    """|y|^2."""
    return y[0] * y[0] + y[1] * y[1] + y[2] * y[2]


def angle_key(y, two, zero):
    """Monotone key of the angle between y and e1 (see :data:`ANGLE_KEY_DOC`)."""
    rho2 = y[1] * y[1] + y[2] * y[2]
    s = rho2 / (rho2 + y[0] * y[0])
    return ti.select(y[0] < zero, two - s, s)


def pick(mask, a, b):
    """a where mask, else b, componentwise (tuples of any length)."""
    return tuple(ti.select(mask, a[j], b[j]) for j in range(len(a)))


def scale(a, x):
    """a x, componentwise."""
    return (a * x[0], a * x[1], a * x[2])


@functools.cache
def scalar_funcs(dtype: str) -> SimpleNamespace:
    """The per-member bookkeeping ``ti.func``s for ``dtype`` (see the module docstring)."""
    dt = ti.f64 if dtype == "float64" else ti.f32

    @ti.func
    def node_time(k, n_steps, h_full, t_final):
        """Time of node k + 1 [time] (t_final exactly after the last step)."""
        t_new = (k + 1) * h_full
        if k == n_steps - 1:
            t_new = t_final
        return t_new

    @ti.func
    def window_of(k, n_steps, h_full, t_final, n_windows):
        """Window of node k + 1 among n_windows equal windows of [0, t_final]."""
        t_new = node_time(k, n_steps, h_full, t_final)
        return ti.min(n_windows - 1, ti.cast(t_new / t_final * n_windows, ti.i32))

    @ti.func
    def next_switch(k, w, n_steps, h_full, t_final, n_windows):
        """A step k' > k not after the first one whose new node lies in a window after w.

        Starts a little below the estimate and steps up; an early k' only makes the caller look
        again (the window has not changed then). Fixed trip counts: ``while`` loops miscompile
        (never end) in the vector codegen of Taichi 1.7.
        """
        ks = NEVER
        if w < n_windows - 1:
            guess = ti.cast((w + 1) * (t_final / n_windows) / h_full, ti.i32) - 3
            ks = ti.max(k + 1, ti.min(guess, n_steps - 1))
            for _ in ti.static(range(SWITCH_TRIES)):
                if ks < n_steps - 1:
                    if window_of(ks, n_steps, h_full, t_final, n_windows) <= w:
                        ks += 1
        return ks

    @ti.func
    def refine_crossing(p0, p1, q0, q1):
        """Fraction th in [0, 1] of a step where the Hermite cubic of M2 crosses zero upwards.

        p0, p1: M2 at the step's ends (p0 < 0 <= p1); q0, q1: h dM2/dt there. A linear guess,
        then two Newton steps on the cubic.
        """
        c1, c2, c3 = ti.cast(1.0, dt), ti.cast(2.0, dt), ti.cast(3.0, dt)
        c4, c6 = ti.cast(4.0, dt), ti.cast(6.0, dt)
        th = p0 / (p0 - p1)
        for _ in ti.static(range(2)):
            t2 = th * th
            t3 = t2 * th
            p = ((c2 * t3 - c3 * t2 + c1) * p0 + (t3 - c2 * t2 + th) * q0
                 + (c3 * t2 - c2 * t3) * p1 + (t3 - t2) * q1)
            dp = ((c6 * t2 - c6 * th) * (p0 - p1) + (c3 * t2 - c4 * th + c1) * q0
                  + (c3 * t2 - c2 * th) * q1)
            if dp != 0:
                th = ti.min(c1, ti.max(ti.cast(0.0, dt), th - p / dp))
        return th

    @ti.func
    def failure_status(q):
        """Status of a step whose |M|^2 / m^2 = q failed the check q < BLOWUP_NORM2."""
        code = STATUS_NONFINITE
        if q - q == 0:  # finite (NaN and infinities give NaN here)
            code = STATUS_BLOWUP
        return code

    return SimpleNamespace(node_time=node_time, window_of=window_of, next_switch=next_switch,
                           refine_crossing=refine_crossing, failure_status=failure_status,
                           blowup=BLOWUP_NORM2)


def assign(dst, src):
    """Store src into the Taichi variables dst, element by element (nested tuples too).

    Taichi refuses to re-bind a name that holds a tuple of variables; this emits the stores
    that ``a, b, c = ...`` would (``Expr._assign``, what Taichi's own assignment calls).
    """
    for d, s in zip(dst, src, strict=True):
        if isinstance(d, (tuple, list)):
            assign(d, s)
        else:
            d._assign(s)
