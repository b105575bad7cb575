"""A compile-once copy of history rows from one lane ring to another, on the device.

A continued lane run (the fate horizon's blocks, the continuation's steps) starts from the
history rows an earlier run left in its ring (:class:`delaymap.ring_rows.RingRows`). Reading
them to the host and writing them into the new ring moved about 18 million rows of 6 and of
12 values through fresh host pages in the default survey; this copies them ring to ring, the
same values (both rings are of the run's dtype)."""

import functools

import taichi as ti

from .lanes import LANES


@functools.cache
def get_ring_to_ring_kernel(dtype: str):
    """``copy(src, src_row, src_lane, dst)``: for every row r of the tables, lane l and column
    c, dst[r, c][l] = src[src_row[r, l], c][src_lane[r, l]] where src_row[r, l] >= 0 (dst keeps
    its value elsewhere); src and dst (R, width) lane vectors of ``dtype`` (:data:`LANES`
    lanes, the same width), src_row and src_lane (rows, lanes) int32, rows <= dst's. Parallel
    over the rows of dst: each thread owns whole destination lane vectors."""
    dt = ti.f64 if dtype == "float64" else ti.f32
    L = LANES[dtype]
    ring_t = ti.types.ndarray(dtype=ti.types.vector(L, dt), ndim=2)
    index_t = ti.types.ndarray(dtype=ti.i32, ndim=2)

    @ti.kernel
    def copy(src: ring_t, src_row: index_t, src_lane: index_t, dst: ring_t):
        for r in range(src_row.shape[0]):
            for c in range(dst.shape[1]):
                v = dst[r, c]
                for lane in ti.static(range(L)):
                    s = src_row[r, lane]
                    if s >= 0:
                        v[lane] = src[s, c][src_lane[r, lane]]
                dst[r, c] = v

    return copy
