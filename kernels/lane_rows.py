"""The lane layout's ring rows: the delayed interval's reads where lanes differ, the new
node's stores (and the lanes' vector constants).

A group's lanes share the ring rows of nodes k - N_max and k - N_max + 1 (read by the caller);
lanes with N_max - 1 delay steps (``short``, a "mixed" group) take the next pair instead, and
the lanes of a group whose delay steps spread by 2 or more gather their own rows. One block for
the state's ring and the tangent pair's: a ``ti.func`` of templates, inlined on the caller's
variables (the four row values are replaced in place). The stores: a row of blocks of n
columns each, written outright when every lane of the group is active, else lane by lane.
"""

import functools

import taichi as ti

from . import core


@functools.cache
def lane_splats(dtype: str, lanes: int):
    """(splat, splat_i): a float of the kernel's dtype, or an int, repeated in every lane.
    Vector constants only: a Python float times a vector crashes the non-scalarised codegen
    in float32 (Taichi 1.7)."""
    dt = ti.f64 if dtype == "float64" else ti.f32
    V = ti.types.vector(lanes, dt)
    VI = ti.types.vector(lanes, ti.i32)

    @ti.func
    def splat(x):
        return V([ti.cast(x, dt) for _ in ti.static(range(lanes))])

    @ti.func
    def splat_i(x):
        return VI([x for _ in ti.static(range(lanes))])

    return splat, splat_i


@functools.cache
def lane_row_shift(n: int, lanes: int):
    """The row block for states of n components and groups of ``lanes``."""
    L = lanes

    @ti.func
    def shift_rows(tab: ti.template(), cy: ti.template(), cf: ti.template(),
                   where: ti.template(), rows: ti.template()):
        """Replace rows = (y_a, h f_a, y_b, h f_b), read from the group's shared ring rows at
        columns cy (values) and cf (h times derivatives) of ``tab``, where lanes differ;
        where = (offset, row c, each lane's row, ring length, mixed, spread, short)."""
        off, jc, jl, ring, mixed, spread, short = ti.static(where)
        ya, fa, yb, fb = ti.static(rows)
        if mixed:
            yc = [tab[off + jc, cy + c] for c in ti.static(range(n))]
            fc = [tab[off + jc, cf + c] for c in ti.static(range(n))]
            core.assign((ya, fa, yb, fb), (core.pick(short, yb, ya), core.pick(short, fb, fa),
                                           core.pick(short, yc, yb), core.pick(short, fc, fb)))
        elif spread >= 2:  # each lane's own rows (a gather)
            for l in ti.static(range(L)):
                ra = off + jl[l]
                rb = off + (jl[l] + 1) % ring
                for c in ti.static(range(n)):
                    ya[c][l] = tab[ra, cy + c][l]
                    fa[c][l] = tab[ra, cf + c][l]
                    yb[c][l] = tab[rb, cy + c][l]
                    fb[c][l] = tab[rb, cf + c][l]

    return shift_rows


@functools.cache
def lane_row_store(n: int):
    """The row store blocks for states of n components: (store_row, store_selected)."""

    @ti.func
    def store_selected(tab: ti.template(), row: ti.template(), blocks: ti.template(),
                       mask: ti.template()):
        """Store blocks = ((first column, n values), ...) in ring row ``row`` of ``tab`` in the
        lanes of ``mask`` only (the others keep theirs)."""
        for c in ti.static(range(n)):
            for b in ti.static(range(len(blocks))):
                col = ti.static(blocks[b][0] + c)
                tab[row, col] = ti.select(mask, blocks[b][1][c], tab[row, col])

    @ti.func
    def store_row(tab: ti.template(), row: ti.template(), blocks: ti.template(),
                  full: ti.template(), active: ti.template()):
        """:func:`store_selected` of the ``active`` lanes (the ring of a lane past its end, or
        before its first step, is the history a longer horizon continues from), outright when
        ``full`` (every lane active)."""
        if full:
            for c in ti.static(range(n)):
                for b in ti.static(range(len(blocks))):
                    tab[row, blocks[b][0] + c] = blocks[b][1][c]
        else:
            store_selected(tab, row, blocks, active)

    return store_row, store_selected
