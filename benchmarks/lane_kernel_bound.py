"""What bounds the lane kernel (issue 23, item 5: 2.5e8 float64 member-steps/s on 2 cores).

    python benchmarks/lane_kernel_bound.py [--members 10000] [--peak-flops-per-cycle 16]

Counts, with Linux ``perf stat``, the hardware events of one ``integrate_ensemble`` call of the
standard rigid-body set (``delaymap bench``'s, h = 0.01; counting enabled around that call only,
through perf's control fifo, after a compiling call) at T = 200 and at T = 400 in fresh
processes, and divides their difference by the difference in member-steps (members x 20,000
steps): what the kernel's step costs, without Python's start, compilation and the read-back. Per
member-step it prints the cycles (all threads), the instructions, the floating-point operations
the core retired (``fp_ret_sse_avx_ops.all``, AMD Zen: one per lane and operation, two for a
fused multiply-add) and those of fused multiply-adds (``mac_flops``); the core clock (cycles per
CPU second); and the cycles the floating-point pipes alone need (FLOPs / peak FLOPs per cycle).
Zen 4 (this machine: AMD family 25) retires per cycle and core at most two 256-bit multiplies
and two 256-bit adds, 16 float64 FLOPs without fused multiply-adds (32 in float32): the default
of ``--peak-flops-per-cycle``, given for float64 (float32 takes twice it).

Then it counts the cycles a member-step the same way with the lane kernel compiled for 4, 8 and
16 float64 lanes (8, 16, 32 in float32; ``kernels.lanes.LANES`` set before the first compile),
and fits the cycles of one vector step (one group of lanes) as a + b lanes from the first two: a
is the work per step that does not grow with the lanes (scalar control, addresses, the loop, the
step's dependency chain), b the work per lane (the vector arithmetic, selects, loads and
stores). Cycles are counted per virtual CPU, so time the machine's other tenants take is not in
them: they scatter by 10-20% between sittings here, the bench's rates by 10-25%. The item-5
verdict takes the median rate of the T = 200 processes.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from tree_import import PREAMBLE

H = 0.01
T_SHORT, T_LONG = 200.0, 400.0
TARGET = 2.5e8  # float64 member-steps/s (issue 23, item 5)
EVENT_SETS = (("cycles", "instructions", "task-clock"),
              ("fp_ret_sse_avx_ops.all",), ("fp_ret_sse_avx_ops.mac_flops",))
LANE_SCAN = {"float64": (4, 8, 16), "float32": (8, 16, 32)}

BENCH = PREAMBLE + f"""
import json, time
dtype, n_lanes, lyapunov, members, T, ctl, ack = sys.argv[2:9]
from delaymap.kernels import lanes
lanes.LANES[dtype] = int(n_lanes)
from delaymap import backend
from delaymap.bench import standard_members
from delaymap.integrate import integrate_ensemble
import numpy as np
mem = standard_members(int(members))
backend.ensure_backend("cpu")
lyap = lyapunov == "1"
integrate_ensemble(mem.take(np.arange(32)), T=4 * {H}, h={H}, dtype=dtype, lyapunov=lyap)
def perf(command):
    if ctl != "-":
        with open(ctl, "w") as c:
            c.write(command + "\\n")
        with open(ack) as a:
            a.readline()
perf("enable")
t0 = time.perf_counter()
res = integrate_ensemble(mem, T=float(T), h={H}, dtype=dtype, lyapunov=lyap)
seconds = time.perf_counter() - t0
perf("disable")
print(json.dumps(dict(rate=res.plan.member_steps / seconds)))
"""


def run_bench(dtype: str, lanes: int, members: int, T: float, events=(), tree: str = "",
              lyapunov: bool = False) -> tuple[dict, dict]:
    """One process integrating the standard set once to compile and once timed, the timed call
    counted by ``perf stat -e events`` (if any; counting is enabled around that call only):
    (its JSON, the counts). ``tree``: an exported tree to import delaymap from ("" for this
    one, see ``tree_import.py``)."""
    with tempfile.TemporaryDirectory() as tmp:
        ctl, ack = (Path(tmp) / "ctl", Path(tmp) / "ack") if events else ("-", "-")
        cmd = [sys.executable, "-c", BENCH, tree, dtype, str(lanes), "1" if lyapunov else "0",
               str(members), str(T), str(ctl), str(ack)]
        if events:
            os.mkfifo(ctl)
            os.mkfifo(ack)
            cmd = ["perf", "stat", "-x", ";", "-D", "-1", "--control",
                   f"fifo:{ctl},{ack}", "-e", ",".join(events), "--"] + cmd
        out = subprocess.run(cmd, capture_output=True, text=True, check=True)
    counts = {}
    for line in out.stderr.splitlines():
        f = line.split(";")
        if len(f) > 2 and f[2] in events:
            if not re.fullmatch(r"[0-9.]+", f[0]):
                raise SystemExit(f"perf could not count {f[2]} here ({f[0]})")
            counts[f[2]] = float(f[0])
    return json.loads(out.stdout.strip().splitlines()[-1]), counts


def per_member_step(dtype: str, lanes: int, members: int) -> tuple[dict, float]:
    """The difference of the counts between T_LONG and T_SHORT, per member-step, and the core
    clock [GHz] of the T_LONG process (its cycles per CPU second: steadier than the
    difference's)."""
    steps = members * round((T_LONG - T_SHORT) / H)
    out, ghz = {"rates": []}, None
    for events in EVENT_SETS:
        res, short = run_bench(dtype, lanes, members, T_SHORT, events)
        _, long_ = run_bench(dtype, lanes, members, T_LONG, events)
        out["rates"].append(res["rate"])
        for e in events:
            out[e] = (long_[e] - short[e]) / steps
        if "task-clock" in events:
            ghz = long_["cycles"] / (long_["task-clock"] * 1e6)  # task-clock in ms
    return out, ghz


def cycles_per_member_step(dtype: str, lanes: int, members: int) -> dict:
    """Cycles and instructions per member-step (the T_LONG - T_SHORT difference) with the
    lane kernel compiled for ``lanes``."""
    steps = members * round((T_LONG - T_SHORT) / H)
    events = EVENT_SETS[0][:2]
    short = run_bench(dtype, lanes, members, T_SHORT, events)[1]
    long_ = run_bench(dtype, lanes, members, T_LONG, events)[1]
    return {e: (long_[e] - short[e]) / steps for e in events}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--members", type=int, default=10_000)
    ap.add_argument("--peak-flops-per-cycle", type=float, default=16.0,
                    help="float64 FLOPs one core can retire per cycle without fused "
                         "multiply-adds (default 16: Zen 4)")
    args = ap.parse_args()
    if shutil.which("perf") is None:
        print("perf (linux-tools) is not installed: nothing measured", file=sys.stderr)
        return 2
    cores = os.cpu_count()
    print(f"{args.members} members, h = {H}, T = {T_LONG:g} - {T_SHORT:g}, {cores} cores")
    for dtype in ("float64", "float32"):
        base = LANE_SCAN[dtype][1]
        c, ghz = per_member_step(dtype, base, args.members)
        peak = args.peak_flops_per_cycle * (2 if dtype == "float32" else 1)
        cyc, flops = c["cycles"], c["fp_ret_sse_avx_ops.all"]
        print(f"\n{dtype}, {base} lanes, per member-step: {cyc:.1f} cycles (all threads), "
              f"{c['instructions']:.1f} instructions (IPC {c['instructions'] / cyc:.2f}), "
              f"{flops:.1f} FLOPs ({c['fp_ret_sse_avx_ops.mac_flops']:.2f} in fused "
              f"multiply-adds); core clock {ghz:.2f} GHz")
        print(f"  per vector step ({base} lanes): {cyc * base:.0f} cycles, "
              f"{c['instructions'] * base:.0f} instructions, {flops:.0f} vector FP operations")
        print(f"  the FP pipes need {flops / peak:.1f} cycles a member-step ({peak:g} FLOPs a "
              f"cycle): {flops / peak / cyc:.0%} of the counted cycles; FLOP bound "
              f"{cores * ghz * 1e9 * peak / flops:.3g} member-steps/s at this clock")
        scan = {k: c if k == base else cycles_per_member_step(dtype, k, args.members)
                for k in LANE_SCAN[dtype]}
        v = {k: k * sc["cycles"] for k, sc in scan.items()}  # cycles of one vector step
        lo, mid = LANE_SCAN[dtype][:2]
        b = (v[mid] - v[lo]) / (mid - lo)
        print("  cycles a member-step by lanes: " + ", ".join(
            f"{k}: {sc['cycles']:.1f} ({k * sc['instructions']:.0f} instructions a vector step)"
            for k, sc in scan.items())
              + f"; a vector step ~ {v[lo] - b * lo:.0f} + {b:.1f} x lanes cycles (fit on {lo}, "
              f"{mid}: the first term does not grow with the lanes)")
        rates = sorted(c["rates"])
        rate = rates[len(rates) // 2]
        if dtype == "float64":
            budget = cores * ghz * 1e9 / TARGET
            verdict = "met" if rate >= TARGET else "MISSED"
            share = rate / TARGET
            print(f"  item 5 target {TARGET:.3g} member-steps/s: {verdict} (the T = {T_SHORT:g} "
                  f"runs' median {rate:.3g}, {share:.2f} of it): "
                  f"{budget:.1f} cycles a member-step at this clock, against "
                  f"{cyc:.1f} counted and {flops / peak:.1f} for the FP pipes alone")
    return 0


if __name__ == "__main__":
    sys.exit(main())
