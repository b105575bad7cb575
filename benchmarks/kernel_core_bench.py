"""Kernel throughput of this tree against an earlier commit, in one sitting, rounds alternating.

    python benchmarks/kernel_core_bench.py [BEFORE_COMMIT] [ROUNDS] [MEMBERS]

Defaults: 61a5e66 (the kernels before the state-generic core), 3 rounds, 10,000 members. Each
round runs ``delaymap.bench.bench`` (the standard rigid-body set, T = 200) in a fresh process
for each tree and each dtype (float64, float32), the two trees alternating, and prints the
member-steps per second of every run, the median per tree and the ratio after / before.
The before tree is exported with ``git archive`` into a temporary folder and imported ahead
of the installed package.
"""

from __future__ import annotations

import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RUN = """
import json, sys
root = sys.argv[1]
if root:
    sys.path.insert(0, root + "/src")
import delaymap
if root:
    delaymap.__path__.append(root)  # delaymap.kernels lives at the tree's top level
from delaymap.bench import bench
print(json.dumps(bench(members=int(sys.argv[2]), dtype=sys.argv[3])))
"""


def run(tree: str, members: int, dtype: str) -> float:
    """Member-steps per second of one bench run of ``tree`` ("" for this tree)."""
    out = subprocess.run([sys.executable, "-c", RUN, tree, str(members), dtype], check=True,
                         capture_output=True, text=True, cwd=ROOT).stdout
    return float(json.loads(out.strip().splitlines()[-1])["member_steps_per_s"])


def main(argv: list[str]) -> int:
    before = argv[1] if len(argv) > 1 else "61a5e66"
    rounds = int(argv[2]) if len(argv) > 2 else 3
    members = int(argv[3]) if len(argv) > 3 else 10_000
    with tempfile.TemporaryDirectory() as tmp:
        archive = subprocess.run(["git", "archive", before], check=True, capture_output=True,
                                 cwd=ROOT).stdout
        subprocess.run(["tar", "-x", "-C", tmp], input=archive, check=True)
        figures: dict[tuple[str, str], list[float]] = {}
        for r in range(rounds):
            for dtype in ("float64", "float32"):
                for name, tree in (("before", tmp), ("after", "")):
                    rate = run(tree, members, dtype)
                    figures.setdefault((name, dtype), []).append(rate)
                    print(f"round {r + 1} {dtype} {name:6s} {rate:.3e} member-steps/s",
                          flush=True)
    for dtype in ("float64", "float32"):
        b = statistics.median(figures[("before", dtype)])
        a = statistics.median(figures[("after", dtype)])
        print(f"{dtype}: before {b:.3e}, after {a:.3e} member-steps/s (medians of {rounds}); "
              f"after / before = {a / b:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
