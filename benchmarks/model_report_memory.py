"""Peak memory of the Landau-Lifshitz report on synthetic stores, this tree against a commit.

Writes synthetic Landau-Lifshitz stores (the report's chunk columns, labels and fates from a
simple rule, no integration: :func:`delaymap.synthetic.write_synthetic_store` with
:func:`ll_rows`) of each ``--members`` size, then runs ``delaymap report`` on a copy of each in
a fresh child process, once with this tree's code and once with ``--baseline``'s (a git
worktree of that commit, its ``src`` first on PYTHONPATH), and prints the child's peak resident
memory (VmHWM, Linux) and wall time, and the growth per member between the smallest and the
largest store for both.

    python benchmarks/model_report_memory.py [--baseline a35af8d] [--members 1e5 1e6]

Writes only into a temporary directory (about 60 MB for 1e6 members).
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

from delaymap.models.landau_lifshitz import theory
from delaymap.spec import spec_from_dict
from delaymap.synthetic import write_synthetic_store

ROOT = Path(__file__).resolve().parents[1]
_CHILD = ("import sys; from delaymap.cli import main; rc = main(['report', sys.argv[1]]); "
          "hwm = open('/proc/self/status').read().split('VmHWM:')[1].split()[0]; "
          "print('VmHWM', hwm, file=sys.stderr); sys.exit(rc)")


def ll_spec(n_members: int):
    """A Landau-Lifshitz spec of about ``n_members``: 161 delays x 16 lambda x 2 branches x
    eps x psi (the preset's rows; eps and psi carry the count)."""
    rest = max(1, round(n_members / (161 * 16 * 2)))
    n_psi = max(1, round(rest / 3))
    return spec_from_dict({
        "model": "landau_lifshitz",
        "grid": {"tau": {"start": 0.0, "stop": 8.0, "num": 161},
                 "lambda": {"start": 0.025, "stop": 0.4, "num": 16}, "B": 1.0,
                 "branch": [-1, 1]},
        "initial": {"eps": [0.05, 0.5, 1.0][:min(3, rest)],
                    "psi": {"start": 0.0, "stop": 3.0, "num": n_psi} if n_psi > 1 else 0.0},
        "integration": {"T": 200.0, "h": 0.01},
        "run": {"chunk_size": 65_536},
    })


def ll_rows(spec, ids: np.ndarray, rng: np.random.Generator) -> pd.DataFrame:
    """Report columns for the members ``ids``: label and fate from the exact stability."""
    frame = spec.members(ids)
    stable = theory.is_stable(frame["tau"], frame["gamma"], frame["lambda"], frame["B"],
                              frame["m"], frame["branch"])
    n = len(ids)
    frame["label"] = np.where(stable, "converging", "divergent")
    frame["fate"] = np.where(stable, "decayed", "singular")
    frame["growth_rate"] = np.where(stable, -1.0, 1.0) * rng.uniform(0.01, 0.1, n)
    frame["status"] = np.where(stable, "ok", "singular")
    frame["norm_drift"] = rng.uniform(0, 1e-12, n)
    frame["fate_converged"] = True
    frame["t_singular"] = np.where(stable, np.nan, rng.uniform(20, 200, n))
    frame["amplitude"] = rng.uniform(0, 1, n)
    return frame


def report_peak(store: Path, pythonpath: str) -> tuple[float, float]:
    """(peak resident MB, wall s) of ``delaymap report store`` in a child process."""
    env = {**os.environ, "PYTHONPATH": pythonpath, "MPLBACKEND": "Agg"}
    t0 = time.perf_counter()
    res = subprocess.run([sys.executable, "-c", _CHILD, str(store)], capture_output=True,
                         text=True, check=False, env=env)
    wall = time.perf_counter() - t0
    if res.returncode != 0:
        raise SystemExit(f"report of {store} failed: {res.stderr[-2000:]}")
    return int(res.stderr.rsplit("VmHWM", 1)[1].split()[0]) / 1024.0, wall


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--members", type=float, nargs="+", default=[1e5, 1e6])
    p.add_argument("--baseline", default="a35af8d")
    args = p.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        tree = Path(tmp) / "baseline"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(tree),
                        args.baseline], check=True, capture_output=True)
        try:
            codes = {args.baseline: str(tree / "src"), "this tree": str(ROOT / "src")}
            peaks: dict[str, list[tuple[int, float]]] = {c: [] for c in codes}
            print(f"{'code':<12} {'members':>10} {'wall':>8} {'peak':>9}")
            for size in args.members:
                spec = ll_spec(int(size))
                store = Path(tmp) / f"store-{spec.n_members}"
                write_synthetic_store(spec, store, rows=ll_rows)
                for code, path in codes.items():
                    copy = Path(tmp) / "copy"
                    shutil.rmtree(copy, ignore_errors=True)
                    shutil.copytree(store, copy)
                    peak, wall = report_peak(copy, path)
                    peaks[code].append((spec.n_members, peak))
                    print(f"{code:<12} {spec.n_members:>10,} {wall:>7.1f}s {peak:>7.0f} MB",
                          flush=True)
            for code, sized in peaks.items():
                if len(sized) >= 2:
                    (n0, p0), (n1, p1) = sized[0], sized[-1]
                    print(f"{code}: {(p1 - p0) * 2**20 / (n1 - n0):.0f} B per member "
                          f"(growth from {n0:,} to {n1:,} members)")
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force",
                            str(tree)], check=False, capture_output=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
