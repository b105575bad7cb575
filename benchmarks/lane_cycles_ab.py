"""Cycles and instructions a member-step of the lane kernel, an earlier commit against this tree.

    python benchmarks/lane_cycles_ab.py COMMIT [--dtype float64] [--lyapunov] [--rounds 3] [--flops]

For each tree (COMMIT's, exported with ``git archive``, and this one), in rounds alternating the
trees, two fresh processes integrate the standard rigid-body set (``delaymap bench``'s, 10,000
members, h = 0.01) at T = 200 and at T = 400, counted by ``perf stat`` around the timed
``integrate_ensemble`` call only (as ``lane_kernel_bound.py`` does); the difference of the two
counts over the 2e8 member-steps between them is what a step costs, without start,
compilation or read-back. Cycles are counted per virtual CPU, so the time other tenants take
is not in them; they still scatter by 10-20% between sittings here, so only ratios measured in
one sitting compare (the least of many rounds is the steadier figure: a round's cycles rise
when another tenant shares the physical core). Prints each round's figures, the medians, the
least cycles and this tree's ratio to COMMIT's.
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import sys
import tempfile
from pathlib import Path

from delaymap.kernels.lanes import LANES
from lane_kernel_bound import T_LONG, T_SHORT, H, run_bench
from tree_import import export, share_numba_cache

EVENTS = ("cycles", "instructions")
FLOPS = "fp_ret_sse_avx_ops.all"  # AMD Zen: one per lane and operation, two for an FMA


def counts(tree: str, dtype: str, lyapunov: bool, members: int, T: float,
           events=EVENTS) -> dict[str, float]:
    """perf's counts of ``events`` in one process's timed call (``tree`` "" for this tree), the
    kernel at this tree's lane count (``lane_kernel_bound.run_bench``)."""
    found = run_bench(dtype, LANES[dtype], members, T, events, tree, lyapunov)[1]
    if set(found) != set(events):
        raise SystemExit(f"perf counted {sorted(found)} of {events} here")
    return found


def per_member_step(tree: str, dtype: str, lyapunov: bool, members: int,
                    events=EVENTS) -> dict[str, float]:
    """The T_LONG - T_SHORT difference of the counts of ``events``, per member-step."""
    steps = members * round((T_LONG - T_SHORT) / H)
    short = counts(tree, dtype, lyapunov, members, T_SHORT, events)
    long_ = counts(tree, dtype, lyapunov, members, T_LONG, events)
    return {e: (long_[e] - short[e]) / steps for e in events}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("commit")
    ap.add_argument("--dtype", choices=("float64", "float32"), default="float64")
    ap.add_argument("--lyapunov", action="store_true")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--members", type=int, default=10_000)
    ap.add_argument("--flops", action="store_true",
                    help=f"also count the retired FLOPs ({FLOPS}) once per tree, in a pass of "
                         "its own (counting it beside the others multiplexes the counters)")
    args = ap.parse_args()
    if shutil.which("perf") is None:
        print("perf (linux-tools) is not installed: nothing measured", file=sys.stderr)
        return 2
    what = f"{args.dtype}{' --lyapunov' if args.lyapunov else ''}, {args.members} members"
    print(f"{what}, per member-step (T = {T_LONG:g} - {T_SHORT:g})")
    with tempfile.TemporaryDirectory() as tmp:
        old = export(args.commit, Path(tmp) / "old")
        share_numba_cache(old)
        trees = {args.commit: str(old), "this tree": ""}
        seen = {name: [] for name in trees}
        if args.flops:
            for name, tree in trees.items():
                c = per_member_step(tree, args.dtype, args.lyapunov, args.members, (FLOPS,))
                print(f"  {name}: {c[FLOPS]:.1f} FLOPs a member-step", flush=True)
        for r in range(args.rounds):
            for name, tree in trees.items():
                c = per_member_step(tree, args.dtype, args.lyapunov, args.members)
                seen[name].append(c)
                print(f"  round {r + 1}, {name}: {c['cycles']:.2f} cycles, "
                      f"{c['instructions']:.2f} instructions", flush=True)
    med = {name: {e: statistics.median(c[e] for c in cs) for e in EVENTS}
           for name, cs in seen.items()}
    for name, m in med.items():
        least = min(c["cycles"] for c in seen[name])
        print(f"{name}: median {m['cycles']:.2f} cycles (least {least:.2f}), "
              f"{m['instructions']:.2f} instructions (IPC {m['instructions'] / m['cycles']:.2f})")
    new, ref = med["this tree"], med[args.commit]
    print(f"this tree / {args.commit}: cycles {new['cycles'] / ref['cycles']:.3f}, "
          f"instructions {new['instructions'] / ref['instructions']:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
