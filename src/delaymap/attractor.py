"""What a member settles on, from the late-motion features of one block: kind, axis, period.

Inputs (from :class:`~delaymap.result.EnsembleResult`): the time mean and the componentwise
range of M over the late half of the features' span, the two Poincare sections (upward zero
crossings of M2 and of M3 with the state there) and, when integrated, the two largest Lyapunov
exponents (least-squares slopes over the same late half). Used by
:func:`delaymap.classify.classify` for members that left the linear regime about +e1. A name is
given only on positive evidence; what has none yet is "not settled", and the fate horizon
(:mod:`delaymap.horizon`) runs it on.

Names (``fate``; ``{axis}`` is one of +e1, -e1, +e2, -e2, +e3, -e3, the principal axis nearest
the late mean of M):

- ``equilibrium {axis}``: at rest (every component ranges less than ``rest_tol`` |M|), or
  still approaching it: lambda1 below zero beyond its margin (a cycle has lambda1 = 0);
- ``limit cycle about {axis} (symmetric|asymmetric)``: the section points return after one
  crossing; symmetric when the orbit is its own image under the body's half-turn about that
  axis: each transverse component's range centred on 0 within ``section_tol`` |M| (the
  extremes at the step nodes are exact to the integration's accuracy) and its time mean 0
  within ``symmetry_tol`` of its range (the span holds a fraction of a period more or less);
  "about {axis}" while the orbit stays in that axis's hemisphere, and also past it for a
  symmetric orbit whose mean lies CENTRE_FRACTION |M| or more along the axis (the same cycle,
  its amplitude past 90 degrees: ``amplitude`` says how far);
- ``limit cycle crossing the equator``: an asymmetric periodic orbit outside every hemisphere;
- ``period-k cycle about {axis}`` (or ``crossing the equator``): the section points return
  after k > 1 crossings, k <= ``max_period_k`` (every point of the kept span, at least 2 k
  of them, within the tolerance of its k-th successor: ``section_tol`` times the orbit's size,
  its largest componentwise range, at most |M|; with exponents, times 1 - exp(lambda2 P_k)
  where lambda2 < 0, P_k the return time, so that the orbit lies within that tolerance of a
  k-periodic one however slowly it contracts), and the k points are told apart (each farther
  from its j-th successor, j a proper divisor of k, than 4 times its distance bound: a
  transient near a cycle of j crossings returns after k as well); the period is the mean
  return time. A near-return these tests reject leaves the cycle open ("not settled"): the
  fate horizon runs the member on until it converges;
- ``chaotic``: lambda1 > 0 beyond its margin (max(3 spreads, ``lyapunov_tol``)) and lambda2
  not below 0 beyond its margin (a chaotic flow has the zero exponent of its own direction;
  the tangent of a slow outward spiral grows too, beside a negative lambda2);
- ``quasi-periodic``: lambda1 and lambda2 both measured at 0 (each within ``lyapunov_tol``,
  and so is three times its spread), no return, and the section points do not contract onto
  a finite set (a torus fills a closed curve; a slow spiral onto a cycle contracts);
- ``limit cycle ...`` without a return but with regular crossings and lambda1 = 0 > lambda2
  beyond margin (a cycle approached by a slow spiral): named for the cycle it approaches,
  unless the points nearly return (at ``section_tol``) after some k, which leaves it open.

With exponents a return also needs lambda1 = 0 within its margin, and where lambda2 is 0 within
its margin too (a torus near a resonance drifts slowly through near-returns) the return must
hold to ``section_tol_neutral``. A return whose lambda2 estimate is not below 0 leaves the
cycle open unless lambda2 is measured at 0 (within ``lyapunov_tol``, and so is three times
its spread): the exponents do not show the cycle attracting (a long chaotic transient that
shadows a saddle cycle returns at that tolerance for a while). Without exponents: a return
or regular crossings name a cycle; nothing names chaos or a torus (``aperiodic``).

Mirror images: the half-turns R1, R2, R3 about the principal axes map solutions onto solutions,
so a cycle about -e1 is the image of one about +e1. :func:`fate_family` drops the sign of the
axis: members whose fates share a family are on one attractor up to the body's symmetry.
"""

from __future__ import annotations

import warnings

import numpy as np

AXES = ("+e1", "-e1", "+e2", "-e2", "+e3", "-e3")
# A symmetric orbit outside every hemisphere is still "about" its axis while its time mean
# lies this far (times |M|) along it: one whose mean is near the centre spans both ends.
CENTRE_FRACTION = 0.1
# A k-cycle's points must lie this many times their distance bound from their j-th
# successors (j a proper divisor of k): a transient near the j-cycle gives at most 2 (_split).
SPLIT_FACTOR = 4.0
# Section-return pairs tested first, the newest (a cheap rejection of most rows, not a rule).
PREFILTER_PAIRS = 8


def fate_family(fate: str) -> str:
    """The fate up to the body's half-turns: the axis without its sign (+e3 and -e3 are mirror
    images), decayed and decaying as "equilibrium e1"."""
    if fate in ("decaying", "decayed"):
        fate = "equilibrium +e1"
    return fate.replace("+e", "e").replace("-e", "e")


# The fate groups of the figures and their order: (group, test on a fate name). A name goes
# to the first group whose test holds. "(not final)" names form their own group.
FATE_GROUPS = (
    ("not final", lambda f: f.endswith(" (not final)")),
    ("back to +e1", lambda f: f in ("decaying", "decayed", "equilibrium +e1")),
    ("primary cycle (symmetric, about +-e1)", lambda f: fate_family(f) ==
     "limit cycle about e1 (symmetric)"),
    ("other cycle about an axis", lambda f: f.startswith("limit cycle about ")),
    ("cycle crossing the equator", lambda f: f.startswith("limit cycle crossing")),
    ("period-k cycle", lambda f: f.startswith("period-")),
    ("rest on another axis", lambda f: f.startswith("equilibrium ")),
    ("chaotic", lambda f: f == "chaotic"),
    ("quasi-periodic", lambda f: f == "quasi-periodic"),
    ("singular (the solution ends)", lambda f: f == "singular"),
    ("no solution followed", lambda f: f in ("non-finite", "blow-up", "invariant lost")),
    ("undecided", lambda f: True),  # growing, neutral, not settled, aperiodic
)


def fate_group(fate: str) -> str:
    """The group of :data:`FATE_GROUPS` a fate name belongs to (the figures' colours)."""
    return next(name for name, test in FATE_GROUPS if test(str(fate)))


def nearest_axis(mean: np.ndarray) -> np.ndarray:
    """The principal axis nearest each mean vector (n, 3): names from :data:`AXES`."""
    k = np.argmax(np.abs(mean), axis=1)
    sign = np.where(mean[np.arange(len(mean)), k] >= 0, "+", "-")
    return np.array([f"{s}e{j + 1}" for s, j in zip(sign, k, strict=True)], dtype=object)


def section_returns(times: np.ndarray, points: np.ndarray, t_from: float, scale: np.ndarray,
                    tol: np.ndarray, k_max: int, rate: np.ndarray | None = None,
                    tol_floor: float = 0.0):
    """The smallest k <= k_max after which the kept section points return: (k, period, near).

    times (n, C) oldest first, points (n, C, 2); only crossings at t >= t_from count. k
    qualifies when at least 2 k points are kept and every point lies within tol * scale
    ((n,) each) of its k-th successor; period = the mean of t_(j+k) - t_j [time]. k = 0 and
    period NaN where no k does.

    With ``rate`` ((n,) [1/time], the orbit's slowest contraction: lambda2 where it is below 0,
    else 0) the tolerance of a k-return (k > 1) is tol * (1 - exp(rate P_k)), P_k the mean
    return time, but never below ``tol_floor``. Near a fixed point of the k-th return map, whose
    multipliers have modulus at most exp(rate P_k), a point at distance d returns within no
    less than (1 - exp(rate P_k)) d: the test so bounds the distance to a k-periodic orbit by
    tol * scale whatever the contraction. Without it a slowly contracting transient (a spiral
    onto a cycle whose multiplier is near -1 or near 1) passes at tol while still farther than
    tol * scale from its cycle, and takes a multiple of the period for its own. A k > 1 must
    also pass :func:`_split`. ``near`` (bool (n,)): some k returned at tol unscaled (and, for
    k > 1, passed the split test at that tolerance): where only the scaling rejects it, the
    orbit may be either a transient or a k-cycle not yet converged.
    """
    n, c = times.shape
    use = np.nan_to_num(times, nan=-np.inf) >= t_from
    # coordinate-major (2, n, C): a pair's distance is then elementwise (see _gaps)
    pts = np.where(use[None], np.moveaxis(points, 2, 0), np.nan)
    tt = np.where(use, times, np.nan)
    count = use.sum(axis=1)
    k_found = np.zeros(n, dtype=np.int64)
    period = np.full(n, np.nan)
    near = np.zeros(n, dtype=bool)
    tol = np.broadcast_to(np.asarray(tol, dtype=float), (n,))
    rate = np.zeros(n) if rate is None else np.minimum(np.nan_to_num(rate), 0.0)
    limit = (tol * scale)[:, None]
    least = np.minimum(tol_floor / tol, 1.0)  # the least factor the scaling gives
    newest = np.where(use, np.arange(c), 0).max(axis=1)  # columns of the newest and the
    oldest = np.where(use, np.arange(c), c).min(axis=1)  # oldest kept point (c: none)
    flat, pairs = pts.reshape(2, n * c), np.arange(PREFILTER_PAIRS)
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN rows
        for k in range(1, min(k_max, c // 2) + 1):
            cand = np.flatnonzero((count >= 2 * k) & (k_found == 0))
            if not cand.size:
                continue
            # First the PREFILTER_PAIRS newest and oldest pairs: a row that fails one of them
            # fails the full test below (which takes every pair), so only the rows left are
            # tested whole; the scaled tolerance is no larger than tol, so it is tested on
            # the rows that pass at tol.
            # (Flat indices into the rows; newest - k - j <= C - 1 - k and oldest + j >= 0.)
            first = np.maximum(newest[cand, None] - k - pairs, 0) + c * cand[:, None]
            cand = cand[_pairs_within(flat[:, first], flat[:, first + k], limit[cand])]
            first = np.minimum(oldest[cand, None] + pairs, c - 1 - k) + c * cand[:, None]
            cand = cand[_pairs_within(flat[:, first], flat[:, first + k], limit[cand])]
            kept = pts[:, cand]
            passed = _pairs_within(kept[:, :, :-k], kept[:, :, k:], limit[cand])
            rows, kept = cand[passed], kept[:, passed]
            if k > 1 and rows.size:
                split = _split(kept, k, np.ones(rows.size))
                rows, kept = rows[split], kept[:, split]
            near[rows] = True
            if not rows.size:
                continue
            return_time = np.nanmean(tt[rows, k:] - tt[rows, :-k], axis=1)
            if k > 1:
                shrink = np.maximum(np.where(rate[rows] < 0,
                                             -np.expm1(rate[rows] * return_time), 1.0),
                                    least[rows])
                # rows at shrink 1 passed both tests above already
                ok = np.ones(rows.size, dtype=bool)
                tight = np.flatnonzero(shrink < 1.0)
                r, kt = rows[tight], kept[:, tight]
                within = _pairs_within(kt[:, :, :-k], kt[:, :, k:],
                                       (tol[r] * shrink[tight] * scale[r])[:, None])
                within[within] = _split(kt[:, within], k, shrink[tight[within]])
                ok[tight] = within
                rows, return_time = rows[ok], return_time[ok]
            k_found[rows] = k
            period[rows] = return_time
    return k_found, period, near


def _split(pts: np.ndarray, k: int, shrink: np.ndarray) -> np.ndarray:
    """Bool (n,): the k points of a k-return (pts (2, n, C), coordinate-major, NaN where not
    kept) are told apart: for every proper divisor j of k, each kept point lies farther than
    SPLIT_FACTOR times the bound on its distance to the k-cycle (its largest k-return gap /
    ``shrink``, see :func:`section_returns`) from its j-th successor. A transient near a cycle
    of j crossings returns after k too, but its points lie within twice that distance of their
    j-th successors."""
    d_k = np.nanmax(_gaps(pts[:, :, k:], pts[:, :, :-k]), axis=1) / shrink
    ok = np.ones(pts.shape[1], dtype=bool)
    for j in (j for j in range(1, k) if k % j == 0):
        d_j = np.nanmin(_gaps(pts[:, :, j:], pts[:, :, :-j]), axis=1)
        ok &= d_j > SPLIT_FACTOR * d_k
    return ok


def _gaps(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The larger coordinate distance of section points a, b (shape (2, n, p) each,
    coordinate-major): (n, p), NaN where either is not kept. (The same values as
    ``abs(b - a).max(axis=-1)`` of point-major tables, without a reduction over an axis of 2.)"""
    return np.maximum(np.abs(b[0] - a[0]), np.abs(b[1] - a[1]))


def _pairs_within(a: np.ndarray, b: np.ndarray, limit: np.ndarray) -> np.ndarray:
    """Bool (n,): every pair of section points a[:, :, j], b[:, :, j] (shape (2, n, p),
    coordinate-major) with both points kept lies within ``limit`` ((n, 1)) in each
    coordinate."""
    d = _gaps(a, b)
    return np.where(np.isfinite(d), d < limit, True).all(axis=1)


def contracting(times: np.ndarray, points: np.ndarray, t_from: float, k_max: int) -> np.ndarray:
    """Bool (n,): the kept section points contract onto a finite set (a spiral onto a cycle
    of up to k_max returns): for some k the median distance to the k-th successor over the
    last third of the kept points is below half of that over the first third."""
    n, c = times.shape
    use = np.nan_to_num(times, nan=-np.inf) >= t_from
    out = np.zeros(n, dtype=bool)
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        for i in np.flatnonzero(use.sum(axis=1) >= 12):
            p = points[i][use[i]]
            for k in range(1, min(k_max, len(p) // 4) + 1):
                d = np.abs(p[k:] - p[:-k]).max(axis=1)
                third = len(d) // 3
                if np.median(d[-third:]) < 0.5 * np.median(d[:third]):
                    out[i] = True
                    break
    return out


def attractor_fates(result, cfg) -> dict[str, np.ndarray]:
    """Per member: ``at_rest`` (bool), ``axis`` (names), ``cycle_k`` (section returns, 0:
    none), ``cycle_period`` [time], ``cycle_name`` (fate for periodic members), ``rest_name``
    (fate for members at rest), ``chaotic``, ``quasi_periodic``, ``approaching``,
    ``spiral_cycle``, ``attracting_cycle`` (lambda1 = 0 > lambda2 beyond their margins: the
    exponents of a cycle that attracts; bools, see the module docstring), ``amplitude``
    [rad]: the largest angle
    between M and that axis over the late half."""
    geo = result.geometry  # the observed vector on its sphere: M for the rigid body
    m = geo.observed_radius(result.members.m)
    if result.last_window_mean is None:  # features without the attractor's (a hand-made result)
        return _unknown(len(m))
    n = len(m)
    obs = list(geo.observed)
    mean, lo, hi = (a[:, obs] for a in (result.last_window_mean, result.last_window_min,
                                        result.last_window_max))
    span = hi - lo
    with np.errstate(invalid="ignore"):
        at_rest = (span < cfg.rest_tol * m[:, None]).all(axis=1)
    axis = nearest_axis(np.nan_to_num(mean))
    rows = np.arange(n)
    idx = np.array([int(a[2]) - 1 for a in axis])
    sign = np.array([1.0 if a[0] == "+" else -1.0 for a in axis])

    lam = result.lyapunov
    has_lam = lam is not None
    if has_lam:
        margin = np.maximum(3 * result.lyapunov_spread, cfg.lyapunov_tol)
        margin = np.where(np.isfinite(margin), margin, np.inf)
        zero1 = np.abs(lam[:, 0]) <= margin[:, 0]
        zero2 = np.abs(lam[:, 1]) <= margin[:, 1]
        # chaos: lambda1 > 0 beyond its margin, with the flow's zero exponent beside it
        # (lambda2 >= 0 within its margin; an outward spiral's tangent grows too, but there
        # the second exponent is the spiral's negative one)
        chaotic = (lam[:, 0] > margin[:, 0]) & (lam[:, 1] >= -margin[:, 1])
        approaching = lam[:, 0] < -margin[:, 0]
        neg2 = lam[:, 1] < -margin[:, 1]
    else:
        zero1 = zero2 = chaotic = approaching = neg2 = np.zeros(n, dtype=bool)
    # Sections: the late half of the first block, the whole span of a continued one.
    t_from = result.t_start if result.t_start > 0 else 0.5 * result.T
    tol = np.where(has_lam & zero2, cfg.section_tol_neutral, cfg.section_tol)
    sections = ((result.crossings, result.section_m2), (result.crossings_m3, result.section_m3))
    # Returns are judged against the orbit's size (its largest componentwise range, at most
    # |M|): a small, slowly decaying oscillation drifts by less than a fixed share of |M|.
    size = np.clip(np.where(np.isfinite(span), span, 0.0).max(axis=1), 1e-300 * m, m)
    # A return must hold the tighter the slower the orbit contracts (see section_returns).
    rate = np.where(neg2, lam[:, 1], 0.0) if has_lam else np.zeros(n)
    unsettled = np.zeros(n, dtype=bool)
    if has_lam:
        # A return with lambda1 off zero is a coincidence, not a cycle; one whose lambda2
        # estimate is not below 0 is open unless lambda2 is measured at 0 (see the module).
        at_zero2 = (np.abs(lam[:, 1]) <= cfg.lyapunov_tol) & (
            3 * result.lyapunov_spread[:, 1] <= cfg.lyapunov_tol)
        unsettled = (lam[:, 1] >= 0) & ~at_zero2
    # Every use of a return below is masked by this (so the other rows are not tested).
    tested = np.flatnonzero(zero1 & ~unsettled) if has_lam else rows
    found = []
    for t, p in sections:
        k, period, near_k = np.zeros(n, dtype=np.int64), np.full(n, np.nan), np.zeros(n, bool)
        k[tested], period[tested], near_k[tested] = section_returns(
            t[tested], p[tested], t_from, size[tested], tol[tested], cfg.max_period_k,
            rate[tested], cfg.section_tol_neutral)
        found.append((k, period, near_k))
    (k2, p2, near2), (k3, p3, near3) = found
    # A near-return at the plain tolerance that the tests above reject leaves the cycle
    # open: a slow transient onto a cycle of j crossings and a k-cycle not yet converged look
    # alike, so the spiral rule below does not name either yet (the horizon runs it on).
    near = near2 | near3
    both = (k2 > 0) & (k3 > 0)
    use3 = (k3 > 0) & ((k2 == 0) | (both & (k3 < k2)))
    cycle_k = np.where(use3, k3, k2)
    cycle_period = np.where(use3, p3, p2)
    if has_lam:
        cycle_k = np.where(zero1 & ~unsettled, cycle_k, 0)
        cycle_period = np.where(cycle_k > 0, cycle_period, np.nan)

    along_lo, along_hi = lo[rows, idx] * sign, hi[rows, idx] * sign
    with np.errstate(invalid="ignore"):
        amplitude = np.arccos(np.clip(np.minimum(along_lo, along_hi) / m, -1.0, 1.0))
    in_hemisphere = np.minimum(along_lo, along_hi) > 0
    trans = np.ones((n, 3), dtype=bool)
    trans[rows, idx] = False
    scale = np.maximum(span, 1e-300 * m[:, None])
    with np.errstate(invalid="ignore"):
        centred = (np.abs(hi + lo) <= cfg.section_tol * m[:, None]) & (
            np.abs(mean) <= cfg.symmetry_tol * scale)
        off_centre = np.abs(mean[rows, idx]) >= CENTRE_FRACTION * m
    sym = (centred | ~trans).all(axis=1)
    names = []
    for i in range(n):
        about = in_hemisphere[i] or (sym[i] and cycle_k[i] <= 1 and off_centre[i])
        where = f"about {axis[i]}" if about else "crossing the equator"
        if cycle_k[i] <= 1:
            kind = "limit cycle " + where
            if about:
                kind += " (symmetric)" if sym[i] else " (asymmetric)"
        else:
            kind = f"period-{cycle_k[i]} cycle {where}"
        names.append(kind)
    quasi = np.zeros(n, dtype=bool)
    if has_lam:  # both measured at 0: within lyapunov_tol, and so is three times the spread
        tol0 = cfg.lyapunov_tol
        quasi = ((np.abs(lam) <= tol0) & (3 * result.lyapunov_spread <= tol0)).all(axis=1) & (
            cycle_k == 0)
    if quasi.any():
        spiral = np.zeros(n, dtype=bool)
        for t, p in sections:
            spiral[quasi] |= contracting(t[quasi], p[quasi], t_from, cfg.max_period_k)
        quasi &= ~spiral
    return {
        "at_rest": at_rest, "axis": axis, "cycle_k": cycle_k, "cycle_period": cycle_period,
        "cycle_name": np.array(names, dtype=object), "amplitude": amplitude,
        "rest_name": np.array([f"equilibrium {a}" for a in axis], dtype=object),
        "chaotic": chaotic, "quasi_periodic": quasi, "approaching": approaching,
        "spiral_cycle": zero1 & neg2 & (cycle_k == 0) & ~near, "exponents": np.full(n, has_lam),
        "attracting_cycle": zero1 & neg2,
    }


def _unknown(n: int) -> dict[str, np.ndarray]:
    """:func:`attractor_fates` for members whose attractor features are absent."""
    no = np.zeros(n, dtype=bool)
    return {
        "at_rest": no, "axis": np.full(n, "+e1", dtype=object), "cycle_k": np.zeros(n, int),
        "amplitude": np.full(n, np.nan),
        "cycle_period": np.full(n, np.nan), "cycle_name": np.full(n, "limit cycle", dtype=object),
        "rest_name": np.full(n, "equilibrium", dtype=object), "chaotic": no,
        "quasi_periodic": no, "approaching": no, "spiral_cycle": no, "exponents": no,
        "attracting_cycle": no,
    }
