"""The lane layout (arch=cpu): members in SIMD lanes, one group of lanes per thread iteration.

Members come in groups of ``lanes`` (8 float64 or 16 float32 values fill one AVX-512 register);
every per-member quantity is a vector over the group, so LLVM emits one SIMD instruction per
operation for the whole group. A group holds N_max and N_max - 1 delay steps (or gathers each
lane's rows) and shares a lane-minor ring of N_max + 2 rows of (y, h dy/dt). Per-lane
differences are selects, never branches, so a member's result does not depend on its
lane-mates. The step's named blocks, inlined (``ti.func`` of templates): the ring rows
(:mod:`.lane_rows`), the rare per-lane events (:mod:`.lane_events`, with the scalar layout's
bookkeeping functions), the attractor span (:mod:`.lane_span`), the tangent pair's
renormalisation (:mod:`.lane_renorm`).

Compile settings (:meth:`LaneKernel.compiling`): Taichi's matrices kept as LLVM vectors
(``real_matrix_scalarize = False``; scalarised, LLVM does not vectorise across lanes) and no
fast-math (reassociation would make a member's bits depend on its lane-mates).
"""


import functools
from dataclasses import dataclass

import taichi as ti

from ..models.base import bind_select, bind_sqrt
from . import core
from .lane_events import lane_events
from .lane_renorm import lane_renormalisation
from .lane_rows import lane_row_shift, lane_row_store, lane_splats
from .lane_span import lane_attractor_span
from .offsets import kernel_offsets
from .tables import float_params

# Members per group: one AVX-512 register (measured best on the 2-core benchmark machine).
LANES = {"float64": 8, "float32": 16}
# Loop slots per lane group: Taichi's CPU tasks take >= 512 slots, so a task holds 2 to 4
# groups and small ensembles use every core.
TASK_PAD = 256


@dataclass(frozen=True)
class LaneKernel:
    """The compiled lane kernel of one (dtype, model, lyapunov): ``advance`` and its tables."""

    advance: object
    dtype: str
    model: object
    lanes: int
    lyapunov: bool

    @property
    def float_params(self):
        return float_params(self.model)

    def compiling(self):
        """This kernel's compile settings, to hold around its launches (see the module doc)."""
        return core.compile_settings(real_matrix_scalarize=False, fast_math=False)


@functools.cache
def get_lane_kernel(dtype: str, model, lyapunov: bool = False) -> LaneKernel:
    """Compile-once factory of the lane kernel for ``dtype``, ``model`` and, with ``lyapunov``,
    the variational equation for the two largest Lyapunov exponents.

    Everything per member is read from ndarrays, so one compiled kernel serves every grid and
    chunk. Taichi compiles at the first launch (inside :meth:`LaneKernel.compiling`).
    """
    dt = ti.f64 if dtype == "float64" else ti.f32
    L = LANES[dtype]
    V = ti.types.vector(L, dt)
    VI = ti.types.vector(L, ti.i32)
    o = kernel_offsets(model, bool(lyapunov))  # column offsets, static switches
    geo = model.geometry  # what is measured on the state (never named here)
    n = o.n
    sf = core.scalar_funcs(dtype)
    bind_sqrt(ti.sqrt)  # for models whose right-hand side takes a square root
    bind_select(ti.select)  # for the geometry's selects (the deviation key)
    lyap = bool(lyapunov)
    renormalise = lane_renormalisation(dtype, model, L) if lyap else None
    serve_events = lane_events(dtype, model, L, lyap)
    add_to_span = lane_attractor_span(model, lyap)
    shift_rows = lane_row_shift(n, L)
    store_row, store_selected = lane_row_store(n)
    splat, splat_i = lane_splats(dtype, L)  # vector constants only (see there)

    @ti.kernel
    def advance(
        k_begin: ti.i32,
        k_end: ti.i32,
        t_final: dt,
        t_start: dt,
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
        tstate: ti.types.ndarray(dtype=V, ndim=2),
        tbuf: ti.types.ndarray(dtype=V, ndim=2),
        lyf: ti.types.ndarray(dtype=V, ndim=2),
        att: ti.types.ndarray(dtype=V, ndim=2),
        sec: ti.types.ndarray(dtype=V, ndim=2),
        cross3_n: ti.types.ndarray(dtype=VI, ndim=1),
    ):
        n_cross = cross_t.shape[1]
        S_T3, S_P3 = 2 * n_cross, 3 * n_cross  # section table: p2 (2 C) | t3 (C) | p3 (2 C)
        # Taichi 1.7 gives each CPU task at least 512 iterations of the parallel loop, which
        # leaves a core idle below ~1000 groups; a group-iteration runs a whole block of steps,
        # so the loop runs over TASK_PAD slots per group and only the first slot works.
        for slot in range(gsc.shape[0] * TASK_PAD):
            if slot % TASK_PAD == 0:
                g = slot // TASK_PAD
                off = gsc[g, o.G_OFF]
                ring = gsc[g, o.G_RING]
                n_max = gsc[g, o.G_NMAX]
                spread = gsc[g, o.G_MIXED]  # N_max - the group's smallest N
                mixed = spread == 1
                is_ode = gsc[g, o.G_ODE]
                has_rec = gsc[g, o.G_REC]
                stop = ti.min(k_end, gsc[g, o.G_STEPS])
                k_first = ti.max(k_begin, gsc[g, o.G_FIRST])  # the earliest lane's first step
                p = [gfp[g, o.P0 + j] for j in ti.static(range(o.n_par))]
                d_hist = [gfp[g, o.D0 + j] for j in ti.static(range(o.n_prep))]
                h_full = gfp[g, o.F_H]
                h_last = gfp[g, o.F_LAST]
                m2inv = gfp[g, o.F_M2INV]
                t_att = gfp[g, o.F_TATT]
                n_delay = gip[g, o.I_DELAY]
                n_steps = gip[g, o.I_STEPS]
                rec_slot = gip[g, o.I_REC]
                first = gip[g, o.I_FIRST]  # lanes before their first step are not active
                # The lanes' status, window and crossing counts stay in memory: only the events
                # block (rare) reads and writes them.
                end = ti.select(status[g] == core.STATUS_OK, n_steps, splat_i(0))
                short = n_delay < splat_i(n_max)
                half, sixth, two = splat(0.5), splat(1.0 / 6.0), splat(2.0)
                zero = splat(0.0)
                one_i, zero_i = splat_i(1), splat_i(0)
                blowup = splat(sf.blowup)
                y = [state[g, o.Y0 + c] for c in ti.static(range(n))]
                f = [state[g, o.F0 + c] for c in ti.static(range(n))]
                wkey, amp2, amp3 = acc[g, o.A_KEY], acc[g, o.A_AMP2], acc[g, o.A_AMP3]
                qmin, qmax = acc[g, o.A_QMIN], acc[g, o.A_QMAX]
                wswitch = wtrack[g, o.W_SWITCH]
                k_att = stop + 0  # from this step on some lane may be in the attractor's span
                for l in ti.static(range(L)):
                    k_att = ti.min(k_att, ti.cast(t_att[l] / h_full[l], ti.i32) - 3)
                one = splat(1.0)
                n_delay_f = splat(0.0)  # N as floats (an int-to-float vector cast miscompiles)
                for l in ti.static(range(L)):
                    n_delay_f[l] = ti.cast(n_delay[l], dt)
                y_hist = [gfp[g, o.YH + c] for c in ti.static(range(n))]
                gt = g * o.T_ROW
                u1 = [tstate[gt, o.TS_U1 + c] for c in ti.static(range(n))]
                l1 = [tstate[gt, o.TS_L1 + c] for c in ti.static(range(n))]
                u2 = [tstate[gt, o.TS_U2 + c] for c in ti.static(range(n))]
                l2 = [tstate[gt, o.TS_L2 + c] for c in ti.static(range(n))]
                u1h = [tstate[gt, o.TS_H1 + c] for c in ti.static(range(n))]
                u2h = [tstate[gt, o.TS_H2 + c] for c in ti.static(range(n))]
                if k_first == 0 and is_ode == 0:  # node 0; the rest of the ring starts as zeros
                    hf0 = core.scale(h_full, f)
                    fresh = first == splat_i(0)  # (a continued lane's row 0 is its history)
                    store_selected(buf, off, ((0, y), (n, hf0)), fresh)
                    if ti.static(lyap):
                        hl10, hl20 = core.scale(h_full, l1), core.scale(h_full, l2)
                        store_selected(tbuf, off, ((o.TR_U1, u1), (o.TR_L1, hl10),
                                                   (o.TR_U2, u2), (o.TR_L2, hl20)), fresh)
                # Regular Hermite weights of the delayed midpoint (full steps), in registers.
                w_mid = [gfp[g, o.W_MID + j] for j in ti.static(range(4))]
                # From k_tail on some lane takes its final step or has finished: per-lane selects
                # of h and of the weights. Before n_max some lane still reads the constant history.
                k_tail = (n_steps - splat_i(1)).min()
                # Between the latest lane's first step and k_tail every lane is active (a lane
                # that failed is never continued): ring rows are stored without the select.
                k_full = first.max()
                # Ring rows of nodes k - N_max, k - N_max + 1, k - N_max + 2 and k + 1.
                ja = ((k_first - n_max) % ring + ring) % ring
                jb = (ja + 1) % ring
                jc = (ja + 2) % ring
                jw = (k_first + 1) % ring
                # Lanes of a spread group (N_max - N_min >= 2) read their own rows: the ring
                # row of node k - N per lane (a gather instead of one row for all lanes).
                jl = splat_i(0)
                for l in ti.static(range(L)):
                    jl[l] = ((k_first - n_delay[l]) % ring + ring) % ring
                # The singular observable at the current node and at the step's stages.
                s_node, s_mid, s_end, s_new = one, one, one, one
                for k in range(k_first, stop):
                    kv = splat_i(k)
                    active = (kv < end) & (kv >= first)
                    is_last = kv == n_steps - splat_i(1)
                    tail = k >= k_tail
                    h = h_full
                    if tail:
                        h = ti.select(is_last, h_last, h_full)
                        grid = active & is_last  # the last node on the step grid
                        store_selected(state, g, ((o.YG, y), (o.FG, f)), grid)
                        if ti.static(lyap):
                            store_selected(tstate, gt, ((o.TS_G1, u1), (o.TS_GL1, l1),
                                                        (o.TS_G2, u2), (o.TS_GL2, l2)), grid)
                    hh = half * h
                    h6 = sixth * h
                    y_new, f_new = y, f
                    u1n, l1n, u2n, l2n = u1, l1, u2, l2
                    regular = one  # the model's singular observable, least over the stages
                    if is_ode:
                        st = core.rk4_ode_stages(model, y, f, h, hh, h6, two, p)
                        core.assign((y_new, f_new), (st[0], st[1]))
                        if ti.static(lyap):
                            core.assign((u1n, l1n), core.rk4_tangent_ode(
                                model, u1, l1, h, hh, h6, two, st[2], st[0], p))
                            core.assign((u2n, l2n), core.rk4_tangent_ode(
                                model, u2, l2, h, hh, h6, two, st[2], st[0], p))
                    else:
                        # Nodes (y, h f) at the ends of the delayed interval.
                        ya = [buf[off + ja, c] for c in ti.static(range(n))]
                        fa = [buf[off + ja, n + c] for c in ti.static(range(n))]
                        yb = [buf[off + jb, c] for c in ti.static(range(n))]
                        fb = [buf[off + jb, n + c] for c in ti.static(range(n))]
                        shift_rows(buf, 0, n, (off, jc, jl, ring, mixed, spread, short),
                                   (ya, fa, yb, fb))
                        # The selects only pick values; the arithmetic after them is the same code
                        # for every lane and every phase.
                        wm = w_mid
                        e = yb
                        if tail:
                            wl = [gfp[g, o.W_MID_LAST + j] for j in ti.static(range(4))]
                            we = [gfp[g, o.W_END_LAST + j] for j in ti.static(range(4))]
                            core.assign((wm, e), (core.pick(is_last, wl, w_mid),
                                                  core.pick(is_last,
                                                            core.hermite_point(we, ya, fa, yb, fb),
                                                            yb)))
                        m = core.let(core.hermite_point(wm, ya, fa, yb, fb))
                        d_mid = model.prepare(m, p)
                        d_end = model.prepare(e, p)
                        if k < n_max:
                            in_hist = kv < n_delay
                            core.assign((d_mid, d_end), (core.pick(in_hist, d_hist, d_mid),
                                                         core.pick(in_hist, d_hist, d_end)))
                        st = core.rk4_delayed_stages(model, y, f, h, hh, h6, two, d_mid, d_end,
                                                     p)
                        core.assign((y_new, f_new), (st[0], st[1]))
                        if ti.static(o.HAS_SINGULAR):
                            core.assign((s_mid, s_end, s_new), core.singular_at_stages(
                                model, st[2], st[0], d_mid, d_end, p))
                            regular = ti.min(s_mid, s_end)
                        # Only active lanes write: the ring of a lane past its end (or before
                        # its first step) is the history a longer horizon continues from.
                        hf = core.scale(h_full, f_new)
                        full = k >= k_full and k < k_tail
                        store_row(buf, off + jw, ((0, y_new), (n, hf)), full, active)
                        m_raw, e_raw = m, e
                        um1, ue1, um2, ue2 = u1h, u1h, u2h, u2h
                        if ti.static(lyap):
                            # The tangent pair's delayed rows, read after the state's step
                            # (shorter live ranges there: fewer spilled vectors).
                            for q in ti.static(range(2)):
                                cu, cl = o.TR_U1 + q * o.TR_STRIDE, o.TR_L1 + q * o.TR_STRIDE
                                ta = [tbuf[off + ja, cu + c] for c in ti.static(range(n))]
                                tfa = [tbuf[off + ja, cl + c] for c in ti.static(range(n))]
                                tb = [tbuf[off + jb, cu + c] for c in ti.static(range(n))]
                                tfb = [tbuf[off + jb, cl + c] for c in ti.static(range(n))]
                                shift_rows(tbuf, cu, cl, (off, jc, jl, ring, mixed, spread,
                                                          short), (ta, tfa, tb, tfb))
                                um = core.hermite_point(wm, ta, tfa, tb, tfb)
                                ue = tb
                                if tail:
                                    we2 = [gfp[g, o.W_END_LAST + j] for j in ti.static(range(4))]
                                    core.assign(ue, core.pick(
                                        is_last, core.hermite_point(we2, ta, tfa, tb, tfb), tb))
                                if ti.static(q == 0):
                                    core.assign((um1, ue1), (um, ue))
                                else:
                                    core.assign((um2, ue2), (um, ue))
                            if k < n_max:
                                in_hist_t = kv < n_delay
                                core.assign((m_raw, e_raw, um1, ue1, um2, ue2), (
                                    core.pick(in_hist_t, y_hist, m_raw),
                                    core.pick(in_hist_t, y_hist, e_raw),
                                    core.pick(in_hist_t, u1h, um1),
                                    core.pick(in_hist_t, u1h, ue1),
                                    core.pick(in_hist_t, u2h, um2),
                                    core.pick(in_hist_t, u2h, ue2)))
                            core.assign(((u1n, l1n), (u2n, l2n)), core.rk4_tangent_pair(
                                model, (u1, u2), (l1, l2), h, hh, h6, two, st[2], st[0], m_raw,
                                e_raw, d_mid, d_end, (um1, um2), (ue1, ue2), p))
                            hl1n, hl2n = core.scale(h_full, l1n), core.scale(h_full, l2n)
                            store_row(tbuf, off + jw, ((o.TR_U1, u1n), (o.TR_L1, hl1n),
                                                       (o.TR_U2, u2n), (o.TR_L2, hl2n)),
                                      full, active)
                    # Streaming features, every lane; masked by `commit`.
                    q = geo.invariant(y_new) * m2inv
                    ok = (q < blowup) & (regular > zero)  # false for NaN too
                    commit = active & ok
                    bad = active & (ok == 0)
                    key = geo.deviation_key(y_new, two, zero)
                    up = commit & (y[o.S1] < zero) & (y_new[o.S1] >= zero)  # the two sections
                    up3 = commit & (y[o.S2] < zero) & (y_new[o.S2] >= zero)
                    switch = commit & (kv >= wswitch)
                    event = bad | up | up3 | switch
                    record = has_rec != 0 and (k + 1) % rec_stride == 0
                    # The next node: active lanes take the new one; a lane whose step failed
                    # (bad, an event) keeps its last good node, set in the events branch, so the
                    # invariant test is off the chain from step to step (same bits as commit).
                    y_next, f_next = core.let(core.pick(active, y_new, y)), core.let(
                        core.pick(active, f_new, f))
                    s_next = ti.select(active, s_new, s_node)
                    t_next = (core.let(u1), core.let(l1), core.let(u2), core.let(l2))
                    if ti.static(lyap):  # the tangent pair alike
                        core.assign(t_next, (
                            core.pick(active, u1n, u1), core.pick(active, l1n, l1),
                            core.pick(active, u2n, u2), core.pick(active, l2n, l2)))
                    # (a comparison mask cannot be reduced directly in the vector codegen)
                    if ti.select(event, one_i, zero_i).max() != 0 or record:
                        # Elements of comparison masks must not be read directly either: the
                        # kernel then silently does nothing. i32 copies are safe.
                        bad_i = ti.select(bad, one_i, zero_i)
                        switch_i = ti.select(switch, one_i, zero_i)
                        up_i = ti.select(up, one_i, zero_i)
                        up3_i = ti.select(up3, one_i, zero_i)
                        commit_i = ti.select(commit, one_i, zero_i)
                        # Not select(event, ...): that is the vector the guard above reduces,
                        # and per-lane reads of it in the branch keep LLVM from turning the
                        # guard into one mask test (it extracts and compares all L lanes every
                        # step instead). A sum of the kinds is another value, nonzero alike.
                        event_i = bad_i + switch_i + up_i + up3_i
                        serve_events(
                            k, g, record, (bad_i, switch_i, up_i, up3_i, commit_i, event_i),
                            (q, regular, h, y, y_new, f, f_new, s_node, s_mid, s_end),
                            (n_steps, h_full, rec_slot),
                            (t_final, t_start, n_windows, rec_stride, n_cross, S_T3, S_P3),
                            (end, wkey, amp2, amp3, wswitch),
                            (acc, win_key, cross_t, sec, rec, status, wtrack, cross_n, cross3_n))
                        core.assign((y_next, f_next), (core.pick(commit, y_new, y),
                                                       core.pick(commit, f_new, f)))
                        s_next = ti.select(commit, s_new, s_node)
                        if ti.static(lyap):
                            core.assign(t_next, (
                                core.pick(commit, u1n, u1), core.pick(commit, l1n, l1),
                                core.pick(commit, u2n, u2), core.pick(commit, l2n, l2)))
                    qmin = ti.select(commit, ti.min(qmin, q), qmin)
                    qmax = ti.select(commit, ti.max(qmax, q), qmax)
                    wkey = ti.select(commit, ti.max(wkey, key), wkey)
                    a_2, a_3 = geo.amplitudes(y_new)
                    amp2 = ti.select(commit, ti.max(amp2, ti.max(a_2, zero - a_2)), amp2)
                    amp3 = ti.select(commit, ti.max(amp3, ti.max(a_3, zero - a_3)), amp3)
                    if k >= k_att:  # the attractor's span: nodes at t >= t_att
                        t_node = ti.select(is_last, splat(t_final), splat(k + 1) * h_full)
                        inlast = commit & (t_node >= t_att)
                        add_to_span(att, g, inlast, h, y_new)
                    core.assign((y, f), (y_next, f_next))
                    if ti.static(o.HAS_SINGULAR):
                        s_node = s_next
                    if ti.static(lyap):
                        # Every lane takes its step's tangent; the renormalisation (every
                        # o.RENORM steps) then changes only lanes that committed a step that is
                        # not their last (a lane's final, shortened step leaves its ring as the
                        # history a longer horizon continues from, see the grid node above).
                        core.assign((u1, l1, u2, l2), t_next)
                        if (k + 1) % o.RENORM == 0:
                            renormalise(k, kv, g, commit, n_steps, n_delay, n_delay_f, n_max,
                                        is_ode, off, ring, y, f, y_hist, h_full, t_att,
                                        t_final, (u1, l1, u2, l2, u1h, u2h), buf, tbuf, lyf)
                    ja = jb
                    jb = jc
                    jc += 1
                    if jc == ring:
                        jc = 0
                    jw += 1
                    if jw == ring:
                        jw = 0
                    jl = ti.select(jl + one_i == splat_i(ring), zero_i, jl + one_i)
                for c in ti.static(range(n)):
                    state[g, o.Y0 + c] = y[c]
                    state[g, o.F0 + c] = f[c]
                acc[g, o.A_KEY], acc[g, o.A_AMP2], acc[g, o.A_AMP3] = wkey, amp2, amp3
                acc[g, o.A_QMIN], acc[g, o.A_QMAX] = qmin, qmax
                wtrack[g, o.W_SWITCH] = wswitch
                if ti.static(lyap):
                    for c in ti.static(range(n)):
                        tstate[g, o.TS_U1 + c] = u1[c]
                        tstate[g, o.TS_L1 + c] = l1[c]
                        tstate[g, o.TS_U2 + c] = u2[c]
                        tstate[g, o.TS_L2 + c] = l2[c]
                        tstate[g, o.TS_H1 + c] = u1h[c]
                        tstate[g, o.TS_H2 + c] = u2h[c]

    return LaneKernel(advance=advance, dtype=dtype, model=model, lanes=L, lyapunov=lyap)

