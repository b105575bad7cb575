"""How long the command line takes to answer: ``delaymap --help`` and ``delaymap simulate``
of one member (short, default, with exponents; mostly Taichi's kernel front end), median of a
few runs each, in fresh processes, against issue 23's targets (0.3 s, 1.5 s).

    python benchmarks/cli_latency.py [RUNS]      (default 5)
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import time

ONE = ["simulate", "--alpha", "0.3", "--m", "1.5", "--tau", "1"]
# (name, arguments, target [s])
COMMANDS = (
    ("delaymap --help", ["--help"], 0.3),
    ("delaymap simulate (T = 20, one member)", [*ONE, "--T", "20"], 1.5),
    ("delaymap simulate (default T = 200)", ONE, 1.5),
    ("delaymap simulate --lyapunov", [*ONE, "--lyapunov"], 1.5),
)


def main(argv: list[str]) -> int:
    runs = int(argv[0]) if argv else 5
    for name, args, target in COMMANDS:
        times = []
        for _ in range(runs):
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-m", "delaymap", *args], check=True,
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            times.append(time.perf_counter() - t0)
        med = statistics.median(times)
        print(f"{name}: median {med:.2f} s (min {min(times):.2f}, max {max(times):.2f}, "
              f"{runs} runs; target {target:g} s: {'met' if med <= target else 'MISSED'})")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
