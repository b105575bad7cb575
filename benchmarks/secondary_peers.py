"""Secondary boundaries of the default survey checked by an independent integrator (JiTCDDE).

For the rows of ``results/default/tables/boundary.csv`` where the primary cycle about +e1 is
replaced by the cycle about -e1, JiTCDDE integrates the members at both ends of the bracket
(tau_secondary_lo, tau_secondary_hi) from the survey's initial state (eps = 0.05, psi = 0) to
T = 200, and the sign of the mean of M1 over the last 20 time units says which hemisphere the
late motion circles: + below the bracket (still the primary cycle), - above it.

Run (``pip install -e ".[peers]"``; one C module per delay, a few minutes):

    python benchmarks/secondary_peers.py [ROWS]     # ROWS: how many rows to check (default 3)
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd
from peer_model import rigid_body_rhs

T = 200.0
EPS = 0.05
BOUNDARY = Path(__file__).resolve().parents[1] / "results/default/tables/boundary.csv"


def late_mean_m1(tau: float, alpha: float, m: float, inertia, tol: float = 1e-9) -> float:
    """Mean of M1 over [T - 20, T] by JiTCDDE (atol = rtol = tol)."""
    from jitcdde import jitcdde

    dde = jitcdde(rigid_body_rhs(inertia, alpha, tau), verbose=False)
    dde.set_integration_parameters(atol=tol, rtol=tol)
    dde.constant_past([m * np.cos(EPS), m * np.sin(EPS), 0.0], time=0.0)
    dde.step_on_discontinuities()
    times = np.arange(T - 20.0, T + 1e-9, 0.05)
    return float(np.mean([dde.integrate(when)[0] for when in times]))


def main(rows: int = 3) -> None:
    b = pd.read_csv(BOUNDARY)
    b = b[b["replaced_by"] == "limit cycle about -e1 (symmetric)"].head(rows)
    out = []
    for _, r in b.iterrows():
        inertia = (r["I1"], r["I2"], r["I3"])
        lo = late_mean_m1(r["tau_secondary_lo"], r["alpha"], r["m"], inertia)
        hi = late_mean_m1(r["tau_secondary_hi"], r["alpha"], r["m"], inertia)
        out.append({"alpha": r["alpha"], "m": r["m"], "tau_lo": r["tau_secondary_lo"],
                    "tau_hi": r["tau_secondary_hi"], "mean_M1_lo": lo, "mean_M1_hi": hi,
                    "agrees": bool(lo > 0 > hi)})
        print(f"alpha = {r['alpha']:g}, m = {r['m']:g}: tau {r['tau_secondary_lo']:.4g} -> "
              f"mean M1 {lo:+.4f}, tau {r['tau_secondary_hi']:.4g} -> {hi:+.4f}  "
              f"{'agrees' if lo > 0 > hi else 'DISAGREES'}")
    print(json.dumps(out))


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 3)
