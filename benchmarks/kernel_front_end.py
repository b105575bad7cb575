"""Taichi's front end for the lane kernels (Python AST to Taichi IR, paid in every process, offline
cache or not), an earlier commit against this tree.

    python benchmarks/kernel_front_end.py COMMIT [RUNS]      (default 3)

For each tree and each lane kernel variant (float64 / float32, with and without exponents), a
fresh process integrates 64 standard members over T = 0.5 in the lane layout and times Taichi's
``Kernel.materialize`` calls (the front end: the AST transform of every kernel the call
compiles, the lane kernel and its small helpers) and the whole first call (front end, LLVM
compilation or the offline cache's load, the run). Prints the medians of RUNS processes.
"""

from __future__ import annotations

import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from tree_import import PREAMBLE, export, share_numba_cache

RUN = PREAMBLE + """
import json, time
dtype, lyapunov = sys.argv[2], sys.argv[3] == "1"
from taichi.lang import kernel_impl
from delaymap import backend
from delaymap.bench import standard_members
from delaymap.integrate import integrate_ensemble
mem = standard_members(64)
backend.ensure_backend("cpu")
materialize, spent = kernel_impl.Kernel.materialize, [0.0]
def timed(self, *args, **kwargs):
    t0 = time.perf_counter()
    try:
        return materialize(self, *args, **kwargs)
    finally:
        spent[0] += time.perf_counter() - t0
kernel_impl.Kernel.materialize = timed
t0 = time.perf_counter()
integrate_ensemble(mem, T=0.5, h=0.01, dtype=dtype, lyapunov=lyapunov, layout="lanes")
print(json.dumps(dict(front_end=spent[0], first_call=time.perf_counter() - t0)))
"""
VARIANTS = (("float64", False), ("float64", True), ("float32", False))


def measure(tree: str, dtype: str, lyapunov: bool) -> dict[str, float]:
    """One fresh process's front-end and first-call seconds (``tree`` "" for this tree)."""
    out = subprocess.run([sys.executable, "-c", RUN, tree, dtype, "1" if lyapunov else "0"],
                         capture_output=True, text=True, check=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def main(argv: list[str]) -> int:
    commit, runs = argv[0], int(argv[1]) if len(argv) > 1 else 3
    with tempfile.TemporaryDirectory() as tmp:
        old = export(commit, Path(tmp) / "old")
        share_numba_cache(old)
        for dtype, lyapunov in VARIANTS:
            name = f"{dtype}{' --lyapunov' if lyapunov else ''}"
            for label, tree in ((commit, str(old)), ("this tree", "")):
                seen = [measure(tree, dtype, lyapunov) for _ in range(runs)]
                fe = statistics.median(s["front_end"] for s in seen)
                first = statistics.median(s["first_call"] for s in seen)
                print(f"{name:18s} {label:10s}: front end {fe:.2f} s, first call {first:.2f} s "
                      f"(medians of {runs})", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
