"""Where the default survey's wall time goes, stage by stage (issue 23, item 2).

    python benchmarks/survey_stages.py [--against COMMIT]

Runs the default survey once, report included, in this fresh process (into a temporary
folder), and prints for each stage of :func:`delaymap.survey.run_survey` its wall time, the
time inside its kernel launches (``layouts.launch_blocks``'s ``launch`` calls, as
``survey_overhead.py`` times them) and this process's CPU time (all threads): the grid's
chunks with their fate horizons, the refinement levels, the error sample, the secondary
check, the continuation stage (and inside it the Floquet kinds,
:func:`delaymap.continuation.floquet_kinds`), and how long this process then waits for the
report's worker process (:class:`delaymap.report_worker.BackgroundReport`): the part of the
report that outlasts the stage. With ``--against COMMIT`` it runs COMMIT's tree first, then
this tree, each in a fresh process (``tree_import.py``; numba's disk cache shared as in
``survey_overhead.py``).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from survey_overhead import KERNEL_S, cpu_s, timed_launch_blocks

STAGES = ("_run_chunks", "_run_levels", "write_error_sample", "write_secondary_check",
          "_continuation_stage")


def timed(module, name: str, rows: list):
    """Replace ``module.name`` by a wrapper appending (name, wall, launches, CPU) to ``rows``."""
    real = getattr(module, name)

    def wrapper(*args, **kwargs):
        t0, k0, c0 = time.perf_counter(), KERNEL_S[0], cpu_s()
        try:
            return real(*args, **kwargs)
        finally:
            rows.append((name, time.perf_counter() - t0, KERNEL_S[0] - k0, cpu_s() - c0))

    setattr(module, name, wrapper)


def run() -> None:
    """One default survey with the stages timed (see the module docstring)."""
    from delaymap import continuation, layout_lanes, layout_scalar, report_worker, survey
    from delaymap.spec import load_spec

    layout_lanes.launch_blocks = timed_launch_blocks
    layout_scalar.launch_blocks = timed_launch_blocks
    rows: list = []
    for name in STAGES:
        timed(survey, name, rows)
    timed(continuation, "floquet_kinds", rows)
    timed(report_worker.BackgroundReport, "finish", rows)
    with tempfile.TemporaryDirectory() as tmp:
        t0, c0 = time.perf_counter(), cpu_s()
        survey.run_survey(load_spec().replace(out=str(Path(tmp) / "run")), progress=False)
        wall, cpu = time.perf_counter() - t0, cpu_s() - c0
    labels = {"finish": "waiting for the report's worker", "floquet_kinds": "  of it Floquet kinds"}
    order = {n: k for k, n in enumerate((*STAGES[:4], "_continuation_stage", "floquet_kinds",
                                         "finish"))}
    for name, w, k, c in sorted(rows, key=lambda r: order[r[0]]):
        print(f"{labels.get(name, name):32s} wall {w:6.1f} s, in launches {k:6.1f} s, "
              f"CPU {c:6.1f} s")
    print(f"{'default survey':32s} wall {wall:6.1f} s, in launches {KERNEL_S[0]:6.1f} s, "
          f"CPU {cpu:6.1f} s (this process)", flush=True)


def against(commit: str) -> None:
    """This benchmark for ``commit``'s tree, then for this tree, each in a fresh process."""
    from tree_import import PREAMBLE, export, share_numba_cache

    code = PREAMBLE + (f"sys.path.insert(0, {str(Path(__file__).parent)!r})\n"
                       f"import runpy\nsys.argv = [{__file__!r}]\n"
                       f"runpy.run_path({__file__!r}, run_name='__main__')\n")
    with tempfile.TemporaryDirectory() as tmp:
        tree = export(commit, Path(tmp) / "tree")
        share_numba_cache(tree)
        for label, root in ((commit, str(tree)), ("this tree", "")):
            print(f"== {label}", flush=True)
            subprocess.run([sys.executable, "-c", code, root], check=True)


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--against", metavar="COMMIT", help="run for COMMIT's tree first")
    args = p.parse_args(argv)
    if args.against:
        against(args.against)
    else:
        from delaymap.host_memory import no_hugepage_advice

        no_hugepage_advice()
        run()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
