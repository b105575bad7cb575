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
from .tables import (
    ACCUMULATORS,
    INT_PARAMS,
    LYAP_FIT,
    LYAP_SUMS,
    SCALAR_RING,
    WINDOW_TRACK,
    float_params,
    state_tables,
)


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
    fpc = float_params(model)
    geo = model.geometry  # what is measured on the state (never named here)
    n = geo.dim
    tabs = state_tables(n)
    STATE, ATTRACTOR = tabs.state, tabs.attractor
    TANGENT_STATE, TANGENT_ROW = tabs.tangent_state, tabs.tangent_row
    (S1, (S1A, S1B)), (S2, (S2A, S2B)) = geo.sections
    n_par, n_prep = len(model.params), model.n_prepared
    P0, D0, YH = fpc.at("model"), fpc.at("d_hist"), fpc.at("y_hist")
    F_H, F_LAST, F_M2INV = fpc.at("h"), fpc.at("last"), fpc.at("m2inv")
    F_TATT = fpc.at("t_att")
    W_MID, W_MID_LAST, W_END_LAST = fpc.at("w_mid"), fpc.at("w_mid_last"), fpc.at("w_end_last")
    I_DELAY, I_STEPS, I_REC = INT_PARAMS.at("delay"), INT_PARAMS.at("steps"), INT_PARAMS.at("rec")
    I_FIRST = INT_PARAMS.at("first")
    R_OFF = INT_PARAMS.size + SCALAR_RING.at("offset")
    R_RING = INT_PARAMS.size + SCALAR_RING.at("ring")
    A = ACCUMULATORS
    A_KEY, A_AMP2, A_AMP3 = A.at("key"), A.at("amp2"), A.at("amp3")
    A_QMIN, A_QMAX = A.at("qmin"), A.at("qmax")
    A_TSTOP = A.at("t_stop")
    Y0, F0 = STATE.at("y"), STATE.at("f")
    YG, FG = STATE.at("y_grid"), STATE.at("f_grid")
    W_CUR, W_SWITCH = WINDOW_TRACK.at("cur"), WINDOW_TRACK.at("switch")
    TS = TANGENT_STATE
    TS_U1, TS_L1, TS_U2, TS_L2 = TS.at("u1"), TS.at("l1"), TS.at("u2"), TS.at("l2")
    TS_H1, TS_H2 = TS.at("u1_hist"), TS.at("u2_hist")
    TS_G1, TS_GL1 = TS.at("u1_grid"), TS.at("l1_grid")
    TS_G2, TS_GL2 = TS.at("u2_grid"), TS.at("l2_grid")
    TR_U1, TR_L1, TR_U2, TR_L2 = (TANGENT_ROW.at(c) for c in ("u1", "hl1", "u2", "hl2"))
    TR_STRIDE = TR_U2 - TR_U1
    T_ROW = 1 if lyap else 0  # without lyapunov the tangent tables are one dummy row
    LF_CUM, LF_SUMS = LYAP_FIT.at("cum"), LYAP_FIT.at("sums")
    RENORM = core.RENORM_STEPS
    AT_MSUM, AT_SPAN = ATTRACTOR.at("msum"), ATTRACTOR.at("span")
    AT_MMIN, AT_MMAX = ATTRACTOR.at("mmin"), ATTRACTOR.at("mmax")
    sf = core.scalar_funcs(dtype)
    bind_sqrt(ti.sqrt)  # for models whose right-hand side takes a square root
    bind_select(ti.select)  # for the geometry's selects (the deviation key)
    HAS_SINGULAR = model.singular is not None  # the model can be undefined somewhere
    FAILURE_SINGULAR = model.failure_is_singular  # and every failed step is that (contract 7)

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
            p = [fp[i, P0 + j] for j in ti.static(range(n_par))]
            d_hist = [fp[i, D0 + j] for j in ti.static(range(n_prep))]
            y_hist = [fp[i, YH + c] for c in ti.static(range(n))]
            h_full = fp[i, F_H]
            h_last = fp[i, F_LAST]
            m2inv = fp[i, F_M2INV]
            t_att = fp[i, F_TATT]
            n_delay = ip[i, I_DELAY]
            n_steps = ip[i, I_STEPS]
            rec_slot = ip[i, I_REC]
            k_first = ti.max(k_begin, ip[i, I_FIRST])  # a continued member starts at its node
            off = ip[i, R_OFF]
            ring = ip[i, R_RING]
            y = [state[i, Y0 + c] for c in ti.static(range(n))]
            f = [state[i, F0 + c] for c in ti.static(range(n))]
            wkey, amp2, amp3 = acc[i, A_KEY], acc[i, A_AMP2], acc[i, A_AMP3]
            qmin, qmax = acc[i, A_QMIN], acc[i, A_QMAX]
            wcur, wswitch = wtrack[i, W_CUR], wtrack[i, W_SWITCH]
            cnt = cross_n[i]
            cnt3 = cross3_n[i]
            stat = status[i]
            msum = [att[i, AT_MSUM + c] for c in ti.static(range(n))]
            mspan = att[i, AT_SPAN]
            mmin = [att[i, AT_MMIN + c] for c in ti.static(range(n))]
            mmax = [att[i, AT_MMAX + c] for c in ti.static(range(n))]
            u1 = [tstate[i * T_ROW, TS_U1 + c] for c in ti.static(range(n))]
            l1 = [tstate[i * T_ROW, TS_L1 + c] for c in ti.static(range(n))]
            u2 = [tstate[i * T_ROW, TS_U2 + c] for c in ti.static(range(n))]
            l2 = [tstate[i * T_ROW, TS_L2 + c] for c in ti.static(range(n))]
            u1h = [tstate[i * T_ROW, TS_H1 + c] for c in ti.static(range(n))]
            u2h = [tstate[i * T_ROW, TS_H2 + c] for c in ti.static(range(n))]
            if k_first == 0 and n_delay > 0:  # node 0; the rest of the ring starts as zeros
                hf0 = core.scale(h_full, f)
                for c in ti.static(range(n)):
                    buf[off, c] = y[c]
                    buf[off, n + c] = hf0[c]
                if ti.static(lyap):
                    hl10, hl20 = core.scale(h_full, l1), core.scale(h_full, l2)
                    for c in ti.static(range(n)):
                        tbuf[off, TR_U1 + c] = u1[c]
                        tbuf[off, TR_L1 + c] = hl10[c]
                        tbuf[off, TR_U2 + c] = u2[c]
                        tbuf[off, TR_L2 + c] = hl20[c]
            w_mid = [fp[i, W_MID + j] for j in ti.static(range(4))]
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
                        state[i, YG + c] = y[c]
                        state[i, FG + c] = f[c]
                    if ti.static(lyap):
                        for c in ti.static(range(n)):
                            tstate[i, TS_G1 + c] = u1[c]
                            tstate[i, TS_GL1 + c] = l1[c]
                            tstate[i, TS_G2 + c] = u2[c]
                            tstate[i, TS_GL2 + c] = l2[c]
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
                            wl = [fp[i, W_MID_LAST + j] for j in ti.static(range(4))]
                            we = [fp[i, W_END_LAST + j] for j in ti.static(range(4))]
                            core.assign((wm, e), (wl, core.hermite_point(we, ya, fa, yb, fb)))
                        m = core.let(core.hermite_point(wm, ya, fa, yb, fb))
                        core.assign((d_mid, d_end), (model.prepare(m, p), model.prepare(e, p)))
                        if ti.static(lyap):
                            core.assign((m_raw, e_raw), (m, e))
                            for q in ti.static(range(2)):
                                cu, cl = TR_U1 + q * TR_STRIDE, TR_L1 + q * TR_STRIDE
                                ta = [tbuf[ja, cu + c] for c in ti.static(range(n))]
                                tfa = [tbuf[ja, cl + c] for c in ti.static(range(n))]
                                tb = [tbuf[jb, cu + c] for c in ti.static(range(n))]
                                tfb = [tbuf[jb, cl + c] for c in ti.static(range(n))]
                                um = core.hermite_point(wm, ta, tfa, tb, tfb)
                                ue = tb
                                if is_last:
                                    we2 = [fp[i, W_END_LAST + j] for j in ti.static(range(4))]
                                    core.assign(ue, core.hermite_point(we2, ta, tfa, tb, tfb))
                                if ti.static(q == 0):
                                    core.assign((um1, ue1), (um, ue))
                                else:
                                    core.assign((um2, ue2), (um, ue))
                    st = core.rk4_delayed_stages(model, y, f, h, hh, h6, two, d_mid, d_end, p)
                    core.assign((y_new, f_new), (st[0], st[1]))
                    if ti.static(HAS_SINGULAR):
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
                            tbuf[jw, TR_U1 + c] = u1n[c]
                            tbuf[jw, TR_L1 + c] = hl1n[c]
                            tbuf[jw, TR_U2 + c] = u2n[c]
                            tbuf[jw, TR_L2 + c] = hl2n[c]
                # Streaming features.
                q = geo.invariant(y_new) * m2inv
                if not (q < sf.blowup and regular > 0):  # also catches NaN
                    stat = sf.failure_status(q, regular)
                    t_stop = sf.node_time(k, n_steps, h_full, t_final) - h
                    if ti.static(HAS_SINGULAR and FAILURE_SINGULAR):
                        stat = core.STATUS_SINGULAR
                    if ti.static(HAS_SINGULAR):
                        if stat == core.STATUS_SINGULAR:
                            t_stop += h * sf.singular_fraction(s_node, s_mid, s_end)
                    acc[i, A_TSTOP] = t_stop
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
                if y[S1] < zero and y_new[S1] >= zero:  # the first section
                    th = sf.refine_crossing(y[S1], y_new[S1], h * f[S1], h * f_new[S1])
                    t_new = sf.node_time(k, n_steps, h_full, t_final)
                    slot = cnt % n_cross
                    cross_t[i, slot] = t_new - h + th * h
                    sec[i, 2 * slot] = sf.hermite_at(y[S1A], y_new[S1A], h * f[S1A],
                                                     h * f_new[S1A], th)
                    sec[i, 2 * slot + 1] = sf.hermite_at(y[S1B], y_new[S1B], h * f[S1B],
                                                         h * f_new[S1B], th)
                    cnt += 1
                if y[S2] < zero and y_new[S2] >= zero:  # the second section
                    th3 = sf.refine_crossing(y[S2], y_new[S2], h * f[S2], h * f_new[S2])
                    t_new3 = sf.node_time(k, n_steps, h_full, t_final)
                    slot3 = cnt3 % n_cross
                    sec[i, S_T3 + slot3] = t_new3 - h + th3 * h
                    sec[i, S_P3 + 2 * slot3] = sf.hermite_at(y[S2A], y_new[S2A], h * f[S2A],
                                                             h * f_new[S2A], th3)
                    sec[i, S_P3 + 2 * slot3 + 1] = sf.hermite_at(y[S2B], y_new[S2B], h * f[S2B],
                                                                 h * f_new[S2B], th3)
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
                if ti.static(HAS_SINGULAR):
                    s_node = s_new
                if ti.static(lyap):
                    if (k + 1) % RENORM == 0 and not is_last:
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
                                a1 = geo.tangential(yj, [tbuf[row, TR_U1 + c]
                                                          for c in ti.static(range(n))])
                                a2 = geo.tangential(yj, [tbuf[row, TR_U2 + c]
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
                                    yj, hfj, [tbuf[row, TR_U1 + c] for c in ti.static(range(n))],
                                    [tbuf[row, TR_L1 + c] for c in ti.static(range(n))])
                                a2, b2 = geo.tangential_pair(
                                    yj, hfj, [tbuf[row, TR_U2 + c] for c in ti.static(range(n))],
                                    [tbuf[row, TR_L2 + c] for c in ti.static(range(n))])
                                g1, g2 = core.gram_schmidt(a1, a2, inv1, c12, inv2)
                                r1, r2 = core.gram_schmidt(b1, b2, inv1, c12, inv2)
                                for c in ti.static(range(n)):
                                    tbuf[row, TR_U1 + c] = g1[c]
                                    tbuf[row, TR_U2 + c] = g2[c]
                                    tbuf[row, TR_L1 + c] = r1[c]
                                    tbuf[row, TR_L2 + c] = r2[c]
                        core.assign((u1, u2), core.gram_schmidt(u1, u2, inv1, c12, inv2))
                        core.assign((l1, l2), core.gram_schmidt(l1, l2, inv1, c12, inv2))
                        if n_hist >= 1:  # (later it is never read; rescaling would overflow)
                            core.assign((u1h, u2h), core.gram_schmidt(u1h, u2h, inv1, c12, inv2))
                        if n_delay > 0:  # the current node's ring row
                            jc = off + (k + 1) % ring
                            hl1c, hl2c = core.scale(h_full, l1), core.scale(h_full, l2)
                            for c in ti.static(range(n)):
                                tbuf[jc, TR_U1 + c] = u1[c]
                                tbuf[jc, TR_U2 + c] = u2[c]
                                tbuf[jc, TR_L1 + c] = hl1c[c]
                                tbuf[jc, TR_L2 + c] = hl2c[c]
                        t_now = sf.node_time(k, n_steps, h_full, t_final)
                        lc1 = lyf[i, LF_CUM] + ti.log(n1)
                        lc2 = lyf[i, LF_CUM + 1] + ti.log(n2)
                        lyf[i, LF_CUM] = lc1
                        lyf[i, LF_CUM + 1] = lc2
                        part, x = sf.lyap_part(t_now, t_att, t_final)
                        if part >= 0:
                            b = LF_SUMS + LYAP_SUMS * part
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
                state[i, Y0 + c] = y[c]
                state[i, F0 + c] = f[c]
            acc[i, A_KEY], acc[i, A_AMP2], acc[i, A_AMP3] = wkey, amp2, amp3
            acc[i, A_QMIN], acc[i, A_QMAX] = qmin, qmax
            wtrack[i, W_CUR], wtrack[i, W_SWITCH] = wcur, wswitch
            cross_n[i] = cnt
            cross3_n[i] = cnt3
            status[i] = stat
            for c in ti.static(range(n)):
                att[i, AT_MSUM + c] = msum[c]
                att[i, AT_MMIN + c] = mmin[c]
                att[i, AT_MMAX + c] = mmax[c]
            att[i, AT_SPAN] = mspan
            if ti.static(lyap):
                for c in ti.static(range(n)):
                    tstate[i, TS_U1 + c] = u1[c]
                    tstate[i, TS_L1 + c] = l1[c]
                    tstate[i, TS_U2 + c] = u2[c]
                    tstate[i, TS_L2 + c] = l2[c]
                    tstate[i, TS_H1 + c] = u1h[c]
                    tstate[i, TS_H2 + c] = u2h[c]

    return ScalarKernel(advance=advance, dtype=dtype, model=model, lyapunov=lyap)
