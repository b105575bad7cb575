"""A member's exact theory depends on its own row alone: the same bits whichever rows it is
computed with, from the cache or computed ahead (:func:`delaymap.theory.spectrum.compute_ahead`,
which the report's worker runs on a survey's grid while the survey still runs)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from delaymap.theory import member_theory, spectrum
from delaymap.theory.spectrum import clear_cache, compute_ahead, spectral_abscissa

INERTIA = (0.8, 0.5, 0.4)


def rows(n: int, seed: int):
    rng = np.random.default_rng(seed)
    return (rng.uniform(0.0, 6.0, n), rng.uniform(0.02, 0.8, n), rng.uniform(0.3, 4.0, n))


@pytest.fixture(autouse=True)
def fresh_rows(monkeypatch):
    """Each test starts and ends with no row cached or computed ahead."""
    monkeypatch.setattr(spectrum, "_AHEAD", {})
    clear_cache()
    yield
    clear_cache()


@pytest.mark.parametrize("axis", [1, 2, 3])
def test_a_rows_abscissa_does_not_depend_on_the_rows_computed_with_it(axis):
    # before 2026-12-22 the Newton polish ran until every root of a batch had converged, so
    # 45 of 400 rows differed in their last bits between one batch and batches of 7
    tau, alpha, m = rows(600, axis)
    together = spectral_abscissa(tau, alpha, m, *INERTIA, axis=axis, use_cache=False)
    for size in (1, 7, 130):
        apart = np.concatenate([
            spectral_abscissa(tau[i:i + size], alpha[i:i + size], m[i:i + size], *INERTIA,
                              axis=axis, use_cache=False) for i in range(0, 600, size)])
        assert np.array_equal(apart, together), size


def test_member_theory_does_not_depend_on_the_rows_computed_with_it():
    tau, alpha, m = rows(500, 7)
    frame = pd.DataFrame({"tau": tau, "alpha": np.round(alpha, 2), "m": np.round(m, 1),
                          "I1": INERTIA[0], "I2": INERTIA[1], "I3": INERTIA[2]})
    together = member_theory(frame)
    parts = []
    for i in range(0, len(frame), 37):
        clear_cache()
        parts.append(member_theory(frame.iloc[i:i + 37]))
    pd.testing.assert_frame_equal(pd.concat(parts), together, check_exact=True)


def test_rows_computed_ahead_give_the_same_bits_and_are_not_computed_again(monkeypatch):
    tau, alpha, m = rows(300, 11)
    fresh = spectral_abscissa(tau, alpha, m, *INERTIA, use_cache=False)
    assert compute_ahead(tau, alpha, m, *INERTIA) == 300
    assert compute_ahead(tau, alpha, m, *INERTIA) == 0  # nothing left to compute
    computed = []
    real = spectrum._roots_scaled

    def counted(t, *args, **kwargs):
        computed.append(len(t))
        return real(t, *args, **kwargs)

    monkeypatch.setattr(spectrum, "_roots_scaled", counted)
    clear_cache()  # the digest clears the cache between chunks: rows computed ahead stay
    again = spectral_abscissa(tau[::-1], alpha[::-1], m[::-1], *INERTIA)
    assert computed == []
    assert np.array_equal(again[::-1], fresh)
    # a row not computed ahead is computed (the same bits as with no row ahead)
    more = spectral_abscissa(np.append(tau[:3], 2.5), np.append(alpha[:3], 0.3),
                             np.append(m[:3], 1.7), *INERTIA)
    assert computed == [1]
    assert more[3] == spectral_abscissa(2.5, 0.3, 1.7, *INERTIA, use_cache=False)


def test_compute_ahead_keeps_no_more_than_its_bound():
    tau, alpha, m = rows(50, 3)
    assert compute_ahead(tau, alpha, m, *INERTIA, max_rows=49) == 0
    assert spectrum._AHEAD == {}
    assert compute_ahead(tau[:20], alpha[:20], m[:20], *INERTIA, max_rows=49) == 20
    assert compute_ahead(tau, alpha, m, *INERTIA, max_rows=49) == 0  # 20 + 30 > 49
    assert len(spectrum._AHEAD) == 20
