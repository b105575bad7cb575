"""Run a survey: validate, lock the store, chunk the grid to fit memory, run the chunks,
verify and store them, resume, report.

One entry point, :func:`run_survey`. The chunk layout (:mod:`delaymap.chunking`) is stored in
the manifest on the first run and reused on every resume; chunks already on disk and verified
against the manifest are skipped, damaged ones recomputed. With ``spec.refine = K`` the
finished grid is followed by K refinement levels (:mod:`delaymap.refine`), each one launch
(chunked like the grid if large), stored and verified like the grid's chunks.

SIGINT (Ctrl-C) and SIGTERM, while :func:`run_survey` runs, stop it after the current kernel
block: finished chunks stay, the manifest says "interrupted", and :class:`SurveyInterrupted`
(a KeyboardInterrupt) tells how to resume. A second signal interrupts at once. The checks and
the continuation stage after the grid (:mod:`delaymap.survey_continuation`) stop at once on a
signal; their files are written atomically, so a resume runs the stage again from the start.

This module runs the chunks and the levels; the run options are checked in
:mod:`delaymap.survey_setup`, a new store's manifest comes from :mod:`delaymap.manifest`, the
checks after the run are :mod:`delaymap.survey_checks`, the bar :mod:`delaymap.survey_progress`.
"""

from __future__ import annotations

import os
import threading
import time
import warnings
from collections.abc import Callable
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .atomic import remove_orphans
from .backend import check_float64, ensure_backend
from .choices import EXECUTORS
from .chunk_checks import ADOPT, DAMAGED, MISSING, OK
from .chunking import (  # noqa: F401 - re-exported: the survey's chunk layout
    ChunkLayout,
    compute_chunk,
    member_bytes,
    plan_chunks,
    stored_layout,
    tau_bytes,
)
from .errors import bad_value
from .executors import DaskExecutor, LocalExecutor
from .lock import StoreLock
from .manifest import new_manifest
from .outdir import TEMP_DIRS, check_out_dir, probe_writable, write_marker
from .report_worker import EarlyReport, report_beside
from .signals import raise_on_signals, stop_on_signals
from .spec import GridSpecMethods, SurveySpec, load_spec
from .store import MEMBERS, QUARANTINE, SurveyStore
from .survey_checks import write_error_sample, write_secondary_check
from .survey_continuation import continuation_pending, write_continuation
from .survey_progress import SurveyProgress
from .survey_setup import default_max_memory, is_writable_location, parse_memory, resolve_out


class SurveyInterrupted(KeyboardInterrupt):
    """The survey stopped on a signal; finished chunks are kept. The message says how to resume."""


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

    Everything is checked before the first write (the spec, the executor and scheduler, the
    memory budget, the arch, the output location); a refusal leaves no manifest behind. The
    store is locked for the whole run (one writer per store). On resume every chunk is
    verified against the manifest; damaged ones are recomputed with a warning naming them.

    Args:
        spec: a :class:`SurveySpec`, a TOML path, or None for the embedded default survey.
        out_dir: survey directory (default: the spec's ``run.out``, else ``results/survey``).
        executor: "local" (this process) or "dask" (see :class:`DaskExecutor`).
        scheduler: Dask scheduler address (executor="dask"); None starts a LocalCluster.
        workers: LocalCluster worker processes (executor="dask", default one per core).
        max_memory: budget per chunk in bytes or as "4GB" (default:
            :func:`delaymap.survey_setup.default_max_memory` over the chunks running at once).
        progress: show a tqdm bar on stderr (member-steps, members done, rate, ETA).
        report: write the report (:func:`delaymap.report.write_report`) at the end, if the
            spec's ``report.enabled`` allows.

    Returns:
        The survey directory (absolute).

    Raises:
        DelaymapInputError: bad arguments, a member too large for ``max_memory``, an
            unwritable or locked directory, or one that holds a different survey.
        BackendUnavailableError: the spec's arch cannot start here.
        SurveyInterrupted: stopped by SIGINT/SIGTERM (finished chunks are kept).
    """
    if not isinstance(spec, GridSpecMethods):
        spec = load_spec(spec)
    if executor not in EXECUTORS:
        raise bad_value("executor", executor, f"one of {', '.join(EXECUTORS)}")
    if executor == "local" and (scheduler is not None or workers is not None):
        raise bad_value("executor", executor, "dask when a scheduler or workers are given")
    runner = LocalExecutor() if executor == "local" else DaskExecutor(scheduler, workers)
    budget = (parse_memory(max_memory) if max_memory is not None
              else default_max_memory(runner.concurrency))
    out = resolve_out(out_dir, spec)
    fresh_layout = plan_chunks(spec, budget)
    check_out_dir(out)  # empty, missing or this tool's store: nobody else's files
    reason = is_writable_location(out)
    if reason:
        raise bad_value("out", str(out), f"a writable directory ({reason})")
    if executor == "local" or (scheduler is None and spec.arch != "cpu"):
        ensure_backend(spec.arch)
        if spec.dtype == "float64":
            check_float64(spec.arch)

    store = SurveyStore(out)
    with StoreLock(out) as lock, EarlyReport(out) as early:
        try:
            probe_writable(out)
            check_out_dir(out)  # again under the lock: nothing changed it since
            manifest = store.claim(spec)
            runner.open()
        except BaseException:
            lock.discard_if_created()
            raise
        try:
            write_marker(out)
            for sub in TEMP_DIRS:
                remove_orphans(out / sub)
            if manifest is None:
                layout = fresh_layout
                manifest = new_manifest(spec, layout)
            else:
                layout = store.layout(manifest, estimates=True)
                largest = int(layout.chunk_bytes().max())
                if max_memory is not None and largest > budget:
                    warnings.warn(f"resuming with the stored chunk layout: its largest chunk "
                                  f"needs about {largest} bytes, more than max_memory = "
                                  f"{budget}", stacklevel=2)
                _repair(store, manifest, layout)
            beside = report and spec.report and continuation_pending(spec, store)
            _run_chunks(spec, store, manifest, layout, runner, executor, budget, progress,
                        early.start if beside else None)
            if store.read_manifest().get("status") == "complete":
                _run_levels(spec, store, manifest, layout, runner, budget, progress)
        finally:
            runner.close()
        complete = store.read_manifest().get("status") == "complete"
        if complete:
            write_error_sample(spec, store)
            write_secondary_check(spec, store)
        report = report and spec.report
        if complete and report and continuation_pending(spec, store):
            # the report's figures are drawn in a second process while the stage runs
            report_beside(out, lambda: _continuation_stage(spec, store, progress), early.worker)
        else:
            if complete:
                _continuation_stage(spec, store, progress)
            if report:
                from .report import write_report

                write_report(out, locked=True)
    return out


def _continuation_stage(spec: SurveySpec, store: SurveyStore, progress: bool) -> None:
    """The continuation stage (:func:`write_continuation`); a signal ends it with
    :class:`SurveyInterrupted`."""
    try:
        with raise_on_signals():
            write_continuation(spec, store, progress)
    except KeyboardInterrupt:
        raise SurveyInterrupted(
            f"survey interrupted during the continuation stage: the grid and its "
            f"refinement are complete and kept in {store.root}; resume with: delaymap "
            f"survey {store.root} (the stage runs again)") from None


def _repair(store: SurveyStore, manifest: dict[str, Any], layout: ChunkLayout) -> None:
    """Verify every chunk; drop the records of damaged or missing ones (they are recomputed,
    with a warning naming each) and record verified unrecorded ones."""
    done = manifest.setdefault("done", {})
    for check in store.check_chunks(manifest, layout):
        key = str(check.k)
        if check.state == ADOPT:
            done[key] = check.record
        elif check.state == DAMAGED:
            done.pop(key, None)
            warnings.warn(f"recomputing {store.chunk_path(check.k)}: {check.reason}",
                          stacklevel=3)
        elif check.state == MISSING and key in done:
            done.pop(key)
            warnings.warn(f"recomputing {store.chunk_path(check.k)}: missing", stacklevel=3)
    moved = store.quarantine(store.ignored_files(layout.n_chunks))
    if moved:
        warnings.warn(f"moved {len(moved)} file(s) that are not chunks of this survey from "
                      f"{store.members_dir} to {store.root / QUARANTINE / MEMBERS}: "
                      f"{', '.join(moved[:5])}", stacklevel=3)


def _run_chunks(spec: SurveySpec, store: SurveyStore, manifest: dict[str, Any],
                layout: ChunkLayout, runner, executor: str, budget: int,
                progress: bool, started: Callable[[], object] | None = None) -> None:
    """The grid's pending chunks; ``started()`` is called once the manifest and the spec are
    written (the report's worker starts then, :class:`~delaymap.report_worker.EarlyReport`)."""
    done = manifest.setdefault("done", {})
    pending = {k: layout.chunk(k) for k in range(layout.n_chunks) if str(k) not in done}
    run = store.read_run()
    run["started"] = run.get("started") or _now()
    session = {"started": _now(), "executor": executor, "max_memory": int(budget),
               "chunks_run": 0, "status": "running", "pid": os.getpid()}
    run["sessions"].append(session)
    manifest.update(status="running", chunks_done=len(done),
                    report="pending" if spec.report else "disabled")
    store.write_manifest(manifest)
    store.write_run(run)
    store.write_spec(spec)
    if started is not None:
        started()

    bar = SurveyProgress(progress, spec.n_members,
                    spec.n_members - sum(len(ids) for ids in pending.values()))
    t0 = time.perf_counter()
    config_hash = spec.hash()

    def sink(k: int, frame) -> None:
        done[str(k)] = store.write_chunk(k, frame, config_hash)
        manifest["chunks_done"] = len(done)
        store.append_record(manifest, k, done[str(k)])
        session["chunks_run"] += 1
        bar.members_done(len(frame))

    stop = threading.Event()
    status = "failed"
    try:
        with stop_on_signals(stop):
            runner.run(spec, pending, sink, stop, bar.advance)
        status = "interrupted" if stop.is_set() else "complete"
    except KeyboardInterrupt:
        status = "interrupted"
        raise
    finally:
        bar.close()
        if status == "complete" and len(done) < layout.n_chunks:
            status = "failed"
        wall = time.perf_counter() - t0
        steps_run = bar.steps_run
        session.update(ended=_now(), status=status, wall_s=round(wall, 3),
                       member_steps=steps_run,
                       member_steps_per_s=round(steps_run / wall, 1) if wall > 0 else None)
        run["ended"] = _now()
        manifest.update(status=status, chunks_done=len(done))
        store.write_manifest(manifest)
        store.write_run(run)
    if status == "interrupted":
        raise SurveyInterrupted(_resume_hint(store.root, len(done), layout.n_chunks))


def _run_levels(spec: SurveySpec, store: SurveyStore, manifest: dict[str, Any],
                layout: ChunkLayout, runner, budget: int, progress: bool) -> None:
    """Refinement levels 1 ... spec.refine after the finished grid (:mod:`delaymap.refine`).

    Each level's member table is computed from the verified files of the earlier levels and
    checked against the manifest's record (a mismatch drops that level and the later ones,
    with a warning); its verified chunks are kept, damaged or missing ones recomputed. The
    manifest's ``refine.rounds`` is this session's K; records of deeper levels are dropped
    (their files stay and are adopted if verified when a later session goes deeper). The
    manifest says "complete" only when every level is.
    """
    import pyarrow.parquet as pq

    from . import refine

    if spec.refine == 0 and "refine" not in manifest:
        return  # a grid-only survey: its manifest stays as it was before refinement existed
    ref = manifest.setdefault("refine", {"levels": {}})
    ref["rounds"] = spec.refine
    levels = ref.setdefault("levels", {})
    for key in [k for k in levels if int(k) > spec.refine]:
        levels.pop(key)
    if spec.refine == 0:
        store.write_manifest(manifest)
        return
    columns = refine.result_columns(spec)
    known = pd.concat([pq.read_table(store.chunk_path(k), columns=columns)
                       .to_pandas() for k in range(layout.n_chunks)], ignore_index=True)
    config_hash = spec.hash()
    first_id = spec.n_members
    for level in range(1, spec.refine + 1):
        table = refine.level_members(known, first_id, spec)
        record = _level_record(spec, levels, level, table, first_id, budget)
        bounds = record["bounds"]
        chunks = [table.iloc[bounds[k]:bounds[k + 1]] for k in range(len(bounds) - 1)]
        done = record["done"]
        _repair_level(store, manifest, level, chunks)
        pending = {k: chunks[k] for k in range(len(chunks)) if str(k) not in done}

        bar = SurveyProgress(progress and bool(pending), len(table),
                        len(table) - sum(len(c) for c in pending.values()))

        def sink(k: int, frame, level=level, record=record, bar=bar) -> None:
            frame = frame.assign(level=np.int64(level))
            record["done"][str(k)] = store.write_chunk(
                k, frame, config_hash, level=level, members_digest=record["members_digest"])
            store.append_record(manifest, k, record["done"][str(k)], level=level)
            bar.members_done(len(frame))

        manifest["status"] = "running"
        store.write_manifest(manifest)
        stop = threading.Event()
        status = "failed"
        try:
            with stop_on_signals(stop):
                runner.run(spec, pending, sink, stop, bar.advance)
            status = "interrupted" if stop.is_set() else "running"
        except KeyboardInterrupt:
            status = "interrupted"
            raise
        finally:
            bar.close()
            if status != "running":
                manifest["status"] = status
                store.write_manifest(manifest)
        if status == "interrupted":
            raise SurveyInterrupted(
                f"survey interrupted during refinement level {level} of {spec.refine}: the "
                f"grid and {len(done)} of {len(chunks)} chunks of the level are kept in "
                f"{store.root}; resume with: delaymap survey {store.root}")
        checks = store.check_level(manifest, level, [c["member_id"].to_numpy() for c in chunks])
        if any(c.state != OK for c in checks):
            manifest["status"] = "failed"
            store.write_manifest(manifest)
            raise RuntimeError(f"refinement level {level}: a chunk did not verify after "
                               f"writing it")
        known = pd.concat([known, *[pq.read_table(store.level_path(level, k),
                                                  columns=columns).to_pandas()
                                    for k in range(len(chunks))]], ignore_index=True)
        first_id += len(table)
    manifest["status"] = "complete"
    store.write_manifest(manifest)


def _level_record(spec: SurveySpec, levels: dict[str, Any], level: int, table: pd.DataFrame,
                  first_id: int, budget: int) -> dict[str, Any]:
    """The manifest record of refinement level ``level`` for its member table ``table``:
    the recorded one if its members digest and first id match, else a new one (dropping the
    records of this level and the deeper ones, with a warning, when they do not match)."""
    from .refine import level_bounds, members_digest

    digest = members_digest(table)
    record = levels.get(str(level))
    if record is not None and (record.get("members_digest") != digest
                               or record.get("first_id") != first_id):
        warnings.warn(f"recomputing refinement level {level} and later: its recorded member "
                      f"set does not match the one the verified earlier levels give",
                      stacklevel=4)
        for key in [k for k in levels if int(k) >= level]:
            levels.pop(key)
        record = None
    if record is None:
        record = {"members": len(table), "first_id": first_id, "members_digest": digest,
                  "bounds": level_bounds(spec, table, budget).tolist(), "done": {}}
        levels[str(level)] = record
    return record


def _repair_level(store: SurveyStore, manifest: dict[str, Any], level: int,
                  chunks: list[pd.DataFrame]) -> None:
    """Verify the chunks of a level (member tables ``chunks``); drop the records of damaged
    or missing ones (recomputed, with a warning naming each), record verified unrecorded
    ones."""
    done = manifest["refine"]["levels"][str(level)]["done"]
    for check in store.check_level(manifest, level, [c["member_id"].to_numpy() for c in chunks]):
        key = str(check.k)
        if check.state == ADOPT:
            done[key] = check.record
        elif check.state == DAMAGED or (check.state == MISSING and key in done):
            done.pop(key, None)
            warnings.warn(f"recomputing {store.level_path(level, check.k)}: {check.reason}",
                          stacklevel=4)


def _resume_hint(out: Path, finished: int, total: int) -> str:
    return (f"survey interrupted: {finished} of {total} chunks are finished and kept in "
            f"{out}; resume with: delaymap survey {out}")


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


