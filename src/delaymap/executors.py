"""Where survey chunks run: in this process, or as tasks on a Dask distributed cluster.

A chunk is a set of member ids of a :class:`~delaymap.spec.SurveySpec`;
:func:`delaymap.chunking.compute_chunk` integrates and classifies it and returns its rows.
Executors only execute: they call it for every pending chunk and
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

from .chunking import compute_chunk
from .errors import bad_value
from .spec import SurveySpec

# Retries of a chunk task that raised (a killed worker is rescheduled by the scheduler itself,
# up to distributed's ``scheduler.allowed-failures``).
DASK_RETRIES = 3
# How often [s] the driver looks for finished tasks and for a stop request.
DASK_POLL_S = 0.2

Sink = Callable[[int, pd.DataFrame], None]
Advance = Callable[[int], None]


# Seconds to wait for an external scheduler before refusing the address (exit 2).
DASK_CONNECT_TIMEOUT_S = 10
# Schemes distributed can connect to.
DASK_SCHEMES = ("tcp", "tls", "inproc", "ucx", "ws", "wss")


class LocalExecutor:
    """Run the chunks one after the other in this process."""

    name = "local"
    concurrency = 1

    def open(self) -> None:
        """Nothing to start (Taichi starts with the first chunk)."""

    def close(self) -> None:
        """Nothing to stop."""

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


def check_scheduler_address(address: str) -> str:
    """A Dask scheduler address "scheme://host:port" (scheme optional, default tcp).

    Raises:
        DelaymapInputError: not of that form, or an unknown scheme or a port out of range.
    """
    allowed = "an address such as tcp://host:8786"
    if not isinstance(address, str) or not address.strip() or any(c.isspace() for c in address):
        raise bad_value("scheduler", address, allowed)
    from distributed.comm import parse_address, parse_host_port

    try:
        scheme, loc = parse_address(address)
        host, port = parse_host_port(loc)
    except (ValueError, TypeError):
        raise bad_value("scheduler", address, allowed) from None
    if scheme not in DASK_SCHEMES or not host or not 0 < int(port) < 65536:
        raise bad_value("scheduler", address, f"{allowed} (scheme one of "
                        f"{', '.join(DASK_SCHEMES)}, port 1 ... 65535)")
    return address


def probe_scheduler(address: str, timeout: float) -> None:
    """Check, within ``timeout`` [s] in all, that a tcp:// address (or one without a scheme)
    answers like a Dask scheduler: it accepts the connection and sends the first frame of
    distributed's handshake, an 8-byte little-endian frame count (a small number). A server
    that stays silent (it accepts TCP but speaks another protocol, or waits for a request as
    HTTP does) or sends anything else is refused in one line, before distributed would read
    its bytes as frame lengths. Other schemes (tls, ucx, ...) are left to distributed.

    Raises:
        DelaymapInputError: naming the address and what it did.
    """
    import socket

    from distributed.comm import parse_address, parse_host_port

    scheme, loc = parse_address(address)
    if scheme != "tcp":
        return
    host, port = parse_host_port(loc)
    what = "a reachable Dask scheduler"
    try:
        with socket.create_connection((host, int(port)), timeout=timeout) as sock:
            sock.settimeout(timeout)
            head = b""
            while len(head) < 8:
                more = sock.recv(8 - len(head))
                if not more:
                    break
                head += more
    except TimeoutError:
        raise bad_value("scheduler", address, f"{what} (it accepted the connection but sent "
                        f"nothing within {timeout:g} s: not a Dask scheduler)") from None
    except OSError as exc:
        raise bad_value("scheduler", address, f"{what} ({exc.strerror or exc})") from None
    if len(head) < 8 or not 0 < int.from_bytes(head, "little") < 1000:
        raise bad_value("scheduler", address, f"{what} (it answered {head[:8]!r}, not "
                        f"distributed's handshake)")


class DaskExecutor:
    """Run the chunks as tasks on dask.distributed.

    Args:
        scheduler: address of a running scheduler ("tcp://host:8786"); None starts a
            LocalCluster of ``workers`` processes (default: one per CPU core).
        workers: worker processes of the LocalCluster (only without ``scheduler``).

    :meth:`open` starts the cluster or connects to the scheduler (so an unreachable one is
    refused before the survey writes anything); :meth:`run` submits; :meth:`close` ends both.
    """

    name = "dask"

    def __init__(self, scheduler: str | None = None, workers: int | None = None) -> None:
        if scheduler is not None and workers is not None:
            raise bad_value("workers", workers, "left out when a scheduler address is given "
                            "(the cluster has its own workers)")
        if scheduler is not None:
            check_scheduler_address(scheduler)
        if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)
                                    or workers < 1):
            raise bad_value("workers", workers, "an integer >= 1")
        self.scheduler = scheduler
        self.workers = workers or (None if scheduler else os.cpu_count() or 1)
        self.client = None
        self.cluster = None

    @property
    def concurrency(self) -> int:
        """Chunks in flight at once on this machine (for the default memory budget)."""
        return self.workers or 1

    def open(self) -> None:
        """Start the LocalCluster or connect to the scheduler.

        Raises:
            DelaymapInputError: the scheduler cannot be reached within
                :data:`DASK_CONNECT_TIMEOUT_S`.
        """
        from distributed import Client, LocalCluster

        if self.scheduler is None:
            threads = max(1, (os.cpu_count() or 1) // self.workers)
            # Ctrl-C reaches the whole process group; the driver alone handles it. Worker
            # processes spawned meanwhile inherit SIG_IGN; restarted ones get the plugin.
            previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if _in_main() else None
            try:
                self.cluster = LocalCluster(
                    n_workers=self.workers, threads_per_worker=1, processes=True,
                    dashboard_address=None, env={"DELAYMAP_THREADS": str(threads)},
                )
            finally:
                if previous is not None:
                    signal.signal(signal.SIGINT, previous)
        if self.scheduler is not None:
            probe_scheduler(self.scheduler, DASK_CONNECT_TIMEOUT_S)
        try:
            self.client = Client(self.cluster if self.cluster is not None else self.scheduler,
                                 timeout=DASK_CONNECT_TIMEOUT_S)
        except Exception as exc:  # noqa: BLE001 - whatever distributed raises: one line
            self.close()
            raise bad_value("scheduler", self.scheduler,
                            f"a reachable Dask scheduler ({type(exc).__name__}: "
                            f"{str(exc).splitlines()[0] if str(exc) else ''})") from None
        if self.cluster is not None:
            self.client.register_plugin(_ignore_sigint_plugin())

    def close(self) -> None:
        if self.client is not None:
            self.client.close()
            self.client = None
        if self.cluster is not None:
            self.cluster.close()
            self.cluster = None

    def run(self, spec: SurveySpec, chunks: dict[int, np.ndarray], sink: Sink,
            stop: threading.Event, advance: Advance) -> None:
        """Submit every chunk as a task; write each result as it completes, until ``stop``."""
        from distributed import as_completed

        if self.client is None:
            self.open()
        client = self.client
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
