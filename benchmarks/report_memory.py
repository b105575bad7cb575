"""Peak memory and wall time of `delaymap report` on synthetic stores, against the targets.

Writes synthetic stores (``delaymap.synthetic``: the report's columns, labels from a simple
rule, no integration) of 1e6 and 1e7 members and one on the overnight preset's grid
(401 x 50 x 50, chunks of 8192), reports each in a fresh child process and prints its peak
resident memory (the child's own VmHWM, Linux) and wall time; then the growth per member from 1e6 to
1e7 against the target (< 30 B per member) and the 1e7 peak against 1 GB.

    python benchmarks/report_memory.py [--no-overnight] [--members N ...]

Writes only into a temporary directory (about 250 MB for 1e7 members).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from delaymap.spec import load_spec
from delaymap.synthetic import synthetic_spec, write_synthetic_store

TARGET_PEAK_MB = 1000.0
TARGET_GROWTH_B = 30.0


# The child reports its own high-water mark: VmHWM belongs to the process image after exec.
# (ru_maxrss from wait4 is not usable here: Linux carries the forking parent's peak into the
# child's, so every child would read at least this process's size after writing a store.)
_CHILD = ("import sys; from delaymap.cli import main; rc = main(['report', sys.argv[1]]); "
          "hwm = open('/proc/self/status').read().split('VmHWM:')[1].split()[0]; "
          "print('VmHWM', hwm, file=sys.stderr); sys.exit(rc)")


def report_peak(store: Path) -> tuple[float, float]:
    """(peak resident MB, wall s) of ``delaymap report store`` in a child process."""
    t0 = time.perf_counter()
    res = subprocess.run([sys.executable, "-c", _CHILD, str(store)], capture_output=True,
                         text=True, check=False)
    wall = time.perf_counter() - t0
    if res.returncode != 0:
        raise SystemExit(f"report of {store} failed: {res.stderr}")
    kib = int(res.stderr.rsplit("VmHWM", 1)[1].split()[0])
    return kib / 1024.0, wall


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--members", type=float, nargs="+", default=[1e6, 1e7])
    p.add_argument("--no-overnight", action="store_true")
    args = p.parse_args(argv)
    cases = [(f"--members {n:.0e}".replace("e+0", "e"), synthetic_spec(int(n)))
             for n in args.members]
    if not args.no_overnight:
        cases.append(("the overnight preset's grid", load_spec(preset="overnight")))
    results = []
    print(f"{'store':<30} {'members':>11} {'chunks':>7} {'wall':>8} {'peak':>9}")
    with tempfile.TemporaryDirectory() as tmp:
        for name, spec in cases:
            out = Path(tmp) / f"store{len(results)}"
            write_synthetic_store(spec, out)
            n_chunks = len(list((out / "members").iterdir()))
            peak, wall = report_peak(out)
            results.append((name, spec.n_members, peak))
            print(f"{name:<30} {spec.n_members:>11,} {n_chunks:>7} {wall:>7.1f}s "
                  f"{peak:>7.0f} MB", flush=True)
    sized = sorted((n, peak) for name, n, peak in results if name.startswith("--members"))
    if len(sized) >= 2:
        (n0, p0), (n1, p1) = sized[0], sized[-1]
        growth = (p1 - p0) * 2**20 / (n1 - n0)
        print(f"growth from {n0:,} to {n1:,} members: {growth:.1f} B per member "
              f"(target < {TARGET_GROWTH_B:g}): {'met' if growth < TARGET_GROWTH_B else 'MISSED'}")
        print(f"peak at {n1:,} members: {p1:.0f} MB (target <= {TARGET_PEAK_MB:g} MB): "
              f"{'met' if p1 <= TARGET_PEAK_MB else 'MISSED'}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
