"""The classifier's thresholds: :class:`ClassifierConfig`, validated on construction.

The survey spec's ``[classify]`` table sets its fields by name; :func:`delaymap.classify.classify`
and :mod:`delaymap.growth_fit` read them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import bad_value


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
        whose centre lies within this times |M| of 0 is centred. A return after k > 1
        crossings must hold to this times 1 - exp(lambda2 P_k) where lambda2 < 0 (P_k its
        return time): the orbit then lies within this of a k-periodic one, however slowly
        it contracts (see :mod:`delaymap.attractor`).
    section_tol_neutral: the same where lambda2 is 0 within its margin too (a torus near a
        resonance nearly returns; a cycle there must return to this, 1e-6); also the least
        tolerance the scaling above gives. Such a return names a cycle only where the lambda2
        estimate is below 0 or measured at 0 (``lyapunov_tol``); else it stays open.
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
