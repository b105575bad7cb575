"""Issue 23, items 3 and 4: the lane kernel's figures against their targets, old and new trees
in one sitting, rounds alternating.

    python benchmarks/issue23_kernels.py [ROUNDS] [MEMBERS] [OLD32] [OLD]

Defaults: 3 rounds, 10,000 members, OLD32 = ec10dc2 (the float32 figure to recover), OLD =
211120d (before this work). Every run is ``delaymap bench`` (the standard rigid-body set,
T = 200, one warm-up call, then one timed :func:`delaymap.integrate_ensemble` call) in a fresh
process, with each tree's own ``bench`` (ec10dc2 has it in ``delaymap.cli_bench``), the older
trees exported with ``git archive`` and imported ahead of the installed package. Per round:
float32 at OLD32, OLD and this tree; float64 plain and with ``--lyapunov`` at OLD and this
tree. Printed: every run, the medians, and

- item 4: float32 of this tree / OLD32 (target >= 1);
- item 3: per round and tree, the --lyapunov member-steps per second over the plain float64
  ones of the same round (target >= 0.5), the median of the rounds;
- plain float64, this tree / OLD (information: its bits are unchanged, see bit_identity.py).

The figures are the bench's (wall time of the timed call); in brackets the member-steps per
CPU second of that call (user + system, all threads), which a busy machine moves less.

On the shared 2-core machine single runs scatter by tens of percent; only the medians of one
sitting are compared.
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
import json, os, sys
root = sys.argv[1]
if root:
    sys.path.insert(0, root + "/src")
import delaymap
if root:
    delaymap.__path__.append(root)  # delaymap.kernels lives at the tree's top level
import delaymap.integrate
if root and not os.path.exists(root + "/src/delaymap/bench.py"):
    from delaymap import cli_bench as mod  # ec10dc2 and before: no lyapunov keyword
    kw = {}
else:
    from delaymap import bench as mod
    kw = {"lyapunov": sys.argv[4] == "1"}
# The CPU seconds (all threads) of each integrate_ensemble call; the bench's timed call is the
# last one.
cpu = []
inner = delaymap.integrate.integrate_ensemble
def timed(*a, **k):
    t0 = os.times()
    r = inner(*a, **k)
    t1 = os.times()
    cpu.append(t1.user + t1.system - t0.user - t0.system)
    return r
delaymap.integrate.integrate_ensemble = timed  # ec10dc2's bench imports it when called
mod.integrate_ensemble = timed
out = mod.bench(members=int(sys.argv[2]), dtype=sys.argv[3], **kw)
out["cpu_seconds"] = cpu[-1]
print(json.dumps(out))
"""


def run(tree: str, members: int, dtype: str, lyapunov: bool) -> tuple[float, float]:
    """Member-steps per second of one bench run of ``tree`` ("" for this tree), and per CPU
    second of its timed call."""
    out = subprocess.run([sys.executable, "-c", RUN, tree, str(members), dtype,
                          "1" if lyapunov else "0"], check=True, capture_output=True, text=True,
                         cwd=ROOT).stdout
    d = json.loads(out.strip().splitlines()[-1])
    return float(d["member_steps_per_s"]), d["member_steps"] / max(d["cpu_seconds"], 1e-9)


def export(commit: str, into: Path) -> str:
    into.mkdir()
    archive = subprocess.run(["git", "archive", commit], check=True, capture_output=True,
                             cwd=ROOT).stdout
    subprocess.run(["tar", "-x", "-C", into], input=archive, check=True)
    return str(into)


def main(argv: list[str]) -> int:
    rounds = int(argv[1]) if len(argv) > 1 else 3
    members = int(argv[2]) if len(argv) > 2 else 10_000
    old32 = argv[3] if len(argv) > 3 else "ec10dc2"
    old = argv[4] if len(argv) > 4 else "211120d"
    with tempfile.TemporaryDirectory() as tmp:
        trees = {old32: export(old32, Path(tmp) / "old32"), old: export(old, Path(tmp) / "old"),
                 "new": ""}
        runs = [(old32, "float32", False), (old, "float32", False), ("new", "float32", False),
                (old, "float64", False), ("new", "float64", False),
                (old, "float64", True), ("new", "float64", True)]
        fig: dict[tuple, list[float]] = {}
        cpu: dict[tuple, list[float]] = {}
        for r in range(rounds):
            for name, dtype, lyap in runs:
                rate, per_cpu = run(trees[name], members, dtype, lyap)
                fig.setdefault((name, dtype, lyap), []).append(rate)
                cpu.setdefault((name, dtype, lyap), []).append(per_cpu)
                print(f"round {r + 1} {name:8s} {dtype}{' --lyapunov' if lyap else '':11s} "
                      f"{rate:.3e} member-steps/s ({per_cpu:.3e} per CPU second)", flush=True)
    med = {k: statistics.median(v) for k, v in fig.items()}
    print(f"\nmedians of {rounds} rounds, {members} members (member-steps/s; per CPU second "
          "of the timed call, all threads, in brackets):")
    for (name, dtype, lyap), v in med.items():
        print(f"  {name:8s} {dtype}{' --lyapunov' if lyap else '':11s} {v:.3e} "
              f"({statistics.median(cpu[(name, dtype, lyap)]):.3e})")
    f32 = med[("new", "float32", False)] / med[(old32, "float32", False)]
    print(f"item 4: float32 new / {old32} = {f32:.3f} (target >= 1: "
          f"{'met' if f32 >= 1 else 'missed'}); new / {old} = "
          f"{med[('new', 'float32', False)] / med[(old, 'float32', False)]:.3f}")
    c32 = (statistics.median(cpu[("new", "float32", False)])
           / statistics.median(cpu[(old32, "float32", False)]))
    print(f"        per CPU second: new / {old32} = {c32:.3f}")
    for name in (old, "new"):
        for what, table in (("", fig), (" per CPU second", cpu)):
            ratios = [a / b for a, b in zip(table[(name, "float64", True)],
                                            table[(name, "float64", False)], strict=True)]
            m = statistics.median(ratios)
            print(f"item 3: {name:8s} --lyapunov / plain{what} per round "
                  f"{' '.join(f'{x:.3f}' for x in ratios)}, median {m:.3f} (target >= 0.5: "
                  f"{'met' if m >= 0.5 else 'missed'})")
    print(f"plain float64 new / {old} = "
          f"{med[('new', 'float64', False)] / med[(old, 'float64', False)]:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
