"""Continuation in tau: follow the attractor reached at one delay to the next, up and down.

One entry point, :func:`continue_in_tau`. For every row (alpha, m, I1, I2, I3, eps, psi) and a
sorted list of delays tau_0 < ... < tau_(n-1), a sweep runs one member per delay in order (up:
tau_0 first; down: tau_(n-1) first). The first member of a sweep starts from the survey's
constant history (eps away from +e1); every later member starts from the last delay segment of
the attractor its predecessor reached, stretched in time to the new delay
(:func:`delaymap.integrate.integrate_from_orbit`). A member that returned to +e1 holds no
perturbation to grow, so its successor starts from the constant history again ("fresh"); one
at rest on another principal axis (-e1, +-e2, +-e3) holds none either (round-off would take
hundreds of time units to show an instability), so its successor starts from the constant
history tilted by the row's eps from that axis ("tilted", :func:`tilted_start`): it returns to
the rest where that rotation is still stable and leaves it where it is not.

Every (row, direction) is one lane, and the lanes' members at step j of their sweeps run
together (the members are independent): those seeded by a constant history in one launch, those
seeded from an orbit in another (:func:`delaymap.integrate.integrate_from_orbits`, each from
its own predecessor's run). A sweep of n delays costs n steps of launches, each
of 2 to ``max_blocks`` blocks of length ``span``: block 1 from the seed, then blocks continued
from where the last stopped (:func:`delaymap.integrate.continue_ensemble`) until two successive
blocks name the same fate (:func:`delaymap.horizon.fates_agree`: name, period, orbit extremes,
lambda1) or max_blocks; the member's fate, exponents and seed for the next delay are those of
its last block. The two largest Lyapunov exponents are always integrated (lambda2 -> 0 where
the followed cycle bifurcates).

A step is "followed" when its fate family (:func:`delaymap.attractor.fate_family`, mirror
images alike) is that of the last attractor followed, "jumped" when not (the followed attractor
is lost between the two delays), "unsettled" for an open fate (growing, not settled: no
attractor named; the next step is still seeded from its orbit), "start" for a sweep's first
member and a fresh restart. The tables of losses
and of the primary cycle's loss of stability are built from the steps by
:mod:`delaymap.continuation_tables`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from .continuation_tables import OPEN_FATES, PRIMARY_FAMILY
from .validation import bad_value, choice, finite_array, int_at_least, positive_finite

DIRECTIONS = ("up", "down", "both")
# The seed of a member that starts from a constant history tilted from the equilibrium its
# predecessor rests on (an exact rest holds no perturbation to grow; see the module).
TILTED = "tilted"
# Default block length [time] and most blocks per step.
SPAN = 300.0
MAX_BLOCKS = 4
# Columns of the steps table (continuation.csv), one row per (row, direction, step).
STEP_COLUMNS = ["row", "alpha", "m", "I1", "I2", "I3", "eps", "psi", "direction", "step", "tau",
                "fate", "family", "label", "amplitude", "period", "lambda1", "lambda2",
                "final", "blocks", "seed", "followed"]
# The columns of a member's last block that a step reads (see settle_blocks).
ROW_COLUMNS = ("fate", "label", "amplitude", "period", "lyapunov1", "lyapunov2")


@dataclass(frozen=True)
class ContinuationResult:
    """steps: :data:`STEP_COLUMNS` (tau [time], amplitude [rad] about the orbit's axis,
    period [time], lambda1, lambda2 [1/time]); losses: where each followed attractor is lost
    and what replaces it (:data:`delaymap.continuation_tables.LOSS_COLUMNS`); primary: the
    primary cycle's loss of stability per row
    (:data:`delaymap.continuation_tables.PRIMARY_COLUMNS`)."""

    steps: pd.DataFrame
    losses: pd.DataFrame
    primary: pd.DataFrame


def continue_in_tau(
    *,
    tau,
    alpha,
    m,
    inertia=(0.8, 0.5, 0.4),
    eps: float = 0.05,
    psi: float = 0.0,
    direction: str = "both",
    span: float = SPAN,
    max_blocks: int = MAX_BLOCKS,
    h: float = 0.01,
    n_windows: int = 40,
    n_crossings: int = 128,
    arch: str = "cpu",
    config=None,
    on_step=None,
) -> ContinuationResult:
    """Follow attractors along tau for one or more rows (see the module docstring).

    Args:
        tau: the delays [time], shape (n,), n >= 2, finite, > 0, strictly increasing.
        alpha: dissipation strength [1/(angular momentum)], a number or shape (r,) (rows).
        m: |M| [angular momentum] > 0, a number or shape (r,).
        inertia: (I1, I2, I3) > 0 for every row, or shape (r, 3).
        eps, psi: the constant history's angle from +e1 and azimuth [rad], every row.
        direction: "up", "down" or "both" (each sweep starts from the constant history).
        span: block length [time] > 0; max_blocks: most blocks per step (>= 2).
        h: largest step [time] (:func:`delaymap.integrate.integrate_ensemble`, step control
            on); n_windows, n_crossings: the kernels' feature sizes; arch: the backend.
        config: a :class:`~delaymap.classifier_config.ClassifierConfig` (default one).
        on_step: None, or a callable given (steps done, steps in all) after every step of
            the sweeps (a progress bar).

    Returns:
        :class:`ContinuationResult`.

    Raises:
        DelaymapInputError: naming the parameter, its value and what is allowed.
    """
    from .classifier_config import ClassifierConfig
    from .continuation_tables import losses_table, primary_table
    from .members import make_members

    taus = _delays(tau)
    direction = choice(direction, "direction", DIRECTIONS)
    span = positive_finite(span, "span")
    max_blocks = int_at_least(max_blocks, "max_blocks", 2)
    h = positive_finite(h, "h")
    if config is not None and not isinstance(config, ClassifierConfig):
        raise bad_value("config", type(config).__name__, "a ClassifierConfig or None")
    cfg = config or ClassifierConfig()
    rows = _rows(alpha, m, inertia, eps, psi)
    dirs = ("up", "down") if direction == "both" else (direction,)
    lanes = pd.concat([rows.assign(direction=d) for d in dirs], ignore_index=True)
    n_lanes, n_tau = len(lanes), len(taus)
    opts = dict(h=h, n_windows=n_windows, n_crossings=n_crossings, arch=arch, span=span,
                max_blocks=max_blocks, cfg=cfg)
    seeds: list = [None] * n_lanes
    prev_family = [None] * n_lanes
    # per lane, read once: its columns, its cone start (eps, psi), whether it sweeps up
    lane_rows = lanes.to_dict("records")
    cone = lanes[["eps", "psi"]].to_numpy(dtype=float)
    up = (lanes["direction"] == "up").to_numpy()
    start = cone.copy()  # constant-history starts
    orbits: dict = {}  # (lane, tau) -> the primary cycle's last delay segment (up sweeps)
    out = []
    for j in range(n_tau):
        tau_j = np.where(lanes["direction"] == "up", taus[j], taus[n_tau - 1 - j])
        members = make_members(lanes.assign(tau=tau_j, eps=start[:, 0], psi=start[:, 1])[
            ["tau", "alpha", "m", "I1", "I2", "I3", "eps", "psi"]])
        frames, sources, final, blocks = run_step(members, seeds, **opts)
        for k in range(n_lanes):
            f = frames[k]
            family = _family(str(f["fate"]))
            seed = ("fresh" if seeds[k] is None else "tilted" if seeds[k] == TILTED
                    else "orbit")
            followed = ("start" if seed == "fresh" or prev_family[k] is None else
                        "unsettled" if family in OPEN_FATES else
                        "followed" if family == prev_family[k] else "jumped")
            out.append({**lane_rows[k], "step": j, "tau": float(tau_j[k]),
                        "fate": str(f["fate"]), "family": family, "label": str(f["label"]),
                        "amplitude": float(f["amplitude"]), "period": float(f["period"]),
                        "lambda1": float(f.get("lyapunov1", np.nan)),
                        "lambda2": float(f.get("lyapunov2", np.nan)), "final": bool(final[k]),
                        "blocks": int(blocks[k]), "seed": seed, "followed": followed})
            if (family == PRIMARY_FAMILY and final[k] and sources[k] is not None
                    and up[k]):
                orbits[(k, float(tau_j[k]))] = last_segment(*sources[k], float(tau_j[k]))
            returned = str(f["label"]) == "converging" or sources[k] is None
            rest = None if returned or not final[k] else _rest_axis(str(f["fate"]))
            seeds[k] = None if returned else TILTED if rest is not None else sources[k]
            start[k] = cone[k] if rest is None else tilted_start(rest, float(cone[k, 0]))
            if returned or family not in OPEN_FATES:  # an open fate names no attractor
                prev_family[k] = None if returned else family
        if on_step is not None:
            on_step(j + 1, n_tau)
    steps = pd.DataFrame(out)[STEP_COLUMNS]
    primary = floquet_kinds(primary_table(steps), lanes, orbits)
    return ContinuationResult(steps=steps, losses=losses_table(steps), primary=primary)


def last_segment(result, index: int, tau: float) -> tuple:
    """(nodes (N + 1, 3), step [time], tau [time]): member ``index``'s last delay segment in
    the run ``result`` (resumable), as :func:`delaymap.floquet.settle_cycle` takes a history."""
    grid = result.grid
    first = int(np.cumsum(grid.count)[index] - grid.count[index])
    nodes = grid.rows[first:first + int(grid.count[index]), :3].copy()
    return nodes, float(result.plan.h[index]), tau


def floquet_kinds(primary: pd.DataFrame, lanes: pd.DataFrame, orbits: dict) -> pd.DataFrame:
    """The primary table with ``kind_from``: "successor" (the kind named by what takes over),
    or "Floquet" where that said "fold" (lambda2 near 0, a distant attractor took over: a
    fold of cycles and a subcritical symmetry-breaking pitchfork look alike from the
    successor). There the cycle at tau_loss_lo, from the sweep's own orbit, gets the
    half-period map's dominant eigenvalue mu (:func:`delaymap.floquet.floquet`, an own
    integrator and variational equation): real < 0 a pitchfork, real > 0 a fold, near +-i a
    period doubling, else a torus; the successor's kind stays where the orbit there is not
    held symmetric or the Floquet route fails."""
    from .floquet import floquet

    primary = primary.copy()
    for j, r in primary.iterrows():
        if r["kind"] != "fold":
            continue
        lane = lanes.index[(lanes["alpha"] == r["alpha"]) & (lanes["m"] == r["m"])
                           & (lanes["I1"] == r["I1"]) & (lanes["I2"] == r["I2"])
                           & (lanes["I3"] == r["I3"]) & (lanes["direction"] == "up")]
        orbit = orbits.get((int(lane[0]), float(r["tau_loss_lo"]))) if len(lane) else None
        if orbit is None:
            continue
        try:
            fl = floquet(float(r["tau_loss_lo"]), float(r["alpha"]), float(r["m"]),
                         (r["I1"], r["I2"], r["I3"]), history=orbit, half_period_only=True)
        except RuntimeError:  # no cycle held there by that route
            continue
        if fl.symmetric:
            primary.loc[j, ["kind", "kind_from"]] = [fl.kind, "Floquet"]
    return primary


def run_step(members, seeds: list, *, h: float, n_windows: int, n_crossings: int, arch: str,
             span: float, max_blocks: int, cfg):
    """One step of every lane: member k (of ``members``, n lanes) starts from ``seeds[k]``
    (None: the constant history; else (result, index) of the run whose last delay segment it
    takes) and runs block after block until two agree or max_blocks. Returns (frames: per
    lane a dict of its last block's features and labels by column, sources: per lane (result, index)
    of its last block, or None where the run failed, final (n,) bool, blocks (n,) int)."""
    from .integrate import integrate_ensemble, integrate_from_orbits

    n = len(members)
    frames, sources = [None] * n, [None] * n
    final, blocks = np.zeros(n, dtype=bool), np.zeros(n, dtype=int)
    constant = np.asarray([s is None or s == TILTED for s in seeds], dtype=bool)
    for lanes in (np.flatnonzero(constant), np.flatnonzero(~constant)):
        if not lanes.size:
            continue
        sub = members.take(lanes)
        if constant[lanes[0]]:
            first = integrate_ensemble(sub, T=span, h=h, n_windows=n_windows,
                                       n_crossings=n_crossings, arch=arch, lyapunov=True,
                                       resumable=True)
        else:
            first = integrate_from_orbits([seeds[k] for k in lanes], sub, span=span, h=h,
                                          lyapunov=True)
        for local, (frame, src, ok, b) in enumerate(settle_blocks(first, cfg, span, max_blocks)):
            k = int(lanes[local])
            frames[k], sources[k], final[k], blocks[k] = frame, src, ok, b
    return frames, sources, final, blocks


def settle_blocks(first, cfg, span: float, max_blocks: int, columns=ROW_COLUMNS) -> list:
    """Per member of the run ``first``: (its last block's row of features and labels (a dict
    by column, ``columns`` only: rows of all 61 columns took 3.7 times as long to read),
    (that block's result, the member's index there) or None where its status is not ok, final
    (two successive blocks agree), blocks run), continuing blocks of ``span`` [time]."""
    from .classify import classify
    from .horizon import fates_agree
    from .integrate import continue_ensemble

    def frame(res):
        return pd.concat([res.features_frame(), classify(res, cfg)], axis=1)

    def rows(fr, at):
        return fr[[c for c in columns if c in fr.columns]].iloc[at].to_dict("records")

    n = len(first.members)
    out: list = [None] * n
    cur, prev = first, frame(first)
    sel, who = np.arange(n), np.arange(n)  # rows of cur still in play, their member numbers
    for b in range(2, max_blocks + 1):
        ok = cur.status[sel] == 0
        stopped = np.flatnonzero(~ok)  # a block's rows are read only where a member ends
        for i, row in zip(stopped, rows(prev, sel[stopped]), strict=True):
            out[who[i]] = (row, None, False, b - 1)
        sel, who = sel[ok], who[ok]
        if not sel.size:
            break
        nxt = continue_ensemble(cur, sel, T=cur.T + span)
        fr = frame(nxt)
        agree = fates_agree(prev.iloc[sel].reset_index(drop=True), fr, cfg,
                            (cur.lyapunov[sel], cur.lyapunov_spread[sel]),
                            (nxt.lyapunov, nxt.lyapunov_spread))
        last = b == max_blocks
        ending = np.arange(len(sel)) if last else np.flatnonzero(agree)
        for i, row in zip(ending, rows(fr, ending), strict=True):
            good = nxt.status[i] == 0
            out[who[i]] = (row, (nxt, i) if good else None, bool(agree[i]), b)
        keep = np.flatnonzero(~agree)
        cur, prev, sel, who = nxt, fr, keep, who[keep]
        if last or not keep.size:
            break
    return out


def delay_grid(tau_from: float, tau_to: float, num: int) -> np.ndarray:
    """``num`` evenly spaced delays [time] from tau_from (> 0) to tau_to (> tau_from),
    shape (num,), num >= 2."""
    tau_from = positive_finite(tau_from, "tau_from")
    tau_to = positive_finite(tau_to, "tau_to")
    if not tau_to > tau_from:
        raise bad_value("tau_to", tau_to, f"a delay above tau_from = {tau_from:g}")
    num = int_at_least(num, "num", 2)
    return np.linspace(tau_from, tau_to, num)


def _delays(tau) -> np.ndarray:
    """The sweep's delays: finite, > 0, strictly increasing, at least 2 (shape (n,))."""
    taus = finite_array(tau, "tau").reshape(-1)
    if taus.size < 2:
        raise bad_value("tau", taus.tolist(), "at least 2 delays")
    if (taus <= 0).any():
        raise bad_value("tau", float(taus[taus <= 0][0]), "delays > 0 (a segment to stretch)")
    if (np.diff(taus) <= 0).any():
        raise bad_value("tau", taus.tolist(), "strictly increasing delays")
    return taus


def _rows(alpha, m, inertia, eps, psi) -> pd.DataFrame:
    """The rows (alpha, m, I1, I2, I3, eps, psi) broadcast to one length, validated by
    :func:`delaymap.members.make_members` (one row number each, column ``row``)."""
    from .members import make_members

    rows = make_members(tau=1.0, alpha=alpha, m=m, inertia=inertia, eps=eps, psi=psi)
    frame = rows.to_frame().drop(columns="tau")
    return frame.assign(row=np.arange(len(frame)))


def _rest_axis(fate: str) -> str | None:
    """The axis ("+e3", "-e1", ...) of a fate at rest on a principal axis, None otherwise."""
    if fate.startswith("equilibrium ") and len(fate) == len("equilibrium +e1"):
        return fate[-3:]
    return None


def tilted_start(axis: str, eps: float) -> tuple[float, float]:
    """(eps, psi) [rad] of the constant history tilted by ``eps`` from the rotation about
    ``axis`` ("+e3", "-e1", ...), towards the next axis (e2 from e1, e3 from e2, e1 from e3):
    u = cos(eps) (+-e_j) + sin(eps) e_(j+1)."""
    j = int(axis[-1]) - 1
    u = np.zeros(3)
    u[j] = np.cos(eps) * (1.0 if axis[0] == "+" else -1.0)
    u[(j + 1) % 3] = np.sin(eps)
    return float(np.arccos(np.clip(u[0], -1.0, 1.0))), float(np.arctan2(u[2], u[1]))


def _family(fate: str) -> str:
    """The fate up to the body's half-turns (:func:`delaymap.attractor.fate_family`)."""
    from .attractor import fate_family

    return fate_family(fate)
