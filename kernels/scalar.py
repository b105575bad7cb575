"""The scalar layout (GPU arches): one member per thread, one flat ring-buffer table.

Node k of member i lives in row ``offset_i + k mod L_i`` of one flat table, ``L_i = N_i + 2``;
a row holds (M, h dM/dt). Members with tau = 0 take no rows. The scheme and the bookkeeping are
the ones of :mod:`delaymap.kernels.core`, in the same operation order as the lane layout, so a
member gets the same bits in both layouts (tested on arch=cpu).

Compile settings (owned here, :meth:`ScalarKernel.compiling`): no fast-math, for the same
path-independent bits as the lane layout.
"""


import functools
from dataclasses import dataclass

import taichi as ti

from . import core
from .tables import ACCUMULATORS, INT_PARAMS, SCALAR_RING, STATE, WINDOW_TRACK, float_params


@dataclass(frozen=True)
class ScalarKernel:
    """The compiled scalar kernel of one (dtype, model): ``advance`` and its table layout."""

    advance: object
    dtype: str
    model: object
    lanes: int = 1

    @property
    def float_params(self):
        return float_params(self.model)

    def compiling(self):
        """This kernel's compile settings, to hold around its launches (see the module doc)."""
        return core.compile_settings(fast_math=False)


@functools.cache
def get_scalar_kernel(dtype: str, model) -> ScalarKernel:
    """Compile-once factory of the scalar kernel for ``dtype`` and ``model``."""
    dt = ti.f64 if dtype == "float64" else ti.f32
    fpc = float_params(model)
    n_par, n_prep = len(model.params), model.n_prepared
    P0, D0 = fpc.at("model"), fpc.at("d_hist")
    F_H, F_LAST, F_M2INV = fpc.at("h"), fpc.at("last"), fpc.at("m2inv")
    W_MID, W_MID_LAST, W_END_LAST = fpc.at("w_mid"), fpc.at("w_mid_last"), fpc.at("w_end_last")
    I_DELAY, I_STEPS, I_REC = INT_PARAMS.at("delay"), INT_PARAMS.at("steps"), INT_PARAMS.at("rec")
    R_OFF, R_RING = INT_PARAMS.size + SCALAR_RING.at("offset"), INT_PARAMS.size + SCALAR_RING.at(
        "ring")
    A_KEY, A_AMP2, A_AMP3 = ACCUMULATORS.at("key"), ACCUMULATORS.at("amp2"), ACCUMULATORS.at(
        "amp3")
    A_QMIN, A_QMAX = ACCUMULATORS.at("qmin"), ACCUMULATORS.at("qmax")
    Y0, F0 = STATE.at("y"), STATE.at("f")
    W_CUR, W_SWITCH = WINDOW_TRACK.at("cur"), WINDOW_TRACK.at("switch")
    sf = core.scalar_funcs(dtype)

    @ti.kernel
    def advance(
        k_begin: ti.i32,
        k_end: ti.i32,
        t_final: dt,
        n_windows: ti.i32,
        rec_stride: ti.i32,
        fp: ti.types.ndarray(dtype=dt, ndim=2),
        ip: ti.types.ndarray(dtype=ti.i32, ndim=2),
        state: ti.types.ndarray(dtype=dt, ndim=2),
        buf: ti.types.ndarray(dtype=dt, ndim=2),
        win_key: ti.types.ndarray(dtype=dt, ndim=2),
        acc: ti.types.ndarray(dtype=dt, ndim=2),
        wtrack: ti.types.ndarray(dtype=ti.i32, ndim=2),
        cross_t: ti.types.ndarray(dtype=dt, ndim=2),
        cross_n: ti.types.ndarray(dtype=ti.i32, ndim=1),
        status: ti.types.ndarray(dtype=ti.i32, ndim=1),
        rec: ti.types.ndarray(dtype=dt, ndim=3),
    ):
        half, sixth = ti.cast(0.5, dt), ti.cast(1.0 / 6.0, dt)
        two, zero = ti.cast(2.0, dt), ti.cast(0.0, dt)
        n_cross = cross_t.shape[1]
        for i in range(fp.shape[0]):
            p = [fp[i, P0 + j] for j in ti.static(range(n_par))]
            d_hist = [fp[i, D0 + j] for j in ti.static(range(n_prep))]
            h_full = fp[i, F_H]
            h_last = fp[i, F_LAST]
            m2inv = fp[i, F_M2INV]
            n_delay = ip[i, I_DELAY]
            n_steps = ip[i, I_STEPS]
            rec_slot = ip[i, I_REC]
            off = ip[i, R_OFF]
            ring = ip[i, R_RING]
            y = (state[i, Y0], state[i, Y0 + 1], state[i, Y0 + 2])
            f = (state[i, F0], state[i, F0 + 1], state[i, F0 + 2])
            wkey, amp2, amp3 = acc[i, A_KEY], acc[i, A_AMP2], acc[i, A_AMP3]
            qmin, qmax = acc[i, A_QMIN], acc[i, A_QMAX]
            wcur, wswitch = wtrack[i, W_CUR], wtrack[i, W_SWITCH]
            cnt = cross_n[i]
            stat = status[i]
            if k_begin == 0 and n_delay > 0:  # node 0; the rest of the ring starts as zeros
                hf0 = core.scale(h_full, f)
                for c in ti.static(range(3)):
                    buf[off, c] = y[c]
                    buf[off, 3 + c] = hf0[c]
            w_mid = [fp[i, W_MID + j] for j in ti.static(range(4))]
            stop = ti.min(k_end, n_steps)
            if stat != core.STATUS_OK:
                stop = k_begin
            for k in range(k_begin, stop):
                is_last = k == n_steps - 1
                h = h_full
                if is_last:
                    h = h_last
                hh = half * h
                h6 = sixth * h
                y_new, f_new = y, f
                if n_delay == 0:
                    core.assign((y_new, f_new), core.rk4_ode(model, y, f, h, hh, h6, two, p))
                else:
                    d_mid, d_end = d_hist, d_hist
                    if k >= n_delay:
                        ja = off + (k - n_delay) % ring
                        jb = off + (k - n_delay + 1) % ring
                        ya = [buf[ja, c] for c in ti.static(range(3))]
                        fa = [buf[ja, 3 + c] for c in ti.static(range(3))]
                        yb = [buf[jb, c] for c in ti.static(range(3))]
                        fb = [buf[jb, 3 + c] for c in ti.static(range(3))]
                        wm = w_mid
                        e = yb
                        if is_last:
                            wl = [fp[i, W_MID_LAST + j] for j in ti.static(range(4))]
                            we = [fp[i, W_END_LAST + j] for j in ti.static(range(4))]
                            core.assign((wm, e), (wl, core.hermite_point(we, ya, fa, yb, fb)))
                        core.assign((d_mid, d_end), (
                            model.prepare(core.let(core.hermite_point(wm, ya, fa, yb, fb)), p),
                            model.prepare(e, p)))
                    core.assign((y_new, f_new), core.rk4_delayed(model, y, f, h, hh, h6, two,
                                                                 d_mid, d_end, p))
                    jw = off + (k + 1) % ring
                    hf = core.scale(h_full, f_new)
                    for c in ti.static(range(3)):
                        buf[jw, c] = y_new[c]
                        buf[jw, 3 + c] = hf[c]
                # Streaming features.
                q = core.norm2(y_new) * m2inv
                if not (q < sf.blowup):  # also catches NaN
                    stat = sf.failure_status(q)
                    break
                key = core.angle_key(y_new, two, zero)
                if k >= wswitch:
                    w_new = sf.window_of(k, n_steps, h_full, t_final, n_windows)
                    if w_new != wcur:
                        win_key[i, wcur] = wkey
                        wkey = zero
                        amp2 = zero
                        amp3 = zero
                        wcur = w_new
                    wswitch = sf.next_switch(k, w_new, n_steps, h_full, t_final, n_windows)
                if y[1] < zero and y_new[1] >= zero:
                    th = sf.refine_crossing(y[1], y_new[1], h * f[1], h * f_new[1])
                    t_new = sf.node_time(k, n_steps, h_full, t_final)
                    cross_t[i, cnt % n_cross] = t_new - h + th * h
                    cnt += 1
                if rec_slot >= 0 and (k + 1) % rec_stride == 0:
                    sr = (k + 1) // rec_stride
                    if sr < rec.shape[1]:
                        for c in ti.static(range(3)):
                            rec[rec_slot, sr, c] = y_new[c]
                qmin = ti.min(qmin, q)
                qmax = ti.max(qmax, q)
                wkey = ti.max(wkey, key)
                amp2 = ti.max(amp2, ti.max(y_new[1], zero - y_new[1]))
                amp3 = ti.max(amp3, ti.max(y_new[2], zero - y_new[2]))
                core.assign((y, f), (y_new, f_new))
            for c in ti.static(range(3)):
                state[i, Y0 + c] = y[c]
                state[i, F0 + c] = f[c]
            acc[i, A_KEY], acc[i, A_AMP2], acc[i, A_AMP3] = wkey, amp2, amp3
            acc[i, A_QMIN], acc[i, A_QMAX] = qmin, qmax
            wtrack[i, W_CUR], wtrack[i, W_SWITCH] = wcur, wswitch
            cross_n[i] = cnt
            status[i] = stat

    return ScalarKernel(advance=advance, dtype=dtype, model=model)
