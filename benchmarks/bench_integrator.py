"""Throughput of the ensemble integrator against members, beside the alternatives, in one run.

On the standard members (``delaymap.bench.standard_members``: tau uniform over [0.01, 3],
alpha over [0.05, 0.6], m over [0.5, 2.5], I = (0.8, 0.5, 0.4), eps = 0.05; T = 200, h = 0.01):

- delaymap, arch=cpu, float64 and float32: the lane kernel (members in SIMD lanes);
- the same Taichi scheme one member per thread (the kernel GPUs run; the CPU kernel before
  issue 6), up to ``--scalar-max`` members;
- the in-project numpy reference integrator (``delaymap.reference.integrate_reference``, the same
  scheme vectorised over members), over a shorter T (``--numpy-T``): its cost is per step.

Every figure is one call of ``integrate_ensemble`` after a warm-up (compilation excluded), so the
ratios between rows are what counts; absolute numbers hold on the machine printed at the top.
Peak resident memory is measured in a fresh process per dtype (``delaymap bench``) at the
largest size. JiTCDDE is in ``bench_peers.py``.

    python benchmarks/bench_integrator.py [--sizes 1000 10000 100000] [--T 200]
        [--json results.json] [--plot throughput.png] [--peers bench_peers.json]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time

import numpy as np

from delaymap.bench import machine, standard_members
from delaymap.integrate import integrate_ensemble
from delaymap.plan import plan_steps
from delaymap.reference import integrate_reference


def time_delaymap(members, T, h, dtype, kernel):
    """(seconds, member-steps, bytes per member) of one warm call with the given CPU layout."""
    integrate_ensemble(members.take(np.arange(min(len(members), 32))), T=4 * h, h=h,
                       dtype=dtype, layout=kernel)
    t0 = time.perf_counter()
    res = integrate_ensemble(members, T=T, h=h, dtype=dtype, layout=kernel)
    return time.perf_counter() - t0, res.plan.member_steps, float(res.bytes_per_member.mean())


def time_numpy(members, T, h):
    t0 = time.perf_counter()
    integrate_reference(members, T=T, h=h)
    return time.perf_counter() - t0, plan_steps(members.tau, T, h).member_steps


def peak_rss(members: int, dtype: str, T: float, h: float) -> dict:
    """``delaymap bench --json`` in a fresh process: its peak RSS and figures."""
    out = subprocess.run(
        [sys.executable, "-m", "delaymap", "bench", "--members", str(members), "--T", str(T),
         "--h", str(h), "--dtype", dtype, "--json"],
        capture_output=True, text=True, check=True,
    )
    return json.loads(out.stdout)


def plot(rows, path, peers=None):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    styles = {("delaymap lanes", "float32"): "o-", ("delaymap lanes", "float64"): "s-",
              ("taichi 1 member/thread", "float32"): "o--",
              ("taichi 1 member/thread", "float64"): "s--",
              ("numpy reference", "float64"): "^:"}
    for (impl, dtype), style in styles.items():
        sel = [r for r in rows if r["impl"] == impl and r["dtype"] == dtype]
        if sel:
            ax.plot([r["members"] for r in sel], [r["member_steps_per_s"] for r in sel], style,
                    label=f"{impl} {dtype}")
    if peers and peers.get("jitcdde_T200"):
        # one trajectory at a time: member-steps/s equivalent = trajectories/s x T / h
        j = peers["jitcdde_T200"]
        eq = j["trajectories_per_s"] * 200.0 / (peers["matched"]["delaymap_h"] or 0.01)
        ax.axhline(eq, color="grey", ls="-.", label=f"JiTCDDE tol {j['tol']:g} (equiv., T = 200)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("members")
    ax.set_ylabel("member-steps per second")
    ax.set_title("Ensemble integration, RK4 + Hermite history, h = 0.01", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 10000, 100000])
    ap.add_argument("--T", type=float, default=200.0)
    ap.add_argument("--h", type=float, default=0.01)
    ap.add_argument("--numpy-T", type=float, default=2.0, help="T for the numpy reference")
    ap.add_argument("--scalar-max", type=int, default=10000,
                    help="largest size for the one-member-per-thread kernel")
    ap.add_argument("--no-rss", action="store_true", help="skip the peak-RSS processes")
    ap.add_argument("--json", metavar="FILE", help="write all rows as JSON")
    ap.add_argument("--plot", metavar="FILE", help="write the throughput plot (PNG)")
    ap.add_argument("--peers", metavar="FILE", help="bench_peers.py --json output, for the plot")
    ap.add_argument("--from-json", metavar="FILE", help="only redraw the plot from --json output")
    args = ap.parse_args()
    peers = json.load(open(args.peers)) if args.peers else None
    if args.from_json:
        plot(json.load(open(args.from_json))["rows"], args.plot, peers)
        return
    print(f"# machine: {machine()}; T = {args.T}, h = {args.h}")
    rows = []
    for n in args.sizes:
        members = standard_members(n)
        for kernel, impl in (("lanes", "delaymap lanes"), ("scalar", "taichi 1 member/thread")):
            if kernel == "scalar" and n > args.scalar_max:
                continue
            for dtype in ("float64", "float32"):
                sec, steps, bpm = time_delaymap(members, args.T, args.h, dtype, kernel)
                rows.append({"impl": impl, "dtype": dtype, "members": n, "T": args.T,
                             "member_steps": steps, "seconds": sec,
                             "member_steps_per_s": steps / sec, "trajectories_per_s": n / sec,
                             "bytes_per_member": bpm})
                print(json.dumps(rows[-1]), file=sys.stderr, flush=True)
        sec, steps = time_numpy(members, args.numpy_T, args.h)
        rows.append({"impl": "numpy reference", "dtype": "float64", "members": n,
                     "T": args.numpy_T, "member_steps": steps, "seconds": sec,
                     "member_steps_per_s": steps / sec,
                     "trajectories_per_s": n / (sec * args.T / args.numpy_T),
                     "bytes_per_member": float("nan")})
        print(json.dumps(rows[-1]), file=sys.stderr, flush=True)
    print(f"{'impl':<24}{'dtype':<9}{'members':>9}{'member-steps/s':>16}{'traj/s (T)':>12}"
          f"{'seconds':>9}{'bytes/member':>14}{'vs 1/thread':>12}")
    for r in rows:
        base = [b for b in rows if b["impl"] == "taichi 1 member/thread"
                and b["dtype"] == r["dtype"] and b["members"] == r["members"]]
        ratio = f"{r['member_steps_per_s'] / base[0]['member_steps_per_s']:.2f}x" if base else ""
        print(f"{r['impl']:<24}{r['dtype']:<9}{r['members']:>9}{r['member_steps_per_s']:>16.3e}"
              f"{r['trajectories_per_s']:>12.3g}{r['seconds']:>9.2f}{r['bytes_per_member']:>14.0f}"
              f"{ratio:>12}")
    rss = {}
    if not args.no_rss:
        n = max(args.sizes)
        for dtype in ("float64", "float32"):
            b = peak_rss(n, dtype, args.T, args.h)
            rss[dtype] = b
            print(f"# delaymap bench --members {n} --dtype {dtype}: peak RSS "
                  f"{b['peak_rss_bytes'] / 2**20:.0f} MiB, "
                  f"{b['bytes_per_member']:.0f} bytes/member on the device "
                  f"(max {b['bytes_per_member_max']:.0f}), compile or cache load "
                  f"{b['compile_seconds']:.2f} s, {b['member_steps_per_s']:.3e} member-steps/s")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"machine": machine(), "rows": rows, "bench": rss}, fh, indent=1)
    if args.plot:
        plot(rows, args.plot, peers)


if __name__ == "__main__":
    main()
