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

growth_rate [1/time] is the least-squares slope of log(window maximum) over the member's
settled linear run, the tail rate the slope over the last windows (both in
:mod:`delaymap.growth_fit`, which says which windows count and where block means replace
the straight-line fit).

amplitude [rad] is the deviation maximum from e1 of the last window; for periodic members (and
members at rest on another axis) the largest angle between M and the axis the motion circles
(the principal axis nearest the last window's mean of M). period [time] the time the
Poincare section points take to repeat where they do (k crossings), else the mean interval
between the last upward zero crossings of M2.

The thresholds are :class:`ClassifierConfig`'s (:mod:`delaymap.classifier_config`).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from .attractor import attractor_fates
from .classifier_config import ClassifierConfig
from .growth_fit import (
    MIN_EFOLDS,
    block_rate,
    crossing_period,
    envelope_slope,
    linear_run,
    settled,
)
from .integrate import EnsembleResult
from .registry import declared
from .result import angle_key, key_to_angle
from .status import Status

LABELS = ("converging", "periodic", "divergent", "undetermined")
# Fewest windows the settled part is fitted on (fewer: the whole linear run, steadier on
# coarse windows).
SETTLED_MIN_WINDOWS = 8
# Without exponents, a member flat inside the linear range names a small cycle only when its
# deviation grew to this factor or more of the initial one (a neutral oscillation stays where
# it started).
SMALL_CYCLE_FACTOR = 2.0
# Windows suggested_windows aims to put in a member's linear regime, and its bounds on K; a
# growth with fewer than MIN_EFOLDS e-folds to its linear end gets SHORT_RUN_WINDOWS there
# (window 0, left out, holds the start's transient; five windows remain for the fit).
FIT_WINDOWS = 40
SHORT_RUN_WINDOWS = 6
MAX_WINDOWS = 10_000
# Each model's abscissa hook (contract rule 13) as "module:function": members -> the exact
# spectral abscissa of each member [1/time], shape (n,); the rigid body's is built in.
ABSCISSAE = {"rigid_body": "delaymap.theory.members:member_abscissa", **declared("ABSCISSA")}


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
    att = attractor_fates(result, cfg)
    # back below the initial history's deviation and still shrinking: returning to +e1, unless
    # the exponents say chaos (a history tilted far from +e1, on a chaotic orbit whose window
    # maxima happen to fall over the tail, is no return; lambda1 > 0 there)
    returned = (tail_rate < -cfg.rate_tol) & (amplitude < a_hist) & ~att["chaotic"]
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
                      minimum: int = 40, model: str = "rigid_body") -> np.ndarray:
    """A window count K per member [shape (n,)] for the growth fit, from the exact spectral
    abscissa s of ``model``'s theory (its ``ABSCISSA`` hook, contract rule 13: cheap).

    The linear regime lasts t_lin = E / |s|, E = log(eps / floor_angle) e-folds for a decay and
    log(linear_max_angle / eps) for growth. Where the survey's K (``minimum``) already puts
    SETTLED_MIN_WINDOWS windows into the span the settled fit uses (past the skipped e-folds,
    short of the growth margin: :func:`delaymap.growth_fit.settled`), K = minimum: that fit,
    which leaves out the start's transient, has its windows, and more only move the window
    edges (a node on an edge falls on either side by rounding, one step off the envelope).
    Else K puts FIT_WINDOWS windows into t_lin; for a growth with fewer than
    MIN_EFOLDS e-folds to its linear end (a large initial tilt: 1.4 from eps = 0.05) only
    SHORT_RUN_WINDOWS: no e-folds are left to skip the start's transient (the first delay
    interval, the faster modes), so the fit must use the whole linear run after window 0, which
    holds the transient (with FIT_WINDOWS the settled fit, a quarter of the run, lay in it:
    benchmarks/window_rule_check.py). Bounded above by MAX_WINDOWS and by T / (4 h_i) (a window
    holds at least four steps; h_i with the step control of :mod:`delaymap.stepcontrol`). One
    launch has one K: take the max over the members run together. ``members``: a
    :class:`~delaymap.members.Members` (the rigid body) or a table of its columns, a
    :class:`~delaymap.members.ModelMembers` (another model). T [time], h [time] as for
    :func:`delaymap.integrate_ensemble`; NaN abscissae (no theory, or a model without the
    hook) get ``minimum``.
    """
    from .members import Members, ModelMembers, make_members, make_model_members
    from .models import MODELS
    from .plan import plan_steps
    from .registry import resolve
    from .stepcontrol import model_step_bound

    cfg = config or ClassifierConfig()
    rigid = model == "rigid_body"
    if rigid and not isinstance(members, Members):
        members = make_members(members)
    elif not rigid and not isinstance(members, ModelMembers):
        members = make_model_members(members)
    ref = ABSCISSAE.get(model)
    s = np.full(len(members), np.nan) if ref is None else np.asarray(resolve(ref)(members),
                                                                       dtype=float)
    eps = np.maximum(np.abs(np.asarray(members.eps, dtype=float)), cfg.floor_angle)
    with np.errstate(divide="ignore", invalid="ignore"):
        efolds = np.where(s < 0, np.log(eps / cfg.floor_angle),
                          np.log(cfg.linear_max_angle / eps))
        t_lin = np.maximum(efolds, 1.0) / np.abs(s)
        short = (s > 0) & (efolds < MIN_EFOLDS)
        k = np.ceil(np.where(short, SHORT_RUN_WINDOWS, FIT_WINDOWS) * T / t_lin)
        # the settled fit's span (growth_fit.settled): the e-folds past the skip, less the
        # growth margin for growth
        fitted = (efolds - cfg.settle_fraction * np.maximum(efolds - MIN_EFOLDS, 0.0)
                  - np.where(s > 0, cfg.growth_margin, 0.0)) / np.abs(s)
        k = np.where(~short & (minimum * fitted >= SETTLED_MIN_WINDOWS * T), minimum, k)
    bound = model_step_bound(MODELS[model], members, h)
    h_i = plan_steps(members.tau, T, h, max_step=bound).h
    k = np.where(np.isfinite(k), k, minimum)
    k = np.minimum(np.minimum(k, MAX_WINDOWS), np.floor(T / (4 * h_i)))
    return np.maximum(k, minimum).astype(int)
