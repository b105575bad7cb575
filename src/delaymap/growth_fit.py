"""The growth fits of the classifier: rates from the window maxima of the deviation angle.

growth_rate [1/time] is the least-squares slope of log(window maximum) over the member's linear
run: the windows after the first, up to (not including) the first window at or above
linear_max_angle (growing members: before saturation; a later return below it is not linear),
whose deviation lies above floor_angle (fast decays: before the floor). Of that run only the
settled part is fitted: the windows past settle_fraction of its e-folds beyond the first
MIN_EFOLDS, where the faster modes of the start have faded, and, for growth, below
linear_max_angle / e^growth_margin, where the cubic correction to the rate is small (the whole
run where that leaves fewer than min_fit_windows windows). This is the small-perturbation rate,
to compare with the spectral abscissa; its accuracy needs windows short against the linear
regime: :func:`delaymap.classify.suggested_windows` gives a K that puts about ``FIT_WINDOWS``
windows there. The tail rate is the slope over the last tail_fraction of the windows. When fewer
than min_fit_windows windows are linear (fast growth), the fit starts from the initial deviation
at t = 0.

Oscillation: the deviation of an oscillating mode e^{sigma t} p(t) is modulated by p, periodic
with half the oscillation period, which biases a straight-line fit over few half-periods. For a
decay whose M2 crossings are regular (period P) and whose fitted part spans between 1.5 and
BLOCK_MAX half-periods P / 2, the rate
is instead the difference of the means of log(window maximum) over its first and last half-period
(P / 2 rounded to whole windows) divided by the distance of their mean times: a mean over one
period of sigma t + log p(t) is exactly linear in t.
"""

from __future__ import annotations

import numpy as np

from .classifier_config import ClassifierConfig

# Block means replace the straight-line fit only over fewer than this many half-periods (over
# more, the modulation averages out of the least-squares slope and that is the steadier one).
BLOCK_MAX = 8
# The settled part keeps at least this many e-folds of the linear run (the skip is
# settle_fraction of the e-folds beyond it).
MIN_EFOLDS = 3.0


def envelope_slope(log_env: np.ndarray, t: np.ndarray, use: np.ndarray, min_points: int):
    """Row-wise least-squares slope of ``log_env`` (n, K) against ``t`` (K,) over mask ``use``.

    Rows with fewer than ``min_points`` used entries get NaN.
    """
    w = use.astype(float)
    cnt = w.sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        tm = (w * t).sum(axis=1) / cnt
        ym = np.where(use, log_env, 0.0).sum(axis=1) / cnt
        dt = np.where(use, t - tm[:, None], 0.0)
        dy = np.where(use, log_env - ym[:, None], 0.0)
        slope = (dt * dy).sum(axis=1) / (dt * dt).sum(axis=1)
    return np.where(cnt >= min_points, slope, np.nan)


def linear_run(ang: np.ndarray, cfg: ClassifierConfig) -> np.ndarray:
    """Bool (n, K): windows of the linear run: after window 0 (the initial perturbation), before
    the first window at or above linear_max_angle, and above floor_angle."""
    k = ang.shape[1]
    above = ang >= cfg.linear_max_angle
    above[:, 0] = False
    first = np.where(above.any(axis=1), above.argmax(axis=1), k)
    before = np.arange(k)[None, :] < first[:, None]
    run = before & (ang > cfg.floor_angle)
    run[:, 0] = False
    return run


def settled(log_ang: np.ndarray, run: np.ndarray, cfg: ClassifierConfig) -> np.ndarray:
    """Bool (n, K): the settled part of the linear run ``run`` (see the module docstring): past
    settle_fraction of the run's log range from its first window, and for a growing run below
    log(linear_max_angle) - growth_margin."""
    k = log_ang.shape[1]
    has = run.any(axis=1)
    first = np.where(has, run.argmax(axis=1), 0)
    last = np.where(has, k - 1 - run[:, ::-1].argmax(axis=1), 0)
    rows = np.arange(log_ang.shape[0])
    start, end = log_ang[rows, first], log_ang[rows, last]
    with np.errstate(invalid="ignore"):
        span = end - start
        skip = cfg.settle_fraction * np.maximum(np.abs(span) - MIN_EFOLDS, 0.0)
        cut = (start + np.sign(span) * skip)[:, None]
        grow = (end > start)[:, None]
        past = np.where(grow, log_ang >= cut, log_ang <= cut)
        cap = log_ang <= np.log(cfg.linear_max_angle) - cfg.growth_margin
    return run & past & (cap | ~grow)


def block_rate(log_env: np.ndarray, t: np.ndarray, use: np.ndarray, block: float) -> float:
    """Rate [1/time] from the means of ``log_env`` (K,) over the first and last ``block`` [time]
    of the used windows (``use`` (K,), taken from its first to its last True), NaN where they
    are fewer than 1.5 blocks (or 4 windows) long."""
    idx = np.flatnonzero(use)
    if idx.size < 4:
        return float("nan")
    width = t[1] - t[0] if t.size > 1 else float("nan")
    nb = max(1, int(round(block / width)))
    lo, hi = idx[0], idx[-1] + 1
    if (hi - lo < 1.5 * nb or hi - lo < 4 or hi - lo > BLOCK_MAX * nb
            or not use[lo:hi].all()):
        return float("nan")
    a, b = slice(lo, lo + nb), slice(hi - nb, hi)
    return float((log_env[b].mean() - log_env[a].mean()) / (t[b].mean() - t[a].mean()))


def crossing_period(crossings: np.ndarray, T: float) -> tuple[np.ndarray, np.ndarray]:
    """Mean interval and relative spread of the kept crossing times (n, C) -> ((n,), (n,)).

    Only crossings still going at the end count: the last one must lie within three mean
    intervals of T, else the period is NaN.
    """
    gaps = np.diff(crossings, axis=1)
    valid = np.isfinite(gaps)
    count = valid.sum(axis=1)
    g = np.where(valid, gaps, 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(count >= 2, g.sum(axis=1) / count, np.nan)
        var = np.where(valid, (gaps - mean[:, None]) ** 2, 0.0).sum(axis=1) / count
        spread = np.sqrt(var) / mean
    last = np.where(np.isfinite(crossings), crossings, -np.inf).max(axis=1)
    recent = T - last <= 3 * mean
    return np.where(recent, mean, np.nan), np.where(recent, spread, np.nan)
