"""A compile-once fill of lane-vector ndarrays (the lane layout's NaN-initialised tables)."""

import functools

import taichi as ti

from .lanes import LANES


@functools.cache
def get_fill_kernel(dtype: str):
    """Compile-once kernel ``fill(nd, value)``: every lane vector of the 2-d ndarray ``nd``
    (of ``dtype``, :data:`LANES` lanes) set to ``value`` in place. Taichi's own
    ``Ndarray.fill`` takes its value as a template argument, so it compiles a new kernel on
    every call (about 2 ms each, thousands of calls in a survey)."""
    dt = ti.f64 if dtype == "float64" else ti.f32

    @ti.kernel
    def fill(nd: ti.types.ndarray(dtype=ti.types.vector(LANES[dtype], dt), ndim=2), value: dt):
        for i, j in nd:
            nd[i, j] = value

    return fill


@functools.cache
def get_fill_rows_kernel(dtype: str):
    """Compile-once kernel ``fill_rows(nd, rows, value)``: the lane vectors of the first
    ``rows`` rows of the 2-d ndarray ``nd`` set to ``value`` in place (a ring served by a
    longer table: the rows past its own are never read)."""
    dt = ti.f64 if dtype == "float64" else ti.f32

    @ti.kernel
    def fill_rows(nd: ti.types.ndarray(dtype=ti.types.vector(LANES[dtype], dt), ndim=2),
                  rows: ti.i32, value: dt):
        for i, j in ti.ndrange(rows, nd.shape[1]):
            nd[i, j] = value

    return fill_rows
