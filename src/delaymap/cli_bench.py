"""``delaymap bench``: a thin layer over :func:`delaymap.bench.bench` (see there)."""

from __future__ import annotations

import json

from .choices import ARCHES, DTYPES, LAYOUTS


def register(subparsers) -> None:
    p = subparsers.add_parser("bench", help="member-steps per second on the standard member set")
    p.add_argument("--members", type=int, default=10_000, help="ensemble size (default 10000)")
    p.add_argument("--T", type=float, default=200.0, help="final time (default 200)")
    p.add_argument("--h", type=float, default=0.01, help="largest step (default 0.01)")
    p.add_argument("--dtype", choices=DTYPES, default="float64")
    p.add_argument("--arch", choices=ARCHES, default="cpu")
    p.add_argument("--layout", choices=LAYOUTS, default=None,
                   help="kernel layout (default: lanes on cpu, scalar on GPUs)")
    p.add_argument("--lyapunov", action="store_true",
                   help="integrate the variational equation too (two Lyapunov exponents)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def run(args) -> int:
    from .bench import bench

    out = bench(args.members, T=args.T, h=args.h, dtype=args.dtype, arch=args.arch,
                layout=args.layout, lyapunov=args.lyapunov)
    if args.json:
        print(json.dumps(out))
        return 0
    print(f"delaymap bench: {out['members']} members, T = {out['T']:g}, h = {out['h']:g}, "
          f"{out['dtype']} on {out['arch']} ({out['layout']} layout, {out['lanes']} lanes, "
          f"{out['threads']} threads)")
    print(f"  machine             {out['machine']}")
    print(f"  member-steps        {out['member_steps']:.4g}")
    print(f"  seconds             {out['seconds']:.3f}  (compile or cache load "
          f"{out['compile_seconds']:.2f} s)")
    print(f"  member-steps / s    {out['member_steps_per_s']:.3e}")
    print(f"  trajectories / s    {out['trajectories_per_s']:.3g}")
    print(f"  bytes per member    {out['bytes_per_member']:.0f} "
          f"(max {out['bytes_per_member_max']:.0f})")
    print(f"  peak RSS            {out['peak_rss_bytes'] / 2**20:.0f} MiB")
    return 0
