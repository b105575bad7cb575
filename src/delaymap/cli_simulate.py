"""``delaymap simulate``: integrate one member and print its features (table or JSON)."""

from __future__ import annotations

import argparse
import json

import numpy as np

from .backend import ARCHES, DTYPES
from .integrate import integrate_ensemble
from .members import make_members


def register(subparsers) -> None:
    p = subparsers.add_parser("simulate", help="integrate one member of eq. (6.6)")
    p.add_argument("--inertia", type=float, nargs=3, metavar=("I1", "I2", "I3"),
                   default=[0.8, 0.5, 0.4], help="principal moments (default 0.8 0.5 0.4)")
    p.add_argument("--alpha", type=float, required=True, help="dissipation strength")
    p.add_argument("--m", type=float, required=True, help="|M|, angular momentum (> 0)")
    p.add_argument("--tau", type=float, required=True, help="delay (>= 0)")
    p.add_argument("--T", type=float, default=200.0, help="final time (default 200)")
    p.add_argument("--h", type=float, default=0.01, help="largest step (default 0.01)")
    p.add_argument("--eps", type=float, default=0.05, help="initial angle [rad] (default 0.05)")
    p.add_argument("--psi", type=float, default=0.0, help="initial azimuth [rad] (default 0)")
    p.add_argument("--dtype", choices=DTYPES, default="float64")
    p.add_argument("--arch", choices=ARCHES, default="cpu")
    p.add_argument("--windows", type=int, default=40, help="feature windows K (default 40)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", metavar="FILE", help="write a PNG of the trajectory")
    p.set_defaults(func=run)


def simulate_one(args: argparse.Namespace) -> dict:
    """Integrate the member the arguments describe; returns the JSON-able summary."""
    from .classify import classify

    members = make_members(tau=args.tau, alpha=args.alpha, m=args.m, inertia=args.inertia,
                           eps=args.eps, psi=args.psi)
    record = [0] if args.plot else []
    # About 4000 plotted samples; integrate_ensemble validates T and h itself.
    stride = max(1, int(args.T / args.h / 4000)) if args.h > 0 and 0 < args.T < 1e300 else 1
    res = integrate_ensemble(members, T=args.T, h=args.h, dtype=args.dtype, arch=args.arch,
                             n_windows=args.windows, record=record, record_stride=stride)
    cls = classify(res).iloc[0]
    out = {
        "tau": args.tau, "alpha": args.alpha, "m": args.m, "inertia": list(args.inertia),
        "eps": args.eps, "psi": args.psi, "T": args.T, "h": args.h, "h_member": res.plan.h[0],
        "steps": int(res.plan.steps[0]), "dtype": args.dtype, "arch": args.arch,
        "final_state": res.final_state[0].tolist(),
        "norm_drift": float(res.norm_drift[0]),
        "energy_final": float(res.energy_final[0]),
        "status": res.status_name[0],
        "window_max_angle": res.window_angle[0].tolist(),
        "crossing_times": [t for t in res.crossings[0].tolist() if np.isfinite(t)],
        "crossing_count": int(res.crossing_count[0]),
        "last_window_max_abs_M2": float(res.last_window_max_abs[0, 0]),
        "last_window_max_abs_M3": float(res.last_window_max_abs[0, 1]),
        "bytes_per_member": int(res.bytes_per_member[0]),
        "label": str(cls["label"]), "fate": cls["fate"],
        "growth_rate": _num(cls["growth_rate"]), "amplitude": _num(cls["amplitude"]),
        "period": _num(cls["period"]),
    }
    if args.plot:
        from .figures import plot_trajectory

        plot_trajectory(res.trajectories[0], members.m[0], args.plot,
                        title=f"tau = {args.tau:g}, alpha = {args.alpha:g}, m = {args.m:g}")
        out["plot"] = args.plot
    return out


def _num(x) -> float | None:
    x = float(x)
    return x if np.isfinite(x) else None


def run(args: argparse.Namespace) -> int:
    out = simulate_one(args)
    if args.json:
        print(json.dumps(out))
        return 0
    rows = [("label", f"{out['label']} ({out['fate']})"),
            ("growth rate [1/time]", out["growth_rate"]), ("amplitude [rad]", out["amplitude"]),
            ("period", out["period"]), ("M(T)", np.round(out["final_state"], 10).tolist()),
            ("| |M|/m - 1 | max", out["norm_drift"]), ("energy at T", out["energy_final"]),
            ("status", out["status"]), ("steps (h_i)", f"{out['steps']} ({out['h_member']:.6g})")]
    for key, value in rows:
        print(f"{key:>22}  {value}")
    if args.plot:
        print(f"{'plot':>22}  {args.plot}")
    return 0
