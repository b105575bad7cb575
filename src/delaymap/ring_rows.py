"""A resumable run's history rows left in its device ring, read back only where asked.

A resumable lane run (``resumable=True``: the fate horizon's blocks, the continuation's steps)
ends with each member's grid point, whose history rows (N_i + 1 a member) a later run starts
from. Reading every member's rows back to the host after every run was about 8 s of the default
survey's 75 (the ``gather`` kernel, 596 calls); the fate horizon and the continuation go on
with only some members, and the others' rows were never read. :class:`RingRows` keeps the ring
and the (ring row, lane) of each history row: a continued lane run copies the rows it starts
from ring to ring on the device (:meth:`RingRows.in_ring`, :mod:`delaymap.kernels.ring_copy`),
and indexing gathers the rows asked for on the host, when they are asked for (numpy takes them
out of the ring in place, :mod:`delaymap.host_view`; the values, their order and their float64
conversion are those of a full read-back). The ring goes back to :mod:`delaymap.ndarray_pool`
when the rows are collected or read whole; a reset of Taichi reads every live one whole first.
"""

from __future__ import annotations

import weakref

import numpy as np

from . import ndarray_pool
from .host_view import host_view


class RingRows:
    """History rows (m, columns) float64, member after member, held in a device ring.

    Indexing (an int, a slice, an int or bool array on the first axis, then any index on the
    columns) gathers those rows only; ``np.asarray`` reads them all (kept on the host, the ring
    given back).

    Args:
        ring: the run's ring, a vector ndarray (R, columns) of lane vectors (float64 or
            float32).
        rows, lanes: (m,) ring row and lane of history row i.
    """

    def __init__(self, ring, rows: np.ndarray, lanes: np.ndarray) -> None:
        self._ring = ring
        self._rows = np.ascontiguousarray(rows, dtype=np.int32)
        self._lanes = np.ascontiguousarray(lanes, dtype=np.int32)
        self._full: np.ndarray | None = None
        self.shape = (len(self._rows), int(ring.shape[1]))
        self._release = weakref.finalize(self, ndarray_pool.pool().give_back_later, ring)
        self._release.atexit = False  # at exit Taichi's program goes first
        ndarray_pool.pool().track(self)

    def __len__(self) -> int:
        return self.shape[0]

    def _gather(self, j: np.ndarray) -> np.ndarray:
        """Rows j (int (k,), in [0, m)) as (k, columns) float64."""
        if self._full is not None:
            return self._full[j]
        values = host_view(self._ring)[self._rows[j], :, self._lanes[j]]  # a copy, (k, c)
        return values.astype(np.float64, copy=False)

    def in_ring(self, j: np.ndarray) -> tuple | None:
        """Where rows j (int (k,), in [0, m)) are on the device: (ring, ring rows (k,) int32,
        lanes (k,) int32), or None once the rows are read whole (the ring given back)."""
        if self._full is not None:
            return None
        return self._ring, self._rows[j], self._lanes[j]

    def __getitem__(self, key) -> np.ndarray:
        first, rest = (key[0], key[1:]) if isinstance(key, tuple) else (key, ())
        m = len(self)
        if isinstance(first, slice):
            j = np.arange(m)[first]
        elif np.ndim(first) == 0:
            return self[(np.asarray([first]),) + rest][0]
        else:
            j = np.asarray(first)
            if j.dtype == bool:
                if j.shape != (m,):
                    raise IndexError(f"boolean index of shape {j.shape} for {m} rows")
                j = np.flatnonzero(j)
            j = j.astype(np.int64, copy=False).reshape(-1)
            if j.size and (j.min() < -m or j.max() >= m):
                raise IndexError(f"row index out of range for {m} rows")
            j = np.where(j < 0, j + m, j)
        out = self._gather(j)
        return out[(slice(None),) + tuple(rest)] if rest else out

    def read_all(self) -> np.ndarray:
        """Every row on the host (m, columns) float64; the ring is given back."""
        if self._full is None:
            self._full = self._gather(np.arange(len(self)))
            self._ring = None
            self._release()
        return self._full

    def __array__(self, dtype=None, copy=None):
        a = self.read_all()
        return a if dtype is None else a.astype(dtype)

