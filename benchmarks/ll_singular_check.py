"""Time to singularity of the Landau-Lifshitz preset, at the survey's step and at a quarter of it.

    python benchmarks/ll_singular_check.py [FACTOR]

Integrates every member of ``delaymap survey --preset landau-lifshitz`` to T (no fate
horizon) at h and at h / FACTOR (default 4) and prints: the status table of the two runs
(members that end singular at the smaller step and not at h would be singularities the
survey's step passed by), and over every member singular in both runs the worst and median
relative difference of the time its solution ends (t_singular), with the member that gives the
worst; then, on a seeded sample of singular members, the difference from scipy's DOP853
(method of steps, an event at cos theta = 1e-6: an independent route). The kernels check
cos theta at every RK stage and locate the crossing inside the step.
"""

from __future__ import annotations

import sys
import time

import numpy as np
import pandas as pd

from delaymap import integrate_ensemble
from delaymap.method_of_steps import solve_model
from delaymap.models import MODELS
from delaymap.spec import load_spec

SAMPLE, SEED = 20, 2026


def main(argv: list[str]) -> int:
    factor = float(argv[1]) if len(argv) > 1 else 4.0
    spec = load_spec(preset="landau-lifshitz")
    table = spec.members().drop(columns="member_id")
    runs = {}
    for name, h in (("h", spec.h), ("h/fine", spec.h / factor)):
        t0 = time.perf_counter()
        runs[name] = integrate_ensemble(table, T=spec.T, h=h, model="landau_lifshitz",
                                        n_windows=2)
        print(f"{name}: h = {h:g}, {len(table)} members in {time.perf_counter() - t0:.1f} s")
    coarse, fine = runs["h"], runs["h/fine"]
    print(pd.crosstab(pd.Series(coarse.status_name, name=f"at h = {spec.h:g}"),
                      pd.Series(fine.status_name, name=f"at h / {factor:g}")))
    both = (coarse.status_name == "singular") & (fine.status_name == "singular")
    rel = np.abs(coarse.t_stop[both] - fine.t_stop[both]) / fine.t_stop[both]
    worst = int(np.flatnonzero(both)[np.argmax(rel)])
    print(f"t_singular over {int(both.sum())} members singular in both runs: relative "
          f"difference worst {rel.max():.2e} (member {worst}: {coarse.t_stop[worst]:.6f} vs "
          f"{fine.t_stop[worst]:.6f}), median {np.median(rel):.2e}; target 1e-3: "
          f"{'met' if rel.max() <= 1e-3 else 'missed'}")
    missed = (fine.status_name == "singular") & (coarse.status_name != "singular")
    print(f"singular at h / {factor:g} but not at h: {int(missed.sum())} members")
    # Independent route on a seeded sample: scipy's DOP853 by the method of steps, stopped by
    # an event at cos theta = 1e-6.
    model = MODELS["landau_lifshitz"]
    rng = np.random.default_rng(SEED)
    pick = rng.choice(np.flatnonzero(coarse.status_name == "singular"), SAMPLE, replace=False)
    params = model.kernel_params(table)
    y0 = model.geometry.initial_state(table["m"].to_numpy(), table["eps"].to_numpy(),
                                      table["psi"].to_numpy())
    err = []
    for i in pick:
        _, _, t_end = solve_model(model, params[i], y0[i], float(table["tau"].iloc[i]),
                                  spec.T, return_stop=True, singular_at=1e-6)
        err.append(abs(coarse.t_stop[i] - t_end) / t_end)
    print(f"against DOP853 on {SAMPLE} sampled singular members (seed {SEED}): relative "
          f"difference worst {max(err):.2e}, median {np.median(err):.2e}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
