"""Where a run continues from: each member's last node on its step grid and its history rows
(:class:`GridPoint`), a selection of members of one without copying its rows
(:class:`GridPointSelection`), and the history nodes a grid point's rows hold
(:func:`history_nodes`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .ring_rows import RingRows


@dataclass(frozen=True)
class GridPoint:
    """Where each member's run continues from: the last node on its step grid.

    A run ends exactly at T with a shortened final step; that step started at node k = steps - 1
    (t = k h_i), the last node of the member's grid t = j h_i. node (n,) int64: k; y, f (n, dim):
    y and dy/dt at node k; count (n,) int64: history rows per member, N_i + 1 (0 for tau = 0);
    rows (sum of count, 2 dim): (y, h_i dy/dt) at nodes k - N_i, ..., k, member after member (the
    rows the steps from node k on read; nodes before t = 0 are never read, the constant history
    is). With the Lyapunov exponents also the tangent pair: tangent (n, TANGENT_STATE.size), the
    kernels' tangent state at node k (the ``*_grid`` columns in place of the current ones), and
    tangent_rows (sum of count, TANGENT_ROW.size), the tangent ring at the same nodes. Taken
    after runs with ``resumable``, meaningful for members that ran to T with status ok. After a
    lane run both row tables are :class:`delaymap.ring_rows.RingRows` (left on the device,
    read where indexed; ``np.asarray`` reads them whole).
    """

    node: np.ndarray
    y: np.ndarray
    f: np.ndarray
    count: np.ndarray
    rows: np.ndarray
    tangent: np.ndarray | None = None
    tangent_rows: np.ndarray | None = None

    def take(self, index: np.ndarray) -> GridPoint:
        """The grid points of members ``index`` (int array, shape (n_sub,)), in that order."""
        index = np.asarray(index, dtype=np.int64)
        cnt, flat = self.count[index], self._row_positions(index)
        if self.tangent is None:
            return GridPoint(self.node[index], self.y[index], self.f[index], cnt, self.rows[flat])
        return GridPoint(self.node[index], self.y[index], self.f[index], cnt, self.rows[flat],
                         self.tangent[index], self.tangent_rows[flat])

    def select(self, index: np.ndarray) -> GridPointSelection:
        """:meth:`take` without copying the history rows: a :class:`GridPointSelection`."""
        index = np.asarray(index, dtype=np.int64)
        return GridPointSelection(self, index, self._row_positions(index))

    def history(self, j: np.ndarray | None = None) -> np.ndarray:
        """History rows j (positions in ``rows``, member after member; None: all)."""
        return np.asarray(self.rows) if j is None else self.rows[j]

    def tangent_history(self, j: np.ndarray | None = None) -> np.ndarray:
        """Tangent rows j (as :meth:`history`)."""
        return np.asarray(self.tangent_rows) if j is None else self.tangent_rows[j]

    def history_in_ring(self, j: np.ndarray, tangent: bool = False) -> tuple | None:
        """Where history rows j (or tangent rows) are on the device, (ring, ring rows, lanes),
        or None where they are host rows (see :meth:`delaymap.ring_rows.RingRows.in_ring`)."""
        table = self.tangent_rows if tangent else self.rows
        return table.in_ring(j) if isinstance(table, RingRows) else None

    def _row_positions(self, index: np.ndarray) -> np.ndarray:
        """Positions in ``rows`` of the history rows of members ``index``, member after member
        (shape (sum of count[index],))."""
        start = np.cumsum(self.count) - self.count
        cnt = self.count[index]
        return np.repeat(start[index] - (np.cumsum(cnt) - cnt), cnt) + np.arange(int(cnt.sum()))


@dataclass(frozen=True)
class GridPointSelection:
    """The grid points of members ``index`` of ``base`` (a :class:`GridPoint`), their history
    rows left in place: a launch gathers only the rows it writes into its ring, once
    (:meth:`GridPoint.take` would copy them first). The fields of a GridPoint but ``rows`` and
    ``tangent_rows``: :meth:`history` and :meth:`tangent_history` read those."""

    base: GridPoint
    index: np.ndarray
    positions: np.ndarray  # positions in base.rows of this selection's history rows, in order

    @property
    def node(self) -> np.ndarray:
        return self.base.node[self.index]

    @property
    def y(self) -> np.ndarray:
        return self.base.y[self.index]

    @property
    def f(self) -> np.ndarray:
        return self.base.f[self.index]

    @property
    def count(self) -> np.ndarray:
        return self.base.count[self.index]

    @property
    def tangent(self) -> np.ndarray | None:
        return None if self.base.tangent is None else self.base.tangent[self.index]

    def history(self, j: np.ndarray | None = None) -> np.ndarray:
        """This selection's history rows j (member after member; None: all)."""
        return self.base.rows[self.positions if j is None else self.positions[j]]

    def tangent_history(self, j: np.ndarray | None = None) -> np.ndarray:
        """This selection's tangent rows j (as :meth:`history`)."""
        return self.base.tangent_rows[self.positions if j is None else self.positions[j]]

    def history_in_ring(self, j: np.ndarray, tangent: bool = False) -> tuple | None:
        """Where this selection's history rows j are on the device (as
        :meth:`GridPoint.history_in_ring`)."""
        return self.base.history_in_ring(self.positions[j], tangent)


def history_counts(delay_steps: np.ndarray) -> np.ndarray:
    """History rows per member (int64, shape of ``delay_steps``): N + 1 for N delay steps,
    none for tau = 0 (N = 0)."""
    return np.where(delay_steps > 0, delay_steps + 1, 0).astype(np.int64)


def history_nodes(node: np.ndarray, delay_steps: np.ndarray):
    """For grid points at ``node`` (n,) with N = ``delay_steps`` (n,), the m history rows
    (N + 1 per member, none for tau = 0): for each its member (m,), its place r in the member's
    rows (m,) and its node index k - N + r (m,)."""
    count = history_counts(delay_steps)
    member = np.repeat(np.arange(len(node)), count)
    r = np.arange(int(count.sum())) - np.repeat(np.cumsum(count) - count, count)
    return member, r, node[member] - delay_steps[member] + r
