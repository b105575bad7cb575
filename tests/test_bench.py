"""``delaymap bench`` output, and the lane kernel's promise that lane-mates do not matter.

Speed itself is measured by ``benchmarks/``, not asserted here.
"""

from __future__ import annotations

import json
import time

import numpy as np
import pytest
from conftest import PAPER_INERTIA

from delaymap import integrate_ensemble, make_members
from delaymap.bench import standard_members
from delaymap.cli import main
from delaymap.layout_lanes import lane_layout
from delaymap.plan import plan_steps

BENCH_KEYS = {"members", "member_steps", "seconds", "compile_seconds", "member_steps_per_s",
              "bytes_per_member", "dtype", "arch", "threads"}


def test_bench_cli_json_keys_and_sanity(capsys):
    t0 = time.perf_counter()
    assert main(["bench", "--members", "64", "--T", "2", "--json"]) == 0
    wall = time.perf_counter() - t0
    out = json.loads(capsys.readouterr().out)
    assert BENCH_KEYS <= set(out)
    assert out["members"] == 64 and out["dtype"] == "float64" and out["arch"] == "cpu"
    assert out["layout"] == "lanes" and out["lanes"] == 8
    expected_steps = plan_steps(standard_members(64).tau, 2.0, 0.01).member_steps
    assert out["member_steps"] == expected_steps
    # The timed call is one of three inside the command: shorter than the command's wall time.
    assert 0 < out["seconds"] < wall and 0 <= out["compile_seconds"] < wall
    assert out["member_steps_per_s"] > out["member_steps"] / wall
    assert out["threads"] >= 1 and out["bytes_per_member"] > 0
    assert out["status_ok"] == 64 and out["norm_drift_max"] < 1e-8


def test_bench_scalar_layout(capsys):
    assert main(["bench", "--members", "16", "--T", "1", "--layout", "scalar", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["layout"] == "scalar" and out["lanes"] == 1 and out["status_ok"] == 16


def test_bench_cli_rejects_bad_members(capsys):
    assert main(["bench", "--members", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "members = 0" in err[0]


def _features(res, idx):
    return [res.final_state[idx], res.window_angle[idx], res.crossings[idx],
            res.crossing_count[idx], res.norm_drift[idx], res.last_window_max_abs[idx],
            res.status[idx]]


@pytest.mark.parametrize("dtype", ["float64", "float32"])
def test_lane_mates_do_not_change_a_member(dtype):
    """Every feature of a member is bit-identical whatever shares its SIMD group.

    Members with N and N + 1 delay steps share groups, lanes finish at different steps (the
    final, shorter step falls on different k), tau = 0 and tau < h are mixed in; subsets and
    permutations put each member beside other mates and in other lanes.
    """
    rng = np.random.default_rng(11)
    n = 40
    tau = np.concatenate([[0.0, 0.0, 0.004, 0.013], rng.choice([0.05, 0.055, 0.3], 12),
                          rng.uniform(0.01, 0.6, n - 16)])
    members = make_members(tau=tau, alpha=rng.uniform(0.05, 0.6, n), m=rng.uniform(0.5, 2.5, n),
                           inertia=PAPER_INERTIA, eps=rng.uniform(0.01, 0.3, n),
                           psi=rng.uniform(0, 6, n))
    kw = dict(T=7.3, h=0.01, dtype=dtype, n_windows=6)
    whole = integrate_ensemble(members, **kw)
    lay = lane_layout(whole.plan, 8)
    nd = whole.plan.delay_steps[lay.member]
    assert (nd.min(axis=1) < nd.max(axis=1)).any()  # some group mixes N and N + 1
    for _ in range(3):
        pick = rng.permutation(n)[: rng.integers(5, n)]
        part = integrate_ensemble(members.take(pick), **kw)
        for a, b in zip(_features(part, slice(None)), _features(whole, pick), strict=True):
            np.testing.assert_array_equal(a, b)
