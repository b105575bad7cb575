"""The optimised LLVM IR of the rigid body's kernels, this tree against an earlier commit.

    python benchmarks/kernel_ir_diff.py [BEFORE_COMMIT] [DTYPE] [lyapunov]

Defaults: 61a5e66 (before the state-generic kernel core), float64, without the exponents.
Each tree compiles the kernels of a small rigid-body run in a fresh process with Taichi's
``print_kernel_llvm_ir_optimized`` on (no offline cache); the script then compares the dumped
modules kernel by kernel after normalising value and block names (numbering only) and prints,
per kernel, the instructions only one side has. Identical instruction streams run at the same
speed whatever the benchmark noise (``benchmarks/kernel_core_bench.py`` measures the speed
itself; on this shared 2-core machine its rounds scatter by +-30%).
"""

from __future__ import annotations

import collections
import re
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RUN = """
import sys
root, dtype, lyapunov = sys.argv[1], sys.argv[2], sys.argv[3] == "1"
if root:
    sys.path.insert(0, root + "/src")
import delaymap
if root:
    delaymap.__path__.append(root)
import taichi as ti
_init = ti.init
def init(*a, **k):
    k.update(print_kernel_llvm_ir_optimized=True, offline_cache=False)
    return _init(*a, **k)
ti.init = init
import pandas as pd
from delaymap import integrate_ensemble
rb = pd.DataFrame(dict(tau=[0.0, 0.5, 1.0, 1.5] * 4, alpha=0.1, m=1.5, I1=2.0, I2=1.2,
                       I3=0.7, eps=0.05, psi=0.3))
integrate_ensemble(rb, T=2.0, h=0.01, dtype=dtype, lyapunov=lyapunov)
"""
NAMES = re.compile(r"%[\w.-]+|^[\w.-]+:|\b(after_if|true_block|false_block|for_loop\w*|"
                   r"after_for|loop\w*|block|entry|exit|crit_edge)[\w.-]*|[\w.]*-phi\d+")


def dump(tree: str, out: Path, dtype: str, lyapunov: bool) -> list[Path]:
    """The .ll files of one tree's kernels ("" for this tree), in compile order."""
    out.mkdir(parents=True)
    subprocess.run([sys.executable, "-c", RUN, tree, dtype, "1" if lyapunov else "0"],
                   check=True, cwd=out, capture_output=True)
    return sorted(out.glob("*.ll"))


def instructions(path: Path) -> collections.Counter:
    """The module's instructions with names and numbering removed, counted."""
    lines = (NAMES.sub("", line).strip() for line in path.read_text().splitlines())
    return collections.Counter(x for x in lines if x and not x.startswith(";"))


def main(argv: list[str]) -> int:
    before = argv[1] if len(argv) > 1 else "61a5e66"
    dtype = argv[2] if len(argv) > 2 else "float64"
    lyapunov = len(argv) > 3 and argv[3] == "lyapunov"
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        archive = subprocess.run(["git", "archive", before], check=True, capture_output=True,
                                 cwd=ROOT).stdout
        (tmp / "tree").mkdir()
        subprocess.run(["tar", "-x", "-C", tmp / "tree"], input=archive, check=True)
        old = dump(str(tmp / "tree"), tmp / "before", dtype, lyapunov)
        new = dump("", tmp / "after", dtype, lyapunov)
        print(f"{len(old)} kernels before ({before}), {len(new)} after; {dtype}"
              f"{', with the exponents' if lyapunov else ''}")
        for a, b in zip(old, new, strict=False):
            ca, cb = instructions(a), instructions(b)
            only_old = sum((ca - cb).values())
            only_new = sum((cb - ca).values())
            print(f"{a.name}: {sum(ca.values())} instructions before, {sum(cb.values())} "
                  f"after; only before {only_old}, only after {only_new}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
