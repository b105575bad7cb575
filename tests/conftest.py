"""Shared fixtures: the paper's example body and the two integrator implementations."""

from __future__ import annotations

import numpy as np
import pytest

from delaymap import integrate_ensemble, make_members
from delaymap.reference import integrate_reference

PAPER_INERTIA = (0.8, 0.5, 0.4)


def _taichi_final(members, T, h):
    return integrate_ensemble(members, T=T, h=h).final_state


def _numpy_final(members, T, h):
    return integrate_reference(members, T=T, h=h)


@pytest.fixture(params=["taichi", "numpy"])
def final_state_of(request):
    """One suite, two implementations: ``final_state_of(members, T, h) -> (n, 3)``."""
    return _taichi_final if request.param == "taichi" else _numpy_final


@pytest.fixture
def paper_member():
    """The paper's example: I = (0.8, 0.5, 0.4), alpha = 0.3, m = 1.5, tau = 0.8."""
    return make_members(tau=0.8, alpha=0.3, m=1.5, inertia=PAPER_INERTIA, eps=0.05)


def fitted_order(h: np.ndarray, err: np.ndarray) -> float:
    """Slope of log(err) against log(h), by least squares."""
    return float(np.polyfit(np.log(h), np.log(err), 1)[0])
