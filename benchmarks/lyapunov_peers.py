"""The largest Lyapunov exponent of chaotic members: delaymap's kernel against JiTCDDE.

JiTCDDE's ``jitcdde_lyap`` integrates the variational equation with its own adaptive scheme and
renormalises over its stored past (the same function-norm idea, an independent code). It works
in the full 3-D state, so its spectrum also holds the zero exponent of |M| conservation (and
the zero of the flow direction); its largest exponent is lambda1 wherever lambda1 > 0.

Run (needs the ``peers`` extra: ``pip install -e ".[peers]"``; compiles one C module per
member, a few minutes in all):

    python benchmarks/lyapunov_peers.py            # prints a table and one JSON line
"""

from __future__ import annotations

import json
import time

import numpy as np
from peer_model import rigid_body_rhs

from delaymap import integrate_ensemble, make_members

# Chaotic members (found by scanning; tests/test_lyapunov.py and tests/test_fates.py use them)
MEMBERS = [
    dict(tau=4.0, alpha=0.05, m=3.5, inertia=(1.7, 0.6, 0.55)),
    dict(tau=2.0, alpha=0.2, m=1.0, inertia=(0.8, 0.79, 0.1)),
    dict(tau=1.0, alpha=0.1, m=1.5, inertia=(1.3, 0.9, 0.2)),
]
T = 6000.0  # both codes average over the second half, (T / 2, T]; chaotic exponents converge slowly
EPS = 0.05


def jitcdde_lambda1(member: dict, T: float, transient: float, tol: float = 1e-8) -> float:
    """Largest exponent by jitcdde_lyap (n_lyap = 3), time-weighted over (transient, T]."""
    from jitcdde import jitcdde_lyap

    f = rigid_body_rhs(member["inertia"], member["alpha"], member["tau"])
    dde = jitcdde_lyap(f, n_lyap=3, verbose=False)
    dde.set_integration_parameters(atol=tol, rtol=tol)
    m = member["m"]
    dde.constant_past([m * np.cos(EPS), m * np.sin(EPS), 0.0], time=0.0)
    dde.step_on_discontinuities()
    lyaps, weights = [], []
    for when in np.arange(dde.t + 10.0, T + 1e-9, 10.0):
        _, lyap, weight = dde.integrate(when)
        if when > transient:
            lyaps.append(lyap)
            weights.append(weight)
    return float(np.max(np.average(np.array(lyaps), axis=0, weights=weights)))


def main() -> None:
    rows = []
    members = make_members(tau=[m["tau"] for m in MEMBERS], alpha=[m["alpha"] for m in MEMBERS],
                           m=[m["m"] for m in MEMBERS],
                           inertia=np.array([m["inertia"] for m in MEMBERS]), eps=EPS)
    t0 = time.perf_counter()
    res = integrate_ensemble(members, T=T, h=0.01, lyapunov=True)
    ours_s = time.perf_counter() - t0
    for i, member in enumerate(MEMBERS):
        t0 = time.perf_counter()
        theirs = jitcdde_lambda1(member, T, T / 2)
        rows.append({**{k: v for k, v in member.items() if k != "inertia"},
                     "inertia": list(member["inertia"]),
                     "delaymap_lambda1": float(res.lyapunov[i, 0]),
                     "delaymap_spread": float(res.lyapunov_spread[i, 0]),
                     "jitcdde_lambda1": theirs,
                     "relative_difference": float(res.lyapunov[i, 0] / theirs - 1),
                     "jitcdde_seconds": time.perf_counter() - t0})
    print(f"{'tau':>5} {'alpha':>6} {'m':>4}  {'delaymap':>10} {'+-':>7}  {'JiTCDDE':>9}  "
          f"{'rel. diff':>9}")
    for r in rows:
        print(f"{r['tau']:5g} {r['alpha']:6g} {r['m']:4g}  {r['delaymap_lambda1']:10.4f} "
              f"{r['delaymap_spread']:7.4f}  {r['jitcdde_lambda1']:9.4f}  "
              f"{r['relative_difference']:+9.1%}")
    print(json.dumps({"T": T, "delaymap_seconds_all": ours_s, "rows": rows}))


if __name__ == "__main__":
    main()
