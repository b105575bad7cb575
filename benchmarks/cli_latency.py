"""How long the command line takes to answer: ``delaymap --help``, ``delaymap simulate`` of one
member (short, default, with exponents; mostly Taichi's start and kernel front end) and the
README's ``delaymap continue`` example (121 delays, both ways, no figure), median of a few runs
each, in fresh processes, against issue 23's targets (0.3 s, 1.5 s; ``continue`` has none).

    python benchmarks/cli_latency.py [RUNS] [--against COMMIT]      (default 5 runs)

With ``--against COMMIT`` each command runs alternately from COMMIT's tree (exported with ``git
archive``, see ``tree_import.py``, numba's disk cache shared, its own kernels) and from this
tree, RUNS times each, and the line gives both medians and their ratio (this tree over
COMMIT's).
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ONE = ["simulate", "--alpha", "0.3", "--m", "1.5", "--tau", "1"]
CONTINUE = ["continue", "--alpha", "0.25", "--m", "2", "--tau-from", "0.56", "--tau-to", "1.76",
            "--num", "121", "--direction", "both", "--no-figure", "--out"]
# (name, arguments, target [s] or None)
COMMANDS = (
    ("delaymap --help", ["--help"], 0.3),
    ("delaymap simulate (T = 20, one member)", [*ONE, "--T", "20"], 1.5),
    ("delaymap simulate (default T = 200)", ONE, 1.5),
    ("delaymap simulate --lyapunov", [*ONE, "--lyapunov"], 1.5),
    ("delaymap continue (README example)", CONTINUE, None),
)


def run_once(args: list[str], tree: str, out: Path) -> float:
    """Wall time [s] of one ``python -m delaymap ARGS`` in a fresh process, delaymap imported
    from ``tree``/src (this tree's installed package when ``tree`` is empty)."""
    env = dict(os.environ)
    if tree:
        env["PYTHONPATH"] = f"{tree}/src" + os.pathsep + env.get("PYTHONPATH", "")
    args = [*args, str(out)] if args and args[-1] == "--out" else args
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "delaymap", *args], check=True, env=env,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def verdict(median: float, target: float | None) -> str:
    if target is None:
        return "no target"
    return f"target {target:g} s: {'met' if median <= target else 'MISSED'}"


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("runs", nargs="?", type=int, default=5)
    p.add_argument("--against", metavar="COMMIT", help="alternate with COMMIT's tree")
    args = p.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        trees = [""]
        if args.against:
            from tree_import import export, share_numba_cache

            old = export(args.against, Path(tmp) / "tree")
            share_numba_cache(old)
            # Its kernels inside its package, so that `python -m delaymap` from its src finds
            # them before the installed package's mapping of delaymap.kernels to ours.
            shutil.copytree(old / "kernels", old / "src" / "delaymap" / "kernels")
            trees = [str(old), ""]
        for name, cmd, target in COMMANDS:
            times: dict[str, list[float]] = {t: [] for t in trees}
            for k in range(args.runs):
                for tree in trees:
                    times[tree].append(run_once(cmd, tree, Path(tmp) / f"out{k}"))
            med = {t: statistics.median(v) for t, v in times.items()}
            here = times[""]
            line = (f"{name}: median {med['']:.2f} s (min {min(here):.2f}, max {max(here):.2f}, "
                    f"{args.runs} runs; {verdict(med[''], target)})")
            if args.against:
                line += (f"; {args.against}: median {med[trees[0]]:.2f} s, this tree / it = "
                         f"{med[''] / med[trees[0]]:.2f}")
            print(line, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
