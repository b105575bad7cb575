"""The GPU code path on Taichi's Vulkan backend (Mesa's llvmpipe in CI) against arch=cpu.

Skipped, with the reason, where no Vulkan device is found (.ci/run installs Mesa's software
driver, mesa-vulkan-drivers, where apt is available).
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import PAPER_INERTIA

from delaymap import backend, integrate_ensemble, make_members
from delaymap.errors import BackendUnavailableError
from delaymap.spec import spec_from_dict
from delaymap.store import load_survey
from delaymap.survey import run_survey

pytestmark = pytest.mark.vulkan


@pytest.fixture(scope="module")
def vulkan():
    """Start Vulkan once for the module; put the CPU back afterwards."""
    try:
        backend.ensure_backend("vulkan")
    except BackendUnavailableError as exc:
        pytest.skip(f"no Vulkan device: {exc}")
    yield
    backend.ensure_backend("cpu")


def _members():
    rng = np.random.default_rng(3)
    tau = np.array([0.0, 0.004, 0.15, 0.8, 1.3, 2.95, 0.0, 0.45])  # tau = 0, tau < h, long
    return make_members(tau=tau, alpha=rng.uniform(0.05, 0.6, 8), m=rng.uniform(0.5, 2.5, 8),
                        inertia=PAPER_INERTIA, eps=0.05, psi=rng.uniform(0, 6, 8))


def _both(dtype, **kw):
    mem = _members()
    gpu = integrate_ensemble(mem, T=50.0, h=0.01, dtype=dtype, arch="vulkan", **kw)
    backend.ensure_backend("cpu")
    cpu = integrate_ensemble(mem, T=50.0, h=0.01, dtype=dtype, arch="cpu", **kw)
    backend.ensure_backend("vulkan")
    return cpu, gpu


@pytest.mark.parametrize("dtype, atol", [("float64", 1e-9), ("float32", 1e-4)])
def test_vulkan_matches_cpu(vulkan, dtype, atol):
    """float64 to 1e-9; float32 to the cpu float32-vs-float64 tolerance (1e-4)."""
    cpu, gpu = _both(dtype, record=[3], record_stride=50)
    np.testing.assert_allclose(gpu.final_state, cpu.final_state, atol=atol)
    np.testing.assert_array_equal(gpu.status, cpu.status)
    np.testing.assert_array_equal(gpu.crossing_count, cpu.crossing_count)
    np.testing.assert_allclose(gpu.window_angle, cpu.window_angle, rtol=10 * atol, atol=atol)
    np.testing.assert_allclose(gpu.crossings, cpu.crossings, atol=100 * atol)
    np.testing.assert_allclose(gpu.norm_drift, cpu.norm_drift, atol=atol)
    np.testing.assert_allclose(gpu.trajectories[3][["M1", "M2", "M3"]],
                               cpu.trajectories[3][["M1", "M2", "M3"]], atol=atol)
    assert gpu.arch == "vulkan"


def test_vulkan_small_survey_labels_equal_cpu(vulkan, tmp_path):
    labels = {}
    for arch in ("vulkan", "cpu"):
        spec = spec_from_dict({
            "grid": {"tau": {"start": 0.0, "stop": 2.0, "num": 41}, "alpha": [0.1, 0.3],
                     "m": [1.5], "inertia": list(PAPER_INERTIA)},
            "integration": {"T": 200.0, "h": 0.01, "arch": arch}, "run": {"chunk_size": 32},
        })
        run_survey(spec, tmp_path / arch, progress=False, report=False)
        labels[arch] = load_survey(tmp_path / arch)["label"].astype(str).tolist()
    backend.ensure_backend("vulkan")
    assert labels["vulkan"] == labels["cpu"]
    assert set(labels["cpu"]) >= {"converging", "periodic"}
