"""Compile-once copies between the lane layout's ring buffers and compact history rows.

A continued run restores each member's history rows into its group's ring (``scatter``), and a
resumable run reads them back (``gather``), without a host copy of the whole ring: the ring is
lane-minor (row, column, lane), so a host-side fancy index over it moves every lane of every
row, and the device transfer the whole table."""

import functools

import taichi as ti

from .lanes import LANES


@functools.cache
def get_ring_copy_kernels(dtype: str):
    """(scatter, gather) for rings of ``dtype`` with :data:`LANES` lanes.

    ``scatter(ring, rows, lane, values)``: ring[rows[i], c][lane[i]] = values[i, c];
    ``gather(ring, rows, lane, values)``: values[i, c] = ring[rows[i], c][lane[i]];
    ring (R, width) lane vectors, rows and lane (m,) int32, values (m, width) of ``dtype``.
    ``scatter`` loops serially over i (one thread): two rows may share a ring row's lane
    vector, and a serial loop needs no argument about how a lane store is emitted.
    ``gather`` only reads the ring and writes distinct values[i, c]: parallel over i."""
    dt = ti.f64 if dtype == "float64" else ti.f32
    ring_t = ti.types.ndarray(dtype=ti.types.vector(LANES[dtype], dt), ndim=2)
    index_t = ti.types.ndarray(dtype=ti.i32, ndim=1)
    values_t = ti.types.ndarray(dtype=dt, ndim=2)

    @ti.kernel
    def scatter(ring: ring_t, rows: index_t, lane: index_t, values: values_t):
        ti.loop_config(serialize=True)
        for i in range(rows.shape[0]):
            for c in range(values.shape[1]):
                ring[rows[i], c][lane[i]] = values[i, c]

    @ti.kernel
    def gather(ring: ring_t, rows: index_t, lane: index_t, values: values_t):
        for i in range(rows.shape[0]):
            for c in range(values.shape[1]):
                values[i, c] = ring[rows[i], c][lane[i]]

    return scatter, gather
