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

- Arithmetic in component form (plain functions on tuples of any length, the model's
  ``geometry.dim``, inlined by Taichi at compile time): the same definitions run on scalars (one
  member per thread) and on lane vectors (members in SIMD lanes), in the same operation order,
  so both layouts give a member the same bits. No Python float literals: constants come in as
  arguments of the layout's own type. What is measured on the state (its invariant, the
  deviation key, the amplitudes, the sections, the tangent projection) is the model's geometry
  (:class:`delaymap.models.geometry.Geometry`), never named here.
- Per-member bookkeeping as ``ti.func`` on scalars (:func:`scalar_funcs`): window index, next
  window change, section-crossing refinement, node time, failure status. The lane layout calls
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
from .tables import LYAP_PARTS

STATUS_OK = int(Status.OK)
STATUS_NONFINITE = int(Status.NONFINITE)
STATUS_BLOWUP = int(Status.BLOWUP)
STATUS_SINGULAR = int(Status.SINGULAR)

ANGLE_KEY_DOC = (
    "key = s if M1 >= 0 else 2 - s with s = (M2^2 + M3^2) / |M|^2: increasing in the angle "
    "between M and the axis e1 on [0, pi]"
)

# Steps between renormalisations of the tangent vectors (Lyapunov exponents): the same for
# every member, so both layouts renormalise at the same steps. The step control keeps
# h_i |lambda| below about 1.4 for every rate lambda of the linearisation, so in 200 steps a
# tangent vector grows or shrinks by at most e^280 and its squared norm stays inside float64
# (e^+-709); renormalising less often halves the cost of the passes over the history.
RENORM_STEPS = 200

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
    return tuple(y[c] + a * x[c] for c in range(len(y)))


def hermite_point(w, ya, fa, yb, fb):
    """Cubic Hermite value from weights w (4) on (y_a, h f_a, y_b, h f_b)."""
    return tuple(w[0] * ya[c] + w[1] * fa[c] + w[2] * yb[c] + w[3] * fb[c]
                 for c in range(len(ya)))


def rk4_combine(y, k1, k2, k3, k4, h6, two):
    """y + h/6 (k1 + 2 k2 + 2 k3 + k4); h6 = h / 6."""
    return tuple(y[c] + h6 * (k1[c] + two * (k2[c] + k3[c]) + k4[c]) for c in range(len(y)))


def rk4_delayed(model, y, f, h, hh, h6, two, d_mid, d_end, p):
    """One RK4 step with the prepared delayed terms at the midpoint and the end given.

    Returns (y_new, f_new): the new node and f there (the next step's k1). hh = h / 2.
    """
    y_new, f_new, _ = rk4_delayed_stages(model, y, f, h, hh, h6, two, d_mid, d_end, p)
    return y_new, f_new


def rk4_delayed_stages(model, y, f, h, hh, h6, two, d_mid, d_end, p):
    """:func:`rk4_delayed` that also returns the stage states (a2, a3, a4) (for the tangent
    and the singular observable)."""
    a2 = let(axpy(hh, f, y))
    k2 = let(model.rate(a2, d_mid, p))
    a3 = let(axpy(hh, k2, y))
    k3 = let(model.rate(a3, d_mid, p))
    a4 = let(axpy(h, k3, y))
    k4 = let(model.rate(a4, d_end, p))
    y_new = let(rk4_combine(y, f, k2, k3, k4, h6, two))
    return y_new, let(model.rate(y_new, d_end, p)), (a2, a3, a4)


def rk4_ode(model, y, f, h, hh, h6, two, p):
    """One RK4 step of the plain ODE (tau = 0: M~ = M at every stage)."""
    y_new, f_new, _ = rk4_ode_stages(model, y, f, h, hh, h6, two, p)
    return y_new, f_new


def rk4_ode_stages(model, y, f, h, hh, h6, two, p):
    """:func:`rk4_ode` that also returns the stage states (a2, a3, a4) for the tangent."""
    a2 = let(axpy(hh, f, y))
    k2 = let(model.rate(a2, let(model.prepare(a2, p)), p))
    a3 = let(axpy(hh, k2, y))
    k3 = let(model.rate(a3, let(model.prepare(a3, p)), p))
    a4 = let(axpy(h, k3, y))
    k4 = let(model.rate(a4, let(model.prepare(a4, p)), p))
    y_new = let(rk4_combine(y, f, k2, k3, k4, h6, two))
    return y_new, let(model.rate(y_new, let(model.prepare(y_new, p)), p)), (a2, a3, a4)


def _tangent_pair(model, y, yd, d, b, bd, p):
    """The tangent map at (y, yd) applied to the two directions b (with delayed bd): through
    the model's shared/apply split where it has one (the point's part computed once)."""
    if model.tangent_shared is None:
        return [let(model.tangent(y, yd, b[q], bd[q], p)) for q in range(2)]
    s = let(model.tangent_shared(y, yd, d, p))
    return [let(model.tangent_apply(y, yd, s, b[q], bd[q], p)) for q in range(2)]


def rk4_tangent_pair(model, u, l, h, hh, h6, two, stages, y_new, yd_mid, yd_end, d_mid, d_end,
                     ud_mid, ud_end, p):
    """One RK4 step of the variational equation u' = J0 u + J1 u(t - tau) for the two tangent
    vectors, on the stages of the state's step (so it is the derivative of the numerical map).

    u, l: pairs of tangent vectors and their derivatives at the node; stages: (a2, a3, a4) of
    the state step; yd_mid, yd_end: delayed states at the midpoint and the end, d_mid, d_end
    their prepared terms; ud_mid, ud_end: pairs of delayed tangents there. The point's part of
    the tangent map is shared by the two vectors. Returns ((u1_new, l1_new), (u2_new, l2_new)).
    """
    a2, a3, a4 = stages
    b2 = [let(axpy(hh, l[q], u[q])) for q in range(2)]
    l2 = _tangent_pair(model, a2, yd_mid, d_mid, b2, ud_mid, p)
    b3 = [let(axpy(hh, l2[q], u[q])) for q in range(2)]
    l3 = _tangent_pair(model, a3, yd_mid, d_mid, b3, ud_mid, p)
    b4 = [let(axpy(h, l3[q], u[q])) for q in range(2)]
    l4 = _tangent_pair(model, a4, yd_end, d_end, b4, ud_end, p)
    un = [let(rk4_combine(u[q], l[q], l2[q], l3[q], l4[q], h6, two)) for q in range(2)]
    ln = _tangent_pair(model, y_new, yd_end, d_end, un, ud_end, p)
    return (un[0], ln[0]), (un[1], ln[1])


def rk4_tangent_ode(model, u, l, h, hh, h6, two, stages, y_new, p):
    """One RK4 step of the variational equation for tau = 0 (the delayed state and tangent are
    the stage's own): (u_new, l_new)."""
    a2, a3, a4 = stages
    b2 = let(axpy(hh, l, u))
    l2 = let(model.tangent(a2, a2, b2, b2, p))
    b3 = let(axpy(hh, l2, u))
    l3 = let(model.tangent(a3, a3, b3, b3, p))
    b4 = let(axpy(h, l3, u))
    l4 = let(model.tangent(a4, a4, b4, b4, p))
    u_new = let(rk4_combine(u, l, l2, l3, l4, h6, two))
    return u_new, let(model.tangent(y_new, y_new, u_new, u_new, p))


def dot(a, b):
    """a . b (left to right: the same operation order as written out)."""
    acc = a[0] * b[0]
    for c in range(1, len(a)):
        acc = acc + a[c] * b[c]
    return acc


def gram_schmidt(u1, u2, inv1, c12, inv2):
    """The orthonormalised pair u1 / n1, (u2 - c12 u1) / n2, given inv1 = 1 / n1, inv2 = 1 / n2."""
    return (scale(inv1, u1), tuple((u2[c] - c12 * u1[c]) * inv2 for c in range(len(u1))))


def pick(mask, a, b):
    """a where mask, else b, componentwise (tuples of any length)."""
    return tuple(ti.select(mask, a[j], b[j]) for j in range(len(a)))


def scale(a, x):
    """a x, componentwise."""
    return tuple(a * x[c] for c in range(len(x)))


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
    def window_of(k, n_steps, h_full, t_start, t_final, n_windows):
        """Window of node k + 1 among n_windows equal windows of [t_start, t_final] (t_start =
        0 for a run from t = 0, then the same bits as t_new / t_final * n_windows)."""
        t_new = node_time(k, n_steps, h_full, t_final)
        return ti.min(n_windows - 1,
                      ti.cast((t_new - t_start) / (t_final - t_start) * n_windows, ti.i32))

    @ti.func
    def next_switch(k, w, n_steps, h_full, t_start, t_final, n_windows):
        """A step k' > k not after the first one whose new node lies in a window after w.

        Starts a little below the estimate and steps up; an early k' only makes the caller look
        again (the window has not changed then). Fixed trip counts: ``while`` loops miscompile
        (never end) in the vector codegen of Taichi 1.7.
        """
        ks = NEVER
        if w < n_windows - 1:
            width = (t_final - t_start) / n_windows
            guess = ti.cast((t_start + (w + 1) * width) / h_full, ti.i32) - 3
            ks = ti.max(k + 1, ti.min(guess, n_steps - 1))
            for _ in ti.static(range(SWITCH_TRIES)):
                if ks < n_steps - 1:
                    if window_of(ks, n_steps, h_full, t_start, t_final, n_windows) <= w:
                        ks += 1
        return ks

    @ti.func
    def refine_crossing(p0, p1, q0, q1):
        """Fraction th in [0, 1] of a step where the Hermite cubic of a section component
        crosses zero upwards.

        p0, p1: the component at the step's ends (p0 < 0 <= p1); q0, q1: h times its
        derivative there. A linear guess,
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
    def hermite_at(p0, p1, q0, q1, th):
        """The cubic Hermite interpolant of one component at fraction th of a step: p0, p1 the
        values at its ends, q0, q1 h times the derivatives there."""
        c1, c2, c3 = ti.cast(1.0, dt), ti.cast(2.0, dt), ti.cast(3.0, dt)
        t2 = th * th
        t3 = t2 * th
        return ((c2 * t3 - c3 * t2 + c1) * p0 + (t3 - c2 * t2 + th) * q0
                + (c3 * t2 - c2 * t3) * p1 + (t3 - t2) * q1)

    @ti.func
    def lyap_part(t_now, t_from, t_final):
        """The sub-span of the fitted span [t_from, t_final] that holds t_now (0 ..
        LYAP_PARTS - 1), -1 before t_from; and x = t_now - t_from [time]."""
        x = t_now - t_from
        part = -1
        if x >= 0:
            part = ti.min(LYAP_PARTS - 1,
                          ti.cast(x / (t_final - t_from) * LYAP_PARTS, ti.i32))
        return part, x

    @ti.func
    def singular_fraction(s0, s_mid, s_end):
        """Fraction th of a step where the singular observable crosses zero: s0 > 0 its value
        at the step's start node, s_mid the least at the two midpoint stages, s_end the least
        at the end stage and the new node; linear between the start and the first stage at or
        below zero (an error below h, the step, in the stop time); the step's midpoint when
        the stages' values are not finite."""
        half = ti.cast(0.5, dt)
        th = ti.cast(1.0, dt)
        if s_mid <= 0:
            th = half * s0 / (s0 - s_mid)
        else:
            th = half + half * s_mid / (s_mid - s_end)
        if not (th >= 0 and th <= 1):  # stages past it non-finite: the step's midpoint
            th = half
        return th

    @ti.func
    def failure_status(q, regular):
        """Status of a failed step: q the invariant ratio (|M|^2 / m^2 on a sphere), ``regular``
        the model's singular observable there (> 0 where the right-hand side is defined)."""
        code = STATUS_NONFINITE
        if q - q == 0:  # finite (NaN and infinities give NaN here)
            code = STATUS_BLOWUP
            if q < BLOWUP_NORM2 and not (regular > 0):
                code = STATUS_SINGULAR
        return code

    return SimpleNamespace(node_time=node_time, window_of=window_of, next_switch=next_switch,
                           refine_crossing=refine_crossing, hermite_at=hermite_at,
                           failure_status=failure_status, lyap_part=lyap_part,
                           singular_fraction=singular_fraction,
                           blowup=BLOWUP_NORM2)


def assign(dst, src):
    """Store src into the Taichi variables dst, element by element (nested tuples too).

    Taichi refuses to re-bind a name that holds a tuple of variables; this emits the stores
    that ``a, b, c = ...`` would (``Expr._assign``, what Taichi's own assignment calls). Every
    source is evaluated into a temporary first, so a source may read a destination (as in
    ``assign((u1, u2), gram_schmidt(u1, u2, ...))``) and still see its old value.
    """
    for d, t in zip(_leaves(dst), [expr_init(v) for v in _leaves(src)], strict=True):
        d._assign(t)


def _leaves(x):
    """The elements of a nested tuple / list, depth first."""
    if isinstance(x, (tuple, list)):
        return [leaf for item in x for leaf in _leaves(item)]
    return [x]


def singular_at_stages(model, stages, y_new, d_mid, d_end, p):
    """The model's singular observable at every stage of a step with its delayed partner:
    (least at the midpoint stages a2, a3; least at the end stage a4 and the new node y_new;
    at the new node). A stage at or below zero means the step passed the singularity."""
    a2, a3, a4 = stages
    s_mid = ti.min(model.singular(a2, d_mid, p), model.singular(a3, d_mid, p))
    s_new = model.singular(y_new, d_end, p)
    return s_mid, ti.min(model.singular(a4, d_end, p), s_new), s_new
