"""section_returns: its cheap rejection of rows (the newest and oldest pairs first) never
changes its answer, checked against a plain loop over the docstring's definition."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from delaymap.attractor import section_returns


def returns_by_definition(times, points, t_from, scale, tol, k_max):
    """The smallest k <= k_max with at least 2 k kept points and every column pair (j, j + k)
    of kept points within tol * scale in each coordinate; the mean of t_(j+k) - t_j over the
    kept pairs. One row at a time, no shortcuts."""
    n, c = times.shape
    k_found, period = np.zeros(n, dtype=np.int64), np.full(n, np.nan)
    for i in range(n):
        kept = np.isfinite(times[i]) & (np.nan_to_num(times[i], nan=-np.inf) >= t_from)
        for k in range(1, min(k_max, c // 2) + 1):
            if kept.sum() < 2 * k:
                continue
            ok, gaps = True, []
            for j in range(c - k):
                if not (kept[j] and kept[j + k]):
                    continue
                d = np.abs(points[i, j + k] - points[i, j]).max()
                if np.isfinite(d) and not d < tol[i] * scale[i]:
                    ok = False
                    break
                gaps.append(times[i, j + k] - times[i, j])
            if ok:
                k_found[i] = k
                period[i] = np.mean(gaps) if gaps else np.nan
                break
    return k_found, period


@st.composite
def section_tables(draw):
    """Rows of section points: period-p sequences (p in 1..6) with noise, a transient at the
    start, random lengths (NaN tails as the kernels leave them), and pure noise rows."""
    n, c = draw(st.integers(1, 12)), draw(st.integers(4, 40))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    times = np.full((n, c), np.nan)
    points = np.full((n, c, 2), np.nan)
    for i in range(n):
        length = int(rng.integers(0, c + 1))
        t = np.cumsum(rng.uniform(0.5, 1.5, length))
        p = int(rng.integers(1, 7))
        cycle = rng.normal(size=(p, 2))
        pts = cycle[np.arange(length) % p] + rng.normal(scale=10 ** rng.uniform(-4, 0),
                                                        size=(length, 2))
        transient = int(rng.integers(0, length + 1))
        pts[:transient] += rng.normal(scale=rng.uniform(0, 2), size=(transient, 2))
        if rng.uniform() < 0.2:
            pts = rng.normal(size=(length, 2))
        times[i, :length], points[i, :length] = t, pts
    t_from = float(rng.uniform(0, 20))
    scale = rng.uniform(0.5, 2.0, n)
    tol = rng.choice([1e-3, 1e-2, 0.1], n)
    k_max = int(rng.integers(1, 20))
    return times, points, t_from, scale, tol, k_max


@settings(max_examples=300, deadline=None)
@given(section_tables())
def test_section_returns_matches_its_definition(table):
    k, period = section_returns(*table)
    k_ref, period_ref = returns_by_definition(*table)
    np.testing.assert_array_equal(k, k_ref)
    np.testing.assert_allclose(period, period_ref, rtol=1e-12, equal_nan=True)


def test_a_late_failure_is_found_past_the_prefiltered_pairs():
    """A period-2 row that breaks once in the middle (neither among the newest nor the oldest
    pairs) has no return at k = 2 but one at k = 4 is not claimed either: the full test runs."""
    c = 60
    t = np.arange(c, dtype=float)[None]
    pts = np.tile(np.array([[0.0, 0.0], [1.0, 1.0]]), (c // 2, 1))[None].copy()
    pts[0, 30] += 0.5  # one point off the cycle, 30 columns from either end
    k, period = section_returns(t, pts, 0.0, np.ones(1), np.array([0.01]), 10)
    assert k[0] == 0 and np.isnan(period[0])
    pts[0, 30] -= 0.5
    k, period = section_returns(t, pts, 0.0, np.ones(1), np.array([0.01]), 10)
    assert k[0] == 2 and period[0] == 2.0
