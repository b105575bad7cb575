"""Label every member from its streaming features: converging, periodic, divergent, undetermined.

The deviation of a member is the angle between M(t) and the initial axis e1. The integrator keeps
its maximum in each of K equal windows of [0, T]; on a log scale those maxima trace the envelope:
a straight line of slope sigma (the growth rate) while the perturbation is small, flat once it
settles on a limit cycle. Rules, in order (thresholds in :class:`ClassifierConfig`):

1. status not ok (the integration failed there)       -> divergent, fate "non-finite" or
                                                          "blow-up" (the status's label)
2. last window below floor_angle                      -> converging, fate "decayed"
3. deviation above escape_angle in any window, unless it is decaying at the end and below
   its initial value                                  -> divergent, fate "escaped"
4. linear regime (every window after the first below linear_max_angle), decided by the
   fitted growth rate: < -rate_tol                    -> converging, fate "decaying"
                       > rate_tol                     -> divergent, fate "growing"
                       otherwise                      -> undetermined, fate "neutral"
5. nonlinear regime, decided by the tail: rate > rate_tol -> divergent, fate "growing";
   rate < -rate_tol and the deviation below its initial value -> converging, fate "decaying";
   otherwise regular M2 crossings -> periodic, fate "limit cycle"; irregular -> divergent,
   fate "aperiodic" (a large excursion that shrinks for a while has not converged)

growth_rate [1/time] is the least-squares slope of log(window maximum) over the windows after
the first whose deviation lies in (floor_angle, linear_max_angle): the small-perturbation rate,
to compare with the spectral abscissa. The tail rate is the same slope over the last
tail_fraction of the windows. When fewer than min_fit_windows windows are linear (fast growth),
the fit starts from the initial deviation at t = 0. amplitude [rad] is the deviation maximum of
the last window;
period [time] the mean interval between the last upward zero crossings of M2.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from .errors import bad_value
from .integrate import EnsembleResult
from .status import Status

LABELS = ("converging", "periodic", "divergent", "undetermined")


@dataclass(frozen=True)
class ClassifierConfig:
    """Classifier thresholds (the survey spec's ``[classify]`` table sets them by name).

    rate_tol [1/time]: growth rates below this in magnitude count as zero (0.004: with K = 40
        windows over T = 200 the fitted slope of a neutral oscillation scatters by about 1e-3).
    escape_angle [rad]: a deviation above this has left the neighbourhood of the equilibrium
        (pi / 2: M has left the hemisphere around the spin axis).
    linear_max_angle [rad]: windows above this are nonlinear and left out of the growth fit.
    floor_angle [rad]: deviations below this count as zero (round-off territory, float32 too).
    tail_fraction: share of the last windows used for the tail rate.
    period_cv_tol: largest relative spread (std / mean) of crossing intervals for "periodic".
    min_fit_windows: fewest windows a slope is fitted on.
    """

    rate_tol: float = 0.004
    escape_angle: float = float(np.pi / 2)
    linear_max_angle: float = 0.2
    floor_angle: float = 1e-12
    tail_fraction: float = 0.25
    period_cv_tol: float = 0.02
    min_fit_windows: int = 3

    def __post_init__(self) -> None:
        for name in ("rate_tol", "escape_angle", "linear_max_angle", "floor_angle"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and np.isfinite(v) and v > 0):
                raise bad_value(f"classify.{name}", v, "a positive finite number")
        if not (isinstance(self.tail_fraction, (int, float)) and 0 < self.tail_fraction <= 1):
            raise bad_value("classify.tail_fraction", self.tail_fraction, "in (0, 1]")
        if not (isinstance(self.period_cv_tol, (int, float)) and 0 < self.period_cv_tol < 1):
            raise bad_value("classify.period_cv_tol", self.period_cv_tol, "in (0, 1)")
        if (isinstance(self.min_fit_windows, bool) or not isinstance(self.min_fit_windows, int)
                or self.min_fit_windows < 2):
            raise bad_value("classify.min_fit_windows", self.min_fit_windows, "an integer >= 2")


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


def classify(result: EnsembleResult, config: ClassifierConfig | None = None) -> pd.DataFrame:
    """Label every member of ``result``.

    Returns:
        DataFrame with a RangeIndex (member order) and columns label (one of :data:`LABELS`),
        growth_rate [1/time], amplitude [rad], period [time], fate (str).
    """
    cfg = config or ClassifierConfig()
    ang = result.window_angle
    n, k = ang.shape
    width = result.T / k
    t_end = width * np.arange(1, k + 1)
    with np.errstate(divide="ignore"):
        log_ang = np.log(ang)
    alive = ang > cfg.floor_angle
    linear = alive & (ang < cfg.linear_max_angle)
    linear[:, 0] = False  # window 0 holds the initial perturbation
    growth = envelope_slope(log_ang, t_end, linear, cfg.min_fit_windows)
    # Fast growth leaves the linear range within a window or two: fit from t = 0 instead.
    a0 = np.maximum(result.initial_angle, cfg.floor_angle)
    t0 = np.concatenate([[0.0], t_end])
    log0 = np.concatenate([np.log(a0)[:, None], log_ang], axis=1)
    use0 = np.concatenate([np.ones((n, 1), dtype=bool), linear], axis=1)
    short = ~np.isfinite(growth)
    growth[short] = envelope_slope(log0[short], t0, use0[short], 2)
    n_tail = max(cfg.min_fit_windows, int(round(cfg.tail_fraction * k)))
    tail = np.zeros_like(alive)
    tail[:, k - n_tail:] = True
    tail_rate = envelope_slope(log_ang, t_end, tail & alive, cfg.min_fit_windows)
    period, spread = crossing_period(result.crossings, result.T)
    amplitude = ang[:, -1]

    label = np.full(n, "undetermined", dtype=object)
    fate = np.full(n, "neutral", dtype=object)
    in_linear = (ang[:, 1:] < cfg.linear_max_angle).all(axis=1) & np.isfinite(growth)
    regular = np.isfinite(period) & (spread < cfg.period_cv_tol)
    returned = (tail_rate < -cfg.rate_tol) & (amplitude < a0)
    escaped = (ang.max(axis=1) > cfg.escape_angle) & ~returned
    rules = [  # later rules apply only where earlier ones did not
        (result.status != Status.OK, "divergent", result.status_name),
        (~alive[:, -1], "converging", "decayed"),
        (escaped, "divergent", "escaped"),
        (in_linear & (growth < -cfg.rate_tol), "converging", "decaying"),
        (in_linear & (growth > cfg.rate_tol), "divergent", "growing"),
        (in_linear, "undetermined", "neutral"),
        (tail_rate > cfg.rate_tol, "divergent", "growing"),
        (returned, "converging", "decaying"),
        (regular, "periodic", "limit cycle"),
        (np.ones(n, dtype=bool), "divergent", "aperiodic"),
    ]
    done = np.zeros(n, dtype=bool)
    for mask, lab, fat in rules:
        sel = mask & ~done
        label[sel] = lab
        fate[sel] = fat[sel] if isinstance(fat, np.ndarray) else fat
        done |= sel
    return pd.DataFrame(
        {
            "label": pd.Categorical(label, categories=LABELS),
            "growth_rate": growth,
            "amplitude": amplitude,
            "period": period,
            "fate": fate.astype(str),
        }
    )
