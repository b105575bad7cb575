"""The overnight preset's time and memory, from a systematic sample of its grid (issue 23, item 6).

    python benchmarks/overnight_estimate.py [--tau-every 8] [--alpha-every 5] [--m-every 5]

Runs the overnight preset's spec (``delaymap survey --preset overnight``: exponents, the fate
horizon, refinement, continuation) on every k-th delay, alpha and m of its grid, end to end in
a fresh child process (into a temporary folder, report included), timing each stage and reading
the child's peak resident memory (VmHWM). Each stage is then scaled to the full grid by what it
grows with:

- the grid (chunks, fate horizon): members; the error sample: nothing (a fixed sample); the
  secondary check: rows;
- refinement: its own members, counted in the sample's manifest, times (full rows / sample
  rows) (a row's boundaries are not thinned by a sparser tau axis, but a sparser axis needs
  more levels to reach the same bracket: the preset's K levels on the sample give brackets
  k times wider, so this is an underestimate by at most the log2(k) levels it would need);
- continuation: rows x followed delays (every row, every ``continuation_stride``-th delay);
- the report: not scaled but measured at full size, on a synthetic store of the whole preset
  grid (:mod:`delaymap.synthetic`, as ``benchmarks/report_memory.py`` does): wall and peak
  resident memory of ``delaymap report`` in a child process.

Prints each stage's sample time (and its time inside kernel launches) and its full-grid
estimate, the sum against the target (8 h on 2 cores), the sample's peak memory, and the
estimates for a 16-core node (kernel time over 8x the cores, the Python between launches as
measured) and for Dask over 4 such nodes (the grid's chunks on the workers; refinement,
checks, continuation and report in the driver process).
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
from delaymap import layout_lanes, layout_scalar, survey as S, report as R
from delaymap.layouts import launch_blocks
from delaymap.spec import load_spec

spec = load_spec(sys.argv[1])
times, kernel, stage = {}, {}, ["other"]

def timed(name, fn):
    def run(*a, **k):
        t0, stage[0] = time.perf_counter(), name
        try:
            return fn(*a, **k)
        finally:
            times[name] = times.get(name, 0.0) + time.perf_counter() - t0
            stage[0] = "other"
    return run

def timed_launch_blocks(launch, plan, block_steps, callback, first):
    def one(k0, k1):
        t0 = time.perf_counter()
        launch(k0, k1)
        kernel[stage[0]] = kernel.get(stage[0], 0.0) + time.perf_counter() - t0
    return launch_blocks(one, plan, block_steps, callback, first)

layout_lanes.launch_blocks = layout_scalar.launch_blocks = timed_launch_blocks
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
print(json.dumps({"times": times, "kernel": kernel}))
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
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from report_memory import report_peak

    from delaymap.choices import PRESETS
    from delaymap.spec import load_spec
    from delaymap.survey_continuation import continuation_delays
    from delaymap.synthetic import write_synthetic_store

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
        got = json.loads(done.stdout.strip().splitlines()[-1])
        times, kernel = got["times"], got["kernel"]
        manifest = json.loads(Path(f"{tmp}/run/manifest.json").read_text())
        spec_full, spec_sample = load_spec(str(full)), load_spec(str(spec_path))
        write_synthetic_store(spec_full, Path(tmp) / "synthetic")
        report_mb, report_s = report_peak(Path(tmp) / "synthetic")
    members_full = spec_full.n_members
    members_sample = spec_sample.n_members
    rows_full = len(axes_full["alpha"]) * len(axes_full["m"]) * len(spec_full.inertia)
    rows_sample = len(axes["alpha"]) * len(axes["m"]) * len(spec_sample.inertia)
    levels = manifest.get("refine", {}).get("levels", {})
    refined = sum(int(rec.get("members", 0)) for rec in levels.values())
    cont_full = rows_full * len(continuation_delays(spec_full))
    cont_sample = rows_sample * len(continuation_delays(spec_sample))
    per_members = members_full / members_sample
    per_rows = rows_full / rows_sample
    scale = {
        "_run_chunks": per_members, "write_error_sample": 1.0,
        "write_secondary_check": per_rows, "report": report_s / max(times["report"], 1e-9),
        "_run_levels": per_rows, "write_continuation": cont_full / cont_sample,
    }
    print(f"overnight preset {full.name}: {members_full:,} members, {rows_full} rows; sample "
          f"every {every}: {members_sample:,} members, {rows_sample} rows, {refined:,} "
          f"refinement members; sample wall {wall:.0f} s (child {times['total']:.0f} s), "
          f"peak resident memory {times['peak_kb'] / 1024:.0f} MB")
    est, est_kernel = {}, {}
    for name, k in scale.items():
        t, kt = times.get(name, 0.0), kernel.get(name, 0.0)
        est[name], est_kernel[name] = t * k, kt * k
        print(f"  {name:22s} sample {t:7.1f} s (kernels {kt:6.1f} s) x {k:6.1f} -> full "
              f"{est[name] / 3600:5.2f} h")
    other = times["total"] - sum(times.get(n, 0.0) for n in scale)
    total = sum(est.values()) + other
    print(f"  {'other':22s} sample {other:7.1f} s (not scaled)")
    verdict = "met" if total <= 8 * 3600 else "MISSED"
    print(f"the report at full size (synthetic store of the whole grid): {report_s:.0f} s, peak "
          f"resident memory {report_mb:.0f} MB")
    print(f"estimate, this machine (2 cores): {total / 3600:.2f} h (target <= 8 h: {verdict})")
    # 16 cores: the kernels' threads over 8x the cores, the Python between launches as it is.
    node = sum(est_kernel.values()) / 8 + (total - sum(est_kernel.values()))
    # Dask over 4 such nodes: the chunks (kernels and their Python) on the workers; the
    # refinement levels, checks, continuation and report in the driver as on one node.
    chunks = est["_run_chunks"]
    driver = node - (est_kernel["_run_chunks"] / 8 + chunks - est_kernel["_run_chunks"])
    dask = driver + (est_kernel["_run_chunks"] / 8 + chunks - est_kernel["_run_chunks"]) / 4
    print(f"estimate, one 16-core node (kernels over 8x the cores, the Python between "
          f"launches not): {node / 3600:.2f} h; Dask over 4 such nodes (the grid's chunks on "
          f"the workers, the rest in the driver): {dask / 3600:.2f} h")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
