"""``delaymap simulate``: a thin layer over :func:`delaymap.simulate.simulate_member`."""

from __future__ import annotations

import argparse
import json

from .choices import ARCHES, DTYPES
from .cli_theory import add_model_arguments, add_model_choice, model_cli, required


def register(subparsers) -> None:
    p = subparsers.add_parser("simulate", help="integrate one member of eq. (6.6) or another "
                                               "model (--model)")
    add_model_choice(p)
    p.add_argument("--inertia", type=float, nargs=3, metavar=("I1", "I2", "I3"), default=None,
                   help="rigid body: principal moments (default 0.8 0.5 0.4); heavy top: "
                        "required")
    p.add_argument("--alpha", type=float, default=None,
                   help="rigid body and heavy top: dissipation strength (required)")
    add_model_arguments(p)
    p.add_argument("--m", type=float, default=None,
                   help="|M| (> 0; required for the rigid body; heavy top: the spin M . Gamma, "
                        "required; Landau-Lifshitz default 1)")
    p.add_argument("--tau", type=float, required=True, help="delay (>= 0)")
    p.add_argument("--T", type=float, default=200.0,
                   help="first horizon (default 200); a fate not final there runs on")
    p.add_argument("--T-max", type=float, default=None, dest="T_max",
                   help="longest horizon: blocks T, 2 T, 4 T, ... until two successive "
                        "blocks agree on the fate (default 16 T; = T: one run to T)")
    p.add_argument("--h", type=float, default=0.01, help="largest step (default 0.01)")
    p.add_argument("--eps", type=float, default=0.05, help="initial angle [rad] (default 0.05)")
    p.add_argument("--psi", type=float, default=0.0, help="initial azimuth [rad] (default 0)")
    p.add_argument("--dtype", choices=DTYPES, default="float64")
    p.add_argument("--arch", choices=ARCHES, default="cpu")
    p.add_argument("--windows", type=int, default=None,
                   help="feature windows K (default: chosen so the growth fit resolves the "
                        "linear regime, from the exact spectral abscissa)")
    p.add_argument("--no-error-estimate", action="store_true",
                   help="skip the Richardson error estimate (a rerun at h / 2)")
    p.add_argument("--lyapunov", action="store_true",
                   help="also the two largest Lyapunov exponents (float64 only)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", metavar="FILE", help="write a PNG of the trajectory")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from .simulate import simulate_member

    if args.model == "rigid_body":
        required(args, args.model, ("alpha", "m"))
        model_args = {}
    else:
        required(args, args.model, model_cli(args.model).REQUIRED)
        model_args = model_cli(args.model).simulate_arguments(args)
    out = simulate_member(tau=args.tau, alpha=args.alpha,
                          m=1.0 if args.m is None else args.m, inertia=args.inertia,
                          eps=args.eps, psi=args.psi, T=args.T, T_max=args.T_max, h=args.h,
                          dtype=args.dtype,
                          arch=args.arch, n_windows=args.windows, plot=args.plot,
                          error_estimate=not args.no_error_estimate, lyapunov=args.lyapunov,
                          model=args.model, **model_args)
    if args.json:
        print(json.dumps(out))
        return 0
    for note in out["warnings"]:
        print("warning: " + " ".join(note.split()))
    final = "final" if out["fate_converged"] else "not final"
    cli = None if args.model == "rigid_body" else model_cli(args.model)
    state = getattr(cli, "STATE", "M")
    invariant = getattr(cli, "INVARIANT", "| |M|/m - 1 | max (invariant check)")
    rows = [("label", f"{out['label']} ({out['fate']})")]
    if "model_fate" in out:
        rows.append(("fate, in the model's words", out["model_fate"]))
    rows += [
            ("horizon", f"{out['horizon']:g} (fate {final})"),
            ("growth rate [1/time]", out["growth_rate"]), ("amplitude [rad]", out["amplitude"]),
            ("period", out["period"]),
            (f"{state}(T)", np.round(out["final_state"], 10).tolist()),
            (f"error of {state}(T), estimated (h vs h/2)", out["error_estimate"]),
            (invariant, out["norm_drift"]),
            ("energy at T", out["energy_final"]),
            ("status", out["status"]), ("steps (h_i)", f"{out['steps']} ({out['h_member']:.6g})"),
            (f"mean of {state}, late half", np.round(out["last_window_mean"], 6).tolist())]
    if "lyapunov" in out:
        rows.append(("Lyapunov exponents [1/time]",
                     f"{out['lyapunov'][0]:.5g} +- {out['lyapunov_spread'][0]:.2g}, "
                     f"{out['lyapunov'][1]:.5g} +- {out['lyapunov_spread'][1]:.2g}"))
    width = max(36, *(len(key) for key, _ in rows))
    for key, value in rows:
        print(f"{key:>{width}}  {value}")
    if args.plot:
        print(f"{'plot':>{width}}  {args.plot}")
    return 0
