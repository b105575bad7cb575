"""Wall time and peak resident memory of a command and every process it starts.

    python benchmarks/tree_memory.py [--every 0.5] -- delaymap survey --out /tmp/s

A survey with a continuation stage draws its report in a second process
(:mod:`delaymap.report_worker`), whose memory ``/usr/bin/time`` does not count: this samples
the resident set of the command's whole process tree (psutil) every ``--every`` seconds and
prints the wall time, the peak of the tree's sum and the peak of the command's own process,
each with the time it was sampled (and the command's own share at the tree's peak), so that a
peak can be placed in a stage. Sampling misses peaks shorter than the interval.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time

import psutil


def tree_rss(proc: psutil.Process) -> tuple[int, int]:
    """(resident bytes of ``proc`` and its descendants together, of ``proc`` alone)."""
    own = proc.memory_info().rss
    total = own
    for child in proc.children(recursive=True):
        try:
            total += child.memory_info().rss
        except psutil.NoSuchProcess:
            pass
    return total, own


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--every", type=float, default=0.5, help="sampling interval [s]")
    p.add_argument("command", nargs=argparse.REMAINDER, help="the command, after --")
    args = p.parse_args(argv)
    command = args.command[1:] if args.command[:1] == ["--"] else args.command
    if not command:
        p.error("give the command after --")
    t0 = time.perf_counter()
    child = subprocess.Popen(command)
    proc = psutil.Process(child.pid)
    peak_total = peak_own = 0
    at_total = at_own = own_then = 0.0  # when each peak was sampled [s]; the own at the tree's
    while child.poll() is None:
        try:
            total, own = tree_rss(proc)
        except psutil.NoSuchProcess:
            break
        now = time.perf_counter() - t0
        if total > peak_total:
            peak_total, at_total, own_then = total, now, own
        if own > peak_own:
            peak_own, at_own = own, now
        time.sleep(args.every)
    status = child.wait()
    wall = time.perf_counter() - t0
    print(f"tree_memory: status {status}, wall {wall:.1f} s, peak resident memory of the "
          f"process tree {peak_total / 1e9:.2f} GB at {at_total:.0f} s (the command's own "
          f"process then {own_then / 1e9:.2f} GB), of the command's own process "
          f"{peak_own / 1e9:.2f} GB at {at_own:.0f} s (sampled every {args.every:g} s)",
          file=sys.stderr)
    return status


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
