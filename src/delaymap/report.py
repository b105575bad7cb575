"""Survey reports: every member set against the exact theory and the paper's thresholds.

:func:`write_report` reads a survey directory (Parquet chunks and manifest), joins each member
with :func:`delaymap.theory.member_theory`, and writes ``DIR/report.md``, CSV tables
(agreement, confusion, boundary, boundaries, errata, fates, fate_runs, other_axis,
multistability, step_limited, attractors and, with sphere-drawn histories, basin_fractions)
and the figures under ``DIR/figures/``. The boundary tables use the members of the refinement
levels too (:mod:`delaymap.refine`); everything else the grid. Sphere-drawn histories enter
only the coexisting attractors (:mod:`delaymap.report_attractors`).

This module runs the report (lock, pending/written state, signals) and assembles report.md;
the tables and their words come from :mod:`delaymap.report_agreement` (agreement, band,
confusion), :mod:`delaymap.report_boundary` (boundary tables), :mod:`delaymap.report_boundary_text`
(the paper's claims, secondary boundaries, refinement), :mod:`delaymap.report_fates` (fates in
words) and :mod:`delaymap.report_horizon` (undetermined share, fate horizons).
"""

from __future__ import annotations

import contextlib
import importlib
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd

from .atomic import atomic_csv, atomic_open, atomic_write
from .errors import bad_value
from .registry import declared
from .report_agreement import BAND_E_FOLDS, agreement_from_counts
from .report_attractors import (
    attractor_lines,
    attractor_table,
    basin_fraction_table,
    hysteresis_rows,
)
from .report_boundary import boundary_list, boundary_row, join_secondary_check
from .report_boundary_text import paper_claims_text, refinement_text, secondary_text
from .report_fates import fate_section, fate_words
from .report_horizon import horizon_text
from .report_text import error_sample_text, markdown_table
from .store import SurveyStore, verified_chunk_paths, verified_level_paths
from .survey_continuation import verified_continuation

# The report writer of each model but the rigid body (its own is here).
MODEL_REPORTS = declared("REPORT")
# Every member with its theory and verdict (Parquet: a survey can hold 1e6 members).
MEMBERS_THEORY = "members_theory.parquet"
# Most members of the bifurcation diagram's row read back (beyond: the first eps, psi only).
BIFURCATION_MAX_MEMBERS = 100_000
# Rows of the continuation shown in the hysteresis figure.
HYSTERESIS_PANELS = 6


class ReportInterrupted(KeyboardInterrupt):
    """A signal stopped the report; the manifest says the report is pending (message: how to
    write it)."""


def write_report(survey_dir: str | Path, *, locked: bool = False) -> Path:
    """Write DIR/report.md, DIR/tables/*.csv, DIR/members_theory.parquet and DIR/figures/*.

    Takes the store lock (unless the caller holds it: ``locked=True``), reads only verified
    chunks, marks the manifest's ``report`` "pending" while it works and "written" at the
    end. SIGINT/SIGTERM stop it with :class:`ReportInterrupted` (the report stays "pending").

    Returns:
        The report's path.

    Raises:
        DelaymapInputError: no survey there, a damaged chunk, or a locked store.
        ReportInterrupted: stopped by a signal.
    """
    from .atomic import remove_orphans
    from .lock import StoreLock
    from .outdir import TEMP_DIRS, probe_writable
    from .signals import raise_on_signals

    root, write = _report_writer(survey_dir)
    store = SurveyStore(root)
    with contextlib.ExitStack() as stack:
        if not locked:
            stack.enter_context(StoreLock(root, name="survey_dir"))
            probe_writable(root, "survey_dir")
            for sub in TEMP_DIRS:  # what a killed report left (this tool's names only)
                remove_orphans(root / sub)
        set_report_state(store, "pending")
        try:
            with raise_on_signals():
                path = write(root)
        except KeyboardInterrupt:
            raise report_interrupted(root) from None
        set_report_state(store, "written")
    return path


def write_report_files(survey_dir: str | Path,
                       continuation_ready: Callable[[], object]) -> Path:
    """The report's files alone (no lock, no manifest state: the caller holds both), for a
    second process drawing the report while the survey's continuation stage runs: the
    rigid body's report calls ``continuation_ready()`` (which returns when the stage's tables
    are written) just before it reads them, every other model's before it starts.

    Returns:
        The report's path.
    """
    root, write = _report_writer(survey_dir)
    if write is _write_report:
        return _write_report(root, continuation_ready, second_process=False)
    continuation_ready()
    return write(root)


def report_interrupted(root: Path) -> ReportInterrupted:
    """The error of a report stopped by a signal (its message says how to write it)."""
    return ReportInterrupted(
        f"report interrupted: {root} holds the survey, its manifest says the report "
        f"is pending; write it with: delaymap report {root} (or resume: delaymap "
        f"survey {root})")


def set_report_state(store: SurveyStore, state: str) -> None:
    """Set the manifest's ``report`` to ``state`` ("pending" or "written")."""
    manifest = store.read_manifest()
    manifest["report"] = state
    store.write_manifest(manifest)


def _report_writer(survey_dir: str | Path) -> tuple[Path, Callable[[Path], Path]]:
    """(root, the survey model's report writer), after checking that ``survey_dir`` holds a
    survey of this tool's."""
    from .outdir import check_out_dir

    root = Path(survey_dir)
    store = SurveyStore(root)
    manifest = store.read_manifest()
    if manifest is None:
        raise bad_value("survey_dir", str(root), "a survey directory (with manifest.json)")
    check_out_dir(root, "survey_dir")  # its own subdirectories, no links
    write = MODEL_REPORTS.get(store.manifest_spec(manifest).model)
    if write is None:
        return root, _write_report
    module, _, name = write.partition(":")  # imported when used (those modules import this)
    return root, getattr(importlib.import_module(module), name)


def _write_report(root: Path, continuation_ready: Callable[[], object] | None = None, *,
                  second_process: bool = True) -> Path:
    """The rigid body's report files; with ``second_process`` its maps drawn by a second
    process (:mod:`delaymap.figure_helper`) while this one digests the chunks and draws the
    rest. Not beside the continuation stage (:mod:`delaymap.report_worker`): there the stage
    and the report's worker keep both cores busy already, and a third process only took
    cycles from them (the survey's wall time did not change) and added 0.2 GB to its peak
    memory. Nor for a survey of more than FIGURE_HELPER_MAX_MEMBERS members, whose members
    would be pickled to the helper and held there too (the report's memory stays bounded)."""
    from .figure_helper import FIGURE_HELPER_MAX_MEMBERS, figure_helper

    store = SurveyStore(root)
    if (not second_process or store.manifest_spec(store.read_manifest()).n_members
            > FIGURE_HELPER_MAX_MEMBERS):
        return _report_files(root, continuation_ready, None)

    with figure_helper() as helper:
        return _report_files(root, continuation_ready, helper)


def _report_files(root: Path, continuation_ready: Callable[[], object] | None,
                  helper) -> Path:
    from . import figures
    from .classify import LABELS
    from .figure_helper import draw
    from .report_data import digest_survey, read_refined
    from .theory import errata_table

    spec, paths, _ = verified_chunk_paths(root)
    level_paths = verified_level_paths(root)
    if not paths:
        raise bad_value("survey_dir", str(root), "a survey with at least one finished chunk "
                        "(run or resume it first)")
    with atomic_open(root / MEMBERS_THEORY) as f:
        digest = digest_survey(spec, paths, f)
    digest.refined = read_refined(level_paths)
    agreement = agreement_from_counts(digest.counts)
    confusion = digest.confusion.reindex(columns=list(LABELS), fill_value=0).fillna(0)
    confusion = confusion.astype(np.int64)
    rows, lists = [], []
    for key in digest.row_keys():  # one row's members at a time (they are ~100 B a member)
        g = digest.row_frame(key)
        rows.append(boundary_row(key, g))
        lists.append(boundary_list(key, g))
        del g
    boundary = join_secondary_check(pd.DataFrame(rows), _secondary_check(root, spec))
    boundaries = pd.concat(lists, ignore_index=True)
    errata = errata_table()
    fates = digest.fate_table()
    words, runs = fate_words(digest)
    multi = digest.multistable()
    other_axis = (pd.concat(digest.axis_rows, ignore_index=True) if digest.axis_rows
                  else pd.DataFrame())
    limited = (pd.concat(digest.step_limited_rows, ignore_index=True)
               if digest.step_limited_rows else pd.DataFrame())
    tables = root / "tables"
    tables.mkdir(parents=True, exist_ok=True)
    for name, table, index in (("agreement", agreement, True), ("confusion", confusion, True),
                               ("boundary", boundary, False),
                               ("boundaries", boundaries, False), ("errata", errata, False),
                               ("fates", fates, True), ("fate_runs", runs, False),
                               ("other_axis", other_axis, False),
                               ("multistability", multi, False),
                               ("step_limited", limited, False)):
        atomic_csv(table, tables / f"{name}.csv", index)
    basin = None
    if len(multi):
        basin = digest.basin_frame(int(multi.loc[multi["n_fates"].idxmax(), "point"]))
    frame = digest.figure_frame()
    maps = None if helper is None else draw(  # drawn there meanwhile
        helper, figures.survey_maps, frame, list(spec.inertia), root / "figures")
    fractions = basin_fraction_table(digest)
    if spec.sphere_histories:
        atomic_csv(fractions, tables / "basin_fractions.csv")
    basin_figs = _basin_fraction_figures(spec, fractions, root / "figures")
    figs = figures.survey_figures(frame, spec, root / "figures",
                                  bifurcation=_bifurcation_row(digest, paths),
                                  examples=[digest.member_of_label(lab) for lab in
                                            ("converging", "periodic", "divergent")],
                                  basin=basin, maps=maps)
    del frame
    if continuation_ready is not None:  # the figures above need no continuation
        continuation_ready()
    continuation = verified_continuation(root, spec)
    attractors = attractor_table(digest, None if continuation is None else continuation.steps)
    atomic_csv(attractors, tables / "attractors.csv")
    attractor_figs = _attractor_figures(spec, attractors, basin_figs, continuation,
                                        root / "figures", helper)
    total = agreement.iloc[-1]
    ok_agree = total["agreement_outside"] >= 0.99
    ok_bound = bool(boundary["within_spacing"].all())
    lines = [
        "# delaymap survey report", "",
        f"{int(np.count_nonzero(digest.family_codes >= 0))} of {spec.n_members} members "
        f"finished; T = {spec.T:g}, h = {spec.h:g}, {spec.dtype} on {spec.arch}; eps = "
        f"{', '.join(f'{e:g}' for e in spec.eps)}"
        + (f"; {spec.sphere_histories} sphere-drawn histories per grid point (only in "
           f"the section on coexisting attractors; the rest is about the (eps, psi) cone's "
           f"{digest.finished} members)" if spec.sphere_histories else "") + ".", "",
        "## Summary", "",
        f"- Agreement with the exact linear stability outside the boundary band: "
        f"**{100 * total['agreement_outside']:.2f}%** of {int(total['outside_band'])} members "
        f"({'meets' if ok_agree else 'misses'} the 99% target).",
        f"- Boundary band (|spectral abscissa| T < {BAND_E_FOLDS:g}): {int(total['band'])} "
        f"members, agreement there {100 * np.nan_to_num(total['agreement_band']):.1f}% "
        f"(not counted above).",
        f"- Simulated critical delay within one grid spacing of the exact tau* in "
        f"{int(boundary['within_spacing'].sum())} of {len(boundary)} (alpha, m, inertia) rows"
        f"{'' if ok_bound else ' (NOT all)'}.",
        f"- {error_sample_text(SurveyStore(root).read_run().get('error_sample'), digest)}",
        f"- Step control: {digest.step_limited} members had their step shrunk below h "
        f"(column step_limited; section below).",
        f"- {horizon_text(spec, paths)}", "",
        "## What becomes of the paper's claims", "", *paper_claims_text(boundary), "",
        *fate_section(digest, fates, words, multi, other_axis, limited),
        *attractor_lines(digest, attractors, fractions, continuation, attractor_figs),
        "## Figures", "", *[f"![{p.stem}](figures/{p.name})" for p in figs], "",
        "## Boundary: simulated critical delay against theory", "",
        markdown_table(boundary.drop(columns=["I1", "I2", "I3"]) if boundary[["I1", "I2", "I3"]]
            .nunique().max() == 1 else boundary), "",
        *secondary_text(boundary),
        *refinement_text(boundary, boundaries, digest, max(lv for lv, _ in level_paths)
                         if level_paths else 0),
        "## Agreement per (alpha, m, inertia)", "", markdown_table(agreement.reset_index()), "",
        "## Confusion matrix (predicted stability x label)", "",
        markdown_table(confusion.reset_index()),
        "", "## Errata: the paper's section 6 against its own formulas and the exact values", "",
        markdown_table(errata), "",
        "Exact values: crossings of the characteristic equation (6.10) with the derived a, "
        "confirmed by the pseudospectral abscissa; Hopf coefficients from the normal form on "
        "the invariant sphere (see docs/theory.md).", "",
    ]
    path = root / "report.md"
    atomic_write(path, "\n".join(lines))
    return path


def _basin_fraction_figures(spec, fractions: pd.DataFrame, out: Path) -> dict[int, str]:
    """The basin-fraction maps of the sphere-drawn histories, per inertia (index: the name
    under ``out`` of each drawn)."""
    from .figures_attractors import basin_fraction_maps

    names = {}
    for k, inertia in enumerate(spec.inertia):
        name = "basin_fractions.png" if len(spec.inertia) == 1 else f"basin_fractions_I{k}.png"
        if len(fractions) and basin_fraction_maps(fractions, inertia, out / name):
            names[k] = name
    return names


def _attractor_figures(spec, attractors: pd.DataFrame, basin_figs: dict[int, str],
                       continuation, out: Path, helper=None) -> list[str]:
    """The coexisting-attractor figures (names under ``out``): the multistability map per
    inertia, each followed by its basin-fraction map where one was drawn (``basin_figs``, see
    :func:`_basin_fraction_figures`); with the continuation stage the hysteresis figure of the
    rows with the most delays of hysteresis (up to HYSTERESIS_PANELS; else the first rows),
    drawn by the figure ``helper`` (:mod:`delaymap.figure_helper`) where there is one."""
    from .figure_helper import draw
    from .figures_attractors import multistability_map
    from .figures_continuation import hysteresis_figure

    names = []
    if not len(attractors):
        return names
    hysteresis = None
    if continuation is not None and len(continuation.steps):
        steps = continuation.steps
        hyst = hysteresis_rows(steps).sort_values(["delays", "row"], ascending=[False, True],
                                                  kind="stable")
        rows = hyst["row"].head(HYSTERESIS_PANELS).tolist()
        rows += [r for r in sorted(steps["row"].unique()) if r not in rows]
        args = (steps[steps["row"].isin(rows[:HYSTERESIS_PANELS])], continuation.primary,
                out / "hysteresis.png")
        hysteresis = draw(helper, hysteresis_figure, *args)
    for k, inertia in enumerate(spec.inertia):
        suffix = "" if len(spec.inertia) == 1 else f"_I{k}"
        if not ((attractors["I1"] == inertia[0]) & (attractors["I2"] == inertia[1])
                & (attractors["I3"] == inertia[2])).any():
            continue
        multistability_map(attractors, inertia, out / f"multistability_map{suffix}.png")
        names.append(f"multistability_map{suffix}.png")
        if k in basin_figs:
            names.append(basin_figs[k])
    if hysteresis is not None:
        hysteresis.result()
        names.append("hysteresis.png")
    return names


def _bifurcation_row(digest, paths) -> tuple | None:
    """(alpha, m, inertia, members) of the row with the most periodic members (first such
    row in sorted order), its members read from the chunks alone; None without any. A row
    of more than :data:`BIFURCATION_MAX_MEMBERS` members (many eps, psi) is read for the first
    (eps, psi) values only, so the figure's memory is bounded (a diagram has fewer pixels)."""
    import pyarrow.parquet as pq

    periodic = digest.counts.sort_index()["periodic"]
    if not (periodic > 0).any():
        return None
    alpha, m, I1, I2, I3 = periodic.idxmax()
    cols = ["member_id", "tau", "alpha", "m", "I1", "I2", "I3", "label", "last_abs_M2",
            "period"]
    if "lyapunov2" in pq.read_schema(paths[0]).names:
        cols.append("lyapunov2")
    filters = [("alpha", "==", alpha), ("m", "==", m), ("I1", "==", I1), ("I2", "==", I2),
               ("I3", "==", I3), *bifurcation_subset(digest.spec)]
    parts = [pq.read_table(p, columns=cols, filters=filters).to_pandas() for p in paths]
    rows = pd.concat(parts, ignore_index=True).sort_values("member_id", kind="stable")
    return alpha, m, (I1, I2, I3), rows.reset_index(drop=True)


def bifurcation_subset(spec) -> list[tuple]:
    """Parquet filters keeping at most BIFURCATION_MAX_MEMBERS members of a row from the
    (eps, psi) cone: the first eps and psi values (none when the whole row fits and holds no
    sphere-drawn histories)."""
    n_eps, n_psi = len(spec.eps), len(spec.psi)
    room = max(1, BIFURCATION_MAX_MEMBERS // len(spec.tau))
    if n_eps * n_psi <= room and not getattr(spec, "sphere_histories", 0):
        return []
    k_psi = min(n_psi, room)
    k_eps = max(1, min(n_eps, room // k_psi))
    return [("eps", "in", list(spec.eps[:k_eps])), ("psi", "in", list(spec.psi[:k_psi]))]


def _secondary_check(root: Path, spec) -> pd.DataFrame | None:
    """The survey's continuation check of its secondary boundaries (tables/
    secondary_check.csv, written by the survey for this config), or None."""
    held = SurveyStore(root).read_run().get("secondary_check")
    path = root / "tables" / "secondary_check.csv"
    if not (isinstance(held, dict) and held.get("config_hash") == spec.hash()
            and path.is_file()):
        return None
    return pd.read_csv(path)


