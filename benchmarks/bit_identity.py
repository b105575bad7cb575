"""Every kernel output of fixed ensembles, this tree against an earlier commit, bit for bit.

    python benchmarks/bit_identity.py [BEFORE_COMMIT]

Default: 61a5e66 (before the state-generic kernel core). In a fresh process per tree (the
earlier one exported with ``git archive`` and imported ahead of the installed package) it runs
a 61-member rigid-body ensemble (both layouts, float64 and float32, with and without the
Lyapunov exponents, continued to a longer horizon) and a 24-member Landau-Lifshitz ensemble
(both layouts, with and without exponents), keeps every array of every result, and prints the
arrays that differ (shape or any bit; NaN equal to NaN) and those only one tree has.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
RUN = """
import sys
root, out = sys.argv[1], sys.argv[2]
if root:
    sys.path.insert(0, root + "/src")
import delaymap
if root:
    delaymap.__path__.append(root)
import numpy as np
import pandas as pd
from delaymap import integrate_ensemble
from delaymap.integrate import continue_ensemble

arrays = {}
rng = np.random.default_rng(7)
n = 61
rb = pd.DataFrame(dict(tau=np.r_[0.0, rng.uniform(0.05, 3.0, n - 1)],
                       alpha=rng.uniform(0.02, 0.3, n), m=rng.uniform(0.5, 3.0, n), I1=2.0,
                       I2=1.2, I3=0.7, eps=rng.uniform(0.01, 0.4, n), psi=rng.uniform(0, 6, n)))
ll = pd.DataFrame(dict(tau=np.r_[0.0, rng.uniform(0.05, 2.0, 23)], gamma=1.0,
                       **{"lambda": rng.uniform(-0.4, 0.4, 24)}, B=rng.uniform(0.5, 2, 24),
                       branch=np.where(rng.uniform(size=24) < 0.5, -1.0, 1.0), m=1.5,
                       eps=0.05, psi=0.3))


def keep(tag, r):
    for k, v in vars(r).items():
        if isinstance(v, np.ndarray):
            arrays[f"{tag}/{k}"] = v
    if r.grid is not None:
        for k, v in vars(r.grid).items():
            if v is not None and hasattr(v, "__array__"):  # a RingRows too: read whole
                arrays[f"{tag}/grid/{k}"] = np.asarray(v)
    for i, tr in r.trajectories.items():
        arrays[f"{tag}/trajectory{i}"] = tr.to_numpy()


for layout in ("lanes", "scalar"):
    for dtype in ("float64", "float32"):
        r = integrate_ensemble(rb, T=40.0, h=0.02, dtype=dtype, layout=layout, record=(1, 5),
                               resumable=True)
        keep(f"rb/{layout}/{dtype}", r)
        keep(f"rb/{layout}/{dtype}/continued", continue_ensemble(r, np.arange(0, n, 3), T=80.0))
    r = integrate_ensemble(rb, T=40.0, h=0.02, layout=layout, lyapunov=True, resumable=True)
    keep(f"rb/{layout}/exponents", r)
    keep(f"rb/{layout}/exponents/continued", continue_ensemble(r, np.arange(0, n, 4), T=70.0))
    for lyap in (False, True):
        keep(f"ll/{layout}/{'exponents' if lyap else 'plain'}",
             integrate_ensemble(ll, T=30.0, h=0.01, model="landau_lifshitz", layout=layout,
                                lyapunov=lyap))
np.savez(out, **arrays)
"""


def capture(tree: str, out: Path) -> dict[str, np.ndarray]:
    """The arrays of one tree ("" for this one)."""
    subprocess.run([sys.executable, "-c", RUN, tree, str(out)], check=True, cwd=ROOT,
                   capture_output=True)
    with np.load(out) as data:
        return {k: data[k] for k in data.files}


def main(argv: list[str]) -> int:
    before = argv[1] if len(argv) > 1 else "61a5e66"
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        archive = subprocess.run(["git", "archive", before], check=True, capture_output=True,
                                 cwd=ROOT).stdout
        (tmp / "tree").mkdir()
        subprocess.run(["tar", "-x", "-C", tmp / "tree"], input=archive, check=True)
        old = capture(str(tmp / "tree"), tmp / "before.npz")
        new = capture("", tmp / "after.npz")
    differ = [k for k in old if k in new and not (
        old[k].shape == new[k].shape and np.array_equal(old[k], new[k], equal_nan=True))]
    for k in differ:
        print(f"differs: {k}")
    print(f"{len(old)} arrays before ({before}), {len(new)} after: {len(differ)} differ; "
          f"only before: {sorted(set(old) - set(new))}; only after: "
          f"{sorted(set(new) - set(old))}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
