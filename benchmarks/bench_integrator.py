"""Member-steps per second of the Taichi ensemble integrator beside the numpy reference.

Standard members: tau uniform over [0.01, 3] (delays below h step with h_i = tau and cost
T / tau steps each, see delaymap.integrate.plan_steps), alpha over [0.05, 0.6], m over
[0.5, 2.5], the paper's inertia (0.8, 0.5, 0.4), eps = 0.05; T = 200, h = 0.01. The numpy
reference runs the same members over a shorter T (its cost per step is what is compared).
Prints a table and, with --json, one JSON object per row.

    python benchmarks/bench_integrator.py [--sizes 1000 10000 100000] [--T 200] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import numpy as np

from delaymap import integrate_ensemble, make_members
from delaymap.integrate import plan_steps
from delaymap.reference import integrate_reference


def standard_members(n: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    return make_members(tau=rng.uniform(0.01, 3, n), alpha=rng.uniform(0.05, 0.6, n),
                        m=rng.uniform(0.5, 2.5, n), inertia=(0.8, 0.5, 0.4), eps=0.05)


def time_taichi(members, T, h, dtype):
    integrate_ensemble(members.take(np.arange(min(len(members), 8))), T=1.0, h=h, dtype=dtype)
    t0 = time.perf_counter()
    res = integrate_ensemble(members, T=T, h=h, dtype=dtype)
    return time.perf_counter() - t0, res.plan.member_steps, float(res.bytes_per_member.mean())


def time_numpy(members, T, h):
    t0 = time.perf_counter()
    integrate_reference(members, T=T, h=h)
    return time.perf_counter() - t0, plan_steps(members.tau, T, h).member_steps


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 10000, 100000])
    ap.add_argument("--T", type=float, default=200.0)
    ap.add_argument("--h", type=float, default=0.01)
    ap.add_argument("--numpy-T", type=float, default=2.0, help="T for the numpy reference")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    print(f"# machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"T = {args.T}, h = {args.h}")
    rows = []
    for n in args.sizes:
        members = standard_members(n)
        for dtype in ("float64", "float32"):
            sec, steps, bpm = time_taichi(members, args.T, args.h, dtype)
            rows.append({"impl": "taichi", "dtype": dtype, "members": n, "member_steps": steps,
                         "seconds": sec, "member_steps_per_s": steps / sec,
                         "bytes_per_member": bpm})
        sec, steps = time_numpy(members, args.numpy_T, args.h)
        rows.append({"impl": "numpy reference", "dtype": "float64", "members": n,
                     "member_steps": steps, "seconds": sec, "member_steps_per_s": steps / sec,
                     "bytes_per_member": float("nan")})
    print(f"{'impl':<16}{'dtype':<9}{'members':>9}{'member-steps/s':>16}{'seconds':>9}"
          f"{'bytes/member':>14}")
    for r in rows:
        print(f"{r['impl']:<16}{r['dtype']:<9}{r['members']:>9}{r['member_steps_per_s']:>16.3e}"
              f"{r['seconds']:>9.2f}{r['bytes_per_member']:>14.0f}")
        if args.json:
            print(json.dumps(r))


if __name__ == "__main__":
    main()
