"""The lane kernel's reused device tables (delaymap.ndarray_pool): a table on reuse holds what a
fresh one would, the ring slack and the free list's bound hold, and a run on reused tables
gives the bits of a run on fresh ones."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from delaymap import integrate_ensemble, ndarray_pool
from delaymap.backend import ensure_backend
from delaymap.integrate import continue_ensemble


@pytest.fixture
def vec():
    ensure_backend("cpu")
    import taichi as ti

    return ti.types.vector(8, ti.f64)


def test_a_reused_ring_is_zeroed_on_its_rows_and_a_filled_table_everywhere(vec):
    from delaymap.kernels.fill import get_fill_kernel

    tables = ndarray_pool.NdarrayPool()
    a = tables.ring(vec, 50, 6)
    rows_a = int(50 * ndarray_pool.RING_HEADROOM)
    assert a.shape == (rows_a, 6) and rows_a > 50  # made fresh with RING_HEADROOM's rows
    get_fill_kernel("float64")(a, 3.5)  # what a run leaves behind
    tables.give_back([a])
    b = tables.ring(vec, 20, 6)
    assert b is a and tables.reused == 1  # the longer table serves the shorter ring
    rows = b.to_numpy()
    assert np.count_nonzero(rows[:20]) == 0 and (rows[20:] == 3.5).all()
    tables.give_back([b])
    c = tables.filled(vec, (rows_a, 6), np.nan)
    assert c is a and np.isnan(c.to_numpy()).all()
    tables.give_back([c])
    d = tables.filled(vec, (rows_a, 6), 0.0)
    assert d is a and np.count_nonzero(d.to_numpy()) == 0
    fresh = tables.filled(vec, (7, 6), 0.0)  # a new table: zeroed by Taichi
    assert np.count_nonzero(fresh.to_numpy()) == 0
    tables.give_back([d, fresh])
    tables.clear()


def test_shapes_served(vec):
    tables = ndarray_pool.NdarrayPool()
    a, b = tables.ring(vec, 100, 6), tables.ring(vec, 60, 6)
    rows_a, rows_b = int(100 * ndarray_pool.RING_HEADROOM), int(60 * ndarray_pool.RING_HEADROOM)
    assert a.shape == (rows_a, 6) and b.shape == (rows_b, 6) and rows_b < 100 < rows_a
    tables.give_back([a, b])
    # a table copied in whole must have its shape exactly; a ring takes the shortest longer one
    others = [tables.table(vec, (99, 6)),  # not a ring: exactly
              tables.ring(vec, 100, 12),  # other columns
              tables.ring(vec, rows_a + 1, 6)]  # too few rows
    assert all(x is not a and x is not b for x in others)
    assert tables.ring(vec, rows_b - 1, 6) is b and tables.ring(vec, rows_b + 1, 6) is a
    assert tables.created == 5 and tables.reused == 2
    tables.give_back(others + [a, b])
    assert tables.table(vec, (rows_a, 6)) is a
    tables.clear()


def test_a_longer_ring_fits_one_made_before(vec):
    # A survey's grid chunks follow tau: each asks for a somewhat longer ring than the last.
    tables = ndarray_pool.NdarrayPool()
    first = tables.ring(vec, 1000, 6)
    tables.give_back([first])
    longer = int(1000 * ndarray_pool.RING_HEADROOM)  # the most rows it was made with
    assert longer > 1000
    assert tables.ring(vec, longer, 6) is first and tables.created == 1
    tables.give_back([first])
    tables.clear()


def test_the_free_list_keeps_at_most_its_bytes(vec):
    row_bytes = 6 * 8 * 8
    tables = ndarray_pool.NdarrayPool(max_free_bytes=250 * row_bytes)
    arrays = [tables.table(vec, (100, 6)) for _ in range(3)]
    big = tables.table(vec, (300, 6))
    tables.give_back(arrays + [big])
    assert tables.free_bytes == 200 * row_bytes  # two of the three (the oldest deleted)
    assert big.arr is None and arrays[0].arr is None  # deleted, not kept
    assert arrays[1].arr is not None and arrays[2].arr is not None
    tables.clear()
    assert tables.free_bytes == 0 and arrays[1].arr is None


def _features(r) -> dict[str, np.ndarray]:
    out = {k: v for k, v in vars(r).items() if isinstance(v, np.ndarray)}
    out.update({f"trajectory{i}": tr.to_numpy() for i, tr in r.trajectories.items()})
    return out


def test_runs_on_reused_tables_give_the_bits_of_fresh_tables():
    rng = np.random.default_rng(3)
    n = 40
    members = pd.DataFrame(dict(tau=np.r_[0.0, rng.uniform(0.05, 2.5, n - 1)],
                                alpha=rng.uniform(0.02, 0.3, n), m=rng.uniform(0.5, 3.0, n),
                                I1=2.0, I2=1.2, I3=0.7, eps=rng.uniform(0.01, 0.4, n),
                                psi=rng.uniform(0, 6, n)))

    def run():
        r = integrate_ensemble(members, T=30.0, h=0.02, lyapunov=True, resumable=True,
                               record=(2,), layout="lanes")
        return _features(r), _features(continue_ensemble(r, np.arange(0, n, 3), T=55.0))

    tables = ndarray_pool.pool()
    tables.clear()
    created = tables.created
    fresh = run()  # every table new
    assert tables.created > created
    # another ensemble's run leaves its tables (other values, NaNs) in the free list
    integrate_ensemble(members.assign(eps=0.3, tau=members.tau * 1.1), T=30.0, h=0.02,
                       lyapunov=True, resumable=True, layout="lanes")
    reused = tables.reused
    again = run()
    assert tables.reused > reused
    for first, second in zip(fresh, again, strict=True):
        assert first.keys() == second.keys()
        for k in first:
            np.testing.assert_array_equal(first[k], second[k], err_msg=k)
