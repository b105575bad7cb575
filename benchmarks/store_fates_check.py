"""A finished rigid-body survey's final fates against an independent integrator, family by family.

    python benchmarks/store_fates_check.py [DIR] [PER_FAMILY] [SEED] [uniform | period]

From the survey store DIR (default results/default), PER_FAMILY (default 6) members of every
attractor family the survey calls final (:func:`delaymap.basins.attractor_family`; "unsettled"
members are left out) are drawn with numpy's default_rng(SEED) (default 0). Each is integrated
again by :func:`delaymap.independent.long_run` (its own numba RK4, Hermite history and tangent
code, no kernel) to T = 3000 at h = 0.005 (the overnight preset: T_max = 6400 at h = 0.01) and
named by :func:`delaymap.independent.reference_fate` on the last 40% of that run (rules written
apart from the classifier); a member that disagrees is run once more to 3 T, and then to 3 T at
h / 2: where the reference's own family changes with its step the member is counted
"step-sensitive" (the attractor that initial history reaches depends on the step, so no run
at one step settles its fate). A member agrees
when the reference's family up to the body's half-turns (:func:`delaymap.attractor.fate_family`)
is the survey's; for members periodic in both the periods are compared too (within 1%), and
where the survey has exponents lambda1 (within 10% of the reference's, or both below 2e-3 in
size). Prints every member and the counts per family. With ``uniform``, PER_FAMILY members
are drawn from all final members alike instead (so that the counts estimate the share of
members named right, not the share of families); with ``period``, only the period-k families
are drawn from (PER_FAMILY of each; a large PER_FAMILY takes them all).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from delaymap.attractor import fate_family
from delaymap.basins import attractor_family
from delaymap.independent import long_run, reference_fate
from delaymap.store import load_survey

T_CHECK, H_CHECK = 3000.0, 0.005
# Samples every 2 steps: the reference's symmetry test measures the half-turn's image against
# the sampled polyline, which at its default stride (10) misses by more than its 1e-3 |M| on
# small fast cycles (a symmetric cycle at tau = 0.41, alpha = 0.9, m = 2.05 read "asymmetric").
SAMPLE_STRIDE = 2
COLUMNS = ["tau", "alpha", "m", "I1", "I2", "I3", "eps", "psi", "fate", "fate_converged",
           "period"]


def judged(r, T: float, h: float = H_CHECK) -> dict:
    """The reference's fate of the member ``r`` (a row of the store) run to ``T`` at step h."""
    run = long_run(tau=r["tau"], alpha=r["alpha"], m=r["m"], inertia=(r["I1"], r["I2"], r["I3"]),
                   eps=r["eps"], psi=r["psi"], T=T, h=h, stride=SAMPLE_STRIDE * round(H_CHECK / h))
    return reference_fate(run, r["m"])


def main(argv: list[str]) -> int:
    root = Path(argv[0]) if argv else Path("results/default")
    per_family = int(argv[1]) if len(argv) > 1 else 6
    seed = int(argv[2]) if len(argv) > 2 else 0
    frame = load_survey(root)
    has_exponents = "lyapunov1" in frame
    frame = frame[COLUMNS + (["lyapunov1"] if has_exponents else [])]
    frame = frame.assign(family=[attractor_family(f, c) for f, c in
                                 zip(frame["fate"], frame["fate_converged"], strict=True)])
    final = frame[frame["family"] != "unsettled"]
    rng = np.random.default_rng(seed)
    mode = argv[3] if len(argv) > 3 else "families"
    if mode == "period":  # the period-k families only
        final = final[final["family"].str.startswith("period-")]
    if mode == "uniform":  # one draw over the members, then by family
        final = final.iloc[np.sort(rng.choice(len(final), size=min(per_family, len(final)),
                                              replace=False))]
        per_family = len(final)
    t0 = time.time()
    counts: dict[str, list[int]] = {}
    periods = [0, 0]
    exponents = [0, 0]
    for family, g in final.groupby("family", sort=True):
        picks = g.iloc[np.sort(rng.choice(len(g), size=min(per_family, len(g)), replace=False))]
        for _, r in picks.iterrows():
            ref = judged(r, T_CHECK)
            good = fate_family(ref["name"]) == family
            longer = ""
            if not good:  # a slow decay or a long transient: three times longer once
                first, ref = ref["name"], judged(r, 3 * T_CHECK)
                good = fate_family(ref["name"]) == family
                longer = f" (at T = {T_CHECK:g}: {first!r}; rerun to {3 * T_CHECK:g})"
            sensitive = False
            if not good:  # does the reference's own answer hold at half its step?
                finer = judged(r, 3 * T_CHECK, H_CHECK / 2)
                sensitive = fate_family(finer["name"]) != fate_family(ref["name"])
                longer += (f" (at h = {H_CHECK / 2:g}: {finer['name']!r}"
                           f"{': step-sensitive' if sensitive else ''})")
            agree = counts.setdefault(family, [0, 0, 0])
            agree[0] += good
            agree[1] += 1
            agree[2] += sensitive
            notes = []
            if np.isfinite(r["period"]) and np.isfinite(ref["period"]):
                ok = abs(r["period"] / ref["period"] - 1.0) <= 0.01
                periods[0] += ok
                periods[1] += 1
                notes.append(f"period {r['period']:.5g} / {ref['period']:.5g}"
                             f"{'' if ok else ' (OFF)'}")
            if has_exponents and np.isfinite(r["lyapunov1"]) and np.isfinite(ref["lam"][0]):
                a, b = float(r["lyapunov1"]), float(ref["lam"][0])
                ok = abs(a - b) <= 0.1 * abs(b) or max(abs(a), abs(b)) < 2e-3
                exponents[0] += ok
                exponents[1] += 1
                notes.append(f"lambda1 {a:.3g} / {b:.3g}{'' if ok else ' (OFF)'}")
            print(f"tau = {r['tau']:.4g}, alpha = {r['alpha']:.3g}, m = {r['m']:.3g}, "
                  f"eps = {r['eps']:.3f}, psi = {r['psi']:.3f}: survey {r['fate']!r}, "
                  f"reference {ref['name']!r}{longer} -> {'agree' if good else 'DISAGREE'}"
                  f"{'; ' if notes else ''}{'; '.join(notes)}", flush=True)
    agree = sum(a for a, _, _ in counts.values())
    total = sum(n for _, n, _ in counts.values())
    sensitive = sum(s for _, _, s in counts.values())
    print(f"{len(final)} of {len(frame)} members final in {len(counts)} families; "
          f"members agreeing: {agree} of {total}; of the {total - agree} others "
          f"{sensitive} step-sensitive (the reference's family changes at h = "
          f"{H_CHECK / 2:g}: the attractor the history reaches depends on the step) ("
          + ", ".join(f"{f}: {a}/{n}" for f, (a, n, _) in counts.items())
          + f"); periods within 1%: {periods[0]} of {periods[1]}; lambda1 within 10% (or both "
          f"below 2e-3): {exponents[0]} of {exponents[1]}; {time.time() - t0:.0f} s "
          f"(T = {T_CHECK:g}, h = {H_CHECK:g})")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
