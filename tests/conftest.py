"""Shared fixtures: the paper's example body and the three integrator implementations."""

from __future__ import annotations

import os

# The theory's small eigenproblems run 10-50x slower with OpenBLAS threads on a shared 2-core
# machine; one thread per process (set before numpy is first imported).
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from delaymap import integrate_ensemble, make_members
from delaymap.reference import integrate_reference

PAPER_INERTIA = (0.8, 0.5, 0.4)


IMPLEMENTATIONS = ("lanes", "scalar", "numpy")


def final_state(implementation: str, members, T: float, h: float) -> np.ndarray:
    """M(T), shape (n, 3), from the lane kernel, the scalar (GPU-layout) kernel on the CPU,
    or the numpy reference."""
    if implementation == "numpy":
        return integrate_reference(members, T=T, h=h)
    return integrate_ensemble(members, T=T, h=h, layout=implementation).final_state


@pytest.fixture(params=IMPLEMENTATIONS)
def final_state_of(request):
    """One suite, three implementations: ``final_state_of(members, T, h) -> (n, 3)``."""
    return lambda members, T, h: final_state(request.param, members, T, h)


@pytest.fixture
def paper_member():
    """The paper's example: I = (0.8, 0.5, 0.4), alpha = 0.3, m = 1.5, tau = 0.8."""
    return make_members(tau=0.8, alpha=0.3, m=1.5, inertia=PAPER_INERTIA, eps=0.05)


def fitted_order(h: np.ndarray, err: np.ndarray) -> float:
    """Slope of log(err) against log(h), by least squares."""
    return float(np.polyfit(np.log(h), np.log(err), 1)[0])
