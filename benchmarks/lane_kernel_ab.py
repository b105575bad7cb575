"""The lane kernel of an earlier commit against this tree's, in one process, calls interleaved.

    python benchmarks/lane_kernel_ab.py COMMIT [--dtype float64] [--lyapunov] [--rounds 12]
                                        [--members 10000] [--T 200]

COMMIT's ``kernels/`` folder (exported with ``git archive``) is imported as a second package,
``delaymap._kernels_before``, beside this tree's ``delaymap.kernels``; everything else (the
models, the layouts, the tables' host side) is this tree's, so the comparison is of kernels/
alone and is refused when COMMIT's ``src/`` differs from this tree's. Both kernels are
compiled first; then each round integrates the standard rigid-body set (``delaymap bench``'s,
h = 0.01) once with each kernel, the order alternating from round to round, so that a slow
spell of this shared machine falls on both alike. Prints each round's seconds (wall, and CPU
time of all threads), the median of the rounds' after / before ratios (paired: steadier than a
ratio of medians), and whether the two kernels gave every member the same bits.
"""

from __future__ import annotations

import argparse
import importlib
import statistics
import subprocess
import sys
import tempfile
import time
import types
from pathlib import Path

import numpy as np
from delaymap.kernels import lanes
from tree_import import ROOT, export

from delaymap import backend
from delaymap.bench import standard_members
from delaymap.integrate import integrate_ensemble

BEFORE = "delaymap._kernels_before"


def import_before(tree: Path):
    """COMMIT's kernels/lanes.py, imported as ``delaymap._kernels_before.lanes``."""
    pkg = types.ModuleType(BEFORE)
    pkg.__path__ = [str(tree / "kernels")]
    pkg.__package__ = BEFORE
    sys.modules[BEFORE] = pkg
    return importlib.import_module(BEFORE + ".lanes")


def run(factory, mem, T: float, dtype: str, lyapunov: bool):
    """One integration with ``factory`` as the lane kernel: (result, wall s, CPU s)."""
    lanes.get_lane_kernel = factory
    t0, c0 = time.perf_counter(), time.process_time()
    res = integrate_ensemble(mem, T=T, h=0.01, dtype=dtype, lyapunov=lyapunov, layout="lanes")
    return res, time.perf_counter() - t0, time.process_time() - c0


def same_bits(a, b) -> bool:
    """Whether two results hold the same arrays bit for bit (NaNs alike)."""
    for k, v in vars(a).items():
        if isinstance(v, np.ndarray):
            w = getattr(b, k)
            if v.shape != w.shape or v.tobytes() != w.tobytes():
                return False
    return True


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("commit")
    ap.add_argument("--dtype", choices=("float64", "float32"), default="float64")
    ap.add_argument("--lyapunov", action="store_true")
    ap.add_argument("--rounds", type=int, default=12)
    ap.add_argument("--members", type=int, default=10_000)
    ap.add_argument("--T", type=float, default=200.0)
    args = ap.parse_args()
    differs = subprocess.run(["git", "diff", "--quiet", args.commit, "--", "src"], cwd=ROOT)
    if differs.returncode != 0:
        print(f"src/ differs between {args.commit} and this tree: the kernels would not be "
              "compared alone (use lane_cycles_ab.py)", file=sys.stderr)
        return 2
    backend.ensure_backend("cpu")
    mem = standard_members(args.members)
    with tempfile.TemporaryDirectory() as tmp:
        before = import_before(export(args.commit, Path(tmp) / "before"))
        kernels = {args.commit: before.get_lane_kernel, "this tree": lanes.get_lane_kernel}
        small = mem.take(np.arange(32))
        for factory in kernels.values():  # compile both
            run(factory, small, 0.04, args.dtype, args.lyapunov)
        steps = args.members * round(args.T / 0.01)
        what = f"{args.dtype}{' --lyapunov' if args.lyapunov else ''}"
        print(f"{what}, {args.members} members, T = {args.T:g} ({steps:.3g} member-steps)")
        seen = {name: [] for name in kernels}
        results = {}
        for r in range(args.rounds):
            order = list(kernels) if r % 2 == 0 else list(kernels)[::-1]
            for name in order:
                res, wall, cpu = run(kernels[name], mem, args.T, args.dtype, args.lyapunov)
                results.setdefault(name, res)
                seen[name].append((wall, cpu))
            print(f"  round {r + 1}: " + ", ".join(
                f"{name} {seen[name][-1][0]:.2f} s ({seen[name][-1][1]:.2f} CPU s)"
                for name in kernels), flush=True)
    lanes.get_lane_kernel = kernels["this tree"]
    for name, ts in seen.items():
        wall = statistics.median(t[0] for t in ts)
        print(f"{name}: median {wall:.2f} s, {steps / wall:.3g} member-steps/s "
              f"(least {min(t[0] for t in ts):.2f} s)")
    for i, what in ((0, "wall"), (1, "CPU")):
        pairs = zip(seen["this tree"], seen[args.commit], strict=True)
        ratio = statistics.median(a[i] / b[i] for a, b in pairs)
        print(f"this tree / {args.commit}, {what} time: median of the rounds' ratios "
              f"{ratio:.3f}")
    print("same bits for every member: "
          + ("yes" if same_bits(results["this tree"], results[args.commit]) else "NO"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
