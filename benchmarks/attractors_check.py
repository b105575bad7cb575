"""A survey's coexisting attractors against an independent integrator, on its multistable points.

    python benchmarks/attractors_check.py [DIR] [POINTS] [SEED]

From a finished survey store DIR (default results/default) with sphere-drawn histories, POINTS
(default 12) grid points that tables/attractors.csv calls multistable (two or more attractor
families) are drawn with numpy's default_rng(SEED) (default 0). At each, one member per family
(the first in member order) is integrated again by :func:`delaymap.independent.long_run` (its
own numba RK4 and right-hand side, no kernel) to T = 3000 at h = 0.005 (the survey: at most
T_max, h = 0.01) and named by :func:`delaymap.independent.reference_fate` (rules written apart
from the classifier); a member that disagrees is run once more to 3 T (a slow decay, lambda1
~ -0.006, still passes the reference's section-return test at T = 3000 and reads "cycle"). A
member agrees when the reference fate's family up to the body's half-turns
(:func:`delaymap.attractor.fate_family`) is the survey's; a point whose members reach two or
more families is confirmed when every one of them agrees (then those families
do coexist); a point multistable only through the attractor a continuation sweep followed
there is counted apart (a history seeded from an orbit is not rerun by this route). Rests on
an axis other than +e1 are also set against that axis's exact linear theory
(:func:`delaymap.theory.axis_theory`: a rest can only be on a stable rotation). Prints every
member and the counts.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from delaymap.attractor import fate_family
from delaymap.basins import attractor_family
from delaymap.independent import long_run, reference_fate
from delaymap.store import load_survey, survey_spec
from delaymap.theory import axis_theory

T_CHECK, H_CHECK = 3000.0, 0.005


def main(argv: list[str]) -> int:
    root = Path(argv[0]) if argv else Path("results/default")
    n_points = int(argv[1]) if len(argv) > 1 else 12
    seed = int(argv[2]) if len(argv) > 2 else 0
    spec = survey_spec(root)
    att = pd.read_csv(root / "tables" / "attractors.csv")
    multi = att[att["n_attractors"] >= 2]
    picks = multi.iloc[np.sort(np.random.default_rng(seed).choice(
        len(multi), size=min(n_points, len(multi)), replace=False))]
    frame = load_survey(root, columns=["tau", "alpha", "m", "I1", "I2", "I3", "eps", "psi",
                                       "fate", "fate_converged"])
    keys = ["tau", "alpha", "m", "I1", "I2", "I3"]
    t0 = time.time()
    members = agree = points_ok = points_members = rests = rests_ok = reruns = 0
    for _, p in picks.iterrows():
        at = frame.merge(p[keys].to_frame().T.astype(float), on=keys)
        at = at.assign(family=[attractor_family(f, c) for f, c in
                               zip(at["fate"], at["fate_converged"], strict=True)])
        ok_point = True
        settled = at[at["family"] != "unsettled"]
        by_members = settled["family"].nunique() >= 2  # else the continuation adds one
        points_members += by_members
        for family, g in settled.groupby("family", sort=True):
            r = g.iloc[0]
            run = long_run(tau=r["tau"], alpha=r["alpha"], m=r["m"],
                           inertia=(r["I1"], r["I2"], r["I3"]), eps=r["eps"], psi=r["psi"],
                           T=T_CHECK, h=H_CHECK)
            ref = reference_fate(run, r["m"])
            good = fate_family(ref["name"]) == family
            longer = ""
            if not good:  # a slow decay or a long transient: three times longer once
                run = long_run(tau=r["tau"], alpha=r["alpha"], m=r["m"],
                               inertia=(r["I1"], r["I2"], r["I3"]), eps=r["eps"],
                               psi=r["psi"], T=3 * T_CHECK, h=H_CHECK)
                first, ref = ref["name"], reference_fate(run, r["m"])
                good = fate_family(ref["name"]) == family
                longer = f" (at T = {T_CHECK:g}: {first!r}; rerun to {3 * T_CHECK:g})"
                reruns += 1
            members += 1
            agree += good
            ok_point &= good
            note = ""
            if family.startswith("equilibrium e") and r["fate"] != "equilibrium +e1" \
                    and r["fate"] not in ("decayed", "decaying"):
                th = axis_theory(np.array([r["tau"]]), np.array([r["alpha"]]),
                                 np.array([r["m"]]), np.array([r["I1"]]), np.array([r["I2"]]),
                                 np.array([r["I3"]]), np.array([int(r["fate"][-1])]))
                stable = bool(th["predicted_stable"].iloc[0])
                rests += 1
                rests_ok += stable
                note = f"  axis theory: {'stable' if stable else 'UNSTABLE'}"
            print(f"tau = {r['tau']:.4g}, alpha = {r['alpha']:.3g}, m = {r['m']:.3g}, "
                  f"eps = {r['eps']:.3f}, psi = {r['psi']:.3f}: survey {r['fate']!r}, "
                  f"reference {ref['name']!r}{longer} -> {'agree' if good else 'DISAGREE'}"
                  f"{note}")
        points_ok += ok_point and by_members
    print(f"{spec.sphere_histories} sphere-drawn histories per point; {len(picks)} of "
          f"{len(multi)} multistable points checked; members agreeing: {agree} of {members}; "
          f"points whose members reach two or more families: {points_members} (confirmed: "
          f"{points_ok}), the rest multistable through a continuation sweep's attractor (not "
          f"rerun here); rests on other axes stable by "
          f"theory: {rests_ok} of {rests}; {reruns} members rerun to {3 * T_CHECK:g} after a "
          f"first disagreement; {time.time() - t0:.0f} s (T = {T_CHECK:g}, h = {H_CHECK:g})")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
