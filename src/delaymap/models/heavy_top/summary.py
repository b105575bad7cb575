"""The exact theory of one sleeping heavy top as a JSON-able dict (``delaymap theory --model
heavy_top``), from both routes of :mod:`.theory`: the crossings and stability intervals from
the characteristic equation, the spectrum at a given delay from the collocated generator."""

from __future__ import annotations

import math

from ...errors import bad_value
from ...validation import finite_number
from . import theory


def top_parameters(alpha, inertia, c) -> tuple[float, tuple[float, float, float], float]:
    """(alpha, (I1, I2, I3), c) validated: alpha > 0 (the delayed dissipation), three moments
    > 0 [mass length^2], c = M g l [energy] finite (> 0 upright, < 0 hanging, 0 no gravity).

    Raises:
        DelaymapInputError: naming the parameter, its value and what is allowed.
    """
    for name, value in (("alpha", alpha), ("inertia", inertia), ("c", c)):
        if value is None:
            raise bad_value(name, None, "given with model = 'heavy_top'")
    alpha = finite_number(alpha, "alpha", lower=0.0, strict_lower=True,
                          allowed="> 0 (the delayed dissipation)")
    try:
        moments = tuple(float(x) for x in inertia)
    except (TypeError, ValueError):
        raise bad_value("inertia", inertia, "three moments (I1, I2, I3) > 0") from None
    if len(moments) != 3 or not all(math.isfinite(x) and x > 0 for x in moments):
        raise bad_value("inertia", inertia, "three moments (I1, I2, I3) > 0")
    return alpha, moments, finite_number(c, "c")


def top_theory_report(alpha, inertia, m, c, tau_max: float = 10.0,
                      tau: float | None = None) -> dict:
    """Linear stability of the sleeping top (M = m e3, Gamma = e3) for one parameter set.

    Args:
        alpha > 0, inertia (I1, I2, I3) > 0 [mass length^2], m = M . Gamma > 0 [angular
        momentum], c = M g l [energy] (c < 0: the hanging top).
        tau_max [time]: crossings and intervals up to this delay.
        tau [time]: also the rightmost roots at this delay.

    Returns:
        model, alpha, inertia, m, c; unstable_at_zero (roots with Re > 0 without delay) and
        stable_at_zero; tau_star (the first loss of stability; None where the top is unstable
        at tau = 0 or stays stable up to tau_max); stable_intervals [[lo, hi], ...] within
        [0, tau_max]; crossings [{tau, omega, direction}] (+1: a root pair moves right); with
        tau: spectral_abscissa and rightmost_roots [[re, im], ...] [1/time].
    """
    alpha, inertia, c = top_parameters(alpha, inertia, c)
    if m is None:
        raise bad_value("m", None, "given with model = 'heavy_top'")
    m = finite_number(m, "m", lower=0.0, strict_lower=True, allowed="> 0")
    tau_max = finite_number(tau_max, "tau_max", lower=0.0, strict_lower=True, allowed="> 0")
    count = theory.unstable_count_at_zero(alpha, inertia, m, c)
    ts = theory.tau_star(alpha, inertia, m, c, tau_max)
    out = {
        "model": "heavy_top", "alpha": alpha, "inertia": list(inertia), "m": m, "c": c,
        "unstable_at_zero": count, "stable_at_zero": count == 0,
        "tau_star": None if math.isnan(ts) else ts, "tau_max": tau_max,
        "stable_intervals": [[lo, hi] for lo, hi in
                             theory.stability_intervals(alpha, inertia, m, c, tau_max)],
        "crossings": [{"tau": x.tau, "omega": x.w, "direction": x.direction}
                      for x in theory.crossings(alpha, inertia, m, c, tau_max)],
    }
    if tau is not None:
        tau = finite_number(tau, "tau", lower=0.0, allowed=">= 0")
        roots = theory.rightmost_roots(tau, alpha, inertia, m, c, k=4)
        out["tau"] = tau
        out["spectral_abscissa"] = float(roots[0].real)
        out["rightmost_roots"] = [[float(r.real), float(r.imag)] for r in roots]
    return out


def top_theory_table(r: dict) -> str:
    """The report of :func:`top_theory_report` as readable text."""
    def g(x):
        return "-" if x is None else f"{x:.6g}"

    pose = "upright (the sleeping top)" if r["c"] > 0 else "hanging" if r["c"] < 0 else \
        "without gravity"
    lines = [
        f"delaymap theory  heavy top  alpha = {r['alpha']:g}  I = {tuple(r['inertia'])}  "
        f"m = {r['m']:g}  c = {r['c']:g}: spinning about the vertical figure axis, {pose}",
        "",
        "transverse perturbations (dM1, dM2, dGamma1, dGamma2): x' = L0 x(t) + L1 x(t - tau)",
        f"  without delay: {r['unstable_at_zero']} root(s) with Re > 0 ("
        + ("stable" if r["stable_at_zero"] else "unstable") + ")",
        "exact: tau* = " + (g(r["tau_star"]) if r["tau_star"] is not None else
                            "none (unstable at tau = 0)" if not r["stable_at_zero"] else
                            f"none (stable up to tau = {r['tau_max']:g})"),
        f"  stable intervals in [0, {r['tau_max']:g}]: "
        + (", ".join(f"[{g(lo)}, {g(hi)}]" for lo, hi in r["stable_intervals"]) or "none"),
        "  crossings:   tau        omega    direction",
    ]
    for x in r["crossings"]:
        lines.append(f"           {x['tau']:10.6f} {x['omega']:10.6f}   {x['direction']:+d}")
    if "tau" in r:
        lines += ["", f"at tau = {r['tau']:g}: spectral abscissa = {r['spectral_abscissa']:.10g}",
                  "  rightmost roots: " + ", ".join(f"{re:.6g}{im:+.6g}i"
                                                   for re, im in r["rightmost_roots"])]
    return "\n".join(lines)
