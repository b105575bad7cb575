"""GridPoint.select (the history rows left in place) against GridPoint.take (copied)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from delaymap.grid_point import GridPoint


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_select_reads_the_rows_take_copies(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 12))
    count = rng.integers(0, 6, n).astype(np.int64)  # 0: a member without delay
    rows = int(count.sum())
    grid = GridPoint(rng.integers(0, 99, n), rng.normal(size=(n, 3)), rng.normal(size=(n, 3)),
                     count, rng.normal(size=(rows, 6)), rng.normal(size=(n, 30)),
                     rng.normal(size=(rows, 12)))
    index = rng.integers(0, n, int(rng.integers(1, 2 * n)))  # repeats, any order
    taken, chosen = grid.take(index), grid.select(index)
    for name in ("node", "y", "f", "count", "tangent"):
        np.testing.assert_array_equal(getattr(chosen, name), getattr(taken, name))
    np.testing.assert_array_equal(chosen.history(), taken.rows)
    np.testing.assert_array_equal(chosen.tangent_history(), taken.tangent_rows)
    if len(taken.rows):
        j = rng.integers(0, len(taken.rows), 7)
        np.testing.assert_array_equal(chosen.history(j), taken.history(j))
        np.testing.assert_array_equal(chosen.tangent_history(j), taken.tangent_rows[j])
