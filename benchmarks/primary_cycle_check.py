"""The primary cycle's loss of stability: continuation in tau against an independent Floquet
computation.

Route 1 (the product): :func:`delaymap.continuation.continue_in_tau`, the Taichi kernels, an up
sweep per row from just above the first Hopf point, each member seeded from the previous
attractor's last delay segment; tau_loss and kind from ``primary_cycle.csv``'s rule (lambda2
extrapolated to 0 inside the bracket, kind from the fate that takes over).

Route 2 (independent): :func:`delaymap.floquet_loss.loss_delay`, its own RK4 with Lagrange
delay interpolation (numba), the symmetric cycle followed in steps of 0.02 from the first delay
where the continuation is on it (a fresh start there) to 0.01 below the continuation's bracket,
then the monodromy and half-period map of the discretised variational DDE, and the delay
where the dominant eigenvalue mu of the half-period map crosses the unit circle, bisected;
the kind from mu (real < 0: a Floquet multiplier mu^2 through +1 with an eigenvector that
changes sign over half a period, parity -1: the symmetry-breaking pitchfork).

Passes when for every row the two tau_loss agree within 1% and the kinds are the same.

Run (about 4 minutes on 2 cores for the two default rows):

    python benchmarks/primary_cycle_check.py [ALPHA,M ...] [--tau-to TAU]

Rows default to (0.25, 2) and (0.3, 2); the sweep runs from tau = 0.56 in steps of 0.01 to
``--tau-to`` (default 1.76).
"""

from __future__ import annotations

import sys
import time
import warnings

import numpy as np

from delaymap.continuation import continue_in_tau
from delaymap.floquet_loss import loss_delay

INERTIA = (0.8, 0.5, 0.4)
# (alpha, m): alpha m = 0.5 and 0.6, first Hopf points tau* = 0.532 and 0.497.
ROWS = ((0.25, 2.0), (0.3, 2.0))
TAU_FROM, TAU_TO = 0.56, 1.76
RTOL = 0.01
PRIMARY = "limit cycle about e1 (symmetric)"


def parse(argv: list[str]) -> tuple[tuple[tuple[float, float], ...], np.ndarray]:
    """(rows, delays) from the command line (see the module docstring)."""
    tau_to = TAU_TO
    if "--tau-to" in argv:
        k = argv.index("--tau-to")
        tau_to = float(argv[k + 1])
        argv = argv[:k] + argv[k + 2:]
    rows = tuple(tuple(float(v) for v in a.split(",")) for a in argv) or ROWS
    return rows, np.round(np.arange(TAU_FROM, tau_to + 1e-4, 0.01), 4)


def main() -> int:
    rows, taus = parse(sys.argv[1:])
    t0 = time.time()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        cont = continue_in_tau(tau=taus, alpha=[a for a, _ in rows], m=[m for _, m in rows],
                               inertia=INERTIA, direction="up")
    t_cont = time.time() - t0
    print(f"continuation: {len(rows)} rows x {len(taus)} delays (up), {t_cont:.0f} s")
    header = (f"{'alpha':>5} {'m':>4} | {'Floquet tau_loss':>16} {'kind':>9} {'mu(lo)':>8} "
              f"{'parity':>6} | {'cont. tau_loss':>14} [{'lo':>5}, {'hi':>5}] {'kind':>9} "
              f"{'lambda2':>8} | {'rel. diff':>9}  replaced by")
    print(header)
    ok = True
    for (alpha, m), (_, p) in zip(rows, cont.primary.iterrows(), strict=True):
        lo, hi = float(p["tau_loss_lo"]), float(p["tau_loss_hi"])
        steps = cont.steps[(cont.steps["alpha"] == alpha) & (cont.steps["m"] == m)]
        start = float(steps["tau"][steps["family"] == PRIMARY].iloc[0])
        tau_f, stable, _, at_lo = loss_delay(alpha, m, INERTIA, tau_from=start,
                                             tau_lo=round(lo - 0.01, 4), tau_hi=hi + 0.01)
        rel = abs(p["tau_loss"] - tau_f) / tau_f
        good = rel < RTOL and p["kind"] == stable.kind
        ok &= good
        print(f"{alpha:5.2f} {m:4.1f} | {tau_f:16.5f} {stable.kind:>9} {stable.mu.real:8.4f} "
              f"{stable.parity:6.2f} | {p['tau_loss']:14.5f} [{lo:5.2f}, {hi:5.2f}] "
              f"{p['kind']:>9} {p['lambda2_before']:8.4f} | {rel:9.2e}  {p['replaced_by']}"
              f" (kind from the {p['kind_from']})"
              f"{'' if good else '   <-- DISAGREE'}")
        same = steps.iloc[int(np.argmin(np.abs(steps["tau"] - at_lo.tau)))]
        print(f"{'':12}same cycle: period at tau = {at_lo.tau:.4f}: Floquet {at_lo.period:.5f}, "
              f"continuation {same['period']:.5f}; followed from tau = {start:g}; "
              f"||Phi_T w - mu^2 w|| / ||w|| = {stable.monodromy_gap:.1e}")
    print(f"total {time.time() - t0:.0f} s; {'PASS' if ok else 'FAIL'} (tau_loss within "
          f"{RTOL:.0%}, same kind)")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
