"""The scalar layout (GPU arches): one member per thread, one flat ring-buffer table.

Node k of member i lives in row ``offset_i + k mod L_i`` of one flat table, ``L_i = N_i + 2``;
a row holds (M, h dM/dt) (and, with ``lyapunov``, a row of the tangent ring holds the two
tangent vectors and h times their derivatives). Members with tau = 0 take no rows. The scheme
and the bookkeeping are the ones of :mod:`delaymap.kernels.core`, in the same operation order as
the lane layout, so a member gets the same bits in both layouts (tested on arch=cpu).

Compile settings (owned here, :meth:`ScalarKernel.compiling`): no fast-math, for the same
path-independent bits as the lane layout.
"""

import functools
from dataclasses import dataclass

import taichi as ti

from ..models.base import bind_select, bind_sqrt
from . import core
from .offsets import kernel_offsets
from .tables import LYAP_SUMS, float_params


@dataclass(frozen=True)
class ScalarKernel:
    """The compiled scalar kernel of one (dtype, model, lyapunov): ``advance`` and its tables."""

    advance: object
    dtype: str
    model: object
    lyapunov: bool
    lanes: int = 1

    @property
    def float_params(self):
        return float_params(self.model)

    def compiling(self):
        """This kernel's compile settings, to hold around its launches (see the module doc)."""
        return core.compile_settings(fast_math=False)


@functools.cache
def get_scalar_kernel(dtype: str, model, lyapunov: bool = False) -> ScalarKernel:
    """Compile-once factory of the scalar kernel for ``dtype``, ``model`` and, with
    ``lyapunov``, the variational equation for the two largest Lyapunov exponents."""
    dt = ti.f64 if dtype == "float64" else ti.f32
    lyap = bool(lyapunov)
    o = kernel_offsets(model, bool(lyapunov))  # column offsets, static switches
    geo = model.geometry  # what is measured on the state (never named here)
    n = o.n
    sf = core.scalar_funcs(dtype)
    bind_sqrt(ti.sqrt)  # for models whose right-hand side takes a square root
    bind_select(ti.select)  # for the geometry's selects (the deviation key)

    @ti.kernel
    def advance(
        k_begin: ti.i32,
        k_end: ti.i32,
        t_final: dt,
        t_start: dt,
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
        tstate: ti.types.ndarray(dtype=dt, ndim=2),
        tbuf: ti.types.ndarray(dtype=dt, ndim=2),
        lyf: ti.types.ndarray(dtype=dt, ndim=2),
        att: ti.types.ndarray(dtype=dt, ndim=2),
        sec: ti.types.ndarray(dtype=dt, ndim=2),
        cross3_n: ti.types.ndarray(dtype=ti.i32, ndim=1),
    ):
        half, sixth = ti.cast(0.5, dt), ti.cast(1.0 / 6.0, dt)
        one, two, zero = ti.cast(1.0, dt), ti.cast(2.0, dt), ti.cast(0.0, dt)
        n_cross = cross_t.shape[1]
        S_T3, S_P3 = 2 * n_cross, 3 * n_cross  # section table: p2 (2 C) | t3 (C) | p3 (2 C)
        for i in range(fp.shape[0]):
            p = [fp[i, o.P0 + j] for j in ti.static(range(o.n_par))]
            d_hist = [fp[i, o.D0 + j] for j in ti.static(range(o.n_prep))]
            y_hist = [fp[i, o.YH + c] for c in ti.static(range(n))]
            h_full = fp[i, o.F_H]
            h_last = fp[i, o.F_LAST]
            m2inv = fp[i, o.F_M2INV]
            t_att = fp[i, o.F_TATT]
            n_delay = ip[i, o.I_DELAY]
            n_steps = ip[i, o.I_STEPS]
            rec_slot = ip[i, o.I_REC]
            k_first = ti.max(k_begin, ip[i, o.I_FIRST])  # a continued member starts at its node
            off = ip[i, o.R_OFF]
            ring = ip[i, o.R_RING]
            y = [state[i, o.Y0 + c] for c in ti.static(range(n))]
            f = [state[i, o.F0 + c] for c in ti.static(range(n))]
            wkey, amp2, amp3 = acc[i, o.A_KEY], acc[i, o.A_AMP2], acc[i, o.A_AMP3]
            qmin, qmax = acc[i, o.A_QMIN], acc[i, o.A_QMAX]
            wcur, wswitch = wtrack[i, o.W_CUR], wtrack[i, o.W_SWITCH]
            cnt = cross_n[i]
            cnt3 = cross3_n[i]
            stat = status[i]
            msum = [att[i, o.AT_MSUM + c] for c in ti.static(range(n))]
            mspan = att[i, o.AT_SPAN]
            mmin = [att[i, o.AT_MMIN + c] for c in ti.static(range(n))]
            mmax = [att[i, o.AT_MMAX + c] for c in ti.static(range(n))]
            u1 = [tstate[i * o.T_ROW, o.TS_U1 + c] for c in ti.static(range(n))]
            l1 = [tstate[i * o.T_ROW, o.TS_L1 + c] for c in ti.static(range(n))]
            u2 = [tstate[i * o.T_ROW, o.TS_U2 + c] for c in ti.static(range(n))]
            l2 = [tstate[i * o.T_ROW, o.TS_L2 + c] for c in ti.static(range(n))]
            u1h = [tstate[i * o.T_ROW, o.TS_H1 + c] for c in ti.static(range(n))]
            u2h = [tstate[i * o.T_ROW, o.TS_H2 + c] for c in ti.static(range(n))]
            if k_first == 0 and n_delay > 0:  # node 0; the rest of the ring starts as zeros
                hf0 = core.scale(h_full, f)
                for c in ti.static(range(n)):
                    buf[off, c] = y[c]
                    buf[off, n + c] = hf0[c]
                if ti.static(lyap):
                    hl10, hl20 = core.scale(h_full, l1), core.scale(h_full, l2)
                    for c in ti.static(range(n)):
                        tbuf[off, o.TR_U1 + c] = u1[c]
                        tbuf[off, o.TR_L1 + c] = hl10[c]
                        tbuf[off, o.TR_U2 + c] = u2[c]
                        tbuf[off, o.TR_L2 + c] = hl20[c]
            w_mid = [fp[i, o.W_MID + j] for j in ti.static(range(4))]
            stop = ti.min(k_end, n_steps)
            if stat != core.STATUS_OK:
                stop = k_first
            # The singular observable at the current node and at the step's stages.
            s_node, s_mid, s_end, s_new = one, one, one, one
            for k in range(k_first, stop):
                is_last = k == n_steps - 1
                h = h_full
                if is_last:
                    h = h_last
                    for c in ti.static(range(n)):  # the last node on the step grid
                        state[i, o.YG + c] = y[c]
                        state[i, o.FG + c] = f[c]
                    if ti.static(lyap):
                        for c in ti.static(range(n)):
                            tstate[i, o.TS_G1 + c] = u1[c]
                            tstate[i, o.TS_GL1 + c] = l1[c]
                            tstate[i, o.TS_G2 + c] = u2[c]
                            tstate[i, o.TS_GL2 + c] = l2[c]
                hh = half * h
                h6 = sixth * h
                y_new, f_new = y, f
                u1n, l1n, u2n, l2n = u1, l1, u2, l2
                regular = one  # the model's singular observable, least over the stages (> 0)
                if n_delay == 0:
                    st = core.rk4_ode_stages(model, y, f, h, hh, h6, two, p)
                    core.assign((y_new, f_new), (st[0], st[1]))
                    if ti.static(lyap):
                        core.assign((u1n, l1n), core.rk4_tangent_ode(
                            model, u1, l1, h, hh, h6, two, st[2], st[0], p))
                        core.assign((u2n, l2n), core.rk4_tangent_ode(
                            model, u2, l2, h, hh, h6, two, st[2], st[0], p))
                else:
                    d_mid, d_end = d_hist, d_hist
                    m_raw, e_raw = y_hist, y_hist
                    um1, ue1, um2, ue2 = u1h, u1h, u2h, u2h
                    if k >= n_delay:
                        ja = off + (k - n_delay) % ring
                        jb = off + (k - n_delay + 1) % ring
                        ya = [buf[ja, c] for c in ti.static(range(n))]
                        fa = [buf[ja, n + c] for c in ti.static(range(n))]
                        yb = [buf[jb, c] for c in ti.static(range(n))]
                        fb = [buf[jb, n + c] for c in ti.static(range(n))]
                        wm = w_mid
                        e = yb
                        if is_last:
                            wl = [fp[i, o.W_MID_LAST + j] for j in ti.static(range(4))]
                            we = [fp[i, o.W_END_LAST + j] for j in ti.static(range(4))]
                            core.assign((wm, e), (wl, core.hermite_point(we, ya, fa, yb, fb)))
                        m = core.let(core.hermite_point(wm, ya, fa, yb, fb))
                        core.assign((d_mid, d_end), (model.prepare(m, p), model.prepare(e, p)))
                        if ti.static(lyap):
                            core.assign((m_raw, e_raw), (m, e))
                            for q in ti.static(range(2)):
                                cu, cl = o.TR_U1 + q * o.TR_STRIDE, o.TR_L1 + q * o.TR_STRIDE
                                ta = [tbuf[ja, cu + c] for c in ti.static(range(n))]
                                tfa = [tbuf[ja, cl + c] for c in ti.static(range(n))]
                                tb = [tbuf[jb, cu + c] for c in ti.static(range(n))]
                                tfb = [tbuf[jb, cl + c] for c in ti.static(range(n))]
                                um = core.hermite_point(wm, ta, tfa, tb, tfb)
                                ue = tb
                                if is_last:
                                    we2 = [fp[i, o.W_END_LAST + j] for j in ti.static(range(4))]
                                    core.assign(ue, core.hermite_point(we2, ta, tfa, tb, tfb))
                                if ti.static(q == 0):
                                    core.assign((um1, ue1), (um, ue))
                                else:
                                    core.assign((um2, ue2), (um, ue))
                    st = core.rk4_delayed_stages(model, y, f, h, hh, h6, two, d_mid, d_end, p)
                    core.assign((y_new, f_new), (st[0], st[1]))
                    if ti.static(o.HAS_SINGULAR):
                        core.assign((s_mid, s_end, s_new), core.singular_at_stages(
                            model, st[2], st[0], d_mid, d_end, p))
                        regular = ti.min(s_mid, s_end)
                    jw = off + (k + 1) % ring
                    hf = core.scale(h_full, f_new)
                    for c in ti.static(range(n)):
                        buf[jw, c] = y_new[c]
                        buf[jw, n + c] = hf[c]
                    if ti.static(lyap):
                        core.assign(((u1n, l1n), (u2n, l2n)), core.rk4_tangent_pair(
                            model, (u1, u2), (l1, l2), h, hh, h6, two, st[2], st[0], m_raw,
                            e_raw, d_mid, d_end, (um1, um2), (ue1, ue2), p))
                        hl1n, hl2n = core.scale(h_full, l1n), core.scale(h_full, l2n)
                        for c in ti.static(range(n)):
                            tbuf[jw, o.TR_U1 + c] = u1n[c]
                            tbuf[jw, o.TR_L1 + c] = hl1n[c]
                            tbuf[jw, o.TR_U2 + c] = u2n[c]
                            tbuf[jw, o.TR_L2 + c] = hl2n[c]
                # Streaming features.
                q = geo.invariant(y_new) * m2inv
                if not (q < sf.blowup and regular > 0):  # also catches NaN
                    stat = sf.failure_status(q, regular)
                    t_stop = sf.node_time(k, n_steps, h_full, t_final) - h
                    if ti.static(o.HAS_SINGULAR and o.FAILURE_SINGULAR):
                        stat = core.STATUS_SINGULAR
                    if ti.static(o.HAS_SINGULAR):
                        if stat == core.STATUS_SINGULAR:
                            t_stop += h * sf.singular_fraction(s_node, s_mid, s_end)
                    acc[i, o.A_TSTOP] = t_stop
                    break
                key = geo.deviation_key(y_new, two, zero)
                if k >= wswitch:
                    w_new = sf.window_of(k, n_steps, h_full, t_start, t_final, n_windows)
                    if w_new != wcur:
                        win_key[i, wcur] = wkey
                        wkey = zero
                        amp2 = zero
                        amp3 = zero
                        wcur = w_new
                    wswitch = sf.next_switch(k, w_new, n_steps, h_full, t_start, t_final,
                                             n_windows)
                if y[o.S1] < zero and y_new[o.S1] >= zero:  # the first section
                    th = sf.refine_crossing(y[o.S1], y_new[o.S1], h * f[o.S1], h * f_new[o.S1])
                    t_new = sf.node_time(k, n_steps, h_full, t_final)
                    slot = cnt % n_cross
                    cross_t[i, slot] = t_new - h + th * h
                    sec[i, 2 * slot] = sf.hermite_at(y[o.S1A], y_new[o.S1A], h * f[o.S1A],
                                                     h * f_new[o.S1A], th)
                    sec[i, 2 * slot + 1] = sf.hermite_at(y[o.S1B], y_new[o.S1B], h * f[o.S1B],
                                                         h * f_new[o.S1B], th)
                    cnt += 1
                if y[o.S2] < zero and y_new[o.S2] >= zero:  # the second section
                    th3 = sf.refine_crossing(y[o.S2], y_new[o.S2], h * f[o.S2], h * f_new[o.S2])
                    t_new3 = sf.node_time(k, n_steps, h_full, t_final)
                    slot3 = cnt3 % n_cross
                    sec[i, S_T3 + slot3] = t_new3 - h + th3 * h
                    sec[i, S_P3 + 2 * slot3] = sf.hermite_at(y[o.S2A], y_new[o.S2A], h * f[o.S2A],
                                                             h * f_new[o.S2A], th3)
                    sec[i, S_P3 + 2 * slot3 + 1] = sf.hermite_at(
                        y[o.S2B], y_new[o.S2B], h * f[o.S2B], h * f_new[o.S2B], th3)
                    cnt3 += 1
                if sf.node_time(k, n_steps, h_full, t_final) >= t_att:  # the attractor's span
                    core.assign((msum, mspan, mmin, mmax), (
                        core.axpy(h, y_new, msum), mspan + h,
                        [ti.min(mmin[c], y_new[c]) for c in ti.static(range(n))],
                        [ti.max(mmax[c], y_new[c]) for c in ti.static(range(n))]))
                if rec_slot >= 0 and (k + 1) % rec_stride == 0:
                    sr = (k + 1) // rec_stride
                    if sr < rec.shape[1]:
                        for c in ti.static(range(n)):
                            rec[rec_slot, sr, c] = y_new[c]
                qmin = ti.min(qmin, q)
                qmax = ti.max(qmax, q)
                wkey = ti.max(wkey, key)
                a_2, a_3 = geo.amplitudes(y_new)
                amp2 = ti.max(amp2, ti.max(a_2, zero - a_2))
                amp3 = ti.max(amp3, ti.max(a_3, zero - a_3))
                core.assign((y, f), (y_new, f_new))
                if ti.static(o.HAS_SINGULAR):
                    s_node = s_new
                if ti.static(lyap):
                    if (k + 1) % o.RENORM == 0 and not is_last:
                        # Project on the sphere's tangent planes, measure the pair over the
                        # history segment [t - tau, t] (trapezoid on the nodes, normalised to
                        # a mean), orthonormalise it everywhere (Gram-Schmidt), log the growth.
                        # Not after the final, shortened step: its ring is the history a
                        # longer horizon continues from, as it stands at the grid node.
                        j0 = ti.max(0, k + 1 - n_delay)
                        s11, s12, s22 = zero, zero, zero
                        if n_delay > 0:
                            for j in range(j0, k + 1):  # the Gram matrix, projected
                                row = off + j % ring
                                yj = [buf[row, c] for c in ti.static(range(n))]
                                a1 = geo.tangential(yj, [tbuf[row, o.TR_U1 + c]
                                                          for c in ti.static(range(n))])
                                a2 = geo.tangential(yj, [tbuf[row, o.TR_U2 + c]
                                                          for c in ti.static(range(n))])
                                wj = one
                                if j == k + 1 - n_delay:
                                    wj = half
                                s11 += wj * core.dot(a1, a1)
                                s12 += wj * core.dot(a1, a2)
                                s22 += wj * core.dot(a2, a2)
                        core.assign(((u1, l1), (u2, l2)), (
                            geo.tangential_pair(y, f, u1n, l1n),
                            geo.tangential_pair(y, f, u2n, l2n)))
                        n_hist = n_delay - (k + 1)
                        if n_hist >= 1:  # the history's tangent, while it is in the segment
                            core.assign((u1h, u2h), (geo.tangential(y_hist, u1h),
                                                     geo.tangential(y_hist, u2h)))
                        wn = one
                        if n_delay > 0:
                            wn = half
                        s11 += wn * core.dot(u1, u1)
                        s12 += wn * core.dot(u1, u2)
                        s22 += wn * core.dot(u2, u2)
                        if n_hist >= 1:
                            wh = ti.cast(n_hist, dt) - half
                            s11 += wh * core.dot(u1h, u1h)
                            s12 += wh * core.dot(u1h, u2h)
                            s22 += wh * core.dot(u2h, u2h)
                        inv_n = one / ti.cast(ti.max(n_delay, 1), dt)
                        s11, s12, s22 = s11 * inv_n, s12 * inv_n, s22 * inv_n
                        n1 = ti.sqrt(s11)
                        c12 = s12 / s11
                        n2 = ti.sqrt(ti.max(s22 - c12 * s12, s11 * ti.cast(1e-30, dt)))
                        inv1, inv2 = one / n1, one / n2
                        if n_delay > 0:
                            for j in range(j0, k + 1):  # project and orthonormalise
                                row = off + j % ring
                                yj = [buf[row, c] for c in ti.static(range(n))]
                                hfj = [buf[row, n + c] for c in ti.static(range(n))]
                                a1, b1 = geo.tangential_pair(
                                    yj, hfj, [tbuf[row, o.TR_U1 + c] for c in ti.static(range(n))],
                                    [tbuf[row, o.TR_L1 + c] for c in ti.static(range(n))])
                                a2, b2 = geo.tangential_pair(
                                    yj, hfj, [tbuf[row, o.TR_U2 + c] for c in ti.static(range(n))],
                                    [tbuf[row, o.TR_L2 + c] for c in ti.static(range(n))])
                                g1, g2 = core.gram_schmidt(a1, a2, inv1, c12, inv2)
                                r1, r2 = core.gram_schmidt(b1, b2, inv1, c12, inv2)
                                for c in ti.static(range(n)):
                                    tbuf[row, o.TR_U1 + c] = g1[c]
                                    tbuf[row, o.TR_U2 + c] = g2[c]
                                    tbuf[row, o.TR_L1 + c] = r1[c]
                                    tbuf[row, o.TR_L2 + c] = r2[c]
                        core.assign((u1, u2), core.gram_schmidt(u1, u2, inv1, c12, inv2))
                        core.assign((l1, l2), core.gram_schmidt(l1, l2, inv1, c12, inv2))
                        if n_hist >= 1:  # (later it is never read; rescaling would overflow)
                            core.assign((u1h, u2h), core.gram_schmidt(u1h, u2h, inv1, c12, inv2))
                        if n_delay > 0:  # the current node's ring row
                            jc = off + (k + 1) % ring
                            hl1c, hl2c = core.scale(h_full, l1), core.scale(h_full, l2)
                            for c in ti.static(range(n)):
                                tbuf[jc, o.TR_U1 + c] = u1[c]
                                tbuf[jc, o.TR_U2 + c] = u2[c]
                                tbuf[jc, o.TR_L1 + c] = hl1c[c]
                                tbuf[jc, o.TR_L2 + c] = hl2c[c]
                        t_now = sf.node_time(k, n_steps, h_full, t_final)
                        lc1 = lyf[i, o.LF_CUM] + ti.log(n1)
                        lc2 = lyf[i, o.LF_CUM + 1] + ti.log(n2)
                        lyf[i, o.LF_CUM] = lc1
                        lyf[i, o.LF_CUM + 1] = lc2
                        part, x = sf.lyap_part(t_now, t_att, t_final)
                        if part >= 0:
                            b = o.LF_SUMS + LYAP_SUMS * part
                            lyf[i, b] += one
                            lyf[i, b + 1] += x
                            lyf[i, b + 2] += x * x
                            lyf[i, b + 3] += lc1
                            lyf[i, b + 4] += x * lc1
                            lyf[i, b + 5] += lc2
                            lyf[i, b + 6] += x * lc2
                    else:
                        core.assign((u1, l1, u2, l2), (u1n, l1n, u2n, l2n))
            for c in ti.static(range(n)):
                state[i, o.Y0 + c] = y[c]
                state[i, o.F0 + c] = f[c]
            acc[i, o.A_KEY], acc[i, o.A_AMP2], acc[i, o.A_AMP3] = wkey, amp2, amp3
            acc[i, o.A_QMIN], acc[i, o.A_QMAX] = qmin, qmax
            wtrack[i, o.W_CUR], wtrack[i, o.W_SWITCH] = wcur, wswitch
            cross_n[i] = cnt
            cross3_n[i] = cnt3
            status[i] = stat
            for c in ti.static(range(n)):
                att[i, o.AT_MSUM + c] = msum[c]
                att[i, o.AT_MMIN + c] = mmin[c]
                att[i, o.AT_MMAX + c] = mmax[c]
            att[i, o.AT_SPAN] = mspan
            if ti.static(lyap):
                for c in ti.static(range(n)):
                    tstate[i, o.TS_U1 + c] = u1[c]
                    tstate[i, o.TS_L1 + c] = l1[c]
                    tstate[i, o.TS_U2 + c] = u2[c]
                    tstate[i, o.TS_L2 + c] = l2[c]
                    tstate[i, o.TS_H1 + c] = u1h[c]
                    tstate[i, o.TS_H2 + c] = u2h[c]

    return ScalarKernel(advance=advance, dtype=dtype, model=model, lyapunov=lyap)
