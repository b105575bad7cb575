"""Throughput of the ensemble integrator on the standard member set (``delaymap bench``).

The standard member set (:func:`standard_members`, also used by ``benchmarks/``): tau uniform
over [0.01, 3], alpha over [0.05, 0.6], m over [0.5, 2.5], the paper's inertia (0.8, 0.5, 0.4),
eps = 0.05, psi = 0, seed 0. Delays start at 0.01 rather than 0: a member with 0 < tau < h steps
with h_i = tau and costs T / tau steps (see :func:`delaymap.integrate.plan_steps`), so a uniform
draw over [0, 3] puts a few members with tau ~ 1e-5 in the set that cost 1e6 steps each and turn
the benchmark into a measurement of one lane.

``seconds`` is the wall time of one :func:`delaymap.integrate_ensemble` call after a warm-up
call (layout, transfers, kernel launches, read-back: what a survey chunk pays);
``compile_seconds`` the first call of the process (compilation, or a load from Taichi's offline
cache when this kernel was compiled before on this machine).
"""

from __future__ import annotations

import os
import platform
import resource
import sys
import time

import numpy as np

from . import backend
from .integrate import integrate_ensemble
from .members import Members, make_members
from .status import Status
from .validation import int_at_least

STANDARD_SEED = 0
STANDARD_TAU = (0.01, 3.0)
STANDARD_ALPHA = (0.05, 0.6)
STANDARD_M = (0.5, 2.5)
STANDARD_INERTIA = (0.8, 0.5, 0.4)
STANDARD_EPS = 0.05


def standard_members(n: int, seed: int = STANDARD_SEED) -> Members:
    """The benchmark members: n draws of (tau, alpha, m) as in the module docstring."""
    rng = np.random.default_rng(seed)
    return make_members(tau=rng.uniform(*STANDARD_TAU, n), alpha=rng.uniform(*STANDARD_ALPHA, n),
                        m=rng.uniform(*STANDARD_M, n), inertia=STANDARD_INERTIA, eps=STANDARD_EPS)


def machine() -> str:
    """CPU model and core count, as the benchmark tables name the machine."""
    model = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    model = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return f"{model}, {os.cpu_count()} logical CPUs"


def peak_rss_bytes() -> int:
    """Peak resident memory of this process so far.

    Linux: VmHWM of /proc/self/status (ru_maxrss would carry over the parent's peak when this
    process was forked from a large one); elsewhere ru_maxrss.
    """
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return int(rss if sys.platform == "darwin" else rss * 1024)


def bench(members: int = 10_000, *, T: float = 200.0, h: float = 0.01, dtype: str = "float64",
          arch: str = "cpu", layout: str | None = None, lyapunov: bool = False) -> dict:
    """Integrate the standard set once to warm up, once timed; returns the figures (a dict).

    Keys: members, member_steps, seconds, compile_seconds, backend_start_seconds,
    member_steps_per_s, trajectories_per_s, bytes_per_member(_max), peak_rss_bytes, dtype,
    arch, layout, lanes, lyapunov, threads, T, h, status_ok, norm_drift_max, machine.
    With ``lyapunov`` the variational equation (two tangent vectors) runs alongside.
    """
    import taichi as ti

    from .kernels.lanes import LANES

    members = int_at_least(members, "members", 1)
    mem = standard_members(members)
    t0 = time.perf_counter()
    backend.ensure_backend(arch)
    start_seconds = time.perf_counter() - t0
    warm = mem.take(np.arange(min(members, 32)))
    t0 = time.perf_counter()
    integrate_ensemble(warm, T=min(T, 4 * h), h=h, dtype=dtype, arch=arch, layout=layout,
                       lyapunov=lyapunov)
    compile_seconds = time.perf_counter() - t0
    t0 = time.perf_counter()
    res = integrate_ensemble(mem, T=T, h=h, dtype=dtype, arch=arch, layout=layout,
                             lyapunov=lyapunov)
    seconds = time.perf_counter() - t0
    threads = int(ti.lang.impl.current_cfg().cpu_max_num_threads) if arch == "cpu" else None
    steps = res.plan.member_steps
    return {
        "members": members,
        "member_steps": steps,
        "seconds": seconds,
        "compile_seconds": compile_seconds,
        "backend_start_seconds": start_seconds,
        "member_steps_per_s": steps / seconds,
        "trajectories_per_s": members / seconds,
        "bytes_per_member": float(res.bytes_per_member.mean()),
        "bytes_per_member_max": float(res.bytes_per_member.max()),
        "peak_rss_bytes": peak_rss_bytes(),
        "dtype": dtype,
        "arch": arch,
        "threads": threads,
        "layout": res.layout,
        "lyapunov": lyapunov,
        "lanes": LANES[dtype] if res.layout == "lanes" else 1,
        "T": T,
        "h": h,
        "status_ok": int((res.status == Status.OK).sum()),
        "norm_drift_max": float(np.max(res.norm_drift)),
        "machine": machine(),
    }
