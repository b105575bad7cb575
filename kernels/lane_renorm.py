"""The lane layout's renormalisation of the tangent pair (Lyapunov exponents), one block.

Every ``RENORM_STEPS`` steps the two tangent vectors are projected off the invariant's normals
over the history segment [t - tau, t] (the ring rows, each lane weighing only its own rows),
measured there (the Gram matrix, trapezoid on the nodes, normalised to a mean), orthonormalised
everywhere (Gram-Schmidt) and their log growth added to the least-squares sums of the
exponents; lanes whose segment starts one node later weigh that node 0. The same arithmetic as
the scalar layout's, with per-lane selects. A ``ti.func`` whose arguments are all templates:
Taichi inlines it into the lane kernel on the caller's own variables (the pair ``tan`` is
renormalised in place), so the compiled kernel is the one the block would be inline.
"""

import functools

import taichi as ti

from . import core
from .lane_rows import lane_splats
from .offsets import kernel_offsets
from .tables import LYAP_SUMS


@functools.cache
def lane_renormalisation(dtype: str, model, lanes: int):
    """The renormalisation block of the lane kernel of (``dtype``, ``model``) with ``lanes``
    members per group (the tangent pair's tables: lyapunov on)."""
    dt = ti.f64 if dtype == "float64" else ti.f32
    L = lanes
    o = kernel_offsets(model, True)
    geo = model.geometry
    n = o.n
    sf = core.scalar_funcs(dtype)
    splat, splat_i = lane_splats(dtype, L)

    @ti.func
    def renormalise(k: ti.template(), kv: ti.template(), g: ti.template(),
                    commit: ti.template(), n_steps: ti.template(), n_delay: ti.template(),
                    n_delay_f: ti.template(), n_max: ti.template(), is_ode: ti.template(),
                    off: ti.template(), ring: ti.template(), y: ti.template(),
                    f: ti.template(), y_hist: ti.template(), h_full: ti.template(),
                    t_att: ti.template(), t_final: ti.template(), tan: ti.template(),
                    buf: ti.template(), tbuf: ti.template(), lyf: ti.template()):
        """Renormalise the lanes' tangent pair tan = (u1, l1, u2, l2, u1h, u2h) in place after
        step k (see the module docstring)."""
        # The caller's variables themselves (a compile-time alias, no copy): updated in place.
        u1, l1, u2, l2, u1h, u2h = ti.static(tan)
        half, one, zero = splat(0.5), splat(1.0), splat(0.0)
        one_i, zero_i = splat_i(1), splat_i(0)
        # The scalar layout's renormalisation, lane by lane (see there);
        # lanes whose segment starts one node later weigh that node 0.
        do = commit & (kv < n_steps - one_i)
        lo = splat_i(k + 1) - n_delay  # first node of each lane's segment
        j0 = ti.max(0, k + 1 - n_max)
        s11, s12, s22 = zero, zero, zero
        # Ring row of node j0, stepped with the nodes (no integer division per row).
        r0 = j0 % ring
        if is_ode == 0:
            rj = r0
            for j in range(j0, k + 1):  # the Gram matrix, projected
                row = off + rj
                rj += 1
                if rj == ring:
                    rj = 0
                yj = [buf[row, c] for c in ti.static(range(n))]
                a1 = geo.tangential(yj, [tbuf[row, o.TR_U1 + c]
                                          for c in ti.static(range(n))])
                a2 = geo.tangential(yj, [tbuf[row, o.TR_U2 + c]
                                          for c in ti.static(range(n))])
                jv = splat_i(j)
                inside = jv >= lo  # rows before a lane's segment: not its
                wj = ti.select(jv == lo, half, one)
                s11 += ti.select(inside, wj * core.dot(a1, a1), zero)
                s12 += ti.select(inside, wj * core.dot(a1, a2), zero)
                s22 += ti.select(inside, wj * core.dot(a2, a2), zero)
        p1, q1 = geo.tangential_pair(y, f, u1, l1)
        p2, q2 = geo.tangential_pair(y, f, u2, l2)
        n_hist = n_delay_f - splat(k + 1)
        h1 = core.pick(n_hist >= one, geo.tangential(y_hist, u1h), u1h)
        h2 = core.pick(n_hist >= one, geo.tangential(y_hist, u2h), u2h)
        wn = one
        if is_ode == 0:
            wn = half
        s11 += wn * core.dot(p1, p1)
        s12 += wn * core.dot(p1, p2)
        s22 += wn * core.dot(p2, p2)
        wh = ti.select(n_hist >= one, n_hist - half, zero)
        s11 += wh * core.dot(h1, h1)
        s12 += wh * core.dot(h1, h2)
        s22 += wh * core.dot(h2, h2)
        inv_n = one / ti.max(n_delay_f, one)
        s11, s12, s22 = s11 * inv_n, s12 * inv_n, s22 * inv_n
        n1 = ti.sqrt(s11)
        c12 = s12 / s11
        n2 = ti.sqrt(ti.max(s22 - c12 * s12, s11 * splat(1e-30)))
        inv1, inv2 = one / n1, one / n2
        if is_ode == 0:
            rj = r0
            for j in range(j0, k + 1):  # project and orthonormalise
                row = off + rj
                rj += 1
                if rj == ring:
                    rj = 0
                yj = [buf[row, c] for c in ti.static(range(n))]
                hfj = [buf[row, n + c] for c in ti.static(range(n))]
                a1, b1 = geo.tangential_pair(
                    yj, hfj,
                    [tbuf[row, o.TR_U1 + c] for c in ti.static(range(n))],
                    [tbuf[row, o.TR_L1 + c] for c in ti.static(range(n))])
                a2, b2 = geo.tangential_pair(
                    yj, hfj,
                    [tbuf[row, o.TR_U2 + c] for c in ti.static(range(n))],
                    [tbuf[row, o.TR_L2 + c] for c in ti.static(range(n))])
                g1, g2 = core.gram_schmidt(a1, a2, inv1, c12, inv2)
                r1, r2 = core.gram_schmidt(b1, b2, inv1, c12, inv2)
                mine = do & (splat_i(j) >= lo)
                for c in ti.static(range(n)):
                    tbuf[row, o.TR_U1 + c] = ti.select(mine, g1[c],
                                                     tbuf[row, o.TR_U1 + c])
                    tbuf[row, o.TR_U2 + c] = ti.select(mine, g2[c],
                                                     tbuf[row, o.TR_U2 + c])
                    tbuf[row, o.TR_L1 + c] = ti.select(mine, r1[c],
                                                     tbuf[row, o.TR_L1 + c])
                    tbuf[row, o.TR_L2 + c] = ti.select(mine, r2[c],
                                                     tbuf[row, o.TR_L2 + c])
        gu = core.gram_schmidt(p1, p2, inv1, c12, inv2)
        gl = core.gram_schmidt(q1, q2, inv1, c12, inv2)
        gh = core.gram_schmidt(h1, h2, inv1, c12, inv2)
        # The history's tangent only while it is in the segment (later it
        # is never read, and rescaling it further would overflow).
        in_seg = do & (n_hist >= one)
        core.assign((u1, u2, l1, l2, u1h, u2h), (
            core.pick(do, gu[0], u1), core.pick(do, gu[1], u2),
            core.pick(do, gl[0], l1), core.pick(do, gl[1], l2),
            core.pick(in_seg, gh[0], u1h), core.pick(in_seg, gh[1], u2h)))
        if is_ode == 0:  # the current node's ring row
            jcur = off + (k + 1) % ring
            hl1c, hl2c = core.scale(h_full, l1), core.scale(h_full, l2)
            for c in ti.static(range(n)):
                tbuf[jcur, o.TR_U1 + c] = ti.select(do, u1[c],
                                                  tbuf[jcur, o.TR_U1 + c])
                tbuf[jcur, o.TR_U2 + c] = ti.select(do, u2[c],
                                                  tbuf[jcur, o.TR_U2 + c])
                tbuf[jcur, o.TR_L1 + c] = ti.select(do, hl1c[c],
                                                  tbuf[jcur, o.TR_L1 + c])
                tbuf[jcur, o.TR_L2 + c] = ti.select(do, hl2c[c],
                                                  tbuf[jcur, o.TR_L2 + c])
        ci = ti.select(do, one_i, zero_i)
        for l in range(L):  # at run time (compiled once, not once per lane): writes memory only
            if ci[l] != 0:
                t_now = sf.node_time(k, n_steps[l], h_full[l], t_final)
                lc1 = lyf[g, o.LF_CUM][l] + ti.log(n1[l])
                lc2 = lyf[g, o.LF_CUM + 1][l] + ti.log(n2[l])
                lyf[g, o.LF_CUM][l] = lc1
                lyf[g, o.LF_CUM + 1][l] = lc2
                part, x = sf.lyap_part(t_now, t_att[l], t_final)
                if part >= 0:
                    b = o.LF_SUMS + LYAP_SUMS * part
                    lyf[g, b][l] += ti.cast(1.0, dt)
                    lyf[g, b + 1][l] += x
                    lyf[g, b + 2][l] += x * x
                    lyf[g, b + 3][l] += lc1
                    lyf[g, b + 4][l] += x * lc1
                    lyf[g, b + 5][l] += lc2
                    lyf[g, b + 6][l] += x * lc2

    return renormalise
