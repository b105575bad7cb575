"""Fates, periods and Lyapunov exponents of ``delaymap simulate`` judged by an independent route.

Members are drawn fresh (seeded): inertias I1 > I2 > I3 in [0.3, 2] (none of the tests' sets),
alpha in [0.05, 0.6], m in [0.5, 2.5], and a delay past the first loss of stability for four in
five of them (up to tau* + 3), before it for the rest. Each is integrated by
:func:`delaymap.independent.long_run` (its own RK4, Hermite history and tangent code) to
T_REF at two steps, h = 0.01 and 0.005, and judged by :func:`delaymap.independent.reference_fate`
on the last 40% of the run; members whose two reference runs disagree (name, period within
0.1%, lambda1 within 10% or 2e-3) are set aside as unresolved by the reference. Against the
reference at h = 0.005 the benchmark counts, for :func:`delaymap.simulate.simulate_member` at
its default settings with the exponents on (what ``delaymap simulate --lyapunov`` gives):

- fate class (converging, periodic, divergent) and axis right;
- exact fate name right ("decaying" / "decayed" read as "equilibrium +e1");
- lambda1 within 10% of the reference, or both below 2e-3 in size;
- period within 1% (members periodic in both).

Run (needs numba, in the test extra; about a minute per ten members):

    python benchmarks/fates_check.py [N] [SEED]      # default N = 40, SEED = 2026
"""

from __future__ import annotations

import sys
import time

import numpy as np

from delaymap.independent import long_run, reference_fate
from delaymap.simulate import simulate_member
from delaymap.theory import tau_star as _tau_star

T_REF = 10_000.0


def tau_star_of(alpha: float, m: float, *inertia: float) -> float:
    return float(np.asarray(_tau_star(alpha, m, *inertia)[0]).reshape(-1)[0])


def draw_members(n: int, seed: int) -> list[dict]:
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        inertia = tuple(float(x) for x in np.sort(rng.uniform(0.3, 2.0, 3))[::-1])
        alpha, m = float(rng.uniform(0.05, 0.6)), float(rng.uniform(0.5, 2.5))
        tau_star = float(tau_star_of(alpha, m, *inertia))
        if not np.isfinite(tau_star):
            continue
        if rng.uniform() < 0.8:
            tau = tau_star + float(rng.uniform(0.02, 3.0))
        else:
            tau = float(rng.uniform(0.0, 0.95)) * tau_star
        out.append(dict(tau=round(tau, 6), alpha=round(alpha, 6), m=round(m, 6),
                        inertia=tuple(round(x, 6) for x in inertia)))
    return out


def reference(member: dict) -> tuple[dict, bool]:
    """The judged fate at h = 0.005, and whether h = 0.01 agrees."""
    fates = [reference_fate(long_run(**member, T=T_REF, h=h, stride=s), member["m"])
             for h, s in ((0.01, 1), (0.005, 2))]
    a, b = fates
    same = a["name"] == b["name"] and lam_close(a["lam"][0], b["lam"][0])
    if b["cls"] == "periodic":
        same &= abs(a["period"] / b["period"] - 1) < 1e-3
    return b, bool(same)


def lam_close(x: float, ref: float) -> bool:
    if not (np.isfinite(x) and np.isfinite(ref)):
        return False
    return abs(x - ref) <= 0.1 * abs(ref) or (abs(x) < 2e-3 and abs(ref) < 2e-3)


def ours_name(fate: str) -> str:
    return "equilibrium +e1" if fate in ("decaying", "decayed") else fate


def fate_axis(name: str) -> str | None:
    for word in name.split():
        if word[:2] in ("+e", "-e"):
            return word.strip("()")
    return None


def main(n: int = 40, seed: int = 2026) -> None:
    members = draw_members(n, seed)
    counts = dict(judged=0, cls=0, name=0, lam=0, periodic=0, period=0)
    set_aside = 0
    t0 = time.time()
    for mem in members:
        ref, consistent = reference(mem)
        out = simulate_member(**mem, lyapunov=True, error_estimate=False)
        ours = ours_name(out["fate"])
        lam1 = out["lyapunov"][0] if out["lyapunov"][0] is not None else np.nan
        line = (f"tau={mem['tau']:.4f} alpha={mem['alpha']:.3f} m={mem['m']:.3f} "
                f"I={mem['inertia']}: ref {ref['name']} (P={ref['period']:.4g}, "
                f"l1={ref['lam'][0]:+.4f}+-{ref['spread'][0]:.1g}) | ours {ours} "
                f"(P={out['period']}, l1={lam1:+.4f}, "
                f"horizon {out.get('horizon', out['T'])})")
        if not consistent or ref["name"] == "unresolved":
            set_aside += 1
            print("  [set aside: reference unresolved]", line)
            continue
        counts["judged"] += 1
        cls_ok = out["label"] == ref["cls"] and fate_axis(ours) == fate_axis(ref["name"])
        name_ok = ours == ref["name"]
        lam_ok = lam_close(lam1, ref["lam"][0])
        counts["cls"] += cls_ok
        counts["name"] += name_ok
        counts["lam"] += lam_ok
        if ref["cls"] == "periodic" and out["label"] == "periodic":
            counts["periodic"] += 1
            counts["period"] += abs(out["period"] / ref["period"] - 1) < 0.01
        marks = "".join(c if ok else "." for c, ok in (("C", cls_ok), ("N", name_ok),
                                                       ("L", lam_ok)))
        print(f"  [{marks}]", line)
    j = max(counts["judged"], 1)
    print(f"\n{counts['judged']} members judged ({set_aside} set aside), seed {seed}, "
          f"{time.time() - t0:.0f} s")
    print(f"fate class and axis right: {counts['cls']} of {counts['judged']} "
          f"({100 * counts['cls'] / j:.0f}%; target 95%)")
    print(f"exact fate name right:     {counts['name']} of {counts['judged']} "
          f"({100 * counts['name'] / j:.0f}%; target 90%)")
    print(f"lambda1 within 10%:        {counts['lam']} of {counts['judged']} "
          f"({100 * counts['lam'] / j:.0f}%; target 90%)")
    p = max(counts["periodic"], 1)
    print(f"period within 1%:          {counts['period']} of {counts['periodic']} "
          f"({100 * counts['period'] / p:.0f}%; target 90%)")


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:3]))
