"""Numpy views of CPU Taichi ndarrays (delaymap.host_view): the values Taichi's own to_numpy
reads, writes that kernels and to_numpy see, the table kept referenced, and a refusal off the
CPU backend."""

import numpy as np
import pytest
import taichi as ti

from delaymap import backend
from delaymap.host_view import host_view


@pytest.fixture(autouse=True)
def _cpu():
    backend.ensure_backend("cpu")


@pytest.mark.parametrize("dtype, np_dtype", [(ti.f64, np.float64), (ti.f32, np.float32),
                                             (ti.i32, np.int32)])
@pytest.mark.parametrize("lanes", [8, 16])
def test_a_vector_table_reads_as_taichi_reads_it(dtype, np_dtype, lanes):
    nd = ti.ndarray(ti.types.vector(lanes, dtype), shape=(5, 7))
    values = (np.random.default_rng(lanes).standard_normal((5, 7, lanes)) * 1e3).astype(np_dtype)
    nd.from_numpy(values)
    view = host_view(nd)
    assert view.dtype == np_dtype and view.shape == (5, 7, lanes)
    np.testing.assert_array_equal(view, nd.to_numpy())
    np.testing.assert_array_equal(view, values)


def test_writes_through_a_view_reach_the_table_and_its_kernels():
    nd = ti.ndarray(ti.types.vector(8, ti.f64), shape=(3, 4))
    host_view(nd)[1, 2, 5] = -2.5
    host_view(nd)[2] = 7.0

    @ti.kernel
    def total(a: ti.types.ndarray(dtype=ti.types.vector(8, ti.f64), ndim=2)) -> ti.f64:
        s = 0.0
        for i, j in a:
            for q in ti.static(range(8)):
                s += a[i, j][q]
        return s

    assert total(nd) == pytest.approx(-2.5 + 7.0 * 4 * 8)
    assert nd.to_numpy()[1, 2, 5] == -2.5


def test_a_scalar_table():
    nd = ti.ndarray(ti.f64, shape=(3, 4))
    nd.from_numpy(np.arange(12.0).reshape(3, 4))
    np.testing.assert_array_equal(host_view(nd), np.arange(12.0).reshape(3, 4))


def test_the_view_keeps_its_table_referenced():
    nd = ti.ndarray(ti.f64, shape=(1000,))
    view = host_view(nd)
    assert view.base.table is nd


def test_off_the_cpu_backend_it_refuses(monkeypatch):
    from taichi.lang import impl

    class Cfg:
        arch = ti.cuda

    nd = ti.ndarray(ti.f64, shape=(2,))
    monkeypatch.setattr(impl, "current_cfg", lambda: Cfg)
    with pytest.raises(ValueError, match="only arch=cpu"):
        host_view(nd)
