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

Streaming features, per member: per window of [0, T] the maximum of a monotone key of the
deviation angle (see :data:`ANGLE_KEY_DOC`), max |M2| and |M3| in the last window, the times of the
last C upward zero crossings of M2 (ring) and their count, min and max of |M|^2 / m^2, status.
"""



import functools

import taichi as ti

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


@functools.cache
def get_kernels(dtype: str):
    """Compile-once factory: the kernels for ``dtype`` ("float64" or "float32").

    Returns an object with the kernel ``advance``. Everything per member (tau, alpha, m,
    inertia, step) is read from ndarrays, so one compiled kernel serves every grid and chunk.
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
    return kernels
