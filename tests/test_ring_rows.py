"""History rows left in the device ring (delaymap.ring_rows.RingRows): indexed like the host
table of the same rows, read whole by np.asarray, the ring given back when read or collected,
and read whole before Taichi is reset."""

from __future__ import annotations

import gc

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from delaymap import integrate_ensemble, make_members, ndarray_pool
from delaymap.ring_rows import RingRows


@pytest.fixture(scope="module")
def run():
    rng = np.random.default_rng(5)
    members = make_members(tau=rng.uniform(0.2, 2.0, 30), alpha=0.3, m=1.5,
                           inertia=(0.8, 0.5, 0.4))
    res = integrate_ensemble(members, T=6.0, h=0.02, lyapunov=True, resumable=True,
                             layout="lanes")
    rows = res.grid.tangent_rows
    # the reference by another route: the whole ring through Taichi's to_numpy, (R, c, lanes)
    host = rows._ring.to_numpy()[rows._rows, :, rows._lanes]
    return res, host


def test_a_lane_run_leaves_its_rows_on_the_device(run):
    run, _ = run
    assert isinstance(run.grid.rows, RingRows) and isinstance(run.grid.tangent_rows, RingRows)
    assert run.grid.rows.shape == (int(run.grid.count.sum()), 6)
    assert run.grid.tangent_rows.shape[0] == run.grid.rows.shape[0]


@settings(max_examples=40, deadline=None)
@given(st.data())
def test_indexing_reads_the_rows_the_host_table_has(run, data):
    run, host = run
    rows = run.grid.tangent_rows
    m = len(rows)
    j = np.asarray(data.draw(st.lists(st.integers(-m, m - 1), max_size=40)), dtype=np.int64)
    np.testing.assert_array_equal(rows[j], host[j])
    a, b = sorted(data.draw(st.tuples(st.integers(0, m), st.integers(0, m))))
    np.testing.assert_array_equal(rows[a:b, :3], host[a:b, :3])
    np.testing.assert_array_equal(rows[a:b:3], host[a:b:3])
    i = data.draw(st.integers(-m, m - 1))
    np.testing.assert_array_equal(rows[i], host[i])
    np.testing.assert_array_equal(rows[i, 2:5], host[i, 2:5])
    mask = np.asarray(data.draw(st.lists(st.booleans(), min_size=m, max_size=m)))
    np.testing.assert_array_equal(rows[mask], host[mask])


def test_bad_indices_are_refused(run):
    rows = run[0].grid.rows
    m = len(rows)
    with pytest.raises(IndexError):
        rows[np.array([0, m])]
    with pytest.raises(IndexError):
        rows[np.array([-m - 1])]
    with pytest.raises(IndexError):
        rows[np.ones(m + 1, dtype=bool)]


def test_the_ring_goes_back_when_read_whole_or_collected():
    tables = ndarray_pool.pool()
    members = make_members(tau=np.linspace(0.3, 1.0, 12), alpha=0.3, m=1.5,
                           inertia=(0.8, 0.5, 0.4))
    res = integrate_ensemble(members, T=4.0, h=0.02, resumable=True, layout="lanes")
    rows = res.grid.rows
    ring = rows._ring
    before = np.asarray(rows).copy()
    assert rows._ring is None and ring.arr is not None  # read whole: the ring given back
    tables.give_back([])  # joins the free list at the next call
    assert any(ring is a for group in tables._groups.values() for a in group.values())
    np.testing.assert_array_equal(rows[np.arange(len(rows))], before)  # from the host copy
    res2 = integrate_ensemble(members, T=4.0, h=0.02, resumable=True, layout="lanes")
    ring2 = res2.grid.rows._ring
    del res2
    gc.collect()
    tables.give_back([])
    assert any(ring2 is a for group in tables._groups.values() for a in group.values())


def test_a_reset_reads_the_live_rows_first():
    members = make_members(tau=np.linspace(0.3, 1.0, 12), alpha=0.3, m=1.5,
                           inertia=(0.8, 0.5, 0.4))
    res = integrate_ensemble(members, T=4.0, h=0.02, resumable=True, layout="lanes")
    rows = res.grid.rows
    expected = rows[np.arange(len(rows))]
    ndarray_pool.pool().forget()  # what ensure_backend does before ti.reset
    assert rows._ring is None
    np.testing.assert_array_equal(np.asarray(rows), expected)


def test_a_continued_run_copies_its_start_ring_to_ring(monkeypatch):
    # From rows left in the ring (copied on the device) and from the same rows on the host:
    # the same continued run, bit for bit, and the device copy is the one taken.
    import dataclasses

    import delaymap.kernels.ring_copy as ring_copy

    from delaymap.integrate import continue_ensemble

    rng = np.random.default_rng(8)
    members = make_members(tau=rng.uniform(0.2, 2.0, 30), alpha=0.3, m=1.5,
                           inertia=(0.8, 0.5, 0.4))
    res = integrate_ensemble(members, T=6.0, h=0.02, lyapunov=True, resumable=True,
                             layout="lanes")
    copies = []
    kernel = ring_copy.get_ring_to_ring_kernel

    def counted(dtype):
        def copy(*args):
            copies.append(int((args[1] >= 0).sum()))  # rows copied
            return kernel(dtype)(*args)
        return copy

    monkeypatch.setattr(ring_copy, "get_ring_to_ring_kernel", counted)
    index = np.arange(0, 30, 2)
    on_device = continue_ensemble(res, index, T=9.0)
    assert len(copies) == 2 and copies[0] > 0  # rows and tangent rows, ring to ring
    host = dataclasses.replace(res.grid, rows=np.asarray(res.grid.rows),
                               tangent_rows=np.asarray(res.grid.tangent_rows))
    on_host = continue_ensemble(dataclasses.replace(res, grid=host), index, T=9.0)
    for name, a in vars(on_device).items():
        if isinstance(a, np.ndarray):
            np.testing.assert_array_equal(a, getattr(on_host, name), err_msg=name)
    np.testing.assert_array_equal(np.asarray(on_device.grid.tangent_rows),
                                  np.asarray(on_host.grid.tangent_rows))
