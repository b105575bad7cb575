"""The lane layout's attractor span, one block: the state's time integral, least and greatest
values over the nodes at t >= t_att, and the span's length, in the group's ``att`` rows.

Kept in memory, not in registers across the step loop (ten more live vectors spill the lane
kernel's registers). All rows are read before any is written: after a store, every ndarray
access reloads its table's address and strides (LLVM cannot rule out aliasing), so
interleaved reads and writes pay that reload per row. A ``ti.func`` of templates, inlined into
the lane kernel on the caller's variables and tables.
"""

import functools

import taichi as ti

from .offsets import kernel_offsets


@functools.cache
def lane_attractor_span(model, lyapunov: bool):
    """The span block of the lane kernel of (``model``, ``lyapunov``)."""
    o = kernel_offsets(model, lyapunov)
    n = o.n

    @ti.func
    def add_to_span(att: ti.template(), g: ti.template(), inside: ti.template(),
                    h: ti.template(), y_new: ti.template()):
        """Add the step of length h to new node y_new (n vectors) to group g's span in the
        lanes of ``inside``."""
        s_c = [att[g, o.AT_MSUM + c] for c in ti.static(range(n))]
        lo_c = [att[g, o.AT_MMIN + c] for c in ti.static(range(n))]
        hi_c = [att[g, o.AT_MMAX + c] for c in ti.static(range(n))]
        sp = att[g, o.AT_SPAN]
        for c in ti.static(range(n)):
            att[g, o.AT_MSUM + c] = ti.select(inside, s_c[c] + h * y_new[c], s_c[c])
            att[g, o.AT_MMIN + c] = ti.select(inside, ti.min(lo_c[c], y_new[c]), lo_c[c])
            att[g, o.AT_MMAX + c] = ti.select(inside, ti.max(hi_c[c], y_new[c]), hi_c[c])
        att[g, o.AT_SPAN] = ti.select(inside, sp + h, sp)

    return add_to_span
