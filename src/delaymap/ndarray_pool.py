"""The lane kernel's device tables kept for reuse between runs of one process.

A survey runs the lane kernel some 300 times (the grid's chunks, the fate horizon's blocks, the
continuation's steps), each with about 18 tables of lane vectors. Creating a Taichi ndarray
zero-fills it on fresh pages (about 50 ms for a 92 MB tangent ring, page faults at 1.5-2 GB/s)
and records a Python traceback (about 0.3 ms at a survey's stack depth); Taichi 1.7 never frees a
vector ndarray itself, so each run deletes its tables at its end (taichi-dev/taichi#8763).

Here a run's vector tables go back to a free list instead, and the next run takes a table of the
same element type and shape from it: a table written whole before the kernel reads it (copied in
from the host) is taken as it is, a filled one is filled on the device (on pages already
touched that takes a fifth of a fresh allocation's time). A ring (the history) is served by the
shortest free table with at least its rows (a fresh one is made :data:`RING_HEADROOM` times
longer than asked, so that the next grid chunk's longer ring fits it), and only its own rows
are zeroed: the kernel
addresses a ring through its groups' offsets, never through its shape, so the fate horizon's
shrinking blocks reuse the grid chunk's ring. A run's tables are all taken before it starts and
given back after its read-back (a resumable run's rings when its history rows are collected or
read whole: :mod:`delaymap.ring_rows`). The free list holds at most :data:`MAX_FREE_BYTES`; the
oldest tables beyond it are deleted. A table's contents on reuse are those a fresh one would
have, so every result is the same bit for bit (``tests/test_ndarray_pool.py``).

One pool per process (:func:`pool`), used from the thread that runs the kernels;
``pool().clear()`` deletes the free tables now; a reset of Taichi
(:func:`delaymap.backend.ensure_backend` on another arch) forgets them.
"""

from __future__ import annotations

import threading
import weakref
from collections import OrderedDict

MAX_FREE_BYTES = 256 * 2**20
"""The most bytes of freed tables kept for reuse (larger tables are deleted at once)."""

RING_HEADROOM = 1.1
"""A ring made fresh has this many times the rows asked for: a survey's grid chunks follow
tau, each needing a somewhat longer ring than the one before, which then fits one made
earlier. 1.5 before 2026-12-22: on the overnight preset's longest-delay chunk (8192 members at
tau 3.6 to 4, rings of about 0.5 GB) that held 0.47 GB more at the peak (2.58 GB against
2.11 GB, one process each), while a default survey made 1274 tables fresh with 1.5 and 1286
with 1.1 (a byte bound on the headroom instead, 16 MB a ring: 2.09 GB and 1353 tables)."""

_DTYPES = {"f64": "float64", "f32": "float32"}


class NdarrayPool:
    """A free list of vector ndarrays, grouped by (lanes, dtype, shape past the first axis)."""

    def __init__(self, max_free_bytes: int = MAX_FREE_BYTES) -> None:
        self.max_free_bytes = int(max_free_bytes)
        self._groups: dict[tuple, dict[int, object]] = {}  # group -> {id: table}
        self._order: OrderedDict[int, tuple[tuple, int]] = OrderedDict()  # oldest first
        self._free_bytes = 0
        self._lock = threading.Lock()
        self._later: list = []  # tables returned by finalizers, joined at the next call
        self._holders: weakref.WeakSet = weakref.WeakSet()  # objects holding tables
        self.created = 0
        self.reused = 0

    @staticmethod
    def _group(elem, shape) -> tuple:
        return (elem.n, str(elem.dtype), tuple(int(s) for s in shape[1:]))

    def _take(self, elem, shape, any_longer: bool):
        """A free table of ``elem`` and ``shape`` (``any_longer``: the shortest with at least
        ``shape[0]`` rows), removed from the free list, or None."""
        need = int(shape[0])
        self._join_later()
        with self._lock:
            group = self._groups.get(self._group(elem, shape), {})
            fits = [(a.shape[0], ident) for ident, a in group.items()
                    if a.shape[0] == need or (any_longer and a.shape[0] > need)]
            if not fits:
                return None
            ident = min(fits)[1]
            nd = group.pop(ident)
            self._free_bytes -= self._order.pop(ident)[1]
        self.reused += 1
        return nd

    def _new(self, elem, shape):
        import taichi as ti

        self.created += 1
        return ti.ndarray(elem, shape=tuple(int(s) for s in shape))

    def table(self, elem, shape):
        """A table of ``elem`` (a ``ti.types.vector``) and ``shape`` whose contents the caller
        writes whole before any kernel reads it."""
        nd = self._take(elem, shape, False)
        return self._new(elem, shape) if nd is None else nd

    def filled(self, elem, shape, value: float):
        """A table of ``elem`` and ``shape`` with every element ``value``."""
        from .kernels.fill import get_fill_kernel

        nd = self._take(elem, shape, False)
        if nd is None:
            nd = self._new(elem, shape)
            if value == 0:  # Taichi zeroes a new table
                return nd
        get_fill_kernel(_DTYPES[str(elem.dtype)])(nd, value)
        return nd

    def ring(self, elem, rows: int, columns: int):
        """A ring: a table of ``elem`` with ``columns`` and at least ``rows`` rows, its first
        ``rows`` rows zeroed (the kernel addresses a ring through its groups' offsets, never
        its shape, so the rows past them are never read)."""
        from .kernels.fill import get_fill_rows_kernel

        nd = self._take(elem, (rows, columns), True)
        if nd is None:  # zeroed whole; longer, so that a later, longer ring fits it
            return self._new(elem, (int(rows * RING_HEADROOM), columns))
        get_fill_rows_kernel(_DTYPES[str(elem.dtype)])(nd, rows, 0.0)
        return nd

    def give_back(self, arrays) -> None:
        """Return a run's tables: vector tables join the free list (the oldest beyond
        :attr:`max_free_bytes` deleted), others are left to Python's collection."""
        from taichi.lang.matrix import MatrixNdarray, VectorNdarray

        evict = []
        arrays = list(arrays) + self._pop_later()
        with self._lock:
            for a in arrays:
                if not isinstance(a, (VectorNdarray, MatrixNdarray)) or a.arr is None:
                    continue
                nbytes = int(a.arr.nelement()) * int(a.arr.element_size())
                if isinstance(a, MatrixNdarray) or nbytes > self.max_free_bytes:
                    evict.append(a)
                    continue
                group = self._group(a, a.shape)
                self._groups.setdefault(group, {})[id(a)] = a
                self._order[id(a)] = (group, nbytes)
                self._free_bytes += nbytes
            while self._free_bytes > self.max_free_bytes:
                ident, (group, nbytes) = self._order.popitem(last=False)
                evict.append(self._groups[group].pop(ident))
                self._free_bytes -= nbytes
        delete_ndarrays(evict)

    def give_back_later(self, array) -> None:
        """Return a table from a finalizer (which may run inside a pool call, when Python
        collects): it joins the free list at the next call."""
        self._later.append(array)  # atomic under the GIL

    def _pop_later(self) -> list:
        out = []
        while self._later:
            out.append(self._later.pop())
        return out

    def _join_later(self) -> None:
        if self._later:
            self.give_back([])

    def track(self, holder) -> None:
        """Remember ``holder`` (it has ``read_all()``, which copies its tables' contents to the
        host and returns them) until it is collected: :meth:`forget` reads it first."""
        self._holders.add(holder)

    def _drop_free(self) -> list:
        """Empty the free list; its tables."""
        with self._lock:
            out = [a for group in self._groups.values() for a in group.values()]
            self._groups.clear()
            self._order.clear()
            self._free_bytes = 0
        return out

    def forget(self) -> None:
        """Drop the free list without deleting (Taichi is being reset: its tables go with
        it); every live holder (:meth:`track`) is read whole first."""
        for holder in list(self._holders):
            holder.read_all()
        self._holders = weakref.WeakSet()
        self._pop_later()
        self._drop_free()

    def clear(self) -> None:
        """Delete every free table now (tables still held stay)."""
        delete_ndarrays(self._drop_free() + self._pop_later())

    @property
    def free_bytes(self) -> int:
        """Bytes held by the free list."""
        return self._free_bytes


def delete_ndarrays(arrays) -> None:
    """Free the device memory of vector or matrix ndarrays now. Taichi 1.7 frees a scalar
    ndarray when Python collects it, but never a vector or matrix one (taichi-dev/taichi#8763):
    without this every run kept its tables, about 94 MB per 2048-member run with the exponents,
    until the process ended."""
    from taichi.lang import impl
    from taichi.lang.matrix import MatrixNdarray, VectorNdarray

    prog = impl.get_runtime().prog
    for a in arrays:
        if isinstance(a, (VectorNdarray, MatrixNdarray)) and a.arr is not None:
            prog.delete_ndarray(a.arr)
            a.arr = None


_POOL: NdarrayPool | None = None


def pool() -> NdarrayPool:
    """This process's pool."""
    global _POOL
    if _POOL is None:
        _POOL = NdarrayPool()
    return _POOL
