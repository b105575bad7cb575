"""The theory summary of one (inertia, alpha, m, axis): everything ``delaymap theory`` prints.

:func:`theory_report` returns a JSON-ready dict; ``delaymap.cli_theory`` only parses arguments
and formats it.
"""

from __future__ import annotations

import math

from ._model import check_axis, check_inertia, check_scalar
from .coefficients import characteristic_coefficients, paper_coefficients, paper_thresholds
from .crossings import crossings, stability_intervals, tau_star
from .hopf import hopf_coefficients, predicted_cycle
from .spectrum import rightmost_roots, spectral_abscissa

# |tau - tau*| / tau* below which tau counts as "near tau*" and the predicted cycle is given.
NEAR_TAU_STAR_RTOL = 0.05
# Rightmost roots reported with tau.
N_ROOTS = 6

REPORT_KEYS = ("inertia", "alpha", "m", "axis", "axis_kind", "tau_max", "a", "b", "c",
               "a_paper", "tau_c_paper", "paper_case", "omega0_paper", "tau0_paper",
               "omega0_formula", "tau0_formula", "tau_star", "tau_star_kind", "omega_star",
               "crossings", "stable_intervals", "hopf")


def _f(x):
    """JSON-safe float: nan -> None, inf -> None."""
    x = float(x)
    return x if math.isfinite(x) else None


def axis_kind(inertia, axis: int = 1) -> str:
    """"major", "minor" or "intermediate" (moment I_axis largest, smallest, between), or
    "degenerate" where I_axis equals another moment."""
    inertia = check_inertia(inertia)
    axis = check_axis(axis)
    ik = inertia[axis - 1]
    others = [x for n, x in enumerate(inertia) if n != axis - 1]
    if ik in others:
        return "degenerate"
    if ik > max(others):
        return "major"
    if ik < min(others):
        return "minor"
    return "intermediate"


def theory_report(inertia, alpha: float, m: float, tau_max: float = 10.0,
                  tau: float | None = None, *, axis: int = 1) -> dict:
    """Everything ``delaymap theory`` prints, as a JSON-ready dict (non-finite floats -> None).

    Args:
        inertia: (I1, I2, I3) > 0 [moment of inertia]; alpha [1/angular momentum];
            m != 0 [angular momentum]; tau_max > 0 [time]: crossings up to this delay;
        tau [time] >= 0: also the spectrum there; axis: 1, 2 or 3, the rotation m e_axis.

    Returns:
        dict with the keys of REPORT_KEYS: a, b, c of the characteristic equation at m e_axis;
        the paper's thresholds (a_paper ... tau0_formula: the paper treats m e_1 only, so
        None for axis 2, 3); tau_star (first loss of stability; 0 if unstable at tau = 0),
        tau_star_kind, omega_star; crossings [{tau, omega, direction, family, k}];
        stable_intervals [[lo, hi or None]]; hopf (normal form at tau*, or None); with tau also
        spectral_abscissa, rightmost_roots [[re, im]] and, near tau*, predicted_cycle.

    Raises:
        DelaymapInputError on bad input, and where I_axis equals another moment.
    """
    I1, I2, I3 = check_inertia(inertia)
    axis = check_axis(axis)
    alpha = check_scalar(alpha, "alpha")
    m = check_scalar(m, "m")
    tau_max = check_scalar(tau_max, "tau_max", "finite and > 0", lower=0.0, strict=True)
    if tau is not None:
        tau = check_scalar(tau, "tau", "finite and >= 0", lower=0.0)
    inertia = (I1, I2, I3)
    a, b, c = (float(x) for x in characteristic_coefficients(alpha, m, I1, I2, I3, axis=axis))
    ts, ws = (float(x) for x in tau_star(alpha, m, I1, I2, I3, axis=axis))
    out = {
        "inertia": [I1, I2, I3], "alpha": alpha, "m": m, "axis": axis,
        "axis_kind": axis_kind(inertia, axis), "tau_max": tau_max, "a": a, "b": b, "c": c,
    }
    paper = dict.fromkeys(("a_paper", "tau_c_paper", "paper_case", "omega0_paper",
                           "tau0_paper", "omega0_formula", "tau0_formula"))
    if axis == 1:
        pt = paper_thresholds(alpha, m, I1, I2, I3).iloc[0]
        paper.update(
            a_paper=float(paper_coefficients(alpha, m, I1, I2, I3)[0]),
            tau_c_paper=_f(pt["tau_c_paper"]), paper_case=pt["paper_case"],
            omega0_paper=_f(pt["omega0_paper"]), tau0_paper=_f(pt["tau0_paper"]),
            omega0_formula=_f(pt["omega0_formula"]), tau0_formula=_f(pt["tau0_formula"]))
    out.update(paper)
    out.update(
        tau_star=_f(ts),
        tau_star_kind=("never stable" if math.isnan(ts) else "never lost" if math.isinf(ts)
                       else "unstable at 0" if ts == 0 else "finite"),
        omega_star=_f(ws),
    )
    # Raises DelaymapInputError naming the inertia where I_axis equals another moment (then
    # lambda = 0 for every tau: the rotation is not an isolated equilibrium on the sphere).
    xs = crossings(alpha, m, inertia, tau_max, axis=axis)
    out["crossings"] = [dict(tau=x.tau, omega=x.omega, direction=x.direction,
                             family=x.family, k=x.k) for x in xs]
    out["stable_intervals"] = [[lo, hi] for lo, hi in
                               stability_intervals(alpha, m, inertia, tau_max, axis=axis)]
    hopf = None
    if math.isfinite(ts) and ts > 0:
        h = hopf_coefficients(alpha, m, inertia, axis=axis)
        hopf = dict(c1_re=h.c1.real, c1_im=h.c1.imag, mu2=h.mu2, beta2=h.beta2, T2=h.T2,
                    dlambda_dtau_re=h.dlambda_dtau.real, dlambda_dtau_im=h.dlambda_dtau.imag,
                    direction=h.direction, cycle_stable=h.cycle_stable,
                    normalisation=h.normalisation)
    out["hopf"] = hopf
    if tau is not None:
        out["tau"] = tau
        out["spectral_abscissa"] = float(spectral_abscissa(tau, alpha, m, I1, I2, I3, axis=axis))
        roots = rightmost_roots(tau, alpha, m, inertia, k=N_ROOTS, axis=axis)
        out["rightmost_roots"] = [[float(r.real), float(r.imag)] for r in roots
                                  if math.isfinite(r.real)]
        if out.get("hopf") and abs(tau - ts) <= NEAR_TAU_STAR_RTOL * ts:
            pc = predicted_cycle(alpha, m, inertia, tau, axis=axis)
            out["predicted_cycle"] = {k: _f(v) for k, v in pc.items()
                                      if k.startswith("amplitude_omega") or k == "period"}
    return out
