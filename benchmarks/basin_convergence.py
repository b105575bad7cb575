"""Basin fractions against the number of sphere-drawn histories, and an independent check of
the attractors they name.

    python benchmarks/basin_convergence.py [N_MAX] [N_CHECK]      (defaults 512, 6)

One row (alpha = 0.25, m = 2, inertia 0.8, 0.5, 0.4) at tau = 1.2 (one attractor), 1.65 and
1.72 (two coexist: the continuation's hysteresis, ``delaymap continue``). Runs
:func:`delaymap.basins.basin_fractions` once with N_MAX histories per delay and prints, for
N = 16, 32, ..., N_MAX (the first N draws: the draws of a smaller N), each family's fraction
with its standard error. Then the independent route: for the first N_CHECK histories of each
family at each delay, :func:`delaymap.independent.long_run` (its own numba RK4, own right-hand
side) integrates the same history to 3000 at h = 0.005, and
:func:`delaymap.independent.reference_fate` (rules written apart from the classifier) names
its fate; the script prints how many land in the same family.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from delaymap.attractor import fate_family
from delaymap.basins import UNSETTLED, basin_fractions
from delaymap.independent import long_run, reference_fate

ROW = {"alpha": 0.25, "m": 2.0, "inertia": (0.8, 0.5, 0.4)}
TAUS = (1.2, 1.65, 1.72)


def main(argv: list[str]) -> int:
    n_max = int(argv[0]) if argv else 512
    n_check = int(argv[1]) if len(argv) > 1 else 6
    t0 = time.perf_counter()
    res = basin_fractions(tau=TAUS, histories=n_max, seed=0, **ROW)
    print(f"basin_fractions: {len(TAUS)} delays x {n_max} histories in "
          f"{time.perf_counter() - t0:.1f} s")
    members = res.members
    sizes = [n for n in (16, 32, 64, 128, 256, 512, 1024, 2048) if n <= n_max]
    for tau in TAUS:
        g = members[members["tau"] == tau]
        families = g["family"].value_counts().index.tolist()
        print(f"\ntau = {tau:g}")
        print(f"{'N':>6} " + " ".join(f"{f[:34]:>40}" for f in families))
        for n in sizes:
            sub = g[g["history"] < n]["family"]
            cells = []
            for f in families:
                p = float((sub == f).mean())
                cells.append(f"{p:.3f} +- {np.sqrt(p * (1 - p) / n):.3f}")
            print(f"{n:>6} " + " ".join(f"{c:>40}" for c in cells))
    agree = total = 0
    t0 = time.perf_counter()
    for tau in TAUS:
        g = members[(members["tau"] == tau) & (members["family"] != UNSETTLED)]
        for family, sub in g.groupby("family"):
            for r in sub.head(n_check).itertuples():
                run = long_run(tau=tau, alpha=ROW["alpha"], m=ROW["m"],
                               inertia=ROW["inertia"], eps=r.eps, psi=r.psi, T=3000.0,
                               h=0.005, stride=2)
                ref = fate_family(reference_fate(run, ROW["m"])["name"])
                ok = ref == family
                agree += ok
                total += 1
                if not ok:
                    print(f"tau = {tau:g}, history {r.history}: survey {family!r}, "
                          f"independent {ref!r}")
    print(f"\nindependent route (T = 3000, h = 0.005): {agree} of {total} histories in the "
          f"same family ({time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
