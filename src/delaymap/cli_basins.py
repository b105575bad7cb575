"""``delaymap basins``: a thin layer over :func:`delaymap.basins.basin_fractions`.

Writes DIR/basins.csv (per delay and attractor family: histories, fraction, stderr),
DIR/attractors.csv (per delay: how many families coexist, which), DIR/basin_members.csv
(every history: eps, psi, fate, family) and DIR/basins.png (the fractions, stacked).
"""

from __future__ import annotations

import argparse

from .choices import ARCHES


def register(subparsers) -> None:
    p = subparsers.add_parser("basins", help="which attractors of eq. (6.6) coexist: basin "
                                             "fractions over sphere-drawn initial histories")
    p.add_argument("--alpha", type=float, required=True, help="dissipation strength")
    p.add_argument("--m", type=float, required=True, help="|M| (> 0)")
    p.add_argument("--inertia", type=float, nargs=3, metavar=("I1", "I2", "I3"),
                   default=[0.8, 0.5, 0.4], help="principal moments (default 0.8 0.5 0.4)")
    p.add_argument("--tau", type=float, nargs="+", required=True, help="delays (>= 0)")
    p.add_argument("--histories", type=int, default=64,
                   help="constant histories drawn uniformly on the sphere per delay "
                        "(default 64)")
    p.add_argument("--seed", type=int, default=0, help="seed of the draws (default 0)")
    p.add_argument("--T", type=float, default=200.0, help="horizon of the first block "
                                                          "(default 200)")
    p.add_argument("--h", type=float, default=0.01, help="largest step (default 0.01)")
    p.add_argument("--arch", choices=ARCHES, default="cpu")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    p.add_argument("--no-figure", action="store_true", help="skip basins.png")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from .atomic import atomic_csv
    from .basins import basin_fractions

    res = basin_fractions(tau=args.tau, alpha=args.alpha, m=args.m, inertia=args.inertia,
                          histories=args.histories, seed=args.seed, T=args.T, h=args.h,
                          arch=args.arch)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for name, table in (("basins.csv", res.fractions), ("attractors.csv", res.attractors),
                        ("basin_members.csv", res.members)):
        atomic_csv(table, out / name)
    if not args.no_figure:
        from .figures_basins import basin_figure

        basin_figure(res.fractions, f"Basins over {args.histories} sphere-drawn histories: "
                     f"alpha = {args.alpha:g}, m = {args.m:g}", out / "basins.png")
    for r in res.attractors.itertuples():
        print(f"tau = {r.tau:g}: {r.n_attractors} attractor families ({r.attractors}); "
              f"{r.unsettled} unsettled")
    print(f"{len(res.members)} histories written to {out}")
    return 0
