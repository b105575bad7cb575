"""delaymap against JiTCDDE at matched accuracy: error <= 1e-6 at T = 50, then trajectories/s.

JiTCDDE (``pip install delaymap[peers]``; it needs a C compiler and SymPy) is what a user would
pick instead: an adaptive Bogacki-Shampine integrator with Hermite history, compiled once from
the symbolic equations. It runs one trajectory at a time; alpha and tau are control parameters,
so changing them does not recompile (m only enters the history). Each trajectory starts with
the constant history and steps onto t = tau, where the first derivative discontinuity lands
(what ``step_on_discontinuities`` does for numeric delays; with tau a control parameter it refuses,
so the few lines are repeated here on JiTCDDE's integrator object, version 1.8).

1. Accuracy. On ``--acc-members`` standard members (``delaymap.bench.standard_members``,
   seed 1) the reference is delaymap at h = ``--h-ref`` (fourth order, checked against scipy's
   method of steps by the test suite). Members where a relative change of 1e-13 in eps moves
   M(50) by more than 1e-9 are chaotic at this accuracy and left out. For delaymap (h) and
   JiTCDDE (atol = rtol) the largest max-over-members error |M(50) - M_ref(50)| is reported; the
   coarsest setting with error <= 1e-6 is the matched one.
2. Cost at matched accuracy. JiTCDDE: trajectories per second over the accuracy members, at T =
   50 and T = 200. delaymap: trajectories per second at the matched h, float64, on
   ``--members`` standard members (one ensemble call), at the same two T.

    python benchmarks/bench_peers.py [--acc-members 16] [--members 10000] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from delaymap import integrate_ensemble
from delaymap.bench import STANDARD_INERTIA, machine, standard_members

TARGET_ERROR = 1e-6
T_ACC = 50.0


def build_jitcdde(max_delay: float):
    """The model (6.6) as a JiTCDDE with control parameters (alpha, tau); compiled once."""
    import symengine
    from jitcdde import jitcdde
    from peer_model import rigid_body_rhs

    alpha, tau = symengine.symbols("alpha tau")
    f = rigid_body_rhs(STANDARD_INERTIA, alpha, tau)
    t0 = time.perf_counter()
    dde = jitcdde(f, control_pars=[alpha, tau], max_delay=max_delay, verbose=False)
    dde.compile_C(verbose=False)
    return dde, time.perf_counter() - t0


def jitcdde_final(dde, member, T: float, tol: float) -> np.ndarray:
    """M(T) of one member (a one-row Members) by JiTCDDE at atol = rtol = tol."""
    tau = float(member.tau[0])
    dde.purge_past()
    dde.constant_past(member.initial_state()[0], time=0.0)
    dde.set_parameters(float(member.alpha[0]), tau)
    dde.set_integration_parameters(atol=tol, rtol=tol)
    # step_on_discontinuities for a delay given as a control parameter (see the docstring)
    dde._initiate()
    dde.initial_discontinuities_handled = True
    target = dde.t + tau
    while dde.DDE.get_t() < target:
        if dde.try_single_step(min(dde.dt, target - dde.DDE.get_t())):
            dde.DDE.accept_step()
    dde.DDE.forget(dde.max_delay)
    return np.asarray(dde.integrate(T), dtype=float)


def robust_members(members, h: float) -> np.ndarray:
    """Mask of members whose M(50) moves < 1e-9 under eps -> eps (1 + 1e-13)."""
    a = integrate_ensemble(members, T=T_ACC, h=h).final_state
    frame = members.to_frame()
    frame["eps"] = frame["eps"] * (1 + 1e-13)
    from delaymap import make_members

    b = integrate_ensemble(make_members(frame), T=T_ACC, h=h).final_state
    return np.abs(a - b).max(axis=1) < 1e-9


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--acc-members", type=int, default=16)
    ap.add_argument("--members", type=int, default=10000,
                    help="ensemble size for delaymap's throughput")
    ap.add_argument("--h-ref", type=float, default=0.0005)
    ap.add_argument("--hs", type=float, nargs="+", default=[0.01, 0.005, 0.004, 0.0025])
    ap.add_argument("--tols", type=float, nargs="+", default=[1e-7, 1e-8, 1e-9, 1e-10, 1e-11])
    ap.add_argument("--json", metavar="FILE")
    args = ap.parse_args()
    print(f"# machine: {machine()}")
    acc = standard_members(args.acc_members, seed=1)
    keep = robust_members(acc, 0.005)
    acc = acc.take(np.nonzero(keep)[0])
    print(f"# accuracy members: {len(acc)} of {args.acc_members} (the rest are chaotic at 1e-9)")
    ref = integrate_ensemble(acc, T=T_ACC, h=args.h_ref).final_state
    out = {"machine": machine(), "accuracy_members": len(acc), "delaymap": [], "jitcdde": []}

    for h in args.hs:
        err = float(np.abs(integrate_ensemble(acc, T=T_ACC, h=h).final_state - ref).max())
        out["delaymap"].append({"h": h, "max_error_T50": err})
    try:
        dde, compile_s = build_jitcdde(max_delay=float(acc.tau.max()) + 0.01)
    except Exception as exc:  # noqa: BLE001 - report why the peer is missing, keep the rest
        dde, compile_s = None, None
        out["jitcdde_error"] = f"{type(exc).__name__}: {exc}"
        print(f"# JiTCDDE unavailable: {out['jitcdde_error']}")
    if dde is not None:
        out["jitcdde_compile_seconds"] = compile_s
        for tol in args.tols:
            t0 = time.perf_counter()
            finals = np.array([jitcdde_final(dde, acc.take(np.array([i])), T_ACC, tol)
                               for i in range(len(acc))])
            sec = time.perf_counter() - t0
            out["jitcdde"].append({"tol": tol, "max_error_T50": float(np.abs(finals - ref).max()),
                                   "trajectories_per_s_T50": len(acc) / sec})

    def matched(rows, key):
        ok = [r for r in rows if r["max_error_T50"] <= TARGET_ERROR]
        return ok[0][key] if ok else None

    h_m = matched(out["delaymap"], "h")
    tol_m = matched(out["jitcdde"], "tol") if dde is not None else None
    out["matched"] = {"delaymap_h": h_m, "jitcdde_tol": tol_m}
    big = standard_members(args.members)
    for T in (T_ACC, 200.0):
        if h_m is not None:
            integrate_ensemble(big.take(np.arange(32)), T=4 * h_m, h=h_m)
            t0 = time.perf_counter()
            res = integrate_ensemble(big, T=T, h=h_m)
            sec = time.perf_counter() - t0
            out[f"delaymap_T{T:g}"] = {"h": h_m, "members": args.members,
                                       "trajectories_per_s": args.members / sec,
                                       "member_steps_per_s": res.plan.member_steps / sec}
        if tol_m is not None:
            t0 = time.perf_counter()
            for i in range(len(acc)):
                jitcdde_final(dde, acc.take(np.array([i])), T, tol_m)
            sec = time.perf_counter() - t0
            out[f"jitcdde_T{T:g}"] = {"tol": tol_m, "trajectories": len(acc),
                                      "trajectories_per_s": len(acc) / sec}

    print(f"\n{'delaymap h':>12}{'max err T=50':>15}")
    for r in out["delaymap"]:
        print(f"{r['h']:>12g}{r['max_error_T50']:>15.2e}")
    if out["jitcdde"]:
        print(f"\n{'JiTCDDE tol':>12}{'max err T=50':>15}{'traj/s T=50':>14}"
              f"   (compiled once in {compile_s:.1f} s)")
        for r in out["jitcdde"]:
            print(f"{r['tol']:>12g}{r['max_error_T50']:>15.2e}{r['trajectories_per_s_T50']:>14.3g}")
    print(f"\nmatched accuracy (max error <= {TARGET_ERROR:g} at T = 50): delaymap h = {h_m}, "
          f"JiTCDDE tol = {tol_m}")
    for T in (T_ACC, 200.0):
        d, j = out.get(f"delaymap_T{T:g}"), out.get(f"jitcdde_T{T:g}")
        line = f"T = {T:g}: "
        if d:
            line += (f"delaymap {d['trajectories_per_s']:.3g} traj/s "
                     f"({d['member_steps_per_s']:.3e} member-steps/s, {d['members']} members)")
        if j:
            line += f"; JiTCDDE {j['trajectories_per_s']:.3g} traj/s"
        if d and j:
            line += f"; ratio {d['trajectories_per_s'] / j['trajectories_per_s']:.0f}x"
        print(line)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=1)


if __name__ == "__main__":
    main()
