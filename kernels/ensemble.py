"""The ensemble integrator kernel: RK4 on delay-aligned steps with Hermite history.

Eq. (6.6) of the seed paper, ``dM/dt = M x Omega + alpha M x (M~ x Omega~)``, Omega = M / I,
M~ = M(t - tau), integrated for every member at once. The member loop is the outermost (parallel)
loop, the time steps run serially inside it; one launch advances every member by a block of steps.

Scheme (4th order for every tau):

- Member i steps with ``h_i = tau_i / N_i``, ``N_i = ceil(tau_i / h)``, so t = tau (where
  d2M/dt2 jumps) and every later breaking point k tau is a step boundary, and the delayed times
  of the RK stages fall on stored nodes (stages 1, 4) or on interval midpoints (stages 2, 3).
- Midpoints come from cubic Hermite interpolation of the stored node states and derivatives;
  the final step may be shorter (t = T exactly), its delayed points at fractions r / (2 h), r / h.
- For steps k < N_i every delayed value lies in the constant history: M~ = M0.
- The derivative at the new node, f(y_{k+1}, M~_{k+1}), is stored for the interpolation and
  reused as k1 of the next step (4 evaluations of f per step). The delayed cross product
  M~ x Omega~ is computed twice per step (midpoint, end) and shared by the stages that use it.
- tau = 0 (N_i = 0): the plain ODE, M~ = M at every stage.

Ring buffer: node k of member i lives in row ``offset_i + k mod L_i`` of one flat table, with
``L_i = N_i + 2``; a row holds (M1, M2, M3, dM1, dM2, dM3). Members with tau = 0 take no rows.

Two kernels share the scheme. ``advance`` (GPU arches) runs one member per thread with the flat
table above. ``advance_lanes`` (arch=cpu, :func:`get_lane_kernels`) runs a group of 8 (float64)
or 16 (float32) members per thread as SIMD lanes: members sorted by (N, steps), a group holds
N_max and N_max - 1 only and shares a lane-minor ring of N_max + 2 rows of (M, h dM/dt), per-lane
differences are selects (see there). delaymap.integrate lays out both and picks one by arch.

Streaming features, per member: per window of [0, T] the maximum of a monotone key of the
deviation angle (see :data:`ANGLE_KEY_DOC`), max |M2| and |M3| in the last window, the times of the
last C upward zero crossings of M2 (ring) and their count, min and max of |M|^2 / m^2, status.
"""



import functools

import taichi as ti

# Loop slots per lane group (see advance_lanes): Taichi's CPU tasks take >= 512 slots, so a
# task holds 2 to 4 groups and small ensembles use every core.
TASK_PAD = 256

STATUS_OK = 0
STATUS_NONFINITE = 1

ANGLE_KEY_DOC = (
    "key = s if M1 >= 0 else 2 - s with s = (M2^2 + M3^2) / |M|^2: increasing in the angle "
    "between M and the axis e1 on [0, pi]"
)

# Column layout of the per-member parameter tables.
FP_ALPHA, FP_INV_I1, FP_INV_I2, FP_INV_I3, FP_H, FP_LAST, FP_M2INV = range(7)
N_FP = 7
IP_DELAY_STEPS, IP_STEPS, IP_OFFSET, IP_LEN, IP_REC_SLOT = range(5)
N_IP = 5

# |M|^2 / m^2 above this counts as non-finite (|M| is conserved, so this is a blow-up).
_BLOWUP_Q = 1.0e6

# Lane kernel (arch=cpu): members per group, one group per thread iteration. 8 float64 or 16
# float32 values fill one AVX-512 register; measured best on the 2-core benchmark machine.
LANES = {"float64": 8, "float32": 16}
# Per-lane float parameters of a group, gfp[g, column] (a vector over the lanes):
# alpha, 1/I1..3, h (full step), last (final step), m^-2, D_hist = M0 x Omega0 (3),
# Hermite weights of the delayed midpoint and end point for a full step (4 + 4) and for the
# final, shorter step (4 + 4), multiplying (y_a, h f_a, y_b, h f_b).
(LF_ALPHA, LF_INV1, LF_INV2, LF_INV3, LF_H, LF_LAST, LF_M2INV, LF_DH1, LF_DH2, LF_DH3) = range(10)
LF_WMID, LF_WEND, LF_WMID_LAST, LF_WEND_LAST = 10, 14, 18, 22
N_LF = 26
# Per-lane int parameters, gip[g, column]: delay steps N, steps, recording slot (-1: none).
LI_DELAY, LI_STEPS, LI_REC = range(3)
N_LI = 3
# Per-group scalars, gsc[g, column]: first ring row, ring length (N_max + 2), N_max, whether
# lanes have N_max - 1 as well (mixed), tau = 0 group, steps of the longest lane, any recorded.
GS_OFFSET, GS_LEN, GS_NMAX, GS_MIXED, GS_ODE, GS_STEPS, GS_REC = range(7)
N_GS = 7
# Running accumulators per lane, acc[g, column]: current-window key max, |M2|, |M3| max since
# the current window began, min and max of |M|^2 / m^2.
AC_KEY, AC_AMP2, AC_AMP3, AC_QMIN, AC_QMAX = range(5)
N_AC = 5
# Window tracking per lane, wtrack[g, column]: current window, step at which the next one starts.
WT_CUR, WT_SWITCH = range(2)
N_WT = 2
_NEVER = 2**30
# Steps up from the estimate of the next window change (it is within 1 or 2 of it).
_SWITCH_TRIES = 5


@functools.cache
def get_kernels(dtype: str):
    """Compile-once factory: the kernels for ``dtype`` ("float64" or "float32").

    Returns an object with the kernels ``advance`` (one member per thread, GPU arches) and
    ``advance_lanes`` (members in SIMD lanes, arch=cpu; ``lanes`` per group). Everything per
    member (tau, alpha, m, inertia, step) is read from ndarrays, so one compiled kernel serves
    every grid and chunk.
    """
    dt = ti.f64 if dtype == "float64" else ti.f32
    vec3 = ti.types.vector(3, dt)

    @ti.func
    def rate(y, d, inv_i, alpha):
        """f = M x Omega + alpha M x D, with D = M~ x Omega~ given."""
        return y.cross(y * inv_i) + alpha * y.cross(d)

    @ti.func
    def delayed_cross(y, inv_i):
        return y.cross(y * inv_i)

    @ti.func
    def hermite(y0, f0, y1, f1, h, th):
        one, two, three = ti.cast(1.0, dt), ti.cast(2.0, dt), ti.cast(3.0, dt)
        th2 = th * th
        th3 = th2 * th
        return (
            (two * th3 - three * th2 + one) * y0
            + (th3 - two * th2 + th) * h * f0
            + (three * th2 - two * th3) * y1
            + (th3 - th2) * h * f1
        )

    @ti.func
    def angle_key(y):
        rho2 = y[1] * y[1] + y[2] * y[2]
        s = rho2 / (rho2 + y[0] * y[0])
        key = s
        if y[0] < 0:
            key = ti.cast(2.0, dt) - s
        return key

    @ti.kernel
    def advance(
        k_begin: ti.i32,
        k_end: ti.i32,
        t_final: dt,
        n_windows: ti.i32,
        rec_stride: ti.i32,
        fp: ti.types.ndarray(dtype=dt, ndim=2),
        ip: ti.types.ndarray(dtype=ti.i32, ndim=2),
        m0: ti.types.ndarray(dtype=dt, ndim=2),
        state: ti.types.ndarray(dtype=dt, ndim=2),
        deriv: ti.types.ndarray(dtype=dt, ndim=2),
        buf: ti.types.ndarray(dtype=dt, ndim=2),
        win_key: ti.types.ndarray(dtype=dt, ndim=2),
        last_amp: ti.types.ndarray(dtype=dt, ndim=2),
        cross_t: ti.types.ndarray(dtype=dt, ndim=2),
        cross_n: ti.types.ndarray(dtype=ti.i32, ndim=1),
        qrange: ti.types.ndarray(dtype=dt, ndim=2),
        status: ti.types.ndarray(dtype=ti.i32, ndim=1),
        rec: ti.types.ndarray(dtype=dt, ndim=3),
    ):
        half, sixth = ti.cast(0.5, dt), ti.cast(1.0 / 6.0, dt)
        one, two, three = ti.cast(1.0, dt), ti.cast(2.0, dt), ti.cast(3.0, dt)
        n_members = fp.shape[0]
        n_cross = cross_t.shape[1]
        for i in range(n_members):
            alpha = fp[i, FP_ALPHA]
            inv_i = vec3(fp[i, FP_INV_I1], fp[i, FP_INV_I2], fp[i, FP_INV_I3])
            h_full = fp[i, FP_H]
            m2inv = fp[i, FP_M2INV]
            n_delay = ip[i, IP_DELAY_STEPS]
            n_steps = ip[i, IP_STEPS]
            offset = ip[i, IP_OFFSET]
            length = ip[i, IP_LEN]
            rec_slot = ip[i, IP_REC_SLOT]
            y = vec3(state[i, 0], state[i, 1], state[i, 2])
            k1 = vec3(deriv[i, 0], deriv[i, 1], deriv[i, 2])
            d_hist = delayed_cross(vec3(m0[i, 0], m0[i, 1], m0[i, 2]), inv_i)
            stop = ti.min(k_end, n_steps)
            if status[i] != STATUS_OK:
                stop = k_begin
            for k in range(k_begin, stop):
                h = h_full
                t_new = (k + 1) * h_full
                if k == n_steps - 1:
                    h = fp[i, FP_LAST]
                    t_new = t_final
                y_new = y
                f_new = k1
                if n_delay == 0:
                    ya = y + half * h * k1
                    k2 = rate(ya, delayed_cross(ya, inv_i), inv_i, alpha)
                    yb = y + half * h * k2
                    k3 = rate(yb, delayed_cross(yb, inv_i), inv_i, alpha)
                    yc = y + h * k3
                    k4 = rate(yc, delayed_cross(yc, inv_i), inv_i, alpha)
                    y_new = y + sixth * h * (k1 + two * (k2 + k3) + k4)
                    f_new = rate(y_new, delayed_cross(y_new, inv_i), inv_i, alpha)
                else:
                    d_mid = d_hist
                    d_end = d_hist
                    if k >= n_delay:
                        j0 = offset + (k - n_delay) % length
                        j1 = offset + (k - n_delay + 1) % length
                        y0 = vec3(buf[j0, 0], buf[j0, 1], buf[j0, 2])
                        f0 = vec3(buf[j0, 3], buf[j0, 4], buf[j0, 5])
                        y1 = vec3(buf[j1, 0], buf[j1, 1], buf[j1, 2])
                        f1 = vec3(buf[j1, 3], buf[j1, 4], buf[j1, 5])
                        if k == n_steps - 1:
                            th = h / h_full
                            d_mid = delayed_cross(
                                hermite(y0, f0, y1, f1, h_full, half * th), inv_i
                            )
                            d_end = delayed_cross(hermite(y0, f0, y1, f1, h_full, th), inv_i)
                        else:
                            y_mid = half * (y0 + y1) + (h_full * ti.cast(0.125, dt)) * (f0 - f1)
                            d_mid = delayed_cross(y_mid, inv_i)
                            d_end = delayed_cross(y1, inv_i)
                    k2 = rate(y + half * h * k1, d_mid, inv_i, alpha)
                    k3 = rate(y + half * h * k2, d_mid, inv_i, alpha)
                    k4 = rate(y + h * k3, d_end, inv_i, alpha)
                    y_new = y + sixth * h * (k1 + two * (k2 + k3) + k4)
                    f_new = rate(y_new, d_end, inv_i, alpha)
                    jw = offset + (k + 1) % length
                    for c in ti.static(range(3)):
                        buf[jw, c] = y_new[c]
                        buf[jw, 3 + c] = f_new[c]
                # Streaming features.
                q = y_new.dot(y_new) * m2inv
                if not (q < _BLOWUP_Q):  # also catches NaN
                    status[i] = STATUS_NONFINITE
                    break
                qrange[i, 0] = ti.min(qrange[i, 0], q)
                qrange[i, 1] = ti.max(qrange[i, 1], q)
                w = ti.min(n_windows - 1, ti.cast(t_new / t_final * n_windows, ti.i32))
                win_key[i, w] = ti.max(win_key[i, w], angle_key(y_new))
                if w == n_windows - 1:
                    last_amp[i, 0] = ti.max(last_amp[i, 0], ti.abs(y_new[1]))
                    last_amp[i, 1] = ti.max(last_amp[i, 1], ti.abs(y_new[2]))
                if y[1] < 0 and y_new[1] >= 0:
                    # Linear guess, then one Newton step on the Hermite cubic of M2.
                    th = y[1] / (y[1] - y_new[1])
                    for _ in ti.static(range(2)):
                        p = hermite(y, k1, y_new, f_new, h, th)
                        th2 = th * th
                        dp = (
                            (ti.cast(6.0, dt) * th2 - ti.cast(6.0, dt) * th) * (y[1] - y_new[1])
                            + (three * th2 - ti.cast(4.0, dt) * th + one) * h * k1[1]
                            + (three * th2 - two * th) * h * f_new[1]
                        )
                        if dp != 0:
                            th = ti.min(one, ti.max(ti.cast(0.0, dt), th - p[1] / dp))
                    cross_t[i, cross_n[i] % n_cross] = t_new - h + th * h
                    cross_n[i] += 1
                if rec_slot >= 0 and (k + 1) % rec_stride == 0:
                    s = (k + 1) // rec_stride
                    if s < rec.shape[1]:
                        for c in ti.static(range(3)):
                            rec[rec_slot, s, c] = y_new[c]
                y = y_new
                k1 = f_new
            for c in ti.static(range(3)):
                state[i, c] = y[c]
                deriv[i, c] = k1[c]

    class _Kernels:
        pass

    kernels = _Kernels()
    kernels.advance = advance
    kernels.dtype = dtype
    # The CPU kernel (members in SIMD lanes); Taichi compiles each kernel at its first launch.
    kernels.lanes = LANES[dtype]
    kernels.advance_lanes = get_lane_kernels(dtype, kernels.lanes).advance_lanes
    return kernels


@functools.cache
def get_lane_kernels(dtype: str, lanes: int):
    """Compile-once factory of the lane kernel (arch=cpu): ``advance_lanes``.

    Members come in groups of ``lanes``; every per-member quantity is a vector over the group
    (``ti.types.vector(lanes, dt)``), so LLVM emits one SIMD instruction per operation for the
    whole group. Each lane's arithmetic is its own: per-lane differences (history phase, the
    final shorter step, finished or stopped lanes, lanes with N_max - 1 delay steps) are selects,
    never branches, so a member's result does not depend on its lane-mates. Rare per-lane
    events (window change, M2 zero crossing, blow-up, recording) run in a scalar branch that
    reads and writes only that lane.

    Must be compiled with ``real_matrix_scalarize = False`` (see
    ``delaymap.integrate._vector_codegen``): scalarised, LLVM does not vectorise across lanes.
    """
    dt = ti.f64 if dtype == "float64" else ti.f32
    L = lanes
    V = ti.types.vector(L, dt)
    VI = ti.types.vector(L, ti.i32)

    # Vector constants only: a Python float times a vector crashes the non-scalarised codegen
    # in float32 (Taichi 1.7).
    @ti.func
    def splat(x):
        return V([ti.cast(x, dt) for _ in ti.static(range(L))])

    @ti.func
    def splat_i(x):
        return VI([x for _ in ti.static(range(L))])

    @ti.func
    def cross(a0, a1, a2, b0, b1, b2):
        return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0

    @ti.func
    def rate(y0, y1, y2, d0, d1, d2, i1, i2, i3, alpha):
        """f = M x (Omega + alpha D) = M x Omega + alpha M x D, D = M~ x Omega~ given."""
        return cross(y0, y1, y2, y0 * i1 + alpha * d0, y1 * i2 + alpha * d1,
                     y2 * i3 + alpha * d2)

    @ti.func
    def selfcross(y0, y1, y2, i1, i2, i3):
        return cross(y0, y1, y2, y0 * i1, y1 * i2, y2 * i3)

    @ti.func
    def window_of(k, n_steps, h_full, t_final, n_windows):
        """Window of node k + 1 (scalar), as the scalar kernel computes it."""
        t_new = (k + 1) * h_full
        if k == n_steps - 1:
            t_new = t_final
        return ti.min(n_windows - 1, ti.cast(t_new / t_final * n_windows, ti.i32))

    @ti.func
    def next_switch(k, w, n_steps, h_full, t_final, n_windows):
        """A step k' > k not after the first one whose new node lies in a window after w.

        Starts a little below the estimate and steps up; an early k' only makes the caller look
        again (the window has not changed then). Fixed trip counts: ``while`` loops miscompile
        (never end) in the vector codegen of Taichi 1.7.
        """
        ks = _NEVER
        if w < n_windows - 1:
            guess = ti.cast((w + 1) * (t_final / n_windows) / h_full, ti.i32) - 3
            ks = ti.max(k + 1, ti.min(guess, n_steps - 1))
            for _ in ti.static(range(_SWITCH_TRIES)):
                if ks < n_steps - 1:
                    if window_of(ks, n_steps, h_full, t_final, n_windows) <= w:
                        ks += 1
        return ks

    @ti.kernel
    def advance_lanes(
        k_begin: ti.i32,
        k_end: ti.i32,
        t_final: dt,
        n_windows: ti.i32,
        rec_stride: ti.i32,
        gsc: ti.types.ndarray(dtype=ti.i32, ndim=2),
        gfp: ti.types.ndarray(dtype=V, ndim=2),
        gip: ti.types.ndarray(dtype=VI, ndim=2),
        state: ti.types.ndarray(dtype=V, ndim=2),
        buf: ti.types.ndarray(dtype=V, ndim=2),
        win_key: ti.types.ndarray(dtype=V, ndim=2),
        acc: ti.types.ndarray(dtype=V, ndim=2),
        wtrack: ti.types.ndarray(dtype=VI, ndim=2),
        cross_t: ti.types.ndarray(dtype=V, ndim=2),
        cross_n: ti.types.ndarray(dtype=VI, ndim=1),
        status: ti.types.ndarray(dtype=VI, ndim=1),
        rec: ti.types.ndarray(dtype=dt, ndim=3),
    ):
        n_cross = cross_t.shape[1]
        # Taichi 1.7 gives each CPU task at least 512 iterations of the parallel loop, which
        # leaves a core idle below ~1000 groups; a group-iteration runs a whole block of steps,
        # so the loop runs over TASK_PAD slots per group and only the first slot works.
        for slot in range(gsc.shape[0] * TASK_PAD):
            if slot % TASK_PAD == 0:
                g = slot // TASK_PAD
                off = gsc[g, GS_OFFSET]
                ring = gsc[g, GS_LEN]
                n_max = gsc[g, GS_NMAX]
                mixed = gsc[g, GS_MIXED]
                is_ode = gsc[g, GS_ODE]
                has_rec = gsc[g, GS_REC]
                stop = ti.min(k_end, gsc[g, GS_STEPS])
                alpha = gfp[g, LF_ALPHA]
                i1, i2, i3 = gfp[g, LF_INV1], gfp[g, LF_INV2], gfp[g, LF_INV3]
                h_full = gfp[g, LF_H]
                h_last = gfp[g, LF_LAST]
                m2inv = gfp[g, LF_M2INV]
                dh0, dh1, dh2 = gfp[g, LF_DH1], gfp[g, LF_DH2], gfp[g, LF_DH3]
                n_delay = gip[g, LI_DELAY]
                n_steps = gip[g, LI_STEPS]
                rec_slot = gip[g, LI_REC]
                stat = status[g]
                end = ti.select(stat == STATUS_OK, n_steps, splat_i(0))
                short = n_delay < splat_i(n_max)
                half, sixth, two = splat(0.5), splat(1.0 / 6.0), splat(2.0)
                zero = splat(0.0)
                one_i, zero_i = splat_i(1), splat_i(0)
                blowup = splat(_BLOWUP_Q)
                y0, y1, y2 = state[g, 0], state[g, 1], state[g, 2]
                f0, f1, f2 = state[g, 3], state[g, 4], state[g, 5]
                wkey, amp2, amp3 = acc[g, AC_KEY], acc[g, AC_AMP2], acc[g, AC_AMP3]
                qmin, qmax = acc[g, AC_QMIN], acc[g, AC_QMAX]
                wcur, wswitch = wtrack[g, WT_CUR], wtrack[g, WT_SWITCH]
                cnt = cross_n[g]
                if k_begin == 0 and is_ode == 0:  # node 0; the rest of the ring starts as zeros
                    buf[off, 0], buf[off, 1], buf[off, 2] = y0, y1, y2
                    buf[off, 3], buf[off, 4], buf[off, 5] = h_full * f0, h_full * f1, h_full * f2
                # Regular Hermite weights of the delayed midpoint (full steps), kept in registers.
                wr0, wr1 = gfp[g, LF_WMID], gfp[g, LF_WMID + 1]
                wr2, wr3 = gfp[g, LF_WMID + 2], gfp[g, LF_WMID + 3]
                # From k_tail on some lane takes its final step or has finished: per-lane selects
                # of h and of the weights. Before n_max some lane still reads the constant history.
                k_tail = (n_steps - splat_i(1)).min()
                # Ring rows of nodes k - N_max, k - N_max + 1, k - N_max + 2 and k + 1.
                ja = ((k_begin - n_max) % ring + ring) % ring
                jb = (ja + 1) % ring
                jc = (ja + 2) % ring
                jw = (k_begin + 1) % ring
                for k in range(k_begin, stop):
                    kv = splat_i(k)
                    active = kv < end
                    is_last = kv == n_steps - splat_i(1)
                    tail = k >= k_tail
                    h = h_full
                    if tail:
                        h = ti.select(is_last, h_last, h_full)
                    hh = half * h
                    h6 = sixth * h
                    n0, n1, n2 = y0, y1, y2
                    g0, g1, g2 = f0, f1, f2
                    if is_ode:
                        a0, a1, a2 = y0 + hh * f0, y1 + hh * f1, y2 + hh * f2
                        d0, d1, d2 = selfcross(a0, a1, a2, i1, i2, i3)
                        k20, k21, k22 = rate(a0, a1, a2, d0, d1, d2, i1, i2, i3, alpha)
                        a0, a1, a2 = y0 + hh * k20, y1 + hh * k21, y2 + hh * k22
                        d0, d1, d2 = selfcross(a0, a1, a2, i1, i2, i3)
                        k30, k31, k32 = rate(a0, a1, a2, d0, d1, d2, i1, i2, i3, alpha)
                        a0, a1, a2 = y0 + h * k30, y1 + h * k31, y2 + h * k32
                        d0, d1, d2 = selfcross(a0, a1, a2, i1, i2, i3)
                        k40, k41, k42 = rate(a0, a1, a2, d0, d1, d2, i1, i2, i3, alpha)
                        n0 = y0 + h6 * (f0 + two * (k20 + k30) + k40)
                        n1 = y1 + h6 * (f1 + two * (k21 + k31) + k41)
                        n2 = y2 + h6 * (f2 + two * (k22 + k32) + k42)
                        d0, d1, d2 = selfcross(n0, n1, n2, i1, i2, i3)
                        g0, g1, g2 = rate(n0, n1, n2, d0, d1, d2, i1, i2, i3, alpha)
                    else:
                        # Nodes (y, h f) at the ends of the delayed interval.
                        ya0, ya1, ya2 = buf[off + ja, 0], buf[off + ja, 1], buf[off + ja, 2]
                        fa0, fa1, fa2 = buf[off + ja, 3], buf[off + ja, 4], buf[off + ja, 5]
                        yb0, yb1, yb2 = buf[off + jb, 0], buf[off + jb, 1], buf[off + jb, 2]
                        fb0, fb1, fb2 = buf[off + jb, 3], buf[off + jb, 4], buf[off + jb, 5]
                        if mixed:
                            yc0, yc1, yc2 = buf[off + jc, 0], buf[off + jc, 1], buf[off + jc, 2]
                            fc0, fc1, fc2 = buf[off + jc, 3], buf[off + jc, 4], buf[off + jc, 5]
                            ya0, ya1, ya2 = (ti.select(short, yb0, ya0), ti.select(short, yb1, ya1),
                                             ti.select(short, yb2, ya2))
                            fa0, fa1, fa2 = (ti.select(short, fb0, fa0), ti.select(short, fb1, fa1),
                                             ti.select(short, fb2, fa2))
                            yb0, yb1, yb2 = (ti.select(short, yc0, yb0), ti.select(short, yc1, yb1),
                                             ti.select(short, yc2, yb2))
                            fb0, fb1, fb2 = (ti.select(short, fc0, fb0), ti.select(short, fc1, fb1),
                                             ti.select(short, fc2, fb2))
                        # The selects only pick values; the arithmetic after them is the same code
                        # for every lane and every phase, so a lane's result never depends on
                        # whether its mates are in their tail or history phase.
                        wm0, wm1, wm2, wm3 = wr0, wr1, wr2, wr3
                        e0, e1, e2 = yb0, yb1, yb2
                        if tail:
                            wm0 = ti.select(is_last, gfp[g, LF_WMID_LAST], wr0)
                            wm1 = ti.select(is_last, gfp[g, LF_WMID_LAST + 1], wr1)
                            wm2 = ti.select(is_last, gfp[g, LF_WMID_LAST + 2], wr2)
                            wm3 = ti.select(is_last, gfp[g, LF_WMID_LAST + 3], wr3)
                            we0, we1 = gfp[g, LF_WEND_LAST], gfp[g, LF_WEND_LAST + 1]
                            we2, we3 = gfp[g, LF_WEND_LAST + 2], gfp[g, LF_WEND_LAST + 3]
                            e0 = ti.select(
                                is_last, we0 * ya0 + we1 * fa0 + we2 * yb0 + we3 * fb0, yb0)
                            e1 = ti.select(
                                is_last, we0 * ya1 + we1 * fa1 + we2 * yb1 + we3 * fb1, yb1)
                            e2 = ti.select(
                                is_last, we0 * ya2 + we1 * fa2 + we2 * yb2 + we3 * fb2, yb2)
                        m0 = wm0 * ya0 + wm1 * fa0 + wm2 * yb0 + wm3 * fb0
                        m1 = wm0 * ya1 + wm1 * fa1 + wm2 * yb1 + wm3 * fb1
                        m2 = wm0 * ya2 + wm1 * fa2 + wm2 * yb2 + wm3 * fb2
                        dm0, dm1, dm2 = selfcross(m0, m1, m2, i1, i2, i3)
                        de0, de1, de2 = selfcross(e0, e1, e2, i1, i2, i3)
                        if k < n_max:
                            in_hist = kv < n_delay
                            dm0 = ti.select(in_hist, dh0, dm0)
                            dm1 = ti.select(in_hist, dh1, dm1)
                            dm2 = ti.select(in_hist, dh2, dm2)
                            de0 = ti.select(in_hist, dh0, de0)
                            de1 = ti.select(in_hist, dh1, de1)
                            de2 = ti.select(in_hist, dh2, de2)
                        k20, k21, k22 = rate(y0 + hh * f0, y1 + hh * f1, y2 + hh * f2,
                                             dm0, dm1, dm2, i1, i2, i3, alpha)
                        k30, k31, k32 = rate(y0 + hh * k20, y1 + hh * k21, y2 + hh * k22,
                                             dm0, dm1, dm2, i1, i2, i3, alpha)
                        k40, k41, k42 = rate(y0 + h * k30, y1 + h * k31, y2 + h * k32,
                                             de0, de1, de2, i1, i2, i3, alpha)
                        n0 = y0 + h6 * (f0 + two * (k20 + k30) + k40)
                        n1 = y1 + h6 * (f1 + two * (k21 + k31) + k41)
                        n2 = y2 + h6 * (f2 + two * (k22 + k32) + k42)
                        g0, g1, g2 = rate(n0, n1, n2, de0, de1, de2, i1, i2, i3, alpha)
                        # Lanes past their end write too: nothing reads their ring any more.
                        buf[off + jw, 0] = n0
                        buf[off + jw, 1] = n1
                        buf[off + jw, 2] = n2
                        buf[off + jw, 3] = h_full * g0
                        buf[off + jw, 4] = h_full * g1
                        buf[off + jw, 5] = h_full * g2
                    # Streaming features, every lane; masked by `commit`.
                    q = (n0 * n0 + n1 * n1 + n2 * n2) * m2inv
                    ok = q < blowup  # false for NaN too
                    commit = active & ok
                    bad = active & (ok == 0)
                    rho2 = n1 * n1 + n2 * n2
                    s = rho2 / (rho2 + n0 * n0)
                    key = ti.select(n0 < zero, two - s, s)
                    up = commit & (y1 < zero) & (n1 >= zero)
                    switch = commit & (kv >= wswitch)
                    event = bad | up | switch
                    record = has_rec != 0 and (k + 1) % rec_stride == 0
                    # (a comparison mask cannot be reduced directly in the vector codegen)
                    if ti.select(event, one_i, zero_i).max() != 0 or record:
                        # Elements of comparison masks must not be read directly either: the
                        # kernel then silently does nothing. i32 copies are safe.
                        bad_i = ti.select(bad, one_i, zero_i)
                        switch_i = ti.select(switch, one_i, zero_i)
                        up_i = ti.select(up, one_i, zero_i)
                        commit_i = ti.select(commit, one_i, zero_i)
                        for l in ti.static(range(L)):
                            if bad_i[l] != 0:
                                stat[l] = STATUS_NONFINITE
                                end[l] = k
                            if switch_i[l] != 0:
                                w_new = window_of(k, n_steps[l], h_full[l], t_final, n_windows)
                                if w_new != wcur[l]:
                                    win_key[g, wcur[l]][l] = wkey[l]
                                    wkey[l] = ti.cast(0.0, dt)
                                    amp2[l] = ti.cast(0.0, dt)
                                    amp3[l] = ti.cast(0.0, dt)
                                    wcur[l] = w_new
                                wswitch[l] = next_switch(k, w_new, n_steps[l], h_full[l], t_final,
                                                         n_windows)
                            if up_i[l] != 0:
                                # Linear guess, then Newton on the Hermite cubic of M2 (2 steps).
                                c1, c2, c3 = ti.cast(1.0, dt), ti.cast(2.0, dt), ti.cast(3.0, dt)
                                c4, c6 = ti.cast(4.0, dt), ti.cast(6.0, dt)
                                hl = h[l]
                                p0, p1 = y1[l], n1[l]
                                q0, q1 = hl * f1[l], hl * g1[l]
                                th = p0 / (p0 - p1)
                                for _ in ti.static(range(2)):
                                    t2 = th * th
                                    t3 = t2 * th
                                    p = ((c2 * t3 - c3 * t2 + c1) * p0 + (t3 - c2 * t2 + th) * q0
                                         + (c3 * t2 - c2 * t3) * p1 + (t3 - t2) * q1)
                                    dp = ((c6 * t2 - c6 * th) * (p0 - p1)
                                          + (c3 * t2 - c4 * th + c1) * q0
                                          + (c3 * t2 - c2 * th) * q1)
                                    if dp != 0:
                                        th = ti.min(c1, ti.max(ti.cast(0.0, dt), th - p / dp))
                                t_new = (k + 1) * h_full[l]
                                if k == n_steps[l] - 1:
                                    t_new = t_final
                                cross_t[g, cnt[l] % n_cross][l] = t_new - hl + th * hl
                                cnt[l] += 1
                            if record and rec_slot[l] >= 0 and commit_i[l] != 0:
                                sr = (k + 1) // rec_stride
                                if sr < rec.shape[1]:
                                    rec[rec_slot[l], sr, 0] = n0[l]
                                    rec[rec_slot[l], sr, 1] = n1[l]
                                    rec[rec_slot[l], sr, 2] = n2[l]
                    qmin = ti.select(commit, ti.min(qmin, q), qmin)
                    qmax = ti.select(commit, ti.max(qmax, q), qmax)
                    wkey = ti.select(commit, ti.max(wkey, key), wkey)
                    amp2 = ti.select(commit, ti.max(amp2, ti.max(n1, zero - n1)), amp2)
                    amp3 = ti.select(commit, ti.max(amp3, ti.max(n2, zero - n2)), amp3)
                    y0, y1, y2 = ti.select(commit, n0, y0), ti.select(commit, n1, y1), ti.select(
                        commit, n2, y2)
                    f0, f1, f2 = ti.select(commit, g0, f0), ti.select(commit, g1, f1), ti.select(
                        commit, g2, f2)
                    ja = jb
                    jb = jc
                    jc += 1
                    if jc == ring:
                        jc = 0
                    jw += 1
                    if jw == ring:
                        jw = 0
                state[g, 0], state[g, 1], state[g, 2] = y0, y1, y2
                state[g, 3], state[g, 4], state[g, 5] = f0, f1, f2
                acc[g, AC_KEY], acc[g, AC_AMP2], acc[g, AC_AMP3] = wkey, amp2, amp3
                acc[g, AC_QMIN], acc[g, AC_QMAX] = qmin, qmax
                wtrack[g, WT_CUR], wtrack[g, WT_SWITCH] = wcur, wswitch
                cross_n[g] = cnt
                status[g] = stat

    class _LaneKernels:
        pass

    kernels = _LaneKernels()
    kernels.advance_lanes = advance_lanes
    kernels.dtype = dtype
    kernels.lanes = lanes
    return kernels
