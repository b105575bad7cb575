"""Numpy views of Taichi ndarrays on the CPU backend: device tables read and written in place.

On ``arch=cpu`` an ndarray's memory is host memory, C-contiguous in its shape followed by its
element's shape (a vector ndarray of shape (G, c) with L-lane vectors is (G, c, L)). Taichi's
``to_numpy`` and ``from_numpy`` copy through a kernel launch each, ``to_numpy`` into a fresh
array whose pages Taichi's threads then fault in (10 to 20 times slower than one thread on this
VM, see :mod:`delaymap.ring_rows`'s history). A view lets numpy copy the rows it needs straight
out of (or into) the table, on the calling thread, with the same values.

A view is valid while its table lives: it holds a reference to the ndarray (so Python does not
collect it), but :func:`delaymap.ndarray_pool.delete_ndarrays` frees the memory whatever holds
it, so views are taken for one copy and dropped, never kept past a table's run. No kernel may
run while a view is written or read (the CPU backend's launches return when the kernel is done).
"""

from __future__ import annotations

import numpy as np


class _Interface:
    """The ``__array_interface__`` of a table's memory; the numpy view's base (keeps the
    ndarray referenced while the view lives)."""

    def __init__(self, nd, pointer: int, shape: tuple[int, ...], dtype: np.dtype) -> None:
        self.table = nd
        self.__array_interface__ = {"data": (pointer, False), "shape": shape,
                                    "typestr": dtype.str, "version": 3}


def host_view(nd) -> np.ndarray:
    """A writable numpy view of ndarray ``nd``'s memory, shape ``nd.arr.total_shape()`` (its
    shape, then its element's), dtype the ndarray's. Raises ValueError off the CPU backend
    (there the memory is not the host's)."""
    import taichi as ti
    from taichi.lang import impl
    from taichi.lang.util import to_numpy_type

    arch = impl.current_cfg().arch
    if arch not in (ti.x64, ti.arm64):
        raise ValueError(f"host_view: an ndarray on arch={arch} is not in host memory "
                         "(only arch=cpu)")
    shape = tuple(int(s) for s in nd.arr.total_shape())
    dtype = np.dtype(to_numpy_type(nd.dtype))
    pointer = int(impl.get_runtime().prog.get_ndarray_data_ptr_as_int(nd.arr))
    return np.asarray(_Interface(nd, pointer, shape, dtype))
