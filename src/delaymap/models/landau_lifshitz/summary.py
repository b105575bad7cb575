"""The exact theory of one Landau-Lifshitz equilibrium as a JSON-able dict (``delaymap theory
--model landau_lifshitz``), from the closed forms of :mod:`.theory`."""

from __future__ import annotations

import math

from ...errors import bad_value
from ...validation import finite_number
from . import theory as ll


def ll_theory_report(gamma: float, lam: float, B: float, m: float, branch: float | None = None,
                     tau_max: float = 10.0, tau: float | None = None) -> dict:
    """Stability of the equilibrium M = branch m B/|B| of (2.4) for one parameter set.

    Args:
        gamma [1/(time field)], lam = lambda (!= 0), B = |B| > 0 [field], m = |M| > 0.
        branch: +1 (M parallel to B) or -1 (antiparallel); default the branch stable at tau = 0
            (-sign lambda).
        tau_max [time]: crossings and intervals up to this delay.
        tau [time]: also the spectrum and the rotating waves at this delay.

    Returns:
        gamma, lambda, B, m, branch, g = gamma |B| and sigma = branch lambda |B| / m [1/time],
        stable_at_zero, tau_star (first loss; None on the branch unstable at tau = 0),
        stable_intervals [[lo, hi], ...] starting by tau_max, crossings [{tau, omega,
        direction}], hopf at tau* ({tau_c, omega, c1_real, mu2, T2, direction}) on the stable
        branch; with tau: spectral_abscissa, rightmost_roots [[re, im], ...] and
        rotating_waves [{delta [rad], period, cos_theta}] (the exact precession cones).
    """
    gamma = finite_number(gamma, "gamma")
    lam = finite_number(lam, "lambda")
    if lam == 0:
        raise bad_value("lambda", lam, "non-zero (lambda = 0 has no damping)")
    B = finite_number(B, "B", lower=0.0, strict_lower=True, allowed="> 0")
    m = finite_number(m, "m", lower=0.0, strict_lower=True, allowed="> 0")
    tau_max = finite_number(tau_max, "tau_max", lower=0.0, strict_lower=True, allowed="> 0")
    if branch is None:
        branch = float(ll.stable_branch_at_zero(lam))
    if branch not in (-1.0, 1.0):
        raise bad_value("branch", branch, "+1 (M parallel to B) or -1 (antiparallel)")
    g, sigma = (float(x) for x in ll.rates(gamma, lam, B, m, branch))
    ts = float(ll.tau_star(gamma, lam, B, m, branch))
    out = {
        "model": "landau_lifshitz", "gamma": gamma, "lambda": lam, "B": B, "m": m,
        "branch": branch, "g": g, "sigma": sigma, "stable_at_zero": sigma < 0,
        "tau_star": ts if sigma < 0 else None, "tau_max": tau_max,
        "stable_intervals": [[lo, hi] for lo, hi in
                             ll.stability_intervals(gamma, lam, B, m, branch, tau_max)],
        "crossings": [{"tau": c.tau, "omega": c.omega, "direction": c.direction}
                      for c in ll.crossings(gamma, lam, B, m, branch, tau_max)],
        "hopf": None,
    }
    if sigma < 0:
        h = ll.hopf(gamma, lam, B, m, branch)
        out["hopf"] = {"tau_c": h.tau_c, "omega": h.omega, "c1_real": h.c1_real,
                       "mu2": h.mu2, "T2": h.T2, "direction": h.direction}
    if tau is not None:
        tau = finite_number(tau, "tau", lower=0.0, allowed=">= 0")
        out["tau"] = tau
        out["spectral_abscissa"] = float(ll.spectral_abscissa(tau, gamma, lam, B, m, branch))
        roots = ll.rightmost_roots(tau, gamma, lam, B, m, branch, k=4)
        out["rightmost_roots"] = [[float(r.real), float(r.imag)] for r in roots]
        out["rotating_waves"] = [{"delta": w.delta, "period": w.period,
                                  "cos_theta": w.cos_theta}
                                 for w in ll.rotating_waves(tau, gamma, lam, B, m, branch)]
    return out


def ll_theory_table(r: dict) -> str:
    """The report of :func:`ll_theory_report` as readable text."""
    def g(x):
        return "-" if x is None else f"{x:.6g}"

    side = "parallel" if r["branch"] > 0 else "antiparallel"
    lines = [
        f"delaymap theory  Landau-Lifshitz (2.4)  gamma = {r['gamma']:g}  lambda = "
        f"{r['lambda']:g}  |B| = {r['B']:g}  |M| = {r['m']:g}  M {side} to B",
        "",
        "linearisation: z' = -i g z(t) + sigma z(t - tau),  g = gamma |B| = "
        f"{g(r['g'])},  sigma = branch lambda |B| / m = {g(r['sigma'])}",
        f"  at tau = 0: {'stable' if r['stable_at_zero'] else 'unstable'} (sigma "
        f"{'<' if r['stable_at_zero'] else '>'} 0)",
        "",
        f"exact: tau* = {g(r['tau_star'])}",
        f"  stable intervals in [0, {r['tau_max']:g}]: "
        + (", ".join(f"({g(lo)}, {g(hi)})" for lo, hi in r["stable_intervals"]) or "none"),
        "  crossings:   tau        omega    direction",
    ]
    for x in r["crossings"]:
        lines.append(f"           {x['tau']:10.6f} {x['omega']:10.6f}   {x['direction']:+d}")
    h = r.get("hopf")
    if h:
        lines += ["", f"Hopf at tau* = {h['tau_c']:.6g}: Re C1 = {h['c1_real']:.6g}  mu2 = "
                  f"{h['mu2']:.6g}  T2 = {h['T2']:.6g}  ({h['direction']}: an unstable "
                  f"precession cone for tau < tau*)"]
    if "tau" in r:
        lines += ["", f"at tau = {r['tau']:g}: spectral abscissa = {r['spectral_abscissa']:.10g}",
                  "  rightmost roots: " + ", ".join(f"{re:.6g}{im:+.6g}i"
                                                   for re, im in r["rightmost_roots"])]
        waves = r["rotating_waves"]
        if waves:
            lines.append("  rotating waves (exact precession cones): " + ", ".join(
                f"delta = {math.degrees(w['delta']):.4g} deg, period {w['period']:.5g}"
                for w in waves[:4]))
    return "\n".join(lines)
