"""Run a survey: chunk the grid to fit memory, run the chunks, store them, resume, report.

One entry point, :func:`run_survey`. Members are sorted by tau (stable in member_id) and cut
into consecutive chunks of at most ``chunk_size`` members whose estimated memory fits the
budget, so chunk k always holds the same members for a given spec and memory budget, and short
delays share chunks (and small ring buffers) with short delays. The layout is stored in the
manifest on the first run and reused on every resume. Chunks already on disk are skipped.

Memory per member (bytes, see :func:`member_bytes`): the kernel's share
(:func:`delaymap.integrate.bytes_per_member`: ring buffer of at most ceil(tau/h)+3 rows of 6
values, state, features) plus the host copies made while a chunk runs.

SIGINT (Ctrl-C) and SIGTERM, while :func:`run_survey` runs, stop it after the current kernel
block: finished chunks stay, the manifest says "interrupted", and :class:`SurveyInterrupted`
(a KeyboardInterrupt) tells how to resume. A second signal interrupts at once.
"""

from __future__ import annotations

import dataclasses
import os
import signal
import sys
import threading
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np

from .backend import limits
from .errors import bad_value
from .executors import DaskExecutor, LocalExecutor
from .plan import bytes_per_member, plan_steps
from .spec import SurveySpec, load_spec
from .store import SPEC_FILE, SurveyStore, versions

# Default memory budget: this fraction of the RAM available at start, shared by the chunks
# running at once (the rest for the OS, Python, Taichi and other work on the machine).
SAFE_MEMORY_FRACTION = 0.5
# Host copies of the ring buffer besides the kernel's: the float64 staging array and its cast
# to the kernel dtype (on the CPU the kernel's own copy is host memory too, counted in
# bytes_per_member).
BUFFER_HOST_COPIES = 2
# Copies of a member's result row alive at once: features frame, classifier frame, the joined
# frame and its Arrow table.
ROW_COPIES = 4
# 8-byte values per result row besides the windows and crossings (member columns, state, ...).
ROW_BASE_VALUES = 40
EXECUTORS = ("local", "dask")
DEFAULT_OUT = "results/survey"


class SurveyInterrupted(KeyboardInterrupt):
    """The survey stopped on a signal; finished chunks are kept. The message says how to resume."""


@dataclass(frozen=True)
class ChunkLayout:
    """Which members each chunk holds.

    order: member ids sorted by tau (stable), shape (n_members,); bounds: chunk k holds
    ``order[bounds[k]:bounds[k + 1]]``, shape (n_chunks + 1,); member_bytes: estimated bytes
    per member in member_id order, shape (n_members,); member_steps: steps per member.
    """

    order: np.ndarray
    bounds: np.ndarray
    member_bytes: np.ndarray
    member_steps: np.ndarray

    @property
    def n_chunks(self) -> int:
        return len(self.bounds) - 1

    def chunk(self, k: int) -> np.ndarray:
        return self.order[self.bounds[k]:self.bounds[k + 1]]

    def chunk_bytes(self) -> np.ndarray:
        """Estimated peak bytes of each chunk, shape (n_chunks,)."""
        cum = np.concatenate([[0], np.cumsum(self.member_bytes[self.order])])
        return np.diff(cum[self.bounds])


def member_bytes(spec: SurveySpec) -> tuple[np.ndarray, np.ndarray]:
    """Estimated bytes and steps per member of ``spec``, in member_id order, shapes (n,).

    Both depend on tau only, so they are computed per tau value and repeated.
    """
    tau = np.asarray(spec.tau, dtype=float)
    plan = plan_steps(tau, spec.T, spec.h)
    device = bytes_per_member(plan, spec.dtype, spec.n_windows, spec.n_crossings)
    host = BUFFER_HOST_COPIES * plan.buffer_rows * 6 * 8
    rows = ROW_COPIES * 8 * (ROW_BASE_VALUES + spec.n_windows + spec.n_crossings)
    reps = spec.n_members // len(tau)
    return (np.repeat(device + host + rows, reps).astype(np.int64),
            np.repeat(plan.steps, reps).astype(np.int64))


def plan_chunks(spec: SurveySpec, max_memory: int) -> ChunkLayout:
    """Cut the tau-sorted members into chunks of <= chunk_size members and <= max_memory bytes.

    Raises:
        DelaymapInputError: a single member needs more than ``max_memory``.
    """
    nbytes, steps = member_bytes(spec)
    if int(nbytes.max()) > max_memory:
        worst = spec.member_tau()[int(np.argmax(nbytes))]
        raise bad_value("max_memory", max_memory, f"at least {int(nbytes.max())} bytes: one "
                        f"member with tau = {worst:g} needs that much (raise --max-memory, "
                        f"or a larger h)")
    order = np.argsort(spec.member_tau(), kind="stable")
    rows = np.repeat(plan_steps(np.asarray(spec.tau), spec.T, spec.h).buffer_rows,
                     spec.n_members // len(spec.tau))[order]
    cum_bytes = np.cumsum(nbytes[order])
    cum_rows = np.cumsum(rows)
    max_rows = limits(spec.arch).max_buffer_entries
    bounds = [0]
    start, n = 0, len(order)
    while start < n:
        base_b = cum_bytes[start - 1] if start else 0
        base_r = cum_rows[start - 1] if start else 0
        stop = min(start + spec.chunk_size,
                   int(np.searchsorted(cum_bytes, base_b + max_memory, side="right")),
                   int(np.searchsorted(cum_rows, base_r + max_rows, side="right")))
        stop = max(stop, start + 1)
        bounds.append(stop)
        start = stop
    return ChunkLayout(order, np.asarray(bounds, dtype=np.int64), nbytes, steps)


def default_max_memory(concurrency: int = 1) -> int:
    """:data:`SAFE_MEMORY_FRACTION` of the available RAM, split over ``concurrency`` chunks."""
    try:
        import psutil

        avail = psutil.virtual_memory().available
    except ModuleNotFoundError:  # pragma: no cover - psutil comes with distributed
        avail = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    return int(SAFE_MEMORY_FRACTION * avail / max(concurrency, 1))


def parse_memory(value: int | str) -> int:
    """Bytes from an int or a string such as "4GB", "512 MiB"."""
    from dask.utils import parse_bytes

    if isinstance(value, bool):
        raise bad_value("max_memory", value, "bytes (an integer) or a size such as '4GB'")
    try:
        n = int(value) if isinstance(value, int) else parse_bytes(str(value))
    except (ValueError, TypeError):
        raise bad_value("max_memory", value, "bytes (an integer) or a size such as '4GB'") \
            from None
    if n <= 0:
        raise bad_value("max_memory", value, "a positive size")
    return n


def run_survey(
    spec: SurveySpec | str | Path | None = None,
    out_dir: str | Path | None = None,
    *,
    executor: str = "local",
    scheduler: str | None = None,
    workers: int | None = None,
    max_memory: int | str | None = None,
    progress: bool = True,
    report: bool = True,
) -> Path:
    """Run (or resume) a survey and write it to ``out_dir``.

    Args:
        spec: a :class:`SurveySpec`, a TOML path, or None for the embedded default survey.
        out_dir: survey directory (default: the spec's ``run.out``, else ``results/survey``).
        executor: "local" (this process) or "dask" (see :class:`DaskExecutor`).
        scheduler: Dask scheduler address (executor="dask"); None starts a LocalCluster.
        workers: LocalCluster worker processes (executor="dask", default one per core).
        max_memory: budget per chunk in bytes or as "4GB" (default:
            :func:`default_max_memory` over the chunks running at once).
        progress: show a tqdm bar on stderr (member-steps, members done, rate, ETA).
        report: write the report (:func:`delaymap.report.write_report`) at the end, if the
            spec's ``report.enabled`` allows.

    Returns:
        The survey directory.

    Raises:
        DelaymapInputError: bad arguments, a member too large for ``max_memory``, or a
            directory that holds a different survey.
        SurveyInterrupted: stopped by SIGINT/SIGTERM (finished chunks are kept).
    """
    if not isinstance(spec, SurveySpec):
        spec = load_spec(spec)
    if executor not in EXECUTORS:
        raise bad_value("executor", executor, f"one of {', '.join(EXECUTORS)}")
    if executor == "local" and (scheduler is not None or workers is not None):
        raise bad_value("executor", executor, "dask when a scheduler or workers are given")
    runner = LocalExecutor() if executor == "local" else DaskExecutor(scheduler, workers)
    budget = (parse_memory(max_memory) if max_memory is not None
              else default_max_memory(runner.concurrency))
    out = Path(out_dir if out_dir is not None else spec.out or DEFAULT_OUT)
    store = SurveyStore(out)
    manifest = store.claim(spec)
    if manifest is None:
        layout = plan_chunks(spec, budget)
        manifest = _new_manifest(spec, layout, budget)
    else:
        layout = _stored_layout(spec, manifest)
        largest = int(layout.chunk_bytes().max())
        if max_memory is not None and largest > budget:
            warnings.warn(f"resuming with the stored chunk layout: its largest chunk needs about "
                          f"{largest} bytes, more than max_memory = {budget}", stacklevel=2)
    done = store.finished_chunks()
    pending = {k: layout.chunk(k) for k in range(layout.n_chunks) if k not in done}
    session = {"started": _now(), "executor": executor, "chunks_run": 0, "status": "running"}
    manifest["sessions"].append(session)
    manifest["status"] = "running"
    store.write_manifest(manifest)
    store.write_spec(dataclasses.replace(spec, out=str(out)))

    total_steps = int(layout.member_steps.sum())
    done_steps = total_steps - sum(int(layout.member_steps[ids].sum())
                                   for ids in pending.values())
    bar = _Progress(progress, total_steps, done_steps, spec.n_members,
                    spec.n_members - sum(len(ids) for ids in pending.values()))
    t0 = time.perf_counter()

    def sink(k: int, frame) -> None:
        store.write_chunk(k, frame)
        session["chunks_run"] += 1
        bar.members_done(len(frame))

    stop = threading.Event()
    status = "failed"
    try:
        with _stop_on_signals(stop):
            runner.run(spec, pending, sink, stop, bar.advance)
        status = "interrupted" if stop.is_set() else "complete"
    except KeyboardInterrupt:
        status = "interrupted"
        raise
    finally:
        bar.close()
        finished = store.finished_chunks()
        if status == "complete" and len(finished) < layout.n_chunks:
            status = "failed"
        wall = time.perf_counter() - t0
        steps_run = bar.steps_run
        session.update(ended=_now(), status=status, wall_s=round(wall, 3),
                       member_steps=steps_run,
                       member_steps_per_s=round(steps_run / wall, 1) if wall > 0 else None)
        manifest.update(status=status, chunks_done=len(finished), ended=_now())
        store.write_manifest(manifest)
    if status == "interrupted":
        raise SurveyInterrupted(_resume_hint(out, len(finished), layout.n_chunks))
    if report and spec.report:
        from .report import write_report

        write_report(out)
    return out


def _resume_hint(out: Path, finished: int, total: int) -> str:
    return (f"survey interrupted: {finished} of {total} chunks are finished and kept in "
            f"{out}; resume with: delaymap survey {out / SPEC_FILE}")


def _new_manifest(spec: SurveySpec, layout: ChunkLayout, budget: int) -> dict[str, Any]:
    nbytes = layout.member_bytes
    tau_bytes = nbytes[:: spec.n_members // len(spec.tau)]
    return {
        "format": 1,
        "config": spec.to_dict(),
        "config_hash": spec.hash(),
        "versions": versions(),
        "arch": spec.arch,
        "dtype": spec.dtype,
        "n_members": spec.n_members,
        "member_steps_total": int(layout.member_steps.sum()),
        "chunks": {
            "count": layout.n_chunks,
            "order": "members sorted by tau, stable in member_id",
            "bounds": layout.bounds.tolist(),
            "chunk_size": spec.chunk_size,
            "max_memory": int(budget),
            "max_chunk_bytes": int(layout.chunk_bytes().max()),
        },
        "bytes_per_member": {
            "min": int(nbytes.min()), "max": int(nbytes.max()), "mean": float(nbytes.mean()),
            "by_tau": {"tau": list(spec.tau), "bytes": tau_bytes.tolist()},
            "estimate": "kernel (ring buffer, state, features) + host copies + result rows",
        },
        "started": _now(),
        "ended": None,
        "status": "running",
        "chunks_done": 0,
        "sessions": [],
    }


def _stored_layout(spec: SurveySpec, manifest: dict[str, Any]) -> ChunkLayout:
    nbytes, steps = member_bytes(spec)
    order = np.argsort(spec.member_tau(), kind="stable")
    bounds = np.asarray(manifest["chunks"]["bounds"], dtype=np.int64)
    if bounds[0] != 0 or bounds[-1] != len(order) or np.any(np.diff(bounds) <= 0):
        raise bad_value("manifest chunks.bounds", f"{len(bounds)} bounds",
                        f"increasing from 0 to {len(order)}")
    return ChunkLayout(order, bounds, nbytes, steps)


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


class _Progress:
    """tqdm bar on stderr over member-steps, with the members done as a postfix."""

    def __init__(self, enabled: bool, total_steps: int, done_steps: int,
                 n_members: int, done_members: int) -> None:
        self.steps_run = 0
        self._members = [done_members, n_members]
        self._bar = None
        if enabled:
            from tqdm.auto import tqdm

            self._bar = tqdm(total=total_steps, initial=done_steps, unit=" member-steps",
                             unit_scale=True, file=sys.stderr, desc="survey", smoothing=0.1,
                             dynamic_ncols=True)
            self._postfix()

    def advance(self, steps: int) -> None:
        self.steps_run += steps
        if self._bar is not None:
            self._bar.update(steps)

    def members_done(self, n: int) -> None:
        self._members[0] += n
        self._postfix()

    def _postfix(self) -> None:
        if self._bar is not None:
            self._bar.set_postfix_str(f"members {self._members[0]}/{self._members[1]}")

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


class _stop_on_signals:
    """Context: SIGINT/SIGTERM set ``stop`` (a second one raises KeyboardInterrupt).

    Handlers are installed only in the main thread and restored on exit.
    """

    def __init__(self, stop: threading.Event) -> None:
        self.stop = stop
        self.saved: dict[int, Callable | int | None] = {}

    def _handle(self, signum, frame) -> None:
        if self.stop.is_set():
            raise KeyboardInterrupt
        self.stop.set()
        print(f"\ndelaymap: {signal.Signals(signum).name} received, stopping after the "
              f"current block (send it again to stop at once)", file=sys.stderr)

    def __enter__(self) -> _stop_on_signals:
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self.saved[sig] = signal.signal(sig, self._handle)
        return self

    def __exit__(self, *exc) -> None:
        for sig, handler in self.saved.items():
            signal.signal(sig, handler)
