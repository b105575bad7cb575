"""The secondary boundaries of a survey's report, rechecked by long independent runs.

For every row of ``DIR/tables/boundary.csv`` with a secondary boundary (the primary cycle about
+e1 giving way, between two final fates, to another attractor), both members of its bracket
(tau_secondary_lo and tau_secondary_hi, the survey's initial history) are integrated by
:func:`delaymap.independent.long_run` (its own RK4 and tangent code) to ten times the longer
of their survey horizons and judged by :func:`delaymap.independent.reference_fate` on the last
40%. A boundary is real when the member below is on the primary cycle (or its mirror image)
and the member above is not; the survey's fate names on both sides are compared too.

Run (numba, in the test extra; a few seconds per row):

    python benchmarks/secondary_check.py [DIR]      # DIR: default results/default
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pandas as pd

from delaymap.atomic import CSV_DIGITS
from delaymap.attractor import fate_family
from delaymap.independent import long_run, reference_fate
from delaymap.secondary import PRIMARY_FAMILY
from delaymap.store import load_survey, survey_spec

CSV_RTOL = 10.0 ** (1 - CSV_DIGITS)  # one unit in the last printed digit, relative


def main(survey_dir: str = "results/default") -> int:
    root = Path(survey_dir)
    boundary = pd.read_csv(root / "tables" / "boundary.csv")
    rows = boundary[np.isfinite(boundary["tau_secondary"])]
    spec = survey_spec(root)
    members = load_survey(root, columns=["tau", "alpha", "m", "I1", "I2", "I3", "fate",
                                         "horizon"], refined=True)
    print(f"{len(rows)} secondary boundaries in {root}")
    real = 0
    for _, r in rows.iterrows():
        inertia = (r["I1"], r["I2"], r["I3"])
        # the table's floats have CSV_DIGITS significant digits (alpha 0.4 for the grid's
        # 0.39999999999999997): match to that precision
        sel = np.logical_and.reduce([np.isclose(members[c], r[c], rtol=CSV_RTOL, atol=0)
                                     for c in ("alpha", "m", "I1", "I2", "I3")])
        fates = []
        for tau in (r["tau_secondary_lo"], r["tau_secondary_hi"]):
            row = members[sel & np.isclose(members["tau"], tau, rtol=CSV_RTOL, atol=0)].iloc[0]
            T = 10.0 * float(row["horizon"])
            run = long_run(tau=float(tau), alpha=float(r["alpha"]), m=float(r["m"]),
                           inertia=inertia, eps=spec.eps[0], psi=spec.psi[0], T=T, h=0.005,
                           stride=2)
            fates.append((row["fate"], reference_fate(run, float(r["m"]))["name"], T))
        below, above = fates
        ok = (fate_family(below[1]) == PRIMARY_FAMILY
              and fate_family(above[1]) != PRIMARY_FAMILY)
        real += ok
        print(f"  {'real ' if ok else 'FALSE'} alpha={r['alpha']:g} m={r['m']:g} "
              f"tau {r['tau_secondary_lo']:.6g} | {r['tau_secondary_hi']:.6g}: survey "
              f"{below[0]} | {above[0]}; long runs (T = {below[2]:g}, {above[2]:g}) "
              f"{below[1]} | {above[1]}; check: {r.get('secondary_check', '')}")
    print(f"real under a 10x longer run on both sides: {real} of {len(rows)}")
    return 0 if real == len(rows) else 1


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:2]))
