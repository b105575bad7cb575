"""Where survey chunks run: in this process, or as tasks on a Dask distributed cluster.

A chunk is a set of member ids of a :class:`~delaymap.spec.SurveySpec`; :func:`compute_chunk`
integrates and classifies it and returns its rows. Executors call it for every pending chunk and
hand each finished frame to ``sink(k, frame)`` in the driver process, which writes it
atomically; so the driver alone touches the survey directory and a cluster needs no shared
filesystem. Both executors run the same function with the same kernels, and every member is
integrated independently of its chunk-mates, so a Dask run gives the same rows as a local one.

- :class:`LocalExecutor`: chunks one after the other; stops after the current kernel block when
  ``stop`` is set (Ctrl-C / SIGTERM), and reports progress after every block.
- :class:`DaskExecutor`: one task per chunk on ``distributed`` (a LocalCluster of worker
  processes, one thread each, when no scheduler address is given). Each worker process starts
  Taichi once (lazily, :func:`delaymap.backend.ensure_backend`) and reuses its compiled kernels.
  A task whose worker dies is rescheduled by the scheduler; one that raises is retried
  :data:`DASK_RETRIES` times. On ``stop`` the pending tasks are cancelled and the ones in flight
  abandoned (their chunks are recomputed on resume).
"""

from __future__ import annotations

import os
import signal
import threading
import time
from collections.abc import Callable

import numpy as np
import pandas as pd

from .classify import classify
from .errors import bad_value
from .integrate import integrate_ensemble
from .members import make_members
from .spec import SurveySpec

# Retries of a chunk task that raised (a killed worker is rescheduled by the scheduler itself,
# up to distributed's ``scheduler.allowed-failures``).
DASK_RETRIES = 3
# How often [s] the driver looks for finished tasks and for a stop request.
DASK_POLL_S = 0.2

Sink = Callable[[int, pd.DataFrame], None]
Advance = Callable[[int], None]


def compute_chunk(
    spec: SurveySpec,
    member_ids: np.ndarray,
    *,
    should_stop: Callable[[], bool] | None = None,
    on_block: Advance | None = None,
) -> pd.DataFrame | None:
    """Integrate and classify the members ``member_ids`` (int array, shape (n,)) of ``spec``.

    Args:
        should_stop: polled after every kernel block; True stops the chunk (returns None).
        on_block: called after every block with the member-steps done since the last call.

    Returns:
        One row per member, in the order of ``member_ids``: member_id, the member columns,
        the features of :meth:`EnsembleResult.features_frame` and the classifier's columns;
        or None when stopped early.
    """
    table = spec.members(member_ids)
    done = [0]

    def callback(p) -> bool:
        if on_block is not None:
            on_block(p.member_steps_done - done[0])
            done[0] = p.member_steps_done
        return bool(should_stop is not None and should_stop())

    result = integrate_ensemble(
        make_members(table), T=spec.T, h=spec.h, dtype=spec.dtype, arch=spec.arch,
        n_windows=spec.n_windows, n_crossings=spec.n_crossings, callback=callback,
    )
    if result.stopped_early:
        return None
    labels = classify(result, spec.classifier_config())
    return pd.concat([table[["member_id"]], result.features_frame(), labels], axis=1)


class LocalExecutor:
    """Run the chunks one after the other in this process."""

    name = "local"
    concurrency = 1

    def run(self, spec: SurveySpec, chunks: dict[int, np.ndarray], sink: Sink,
            stop: threading.Event, advance: Advance) -> None:
        """Compute every chunk of ``chunks`` ({k: member ids}) in order of k, until ``stop``."""
        for k in sorted(chunks):
            if stop.is_set():
                return
            frame = compute_chunk(spec, chunks[k], should_stop=stop.is_set, on_block=advance)
            if frame is None:
                return
            sink(k, frame)


class DaskExecutor:
    """Run the chunks as tasks on dask.distributed.

    Args:
        scheduler: address of a running scheduler ("tcp://host:8786"); None starts a
            LocalCluster of ``workers`` processes (default: one per CPU core).
        workers: worker processes of the LocalCluster (only without ``scheduler``).
    """

    name = "dask"

    def __init__(self, scheduler: str | None = None, workers: int | None = None) -> None:
        if scheduler is not None and workers is not None:
            raise bad_value("workers", workers, "left out when a scheduler address is given "
                            "(the cluster has its own workers)")
        if scheduler is not None and not (isinstance(scheduler, str) and scheduler.strip()):
            raise bad_value("scheduler", scheduler, "an address such as tcp://host:8786")
        if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)
                                    or workers < 1):
            raise bad_value("workers", workers, "an integer >= 1")
        self.scheduler = scheduler
        self.workers = workers or (None if scheduler else os.cpu_count() or 1)

    @property
    def concurrency(self) -> int:
        """Chunks in flight at once on this machine (for the default memory budget)."""
        return self.workers or 1

    def run(self, spec: SurveySpec, chunks: dict[int, np.ndarray], sink: Sink,
            stop: threading.Event, advance: Advance) -> None:
        """Submit every chunk as a task; write each result as it completes, until ``stop``."""
        from distributed import Client, LocalCluster, as_completed

        cluster = None
        if self.scheduler is None:
            threads = max(1, (os.cpu_count() or 1) // self.workers)
            # Ctrl-C reaches the whole process group; the driver alone handles it. Worker
            # processes spawned meanwhile inherit SIG_IGN; restarted ones get the plugin.
            previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if _in_main() else None
            try:
                cluster = LocalCluster(
                    n_workers=self.workers, threads_per_worker=1, processes=True,
                    dashboard_address=None, env={"DELAYMAP_THREADS": str(threads)},
                )
            finally:
                if previous is not None:
                    signal.signal(signal.SIGINT, previous)
        try:
            client = Client(cluster if cluster is not None else self.scheduler)
        except OSError as exc:
            if cluster is not None:
                cluster.close()
            raise bad_value("scheduler", self.scheduler, f"a reachable Dask scheduler ({exc})")\
                from None
        if cluster is not None:
            client.register_plugin(_ignore_sigint_plugin())
        try:
            futures = {
                client.submit(compute_chunk, spec, chunks[k], key=f"delaymap-chunk-{k:05d}-"
                              f"{spec.hash()}-{os.getpid()}-{time.time_ns()}", pure=False,
                              retries=DASK_RETRIES): k
                for k in sorted(chunks)
            }
            pending = as_completed(futures)
            while not pending.is_empty():
                if stop.is_set():
                    client.cancel(list(futures))
                    return
                for fut in pending.next_batch(block=False):
                    frame = fut.result()
                    sink(futures[fut], frame)
                    advance(int(frame["steps"].sum()))
                    fut.release()
                time.sleep(DASK_POLL_S)
        finally:
            client.close()
            if cluster is not None:
                cluster.close()


def _in_main() -> bool:
    return threading.current_thread() is threading.main_thread()


def _ignore_sigint_plugin():
    """A WorkerPlugin that makes a LocalCluster worker process ignore SIGINT."""
    from distributed import WorkerPlugin

    class IgnoreSigint(WorkerPlugin):
        name = "delaymap-ignore-sigint"

        def setup(self, worker) -> None:
            if _in_main():
                signal.signal(signal.SIGINT, signal.SIG_IGN)

    return IgnoreSigint()
