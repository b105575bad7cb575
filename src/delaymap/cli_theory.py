"""``delaymap theory``: the exact stability theory of the rotation m e_axis for one
(inertia, alpha, m, axis), or (``--model NAME``, one of :data:`delaymap.choices.MODEL_CLI`)
of that model's equilibrium.

A thin layer over :func:`delaymap.theory.theory_report` and each model's command-line module
(its ``theory_report`` and ``theory_table``): a readable table by default, ``--json`` prints
the report's dict as one JSON object.
"""

from __future__ import annotations

import importlib
import json

from .choices import MODEL_CLI
from .errors import DelaymapInputError, bad_value

MODEL_CHOICES = ("rigid_body", *MODEL_CLI)


def model_cli(model: str):
    """The command-line module of ``model`` (one of :data:`delaymap.choices.MODEL_CLI`)."""
    return importlib.import_module(MODEL_CLI[model])


def add_model_choice(p) -> None:
    """``--model`` (``simulate`` and ``theory``)."""
    others = " or ".join(f"{name} ({model_cli(name).EQUATION})" for name in MODEL_CLI)
    p.add_argument("--model", choices=MODEL_CHOICES, default="rigid_body", type=model_name,
                   help="rigid_body (eq. 6.6, default)" + (f" or {others}" if others else "")
                   + "; hyphens read as underscores, as a model's preset spells it")


def model_name(text: str) -> str:
    """A model's name as given on the command line: hyphens read as underscores, so that a
    model's preset name (``--preset`` spells it with hyphens) names the model too."""
    return text.replace("-", "_")


def add_model_arguments(p) -> None:
    """Every other model's flags (``simulate`` and ``theory``)."""
    for name in MODEL_CLI:
        if getattr(model_cli(name), "FLAGS_FROM", None) is None:  # else that model's flags
            model_cli(name).add_arguments(p)


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "theory", help="exact stability theory: crossings, tau*, Hopf (rigid body, or "
                       "another model with --model)",
        description="Exact stability theory of the steady rotation m e_k (k = --axis) of "
                    "eq. (6.6), axis 1 the paper's M1 = (m, 0, 0)" + "".join(
                        f"; or, with --model {name}, of {model_cli(name).THEORY_OF}"
                        for name in MODEL_CLI) + ".",
    )
    add_model_choice(p)
    p.add_argument("--inertia", nargs=3, type=float, default=None, metavar=("I1", "I2", "I3"),
                   help="rigid body and heavy top: principal moments (required)")
    p.add_argument("--alpha", type=float, default=None,
                   help="rigid body and heavy top: dissipation (required)")
    p.add_argument("--m", type=float, default=None,
                   help="|M| (required for the rigid body; heavy top: the spin M . Gamma, "
                        "required; Landau-Lifshitz default 1)")
    add_model_arguments(p)
    p.add_argument("--tau-max", type=float, default=10.0, help="crossings up to this delay")
    p.add_argument("--tau", type=float, default=None, help="also the spectrum at this delay")
    p.add_argument("--axis", type=int, choices=(1, 2, 3), default=1,
                   help="rigid body: the rotation about e_axis (default 1)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def required(args, model: str, names: tuple[str, ...]) -> None:
    """Refuse a missing model argument, naming it (argparse cannot: it depends on --model)."""
    for name in names:
        if getattr(args, name) is None:
            flag = "--lambda" if name == "lam" else f"--{name}"
            raise bad_value(flag, None, f"given with --model {model}")


def _table(r: dict) -> str:
    def g(x):
        return "-" if x is None else (f"{x:.6g}" if isinstance(x, float) else str(x))

    ax = r["axis"]
    lines = [
        f"delaymap theory  I = {tuple(r['inertia'])}  alpha = {r['alpha']:g}  m = {r['m']:g}"
        f"  axis = {ax} ({r['axis_kind']})",
        "",
        f"characteristic equation at m e{ax}: lambda^2 + a lambda e^{{-lambda tau}}"
        " + b e^{-2 lambda tau} + c = 0" + ("   (6.10)" if ax == 1 else ""),
    ]
    if ax == 1:
        lines += [
            f"  a = {g(r['a'])}   (printed (6.13): {g(r['a_paper'])})   b = {g(r['b'])}"
            f"   c = {g(r['c'])}",
            "",
            f"paper: tau_c (6.11) = {g(r['tau_c_paper'])}   case ({r['paper_case']})",
            f"  printed a: omega0 = {g(r['omega0_paper'])}   tau0 = {g(r['tau0_paper'])}",
            f"  derived a: omega0 = {g(r['omega0_formula'])}   tau0 = {g(r['tau0_formula'])}",
        ]
    else:
        lines += [f"  a = {g(r['a'])}   b = {g(r['b'])}   c = {g(r['c'])}"
                  "   (the paper treats axis 1 only)"]
    lines += [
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
    from .theory import theory_report

    other = None if args.model == "rigid_body" else model_cli(args.model)
    try:
        if other is not None:
            required(args, args.model, other.REQUIRED)
            r = other.theory_report(args)
        else:
            required(args, args.model, ("inertia", "alpha", "m"))
            r = theory_report(args.inertia, args.alpha, args.m, args.tau_max, args.tau,
                              axis=args.axis)
    except DelaymapInputError:
        raise
    except ValueError as exc:  # any other ValueError from numpy on bad input
        raise bad_value("arguments", str(exc), "valid numbers") from None
    if args.json:
        print(json.dumps(r))
    else:
        print(_table(r) if other is None else other.theory_table(r))
    return 0
