"""Label every member from its streaming features: converging, periodic, divergent, undetermined.

The deviation of a member is the angle between M(t) and the initial axis e1. The integrator keeps
its maximum in each of K equal windows of [0, T]; on a log scale those maxima trace the envelope:
a straight line of slope sigma (the growth rate) while the perturbation is small, flat once it
settles on a limit cycle. Rules, in order (thresholds in :class:`ClassifierConfig`):

The labels, physically: converging returns to the equilibrium under study (+e1); periodic
settles on a periodic orbit, whatever axis it circles (period-k included); divergent leaves the
equilibrium and settles on no periodic orbit (another equilibrium, a quasi-periodic or chaotic
motion, or a failed integration, named in ``fate``); undetermined: the run is too short to
tell. The late motion decides, never a transient excursion. Rules, in order:

1. status not ok (the integration failed there)       -> divergent, fate "non-finite" or
                                                          "blow-up" (the status's label)
2. last window below floor_angle                      -> converging, fate "decayed"
3. linear regime (every window after the first below linear_max_angle), decided by the
   fitted growth rate: < -rate_tol                    -> converging, fate "decaying"
                       > rate_tol                     -> divergent, fate "growing"
                       otherwise                      -> undetermined, fate "neutral"
4. nonlinear regime, decided by the late motion (:mod:`delaymap.attractor` names it): at rest
   on +e1, or shrinking back towards it below its initial deviation -> converging, "decaying";
   at rest on another axis -> divergent, "equilibrium {axis}"; Poincare section points that
   repeat -> periodic, "limit cycle about {axis} (symmetric|asymmetric)", "... crossing the
   equator" or "period-k cycle ..."; with exponents, lambda1 < 0 -> the equilibrium it
   approaches (+e1: converging, only while the deviation shrinks); regular M2 crossings or
   lambda1 = 0 > lambda2 -> periodic; lambda1 > 0 -> divergent "chaotic", lambda1 = lambda2 = 0
   -> divergent "quasi-periodic";
   still moving away (tail rate > rate_tol) -> divergent "not settled" (it left the
   equilibrium and has settled on nothing within T), else divergent "aperiodic".

growth_rate [1/time] is the least-squares slope of log(window maximum) over the member's linear
run: the windows after the first, up to (not including) the first window at or above
linear_max_angle (growing members: before saturation; a later return below it is not linear),
whose deviation lies above floor_angle (fast decays: before the floor). Of that run only the
settled part is fitted: the windows past settle_fraction of its e-folds beyond the first
MIN_EFOLDS, where the faster modes of the start have faded, and, for growth, below
linear_max_angle / e^growth_margin, where the cubic correction to the rate is small (the whole
run where that leaves fewer than min_fit_windows windows). This is the small-perturbation rate,
to compare with the spectral abscissa; its accuracy needs windows short against the linear
regime: :func:`suggested_windows` gives a K that puts about ``FIT_WINDOWS`` windows there. The
tail rate is the slope over the last tail_fraction of the windows. When fewer than
min_fit_windows windows are linear (fast growth), the fit starts from the initial deviation at t
= 0.

Oscillation: the deviation of an oscillating mode e^{sigma t} p(t) is modulated by p, periodic
with half the oscillation period, which biases a straight-line fit over few half-periods. For a
decay whose M2 crossings are regular (period P) and whose fitted part spans between 1.5 and
BLOCK_MAX half-periods P / 2, the rate
is instead the difference of the means of log(window maximum) over its first and last half-period
(P / 2 rounded to whole windows) divided by the distance of their mean times: a mean over one
period of sigma t + log p(t) is exactly linear in t.

amplitude [rad] is the deviation maximum from e1 of the last window; for periodic members (and
members at rest on another axis) the largest angle between M and the axis the motion circles
(the principal axis nearest the last window's mean of M). period [time] the time the
Poincare section points take to repeat where they do (k crossings), else the mean interval
between the last upward zero crossings of M2.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from .attractor import attractor_fates
from .errors import bad_value
from .integrate import EnsembleResult
from .result import angle_key, key_to_angle
from .status import Status

LABELS = ("converging", "periodic", "divergent", "undetermined")
# Block means replace the straight-line fit only over fewer than this many half-periods (over
# more, the modulation averages out of the least-squares slope and that is the steadier one).
BLOCK_MAX = 8
# The settled part keeps at least this many e-folds of the linear run (the skip is
# settle_fraction of the e-folds beyond it).
MIN_EFOLDS = 3.0
# Fewest windows the settled part is fitted on (fewer: the whole linear run, steadier on
# coarse windows).
SETTLED_MIN_WINDOWS = 8
# Without exponents, a member flat inside the linear range names a small cycle only when its
# deviation grew to this factor or more of the initial one (a neutral oscillation stays where
# it started).
SMALL_CYCLE_FACTOR = 2.0
# Windows suggested_windows aims to put in a member's linear regime, and its bounds on K.
FIT_WINDOWS = 40
MAX_WINDOWS = 10_000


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
    settle_fraction: share of the linear run's e-folds skipped before the growth fit (0.5).
    growth_margin: growth fits stop this many e-folds below linear_max_angle (1.0).
    period_cv_tol: largest relative spread (std / mean) of crossing intervals for "periodic".
    min_fit_windows: fewest windows a slope is fitted on.
    rest_tol: a last window whose every component of M ranges less than this times |M| is at
        rest (an equilibrium).
    section_tol: Poincare section points closer than this times the orbit's size (its
        largest componentwise range, at most |M|) are the same point; a transverse range
        whose centre lies within this times |M| of 0 is centred.
    section_tol_neutral: the same where lambda2 is 0 within its margin too (a torus near a
        resonance nearly returns; a cycle there must return to this, 1e-6).
    max_period_k: the longest return (in section crossings) a period-k cycle is named for
        (64; it needs 2 k kept crossings, see ``n_crossings``).
    symmetry_tol: a cycle is symmetric about its axis when each transverse component's range
        is centred on 0 (``section_tol``) and its time mean lies within this fraction of the
        range of 0 (the span holds a fraction of a period more or less).
    lyapunov_tol [1/time]: exponents within the larger of this and 3 spreads count as 0
        (1e-4: the least-squares exponents scatter by about 1e-5 over a few hundred time
        units on regular motion, where the spread is the larger margin anyway; so a cycle
        attracting at lambda2 = -8e-4 is told from a torus, and a decay at -4e-4 from a cycle).
    chaos_rtol: "chaotic" is final (:mod:`delaymap.horizon`) when lambda1 of two successive
        blocks agree within this relative difference and three spreads of the later one lie
        within it too (0.1: lambda1 to 10%; a survey can accept less for time).
    invariant_tol: a member whose |M| left m by more than this fraction at some step
        (``norm_drift``) and that left the linear regime has not followed a solution after
        it: fate "invariant lost", label divergent if it left the linear neighbourhood of its
        equilibrium (a window angle above linear_max_angle; near the equilibrium the step
        resolves the rates, so |M| is lost only in large excursions), else undetermined
        (1e-3: float32 round-off over 2e4 steps gives
        about 1.4e-5, float64 about 3e-12; it is broken where a step passes close to the
        Landau-Lifshitz singularity cos theta = 0, whose 1 / cos theta factor makes the step
        far too long, and by a stiff rigid body once it has left the equilibrium whose
        rates the step control bounded).
    """

    rate_tol: float = 0.004
    escape_angle: float = float(np.pi / 2)
    linear_max_angle: float = 0.2
    floor_angle: float = 1e-12
    tail_fraction: float = 0.25
    settle_fraction: float = 0.5
    growth_margin: float = 1.0
    period_cv_tol: float = 0.02
    min_fit_windows: int = 3
    rest_tol: float = 1e-4
    section_tol: float = 1e-3
    section_tol_neutral: float = 1e-6
    max_period_k: int = 64
    symmetry_tol: float = 0.05
    lyapunov_tol: float = 1e-4
    chaos_rtol: float = 0.1
    invariant_tol: float = 1e-3

    def __post_init__(self) -> None:
        for name in ("rate_tol", "escape_angle", "linear_max_angle", "floor_angle", "rest_tol",
                     "section_tol", "section_tol_neutral", "symmetry_tol", "lyapunov_tol",
                     "invariant_tol"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and np.isfinite(v) and v > 0):
                raise bad_value(f"classify.{name}", v, "a positive finite number")
        if not (isinstance(self.tail_fraction, (int, float)) and 0 < self.tail_fraction <= 1):
            raise bad_value("classify.tail_fraction", self.tail_fraction, "in (0, 1]")
        if not (isinstance(self.settle_fraction, (int, float)) and 0 <= self.settle_fraction < 1):
            raise bad_value("classify.settle_fraction", self.settle_fraction, "in [0, 1)")
        if not (isinstance(self.growth_margin, (int, float)) and np.isfinite(self.growth_margin)
                and self.growth_margin >= 0):
            raise bad_value("classify.growth_margin", self.growth_margin, "a finite number >= 0")
        if not (isinstance(self.chaos_rtol, (int, float)) and 0 < self.chaos_rtol <= 1):
            raise bad_value("classify.chaos_rtol", self.chaos_rtol, "in (0, 1]")
        if not (isinstance(self.period_cv_tol, (int, float)) and 0 < self.period_cv_tol < 1):
            raise bad_value("classify.period_cv_tol", self.period_cv_tol, "in (0, 1)")
        if (isinstance(self.min_fit_windows, bool) or not isinstance(self.min_fit_windows, int)
                or self.min_fit_windows < 2):
            raise bad_value("classify.min_fit_windows", self.min_fit_windows, "an integer >= 2")
        if (isinstance(self.max_period_k, bool) or not isinstance(self.max_period_k, int)
                or not 1 <= self.max_period_k <= 1000):
            raise bad_value("classify.max_period_k", self.max_period_k, "an integer in [1, 1000]")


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


def classify(result: EnsembleResult, config: ClassifierConfig | None = None) -> pd.DataFrame:
    """Label every member of ``result``.

    Returns:
        DataFrame with a RangeIndex (member order) and columns label (one of :data:`LABELS`),
        growth_rate [1/time], amplitude [rad], period [time], fate (str), linear_regime (bool:
        every window after the first stayed in the linear regime about +e1, where the growth
        rate decides the label).
    """
    if not isinstance(result, EnsembleResult):
        raise TypeError(f"classify: result must be an EnsembleResult (from "
                        f"integrate_ensemble), not {type(result).__name__}")
    if config is not None and not isinstance(config, ClassifierConfig):
        raise TypeError(f"classify: config must be a ClassifierConfig, not "
                        f"{type(config).__name__}")
    cfg = config or ClassifierConfig()
    ang = result.window_angle
    n, k = ang.shape
    width = (result.T - result.t_start) / k  # windows of the features' span [t_start, T]
    t_end = width * np.arange(1, k + 1)
    with np.errstate(divide="ignore"):
        log_ang = np.log(ang)
    alive = ang > cfg.floor_angle
    linear = linear_run(ang, cfg)
    growth = envelope_slope(log_ang, t_end, settled(log_ang, linear, cfg),
                            max(cfg.min_fit_windows, SETTLED_MIN_WINDOWS))
    loose = ~np.isfinite(growth)
    growth[loose] = envelope_slope(log_ang[loose], t_end, linear[loose], cfg.min_fit_windows)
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
    regular_p = np.isfinite(period) & (spread < cfg.period_cv_tol)
    fit = settled(log_ang, linear, cfg)
    fit[loose] = linear[loose]
    # Block means for decays over few half-periods (a decaying member's late crossings are its
    # linear oscillation; a growing member's are its saturated cycle's, so not used there).
    for i in np.flatnonzero(regular_p & ~short & (growth < 0)):
        r = block_rate(log_ang[i], t_end, fit[i], period[i] / 2)
        if not np.isfinite(r):
            r = block_rate(log_ang[i], t_end, linear[i], period[i] / 2)
        if np.isfinite(r):
            growth[i] = r
    amplitude = ang[:, -1]

    label = np.full(n, "undetermined", dtype=object)
    fate = np.full(n, "neutral", dtype=object)
    in_linear = (ang[:, 1:] < cfg.linear_max_angle).all(axis=1) & np.isfinite(growth)
    regular = np.isfinite(period) & (spread < cfg.period_cv_tol)
    # the deviation of the initial history (a continued block starts from a later one)
    a_hist = key_to_angle(angle_key(result.members.initial_state()))
    # back below the initial history's deviation and still shrinking: returning to +e1
    returned = (tail_rate < -cfg.rate_tol) & (amplitude < a_hist)
    att = attractor_fates(result, cfg)
    home = att["axis"] == "+e1"
    exponents = att["exponents"]
    cycle_like = att["spiral_cycle"] & regular
    repeating = att["cycle_k"] > 0
    # The tail rate about the member's own axis where the windows measure it: about +e1 the
    # window angle itself, about -e1 (the same axis line) pi minus it (the window maxima of
    # the angle from +e1 are the minima of the deviation from -e1).
    own_rate = tail_rate.copy()
    opposite = att["axis"] == "-e1"
    if opposite.any():
        dev = np.pi - ang[opposite]
        with np.errstate(divide="ignore", invalid="ignore"):
            own_rate[opposite] = envelope_slope(np.log(dev), t_end,
                                                tail[opposite] & (dev > cfg.floor_angle),
                                                cfg.min_fit_windows)
    # Widening only where the tail rises window after window (at least 3 steps in 4): the
    # window maxima of a cycle longer than a window scatter up and down instead.
    own_dev = np.where(opposite[:, None], np.pi - ang, ang)[:, k - n_tail:]
    rising = (np.diff(own_dev, axis=1) > 0).mean(axis=1) >= 0.75
    cycle_named = repeating | regular | cycle_like
    period = np.where(att["cycle_k"] > 0, att["cycle_period"], period)
    lost = result.norm_drift > cfg.invariant_tol
    rules = [  # later rules apply only where earlier ones did not
        (result.status != Status.OK, "divergent", result.status_name),
        (~alive[:, -1], "converging", "decayed"),
        (in_linear & (growth < -cfg.rate_tol), "converging", "decaying"),
        (in_linear & (growth > cfg.rate_tol), "divergent", "growing"),
        # flat inside the linear range, grown past the initial deviation and on a cycle
        # (with exponents lambda1 = 0 > lambda2, which a decay's equal pair is not; without,
        # section returns and twice the initial deviation): a small cycle past a Hopf point.
        # (A deviation that shrank onto a flat tail is no evidence: near a supercritical Hopf
        # point the decay below it is algebraic, with the same exponents.)
        (in_linear & np.where(exponents,
                              att["attracting_cycle"] & (repeating | regular)
                              & (amplitude > a_hist),
                              repeating & (amplitude > SMALL_CYCLE_FACTOR * a_hist)),
         "periodic", att["cycle_name"]),
        (in_linear, "undetermined", "neutral"),
        # |M| not kept: the late state is no solution's, but the member had left the linear
        # neighbourhood of its equilibrium (where the step resolves the rates) before that
        (lost & (ang.max(axis=1) > cfg.linear_max_angle), "divergent", "invariant lost"),
        (lost, "undetermined", "invariant lost"),
        (att["at_rest"] & home, "converging", "decaying"),
        (att["at_rest"], "divergent", att["rest_name"]),
        (returned, "converging", "decaying"),
        # a deviation from its axis still growing or shrinking over the tail is no cycle,
        # however regular its crossings (a precession widening or spiralling in about the
        # axis of a rotation symmetry crosses the section at a steady period)
        (cycle_named & rising & (own_rate > cfg.rate_tol), "divergent", "not settled"),
        # still widening at (at least half) its linear growth rate: not saturated on a cycle
        # yet, only past the linear range (slope scatter: about rate_tol / 4, see rate_tol)
        (cycle_named & rising & (growth > 0)
         & (own_rate > np.maximum(0.5 * growth, cfg.rate_tol / 4)), "divergent", "growing"),
        (cycle_named & opposite & (own_rate < -cfg.rate_tol), "divergent", att["rest_name"]),
        (repeating, "periodic", att["cycle_name"]),
        # lambda1 < 0 without repeating points: approaching an equilibrium (on +e1 only while
        # the deviation from it shrinks)
        (att["approaching"] & home & (tail_rate < -cfg.rate_tol), "converging", "decaying"),
        (att["approaching"] & ~home, "divergent", att["rest_name"]),
        # lambda1 = 0 > lambda2 and regular crossings: a slow spiral onto that cycle; without
        # exponents regular crossings alone name it
        (cycle_like | (regular & ~exponents), "periodic", att["cycle_name"]),
        (att["chaotic"], "divergent", "chaotic"),
        (att["quasi_periodic"], "divergent", "quasi-periodic"),
        # no positive evidence of an attractor yet (with exponents: none that names one)
        ((tail_rate > cfg.rate_tol) | exponents, "divergent", "not settled"),
        (np.ones(n, dtype=bool), "divergent", "aperiodic"),
    ]
    done = np.zeros(n, dtype=bool)
    for mask, lab, fat in rules:
        sel = mask & ~done
        label[sel] = lab
        fate[sel] = fat[sel] if isinstance(fat, np.ndarray) else fat
        done |= sel
    # Periodic members and members at rest elsewhere: the amplitude about their own axis.
    own_axis = ((label == "periodic") | ((label == "divergent") & att["at_rest"])) & np.isfinite(
        att["amplitude"])
    amplitude = np.where(own_axis, att["amplitude"], amplitude)
    return pd.DataFrame(
        {
            "label": pd.Categorical(label, categories=LABELS),
            "growth_rate": growth,
            "amplitude": amplitude,
            "period": period,
            "fate": fate.astype(str),
            "linear_regime": in_linear,
        }
    )


def suggested_windows(members, T: float, h: float, config: ClassifierConfig | None = None,
                      minimum: int = 40) -> np.ndarray:
    """A window count K per member [shape (n,)] that puts about FIT_WINDOWS windows into its
    linear regime, from the exact spectral abscissa s (cheap): the regime lasts
    log(eps / floor_angle) / |s| for a decay and log(linear_max_angle / eps) / s for growth.
    Bounded below by ``minimum`` and above by MAX_WINDOWS and by T / (4 h_i) (a window holds at
    least four steps; h_i from :func:`delaymap.plan.plan_steps` with the step control of
    :mod:`delaymap.stepcontrol`). One launch has one K: take the max over the members run
    together. T [time], h [time] as for :func:`delaymap.integrate_ensemble`.
    """
    from .members import Members, make_members
    from .plan import plan_steps
    from .stepcontrol import stability_step_bound
    from .theory import spectral_abscissa

    cfg = config or ClassifierConfig()
    if not isinstance(members, Members):
        members = make_members(members)
    I = np.asarray(members.inertia, dtype=float)
    s = spectral_abscissa(members.tau, members.alpha, members.m, I[:, 0], I[:, 1], I[:, 2])
    eps = np.maximum(np.abs(np.asarray(members.eps, dtype=float)), cfg.floor_angle)
    with np.errstate(divide="ignore", invalid="ignore"):
        efolds = np.where(s < 0, np.log(eps / cfg.floor_angle),
                          np.log(cfg.linear_max_angle / eps))
        t_lin = np.maximum(efolds, 1.0) / np.abs(s)
        k = np.ceil(FIT_WINDOWS * T / t_lin)
    h_i = plan_steps(members.tau, T, h, max_step=stability_step_bound(members)).h
    k = np.where(np.isfinite(k), k, minimum)
    k = np.minimum(np.minimum(k, MAX_WINDOWS), np.floor(T / (4 * h_i)))
    return np.maximum(k, minimum).astype(int)
