"""``delaymap theory``: the exact stability theory of M1 for one (inertia, alpha, m).

A readable table by default; ``--json`` prints one JSON object (see :func:`theory_report`).
"""

from __future__ import annotations

import json
import math

from .errors import DelaymapInputError, bad_value

# |tau - tau*| / tau* below which --tau counts as "near tau*" and the predicted cycle is given.
NEAR_TAU_STAR_RTOL = 0.05
# Rightmost roots printed with --tau.
N_ROOTS = 6


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "theory", help="exact stability theory of M1 = (m, 0, 0): crossings, tau*, Hopf, paper",
        description="Exact stability theory of the equilibrium M1 = (m, 0, 0) of eq. (6.6).",
    )
    p.add_argument("--inertia", nargs=3, type=float, required=True, metavar=("I1", "I2", "I3"))
    p.add_argument("--alpha", type=float, required=True)
    p.add_argument("--m", type=float, required=True)
    p.add_argument("--tau-max", type=float, default=10.0, help="crossings up to this delay")
    p.add_argument("--tau", type=float, default=None, help="also the spectrum at this delay")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def _f(x):
    """JSON-safe float: nan -> None, inf -> None."""
    x = float(x)
    return x if math.isfinite(x) else None


def theory_report(inertia, alpha: float, m: float, tau_max: float = 10.0,
                  tau: float | None = None) -> dict:
    """Everything ``delaymap theory`` prints, as a JSON-ready dict."""
    from . import theory as th
    from .theory._model import check_inertia, check_scalar

    I1, I2, I3 = check_inertia(inertia)
    alpha = check_scalar(alpha, "alpha")
    m = check_scalar(m, "m")
    tau_max = check_scalar(tau_max, "tau_max", "finite and > 0", lower=0.0, strict=True)
    if tau is not None:
        tau = check_scalar(tau, "tau", "finite and >= 0", lower=0.0)
    a, b, c = (float(x) for x in th.characteristic_coefficients(alpha, m, I1, I2, I3))
    ap = float(th.paper_coefficients(alpha, m, I1, I2, I3)[0])
    pt = th.paper_thresholds(alpha, m, I1, I2, I3).iloc[0]
    ts, ws = (float(x) for x in th.tau_star(alpha, m, I1, I2, I3))
    out = {
        "inertia": [I1, I2, I3], "alpha": alpha, "m": m, "tau_max": tau_max,
        "a": a, "b": b, "c": c, "a_paper": ap,
        "tau_c_paper": _f(pt["tau_c_paper"]), "paper_case": pt["paper_case"],
        "omega0_paper": _f(pt["omega0_paper"]), "tau0_paper": _f(pt["tau0_paper"]),
        "omega0_formula": _f(pt["omega0_formula"]), "tau0_formula": _f(pt["tau0_formula"]),
        "tau_star": _f(ts),
        "tau_star_kind": ("never stable" if math.isnan(ts) else "never lost" if math.isinf(ts)
                          else "unstable at 0" if ts == 0 else "finite"),
        "omega_star": _f(ws),
    }
    if c == 0:
        out.update(crossings=[], stable_intervals=[], hopf=None,
                   note="I1 equals I2 or I3: lambda = 0 for every tau, no isolated equilibrium")
    else:
        xs = th.crossings(alpha, m, (I1, I2, I3), tau_max)
        out["crossings"] = [dict(tau=x.tau, omega=x.omega, direction=x.direction,
                                 family=x.family, k=x.k) for x in xs]
        out["stable_intervals"] = [[lo, hi] for lo, hi in
                                   th.stability_intervals(alpha, m, (I1, I2, I3), tau_max)]
        hopf = None
        if math.isfinite(ts) and ts > 0:
            h = th.hopf_coefficients(alpha, m, (I1, I2, I3))
            hopf = dict(c1_re=h.c1.real, c1_im=h.c1.imag, mu2=h.mu2, beta2=h.beta2, T2=h.T2,
                        dlambda_dtau_re=h.dlambda_dtau.real, dlambda_dtau_im=h.dlambda_dtau.imag,
                        direction=h.direction, cycle_stable=h.cycle_stable,
                        normalisation=h.normalisation)
        out["hopf"] = hopf
    if tau is not None:
        out["tau"] = tau
        out["spectral_abscissa"] = float(th.spectral_abscissa(tau, alpha, m, I1, I2, I3))
        roots = th.rightmost_roots(tau, alpha, m, (I1, I2, I3), k=N_ROOTS)
        out["rightmost_roots"] = [[float(r.real), float(r.imag)] for r in roots
                                  if math.isfinite(r.real)]
        if out.get("hopf") and abs(tau - ts) <= NEAR_TAU_STAR_RTOL * ts:
            pc = th.predicted_cycle(alpha, m, (I1, I2, I3), tau)
            out["predicted_cycle"] = {k: _f(pc[k]) for k in
                                      ("amplitude_omega2", "amplitude_omega3", "period")}
    return out


def _table(r: dict) -> str:
    def g(x):
        return "-" if x is None else (f"{x:.6g}" if isinstance(x, float) else str(x))

    lines = [
        f"delaymap theory  I = {tuple(r['inertia'])}  alpha = {r['alpha']:g}  m = {r['m']:g}",
        "",
        "characteristic equation (6.10): lambda^2 + a lambda e^{-lambda tau}"
        " + b e^{-2 lambda tau} + c = 0",
        f"  a = {g(r['a'])}   (printed (6.13): {g(r['a_paper'])})   b = {g(r['b'])}"
        f"   c = {g(r['c'])}",
        "",
        f"paper: tau_c (6.11) = {g(r['tau_c_paper'])}   case ({r['paper_case']})",
        f"  printed a: omega0 = {g(r['omega0_paper'])}   tau0 = {g(r['tau0_paper'])}",
        f"  derived a: omega0 = {g(r['omega0_formula'])}   tau0 = {g(r['tau0_formula'])}",
        "",
        f"exact: tau* = {g(r['tau_star'])}   omega* = {g(r['omega_star'])}",
        f"  stable intervals in [0, {r['tau_max']:g}]: "
        + (", ".join(f"[{g(lo)}, {g(hi) if hi is not None else 'inf'})"
                     for lo, hi in r["stable_intervals"]) or "none"),
        "  crossings:   tau        omega    direction  family",
    ]
    for x in r["crossings"]:
        lines.append(f"           {x['tau']:10.6f} {x['omega']:10.6f}   {x['direction']:+d}"
                     f"         {x['family']} (k={x['k']})")
    h = r.get("hopf")
    if h:
        lines += ["", f"Hopf at tau* ({h['normalisation']} normalisation):",
                  f"  C1(0) = {h['c1_re']:.6g} {h['c1_im']:+.6g}i   dlambda/dtau = "
                  f"{h['dlambda_dtau_re']:.6g} {h['dlambda_dtau_im']:+.6g}i",
                  f"  mu2 = {h['mu2']:.6g}   beta2 = {h['beta2']:.6g}   T2 = {h['T2']:.6g}",
                  f"  {h['direction']}, cycle {'stable' if h['cycle_stable'] else 'unstable'}"]
    if "tau" in r:
        lines += ["", f"at tau = {r['tau']:g}: spectral abscissa = {r['spectral_abscissa']:.10g}",
                  "  rightmost roots: " + ", ".join(f"{re:.6g}{im:+.6g}i"
                                                   for re, im in r["rightmost_roots"])]
        pc = r.get("predicted_cycle")
        if pc:
            lines.append(f"  predicted cycle: max|Omega2| = {g(pc['amplitude_omega2'])}  "
                         f"max|Omega3| = {g(pc['amplitude_omega3'])}  period = {g(pc['period'])}")
    return "\n".join(lines)


def run(args) -> int:
    try:
        r = theory_report(args.inertia, args.alpha, args.m, args.tau_max, args.tau)
    except DelaymapInputError:
        raise
    except ValueError as exc:  # any other ValueError from numpy on bad input
        raise bad_value("arguments", str(exc), "valid numbers") from None
    if args.json:
        print(json.dumps(r))
    else:
        print(_table(r))
    return 0
