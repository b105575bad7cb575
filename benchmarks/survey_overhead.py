"""The default survey's wall time against its kernel time (issue 23, item 2: at most 1.3x).

    python benchmarks/survey_overhead.py [--no-report] [--against COMMIT]

Runs the default survey (``delaymap survey``'s spec, into a temporary folder) twice in this one
process. The first run's wall time is what a user waits for: Taichi's start, every kernel's
compilation, the grid, the fate horizon, the error sample, the refinement levels and the
secondary check (and the report unless ``--no-report``). The second run, into a fresh folder,
finds every kernel compiled and writes no report (so that no report process drawing beside the
continuation stage slows its launches); the time spent inside the kernel launches of its block
loops (``layouts.launch_blocks``: each ``launch`` call timed, the CPU backend returns when the
kernel is done) is the kernel time. Prints both, their parts, and the ratio, and for each run
the CPU time of this process outside the launches (all threads; unlike wall time it does not
grow when other VMs take the machine's cores, so it compares trees across noisy sittings).
Each run's CPU budget too: the launches' CPU time (and the cores they kept busy), this
process's outside them and the report's worker process's (a child, counted once it ended),
and their sum over the cores, the least wall time that much CPU work allows. The first run's
floor over the kernel time is the least wall / kernel ratio any overlap of the parts can give.
Like the CLI, it turns numpy's huge-page advice off (:mod:`delaymap.host_memory`; set
``NUMPY_MADVISE_HUGEPAGE=1`` to keep it).

With ``--against COMMIT`` it runs the whole benchmark twice, each in a fresh process, in one
sitting: first for COMMIT's tree (exported with ``git archive``, see ``tree_import.py``), then
for this tree. The exported tree gets this tree's on-disk numba cache where a module's source
is the same (``tree_import.share_numba_cache``): without it its first run paid the Floquet
loop's 4 s compilation, which this tree's warm cache does not (runs before 2026-12-21's sixth
sitting were biased so).
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from delaymap import layout_lanes, layout_scalar
from delaymap.layouts import launch_blocks
from delaymap.spec import load_spec
from delaymap.survey import run_survey

KERNEL_S = [0.0]
KERNEL_CPU_S = [0.0]


def cpu_s(who: int = resource.RUSAGE_SELF) -> float:
    """CPU seconds of this process so far, all threads (what another VM's load does not add);
    with ``who = RUSAGE_CHILDREN``, of its ended and waited-for child processes (the report's
    worker)."""
    r = resource.getrusage(who)
    return r.ru_utime + r.ru_stime


def timed_launch_blocks(launch, plan, block_steps, callback, first):
    """launch_blocks with every ``launch`` call's wall time added to KERNEL_S (and its CPU
    time to KERNEL_CPU_S)."""
    def timed(k0, k1):
        t0, c0 = time.perf_counter(), cpu_s()
        launch(k0, k1)
        KERNEL_S[0] += time.perf_counter() - t0
        KERNEL_CPU_S[0] += cpu_s() - c0

    return launch_blocks(timed, plan, block_steps, callback, first)


def cpu_budget(wall: float, launch_cpu: float, launch_wall: float, outside: float,
               report: float) -> tuple[str, float]:
    """One run's CPU seconds by part (a line), and the wall time [s] they allow at best: their
    sum over the machine's cores (every core busy from start to end). Above 1.3 times the
    kernel time that floor alone misses item 2: then only less CPU work, not better overlap of
    the parts, can meet it."""
    cores = os.cpu_count() or 1
    total = launch_cpu + outside + report
    return ((f"  CPU: launches {launch_cpu:.1f} s ({launch_cpu / max(launch_wall, 1e-9):.2f} of "
            f"{cores} cores while they run), this process outside them {outside:.1f} s, the "
            f"report's process {report:.1f} s; in all {total:.1f} s, at least "
            f"{total / cores:.1f} s of wall on {cores} cores (the run took {wall:.1f} s)"),
            total / cores)


def against(commit: str, argv: list[str]) -> int:
    """This benchmark (options ``argv``) for ``commit``'s tree, then for this tree, each in a
    fresh process."""
    from tree_import import PREAMBLE, export, share_numba_cache

    run = PREAMBLE + (f"import runpy\nsys.argv = [{__file__!r}] + sys.argv[2:]\n"
                      f"runpy.run_path({__file__!r}, run_name='__main__')\n")
    with tempfile.TemporaryDirectory() as tmp:
        tree = export(commit, Path(tmp) / "tree")
        shared, differ = share_numba_cache(tree)
        print(f"numba's disk cache shared with {commit}'s tree for {', '.join(shared) or 'none'}"
              + (f"; compiled in its first run: {', '.join(differ)}" if differ else ""))
        for label, root in ((commit, str(tree)), ("this tree", "")):
            print(f"== {label}", flush=True)
            subprocess.run([sys.executable, "-c", run, root, *argv], check=True)
    return 0


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--no-report", action="store_true")
    p.add_argument("--against", metavar="COMMIT", help="run for COMMIT's tree first")
    args = p.parse_args(argv)
    if args.against:
        return against(args.against, ["--no-report"] if args.no_report else [])
    try:  # as the CLI does (delaymap.host_memory); a tree before it keeps numpy's advice
        from delaymap.host_memory import no_hugepage_advice
    except ImportError:
        pass
    else:
        print(f"numpy's huge-page advice off: {no_hugepage_advice()}")
    layout_lanes.launch_blocks = timed_launch_blocks
    layout_scalar.launch_blocks = timed_launch_blocks
    spec = load_spec().replace(enabled=not args.no_report)
    walls, kernels, floors = [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(2):
            KERNEL_S[0] = KERNEL_CPU_S[0] = 0.0
            t0, c0, r0 = time.perf_counter(), cpu_s(), cpu_s(resource.RUSAGE_CHILDREN)
            run_survey(spec.replace(out=str(Path(tmp) / f"run{k}")), progress=False,
                       report=k == 0)
            walls.append(time.perf_counter() - t0)
            kernels.append(KERNEL_S[0])
            outside = cpu_s() - c0 - KERNEL_CPU_S[0]
            report = cpu_s(resource.RUSAGE_CHILDREN) - r0
            print(f"run {k + 1}: wall {walls[-1]:.1f} s, inside kernel launches "
                  f"{kernels[-1]:.1f} s; CPU time of this process outside them {outside:.1f} s "
                  f"(the report's process not counted)", flush=True)
            line, floor = cpu_budget(walls[-1], KERNEL_CPU_S[0], kernels[-1], outside, report)
            floors.append(floor)
            print(line, flush=True)
    if not hasattr(layout_lanes, "release_ndarrays"):  # a tree with delaymap.ndarray_pool
        from delaymap import ndarray_pool

        tables = ndarray_pool.pool()
        print(f"lane kernel tables over both runs: {tables.created} created, {tables.reused} "
              f"reused (delaymap.ndarray_pool)")
    ratio = walls[0] / kernels[1]
    print(f"default survey{' (no report)' if args.no_report else ''}: wall {walls[0]:.1f} s "
          f"(first run, fresh process), kernel time {kernels[1]:.1f} s (second run, every "
          f"kernel compiled, no report): wall / kernel = {ratio:.2f} (target <= 1.3: "
          f"{'met' if ratio <= 1.3 else 'MISSED'}); the second run's wall {walls[1]:.1f} s")
    print(f"the first run's CPU floor {floors[0]:.1f} s / kernel time = "
          f"{floors[0] / kernels[1]:.2f}: the least wall / kernel its CPU work allows")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
