"""The lane layout's rare per-lane events of a step, one block.

After a step, lanes with an event are served one by one, each reading and writing only its own
lane: a failed step (its status, and the time it stopped: for a singular member the crossing
of the singular observable located inside the step), a window change (the window maxima
flushed), an upward crossing of either Poincare section (its time and the two kept components,
refined on the step's Hermite cubic), and the recording of a sample. The bookkeeping functions
are the scalar layout's (:func:`delaymap.kernels.core.scalar_funcs`). The lanes are a loop at
run time, not unrolled: the block is compiled once instead of once per lane, which took about
three quarters of Taichi's front end for the kernel (1.3 s of float64's 1.9 s, 2.6 s of
float32's 3.1 s; ``benchmarks/kernel_front_end.py``). The lanes' status, window and crossing
counts live in the group's rows in memory (only this block uses them); the window maxima and
the next window change, which the step keeps in registers, are written there before the loop
and read back after it: the loop's per-lane stores go to memory, never into the vectors the step
keeps in registers (LLVM does not promote a vector written at a run-time index to registers,
so it would live in memory through every step). A ``ti.func`` whose arguments are all
templates, bundled in tuples and unpacked at compile time (``ti.static``): Taichi inlines it
into the lane kernel on the caller's own variables and tables.
"""

import functools

import taichi as ti

from . import core
from .offsets import kernel_offsets


@functools.cache
def lane_events(dtype: str, model, lanes: int, lyapunov: bool):
    """The events block of the lane kernel of (``dtype``, ``model``, ``lyapunov``) with
    ``lanes`` members per group."""
    dt = ti.f64 if dtype == "float64" else ti.f32
    L = lanes
    o = kernel_offsets(model, lyapunov)
    n = o.n
    sf = core.scalar_funcs(dtype)

    @ti.func
    def serve(k: ti.template(), g: ti.template(), record: ti.template(),
              masks: ti.template(), step: ti.template(), member: ti.template(),
              run: ti.template(), track: ti.template(), tables: ti.template()):
        """Serve the lanes' events of step k of group g (see the module docstring); ``track``
        holds the caller's per-lane bookkeeping vectors, updated in place."""
        bad_i, switch_i, up_i, up3_i, commit_i, event_i = ti.static(masks)
        q, regular, h, y, y_new, f, f_new, s_node, s_mid, s_end = ti.static(step)
        n_steps, h_full, rec_slot = ti.static(member)
        t_final, t_start, n_windows, rec_stride, n_cross, S_T3, S_P3 = ti.static(run)
        end, wkey, amp2, amp3, wswitch = ti.static(track)
        acc, win_key, cross_t, sec, rec, status, wtrack, cross_n, cross3_n = ti.static(tables)
        # The bookkeeping the step keeps in registers goes to its rows in memory, where the
        # lane loop (at run time: the block is compiled once, not once per lane) indexes it.
        acc[g, o.A_KEY], acc[g, o.A_AMP2], acc[g, o.A_AMP3] = wkey, amp2, amp3
        wtrack[g, o.W_SWITCH] = wswitch
        for l in range(L):
            if event_i[l] != 0:  # one test per lane; the kinds inside
                if bad_i[l] != 0:
                    st = sf.failure_status(q[l], regular[l])
                    ht = h[l]
                    t_stop = sf.node_time(k, n_steps[l], h_full[l], t_final) - ht
                    if ti.static(o.HAS_SINGULAR and o.FAILURE_SINGULAR):
                        st = core.STATUS_SINGULAR
                    if ti.static(o.HAS_SINGULAR):
                        if st == core.STATUS_SINGULAR:
                            t_stop += ht * sf.singular_fraction(
                                s_node[l], s_mid[l], s_end[l])
                    status[g][l] = st
                    acc[g, o.A_TSTOP][l] = t_stop
                if switch_i[l] != 0:
                    w_new = sf.window_of(k, n_steps[l], h_full[l], t_start,
                                         t_final, n_windows)
                    w_old = wtrack[g, o.W_CUR][l]
                    if w_new != w_old:
                        win_key[g, w_old][l] = acc[g, o.A_KEY][l]
                        acc[g, o.A_KEY][l] = ti.cast(0.0, dt)
                        acc[g, o.A_AMP2][l] = ti.cast(0.0, dt)
                        acc[g, o.A_AMP3][l] = ti.cast(0.0, dt)
                        wtrack[g, o.W_CUR][l] = w_new
                    wtrack[g, o.W_SWITCH][l] = sf.next_switch(k, w_new, n_steps[l], h_full[l],
                                                              t_start, t_final, n_windows)
                if up_i[l] != 0:
                    hl = h[l]
                    th = sf.refine_crossing(y[o.S1][l], y_new[o.S1][l],
                                            hl * f[o.S1][l], hl * f_new[o.S1][l])
                    t_new = sf.node_time(k, n_steps[l], h_full[l], t_final)
                    c2 = cross_n[g][l]
                    s2 = c2 % n_cross
                    cross_t[g, s2][l] = t_new - hl + th * hl
                    sec[g, 2 * s2][l] = sf.hermite_at(
                        y[o.S1A][l], y_new[o.S1A][l], hl * f[o.S1A][l],
                        hl * f_new[o.S1A][l], th)
                    sec[g, 2 * s2 + 1][l] = sf.hermite_at(
                        y[o.S1B][l], y_new[o.S1B][l], hl * f[o.S1B][l],
                        hl * f_new[o.S1B][l], th)
                    cross_n[g][l] = c2 + 1
                if up3_i[l] != 0:
                    hl3 = h[l]
                    th3 = sf.refine_crossing(y[o.S2][l], y_new[o.S2][l],
                                             hl3 * f[o.S2][l], hl3 * f_new[o.S2][l])
                    t_new3 = sf.node_time(k, n_steps[l], h_full[l], t_final)
                    c3 = cross3_n[g][l]
                    slot3 = c3 % n_cross
                    sec[g, S_T3 + slot3][l] = t_new3 - hl3 + th3 * hl3
                    sec[g, S_P3 + 2 * slot3][l] = sf.hermite_at(
                        y[o.S2A][l], y_new[o.S2A][l], hl3 * f[o.S2A][l],
                        hl3 * f_new[o.S2A][l], th3)
                    sec[g, S_P3 + 2 * slot3 + 1][l] = sf.hermite_at(
                        y[o.S2B][l], y_new[o.S2B][l], hl3 * f[o.S2B][l],
                        hl3 * f_new[o.S2B][l], th3)
                    cross3_n[g][l] = c3 + 1
            if record and rec_slot[l] >= 0 and commit_i[l] != 0:
                sr = (k + 1) // rec_stride
                if sr < rec.shape[1]:
                    for c in ti.static(range(n)):
                        rec[rec_slot[l], sr, c] = y_new[c][l]
        core.assign((wkey, amp2, amp3, wswitch), (
            acc[g, o.A_KEY], acc[g, o.A_AMP2], acc[g, o.A_AMP3], wtrack[g, o.W_SWITCH]))
        core.assign((end,), (ti.select(bad_i != 0, k, end),))

    return serve
