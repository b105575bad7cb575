"""The scalar kernel layout's driver (GPU arches; also runs on arch=cpu): one member per
thread, the ring buffers of all members in one flat table with per-member offsets
(:mod:`delaymap.kernels.scalar`)."""

from __future__ import annotations

import numpy as np

from .backend import started_arch
from .grid_point import history_nodes
from .layouts import (
    LaunchInputs,
    RawFeatures,
    decode,
    feature_tables,
    float_table,
    item_size,
    launch_blocks,
    recording_table,
    state_table,
    tangent_tables,
)
from .status import Status


def run_scalar(inp: LaunchInputs) -> RawFeatures:
    """One member per thread (GPU arches; also runs on arch=cpu)."""
    import taichi as ti

    from .kernels.scalar import get_scalar_kernel
    from .kernels.tables import ACCUMULATORS, INT_PARAMS, SCALAR_RING, WINDOW_TRACK

    STATE, TANGENT_ROW, width = inp.tables.state, inp.tables.tangent_row, inp.tables.ring_width
    kern = get_scalar_kernel(inp.dtype, inp.model, inp.lyapunov)
    np_dt = np.float64 if inp.dtype == "float64" else np.float32
    ti_dt = ti.f64 if inp.dtype == "float64" else ti.f32
    plan = inp.plan
    n = inp.params.shape[0]
    fp = float_table(inp, kern.float_params)
    rec_slot = np.full(n, -1, dtype=np.int64)
    rec_slot[list(inp.record)] = np.arange(len(inp.record))
    ip = np.zeros((n, INT_PARAMS.size + SCALAR_RING.size), dtype=np.int64)
    ip[:, INT_PARAMS.at("delay")] = plan.delay_steps
    ip[:, INT_PARAMS.at("steps")] = plan.steps
    ip[:, INT_PARAMS.at("rec")] = rec_slot
    first = inp.first_steps()
    ip[:, INT_PARAMS.at("first")] = first
    ip[:, INT_PARAMS.size + SCALAR_RING.at("offset")] = plan.offset
    ip[:, INT_PARAMS.size + SCALAR_RING.at("ring")] = np.maximum(plan.buffer_rows, 1)
    state = state_table(inp)
    acc = np.zeros((n, ACCUMULATORS.size))
    acc[:, ACCUMULATORS.at("key")] = inp.key0
    acc[:, ACCUMULATORS.at("qmin")] = inp.q0
    acc[:, ACCUMULATORS.at("qmax")] = inp.q0
    acc[:, ACCUMULATORS.at("t_stop")] = np.nan
    total_rows = int(plan.buffer_rows.sum())
    buf = tbuf = None
    if inp.start is not None and total_rows:
        s_member, _, s_node = history_nodes(inp.start.node, plan.delay_steps)
        s_rows = plan.offset[s_member] + np.mod(s_node, plan.buffer_rows[s_member])
        buf = np.zeros((total_rows, width))
        buf[s_rows] = inp.start.history()
        if inp.lyapunov:
            tbuf = np.zeros((total_rows, TANGENT_ROW.size))
            tbuf[s_rows] = inp.start.tangent_history()
    host = {
        "fp": fp, "ip": ip, "state": state, "buf": buf, "win_key": None, "acc": acc,
        "wtrack": np.zeros((n, WINDOW_TRACK.size), dtype=np.int64),
        "cross_t": np.full((n, inp.n_crossings), np.nan),
        "cross_n": np.zeros(n, dtype=np.int64),
        "status": np.full(n, int(Status.OK), dtype=np.int64), "rec": recording_table(inp),
    }
    tstate, lyf = tangent_tables(inp)
    att, sec = feature_tables(inp)
    host.update(tstate=tstate, tbuf=tbuf, lyf=lyf, att=att, sec=sec,
                cross3_n=np.zeros(n, dtype=np.int64))  # kernel argument order
    tan_rows = max(total_rows, 1) if inp.lyapunov else 1
    zero_shapes = {"buf": (max(total_rows, 1), width), "win_key": (n, inp.n_windows),
                   "tbuf": (tan_rows, TANGENT_ROW.size)}
    # On the CPU the kernel reads and writes host arrays in place (Taichi passes their
    # pointers): no device tables, and none of the copy launches in and out. Elsewhere each
    # table is a Taichi ndarray on the device.
    on_host = started_arch() == "cpu"
    dev = {}
    for name, a in host.items():
        if a is None:  # zeroed: no host copy of the history
            dev[name] = (np.zeros(zero_shapes[name], dtype=np_dt) if on_host
                         else ti.ndarray(ti_dt, shape=zero_shapes[name]))
            continue
        is_int = a.dtype.kind == "i"
        table = np.array(a, dtype=np.int32 if is_int else np_dt, order="C")  # our own copy
        if not on_host:
            nd = ti.ndarray(ti.i32 if is_int else ti_dt, shape=a.shape)
            nd.from_numpy(table)
            table = nd
        dev[name] = table
    args = list(dev.values())

    def read(name: str) -> np.ndarray:
        return dev[name] if on_host else dev[name].to_numpy()

    def launch(k0, k1):
        kern.advance(k0, k1, inp.T, inp.t_start, inp.n_windows, inp.record_stride, *args)

    with kern.compiling():
        stopped = launch_blocks(launch, plan, inp.block_steps, inp.callback, first)
    ti.sync()
    out = {k: read(k) for k in ("state", "acc", "wtrack", "win_key", "cross_t", "cross_n",
                                "status", "rec", "lyf", "att", "sec", "cross3_n", "tstate")}
    history = tangent_history = None
    if inp.resumable:
        # Ring row of each grid-point history node (member i's node j: offset_i + j mod L_i)
        h_member, _, h_node = history_nodes(np.maximum(plan.steps - 1, 0), plan.delay_steps)
        h_rows = plan.offset[h_member] + np.mod(h_node, np.maximum(plan.buffer_rows, 1)[h_member])
        history = read("buf")[h_rows].astype(np.float64)
        if inp.lyapunov:
            tangent_history = read("tbuf")[h_rows].astype(np.float64)
    item = item_size(inp.dtype)
    fixed = item * (fp.shape[1] + STATE.size + ACCUMULATORS.size + inp.n_windows
                    + inp.n_crossings + att.shape[1] + sec.shape[1]) + 4 * (
                        ip.shape[1] + WINDOW_TRACK.size + 3)
    row_values = width + (TANGENT_ROW.size if inp.lyapunov else 0)
    tangent_fixed = item * (host["tstate"].shape[1] + host["lyf"].shape[1]) if inp.lyapunov else 0
    bpm = plan.buffer_rows * row_values * item + fixed + tangent_fixed
    f64, i64 = np.float64, np.int64
    return decode(inp, out["state"].astype(f64), out["acc"].astype(f64),
                   out["wtrack"].astype(i64), out["win_key"].astype(f64),
                   out["cross_t"].astype(f64), out["cross_n"].astype(i64),
                   out["status"].astype(i64), out["rec"].astype(f64), stopped, bpm,
                   out["lyf"].astype(f64) if inp.lyapunov else None, out["att"].astype(f64),
                   out["sec"].astype(f64), out["cross3_n"].astype(i64), history,
                   out["tstate"].astype(f64), tangent_history)
