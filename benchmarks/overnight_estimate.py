"""The overnight preset's time and memory, from a systematic sample of its grid (issue 23, item 6).

    python benchmarks/overnight_estimate.py [--tau-every 8] [--alpha-every 5] [--m-every 5]

Runs the overnight preset's spec (``delaymap survey --preset overnight``: exponents, the fate
horizon, refinement, continuation) on every k-th delay, alpha and m of its grid, end to end in
a fresh child process (into a temporary folder, report included), timing each stage and reading
the child's peak resident memory (VmHWM). Each stage is then scaled to the full grid by what it
grows with:

- the grid (chunks, fate horizon), the error sample and the secondary check: members;
- refinement: its own members, counted in the sample's manifest, times (full rows / sample
  rows) (a row's boundaries are not thinned by a sparser tau axis, but a sparser axis needs
  more levels to reach the same bracket: the preset's K levels on the sample give brackets
  k times wider, so this is an underestimate by at most the log2(k) levels it would need);
- continuation: rows x followed delays (every row, every ``continuation_stride``-th delay);
- the report: members (its streaming digest; the figures per panel, about 1 s each).

Prints each stage's sample time and its full-grid estimate, the sum against the target (8 h on
2 cores), the sample's peak memory, and the estimates for a 16-core node and for Dask over
several (the grid and refinement are chunks on workers; continuation and the report run in the
driver process, so they scale with the cores of one node only).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

CHILD = r"""
import json, sys, time
from pathlib import Path
from delaymap import survey as S, report as R
from delaymap.spec import load_spec

spec = load_spec(sys.argv[1])
times = {}

def timed(name, fn):
    def run(*a, **k):
        t0 = time.perf_counter()
        try:
            return fn(*a, **k)
        finally:
            times[name] = times.get(name, 0.0) + time.perf_counter() - t0
    return run

for name in ("_run_chunks", "_run_levels", "write_error_sample", "write_secondary_check",
             "write_continuation"):
    setattr(S, name, timed(name, getattr(S, name)))
R.write_report = timed("report", R.write_report)
t0 = time.perf_counter()
S.run_survey(spec, sys.argv[2], progress=False)
times["total"] = time.perf_counter() - t0
for line in open("/proc/self/status"):
    if line.startswith("VmHWM"):
        times["peak_kb"] = int(line.split()[1])
print(json.dumps(times))
"""


def sample_spec(full: Path, every: dict[str, int], out: Path) -> tuple[Path, dict, dict]:
    """A spec file of the preset with its grid thinned (every k-th value of each axis)."""
    import tomllib

    data = tomllib.loads(full.read_text())
    grid = data["grid"]
    axes_full, axes = {}, {}
    for name, k in every.items():
        v = grid[name]
        values = np.linspace(v["start"], v["stop"], v["num"]) if isinstance(v, dict) else \
            np.asarray(v, dtype=float)
        axes_full[name], axes[name] = values, values[::k]
    lines = [full.read_text().split("[grid]")[0], "[grid]"]
    for name, values in axes.items():
        lines.append(f"{name} = [{', '.join(repr(float(x)) for x in values)}]")
    lines.append(f"inertia = {grid['inertia']!r}")
    rest = full.read_text().split("[grid]")[1]
    rest = rest[rest.index("\n["):] if "\n[" in rest else ""
    path = out / "sample.toml"
    path.write_text("\n".join(lines) + "\n" + rest.replace("out = ", "# out = "))
    return path, axes_full, axes


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--tau-every", type=int, default=8)
    p.add_argument("--alpha-every", type=int, default=5)
    p.add_argument("--m-every", type=int, default=5)
    args = p.parse_args(argv)
    from delaymap.choices import PRESETS
    from delaymap.spec import load_spec
    from delaymap.survey_continuation import continuation_delays

    full = Path(__file__).resolve().parents[1] / "src" / "delaymap" / "data" / PRESETS["overnight"]
    every = {"tau": args.tau_every, "alpha": args.alpha_every, "m": args.m_every}
    with tempfile.TemporaryDirectory() as tmp:
        spec_path, axes_full, axes = sample_spec(full, every, Path(tmp))
        t0 = time.perf_counter()
        done = subprocess.run([sys.executable, "-c", CHILD, str(spec_path), f"{tmp}/run"],
                              capture_output=True, text=True)
        wall = time.perf_counter() - t0
        if done.returncode:
            print(done.stderr[-3000:])
            return 1
        times = json.loads(done.stdout.strip().splitlines()[-1])
        manifest = json.loads(Path(f"{tmp}/run/manifest.json").read_text())
    spec_full, spec_sample = load_spec(str(full)), load_spec(str(spec_path))
    members_full = spec_full.n_members
    members_sample = spec_sample.n_members
    rows_full = len(axes_full["alpha"]) * len(axes_full["m"]) * len(spec_full.inertia)
    rows_sample = len(axes["alpha"]) * len(axes["m"]) * len(spec_sample.inertia)
    levels = manifest.get("refine", {}).get("levels", {})
    refined = sum(int(rec.get("members", 0)) for rec in levels.values())
    cont_full = rows_full * len(continuation_delays(spec_full))
    cont_sample = rows_sample * len(continuation_delays(spec_sample))
    per_members = members_full / members_sample
    scale = {
        "_run_chunks": per_members, "write_error_sample": per_members,
        "write_secondary_check": per_members, "report": per_members,
        "_run_levels": rows_full / rows_sample,
        "write_continuation": cont_full / cont_sample,
    }
    print(f"overnight preset {full.name}: {members_full:,} members, {rows_full} rows; sample "
          f"every {every}: {members_sample:,} members, {rows_sample} rows, {refined:,} "
          f"refinement members; sample wall {wall:.0f} s (child {times['total']:.0f} s), "
          f"peak resident memory {times['peak_kb'] / 1024:.0f} MB")
    est = {}
    for name, k in scale.items():
        t = times.get(name, 0.0)
        est[name] = t * k
        print(f"  {name:24s} sample {t:8.1f} s  x {k:8.1f}  -> full {est[name] / 3600:6.2f} h")
    other = times["total"] - sum(times.get(n, 0.0) for n in scale)
    total = sum(est.values()) + other
    print(f"  {'other':24s} sample {other:8.1f} s (not scaled)")
    verdict = "met" if total <= 8 * 3600 else "MISSED"
    print(f"estimate, this machine (2 cores): {total / 3600:.2f} h (target <= 8 h: {verdict})")
    parallel = est["_run_chunks"] + est["_run_levels"] + est["write_error_sample"]
    serial = total - parallel
    print(f"estimate, one 16-core node: {(parallel / 8 + serial / 8) / 3600:.2f} h "
          f"(everything in threads over 8x the cores); Dask over 4 such nodes: "
          f"{(parallel / 32 + serial / 8) / 3600:.2f} h (chunks on 64 cores, continuation and "
          f"report on the driver's 16)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
