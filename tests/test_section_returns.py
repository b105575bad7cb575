"""section_returns: its cheap rejection of rows (the newest and oldest pairs first) never
changes its answer, checked against a plain loop over the docstring's definition; the
contraction-scaled tolerance and the split test on the transients they are there for."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from delaymap.attractor import section_returns


def pair_gaps(times, points, kept, k):
    """The kept column pairs (j, j + k) of one row: (largest coordinate gaps, time gaps)."""
    c = len(times)
    pairs = [j for j in range(c - k) if kept[j] and kept[j + k]]
    gaps = [np.abs(points[j + k] - points[j]).max() for j in pairs]
    return np.array(gaps), np.array([times[j + k] - times[j] for j in pairs])


def returns_at(row, k: int, factor: float) -> bool:
    """One row (times, points, kept, tol, scale) returns after k crossings at ``factor``
    times its tolerance, and for k > 1 its points are split (the definition below)."""
    times, points, kept, tol, scale = row
    gaps = pair_gaps(times, points, kept, k)[0]
    finite = gaps[np.isfinite(gaps)]
    if not (finite < tol * factor * scale).all():
        return False
    if k == 1 or not len(finite):
        return True
    bound = finite.max() / factor
    return all((pair_gaps(times, points, kept, d)[0] > 4.0 * bound).all()
               for d in range(1, k) if k % d == 0)


def returns_by_definition(times, points, t_from, scale, tol, k_max, rate=None, tol_floor=0.0):
    """The smallest k <= k_max with at least 2 k kept points and every column pair (j, j + k)
    of kept points within tol * scale in each coordinate (k > 1 with ``rate`` < 0: tol times
    1 - exp(rate P_k), P_k the mean of t_(j+k) - t_j, not below ``tol_floor``), and for k > 1
    every kept pair (j, j + d), d a proper divisor of k, farther apart than 4 times the largest
    k-gap over that factor; the period is P_k. One row at a time, no shortcuts."""
    n, c = times.shape
    rate = np.zeros(n) if rate is None else rate
    k_found, period = np.zeros(n, dtype=np.int64), np.full(n, np.nan)
    near = np.zeros(n, dtype=bool)
    for i in range(n):
        kept = np.isfinite(times[i]) & (np.nan_to_num(times[i], nan=-np.inf) >= t_from)
        row = (times[i], points[i], kept, tol[i], scale[i])
        for k in range(1, min(k_max, c // 2) + 1):
            if kept.sum() < 2 * k:
                continue
            dt = pair_gaps(times[i], points[i], kept, k)[1]
            p_k = np.mean(dt) if len(dt) else np.nan
            factor = 1.0 - np.exp(rate[i] * p_k) if k > 1 and rate[i] < 0 else 1.0
            near[i] |= returns_at(row, k, 1.0)
            if returns_at(row, k, max(factor, min(tol_floor / tol[i], 1.0))):
                k_found[i] = k
                period[i] = p_k
                break
    return k_found, period, near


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
    rate = np.where(rng.uniform(size=n) < 0.5, -(10 ** rng.uniform(-4, -0.5, n)), 0.0)
    tol_floor = float(rng.choice([0.0, 1e-6, 1e-3]))
    return times, points, t_from, scale, tol, k_max, rate, tol_floor


@settings(max_examples=300, deadline=None)
@given(section_tables())
def test_section_returns_matches_its_definition(table):
    k, period, near = section_returns(*table)
    k_ref, period_ref, near_ref = returns_by_definition(*table)
    np.testing.assert_array_equal(k, k_ref)
    # near: some k returned at the unscaled tolerance (up to the k found)
    np.testing.assert_array_equal(near, near_ref)
    np.testing.assert_allclose(period, period_ref, rtol=1e-12, equal_nan=True)


def test_a_late_failure_is_found_past_the_prefiltered_pairs():
    """A period-2 row that breaks once in the middle (neither among the newest nor the oldest
    pairs) has no return at k = 2 but one at k = 4 is not claimed either: the full test runs."""
    c = 60
    t = np.arange(c, dtype=float)[None]
    pts = np.tile(np.array([[0.0, 0.0], [1.0, 1.0]]), (c // 2, 1))[None].copy()
    pts[0, 30] += 0.5  # one point off the cycle, 30 columns from either end
    k, period, _ = section_returns(t, pts, 0.0, np.ones(1), np.array([0.01]), 10)
    assert k[0] == 0 and np.isnan(period[0])
    pts[0, 30] -= 0.5
    k, period, _ = section_returns(t, pts, 0.0, np.ones(1), np.array([0.01]), 10)
    assert k[0] == 2 and period[0] == 2.0


def spiral(n_points, multiplier, start, centre=(0.3, -0.2)):
    """Section points of a transient near a fixed point of the section map: z_j = centre +
    start * multiplier**j in the complex plane, as (1, n_points, 2), crossing times 0, 3, 6, ..."""
    z = complex(*centre) + start * multiplier ** np.arange(n_points)
    return 3.0 * np.arange(n_points, dtype=float)[None], np.stack([z.real, z.imag], axis=1)[None]


def test_a_slow_flip_transient_is_no_period_2_cycle():
    """Multiplier -0.995: the points alternate about one fixed point, 0.05 away, and return
    after two crossings within 5e-4 < 1e-3. The tolerance scaled by 1 - exp(lambda2 P_2)
    (about 0.01) takes no return; without the rate the period-2 name stands (what the rate is
    for)."""
    t, pts = spiral(60, -0.995, 0.05)
    tol = np.array([1e-3])
    k_plain, _, _ = section_returns(t, pts, 0.0, np.ones(1), tol, 10)
    k, _, _ = section_returns(t, pts, 0.0, np.ones(1), tol, 10, np.array([np.log(0.995) / 3.0]))
    assert k_plain[0] == 2
    assert k[0] == 0


def test_a_slow_rotating_transient_is_no_period_5_cycle():
    """Multiplier 0.998 exp(2 pi i / 5): a spiral onto one fixed point that nearly closes
    after five crossings; with its rate no k is taken."""
    t, pts = spiral(80, 0.998 * np.exp(2j * np.pi / 5), 0.05)
    rate = np.array([np.log(0.998) / 3.0])
    k_plain, _, _ = section_returns(t, pts, 0.0, np.ones(1), np.array([1e-3]), 10)
    k, _, _ = section_returns(t, pts, 0.0, np.ones(1), np.array([1e-3]), 10, rate)
    assert k_plain[0] == 5
    assert k[0] == 0


def test_a_converged_period_2_cycle_keeps_its_name_under_slow_contraction():
    """Two points 0.1 apart, each approached to 1e-7 (multiplier 0.998 per crossing): the
    return holds far inside the scaled tolerance and the points are split."""
    t, pts = spiral(60, -0.998, 1e-7)
    pts = pts + np.array([[0.05, 0.0], [-0.05, 0.0]])[np.arange(60) % 2][None]
    k, period, _ = section_returns(t, pts, 0.0, np.ones(1), np.array([1e-3]), 10,
                                np.array([np.log(0.998) / 3.0]))
    assert k[0] == 2 and period[0] == 6.0


def test_a_return_whose_points_are_not_split_takes_the_true_period():
    """x_j = a (-1)^j + b c_j with c = (1, 1, -1, -1, ...): the 2-gaps (2 b = 9e-4) pass 1e-3,
    but the points also lie within 2 a - 2 b = 2e-4 of their next one, less than 4 times their
    2-gap: no period-2 cycle. The orbit is period-4 (its 4-gaps are 0), and is named so."""
    j = np.arange(64)
    x = 0.55e-3 * (-1.0) ** j + 0.45e-3 * np.where(j % 4 < 2, 1.0, -1.0)
    pts = np.stack([x, np.zeros_like(x)], axis=1)[None]
    t = np.arange(64, dtype=float)[None]
    k, period, _ = section_returns(t, pts, 0.0, np.ones(1), np.array([1e-3]), 10)
    assert k[0] == 4 and period[0] == 4.0
