"""``delaymap continue``: a thin layer over :func:`delaymap.continuation.continue_in_tau`.

Writes DIR/continuation.csv (every step of every sweep), DIR/losses.csv (where each followed
attractor is lost and what replaces it), DIR/primary_cycle.csv (the primary cycle's loss of
stability per row) and DIR/hysteresis.png (amplitude against tau, both sweeps).
"""

from __future__ import annotations

import argparse

from .choices import ARCHES


def register(subparsers) -> None:
    p = subparsers.add_parser("continue", help="follow attractors of eq. (6.6) along tau, "
                                               "up and down (hysteresis)")
    p.add_argument("--alpha", type=float, nargs="+", required=True,
                   help="dissipation strength; several values: several rows (with --m)")
    p.add_argument("--m", type=float, nargs="+", required=True,
                   help="|M| (> 0), one value or one per --alpha")
    p.add_argument("--inertia", type=float, nargs=3, metavar=("I1", "I2", "I3"),
                   default=[0.8, 0.5, 0.4], help="principal moments (default 0.8 0.5 0.4)")
    p.add_argument("--tau-from", type=float, required=True, dest="tau_from",
                   help="first delay (> 0)")
    p.add_argument("--tau-to", type=float, required=True, dest="tau_to",
                   help="last delay (> --tau-from)")
    p.add_argument("--num", type=int, default=60, help="delays, evenly spaced (default 60)")
    p.add_argument("--direction", default="both", help="up, down or both (default both)")
    p.add_argument("--eps", type=float, default=0.05,
                   help="initial angle [rad] of a fresh start (default 0.05)")
    p.add_argument("--psi", type=float, default=0.0, help="initial azimuth [rad] (default 0)")
    p.add_argument("--span", type=float, default=300.0,
                   help="block length (default 300); 2 to --max-blocks blocks per delay")
    p.add_argument("--max-blocks", type=int, default=4, dest="max_blocks",
                   help="most blocks per delay (default 4)")
    p.add_argument("--h", type=float, default=0.01, help="largest step (default 0.01)")
    p.add_argument("--arch", choices=ARCHES, default="cpu")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    p.add_argument("--no-figure", action="store_true", help="skip hysteresis.png")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from .atomic import atomic_csv
    from .continuation import continue_in_tau, delay_grid

    taus = delay_grid(args.tau_from, args.tau_to, args.num)
    res = continue_in_tau(tau=taus, alpha=args.alpha, m=args.m, inertia=args.inertia,
                          eps=args.eps, psi=args.psi, direction=args.direction,
                          span=args.span, max_blocks=args.max_blocks, h=args.h, arch=args.arch)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for name, table in (("continuation.csv", res.steps), ("losses.csv", res.losses),
                        ("primary_cycle.csv", res.primary)):
        atomic_csv(table, out / name)
    if not args.no_figure:
        from .figures_continuation import hysteresis_figure

        hysteresis_figure(res.steps, res.primary, out / "hysteresis.png")
    for _, p in res.primary.iterrows():
        print(f"alpha = {p['alpha']:g}, m = {p['m']:g}: primary cycle {p['kind']}"
              + (f" at tau = {p['tau_loss']:.5g} (between {p['tau_loss_lo']:g} and "
                 f"{p['tau_loss_hi']:g}), replaced by {p['replaced_by']}"
                 if p["tau_loss"] == p["tau_loss"] else ""))
    print(f"{len(res.steps)} steps, {len(res.losses)} losses written to {out}")
    return 0
