"""How long the command line takes to answer: ``delaymap --help`` and one short
``delaymap simulate`` (mostly kernel compilation), median of a few runs each, in fresh
processes.

    python benchmarks/cli_latency.py [RUNS]      (default 5)
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import time

COMMANDS = {
    "delaymap --help": ["--help"],
    "delaymap simulate (T = 20, one member)": ["simulate", "--alpha", "0.1", "--m", "1",
                                               "--tau", "1", "--T", "20"],
}


def main(argv: list[str]) -> int:
    runs = int(argv[0]) if argv else 5
    for name, args in COMMANDS.items():
        times = []
        for _ in range(runs):
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-m", "delaymap", *args], check=True,
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            times.append(time.perf_counter() - t0)
        print(f"{name}: median {statistics.median(times):.2f} s "
              f"(min {min(times):.2f}, max {max(times):.2f}, {runs} runs)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
