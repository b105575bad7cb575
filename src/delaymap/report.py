"""Survey reports: every member set against the exact theory and the paper's thresholds.

:func:`write_report` reads a survey directory (Parquet chunks and manifest), joins each member
with :func:`delaymap.theory.member_theory`, and writes ``DIR/report.md``, CSV tables
(agreement, confusion, boundary, errata) and the figures under ``DIR/figures/``.

Agreement is about linear stability: a member predicted stable (spectral abscissa < 0) should be
labelled converging; one predicted unstable, periodic or divergent. Members whose perturbation
changes by less than ``exp(BAND_E_FOLDS)`` over the run (|abscissa| T < BAND_E_FOLDS) are too
close to the boundary to be decided within T: they are counted apart (the "band").
"""

from __future__ import annotations

import contextlib
from pathlib import Path

import numpy as np
import pandas as pd

from .atomic import atomic_open, atomic_write
from .errors import bad_value
from .store import SPEC_FILE, SurveyStore, verified_chunk_paths

# |spectral abscissa| * T below this: the run is too short to decide (e^2 ~ 7x change).
BAND_E_FOLDS = 2.0
ROW_KEYS = ["alpha", "m", "I1", "I2", "I3"]
# Every member with its theory and verdict (Parquet: a survey can hold 1e6 members).
MEMBERS_THEORY = "members_theory.parquet"
UNSTABLE_LABELS = ("periodic", "divergent")
# tau0 from (6.14)/(6.15) with the derived a "gives tau*" when within this relative error.
FORMULA_MATCH_RTOL = 1e-6


def join_theory(df: pd.DataFrame, T: float) -> pd.DataFrame:
    """Members with the theory columns, ``predicted``/``simulated`` stability and the band.

    Adds: the columns of :func:`delaymap.theory.member_theory`; predicted ("stable" or
    "unstable"); simulated ("stable", "unstable" or "undetermined", from the label);
    in_band (|abscissa| T < BAND_E_FOLDS); agrees (predicted == simulated).
    """
    from .theory import member_theory

    out = df.join(member_theory(df))
    out["predicted"] = np.where(out["predicted_stable"], "stable", "unstable")
    label = out["label"].astype(str)
    out["simulated"] = np.select(
        [label == "converging", label.isin(UNSTABLE_LABELS)], ["stable", "unstable"],
        "undetermined")
    out["in_band"] = np.abs(out["spectral_abscissa"]) * T < BAND_E_FOLDS
    out["agrees"] = out["predicted"] == out["simulated"]
    return out


AGREEMENT_COUNTS = ["members", "outside_band", "agree_outside", "band", "agree_band",
                    "undetermined", "periodic"]


def agreement_counts(joined: pd.DataFrame) -> pd.DataFrame:
    """Per (alpha, m, inertia) row: integer counts that add up over chunks (index ROW_KEYS).

    Columns :data:`AGREEMENT_COUNTS`: members, outside_band, agree_outside (agreeing members
    outside the band), band, agree_band, undetermined, periodic (labelled periodic).
    """
    frame = pd.DataFrame({
        **{k: joined[k] for k in ROW_KEYS},
        "members": 1,
        "outside_band": ~joined["in_band"],
        "agree_outside": ~joined["in_band"] & joined["agrees"],
        "band": joined["in_band"],
        "agree_band": joined["in_band"] & joined["agrees"],
        "undetermined": joined["simulated"] == "undetermined",
        "periodic": joined["label"].astype(str) == "periodic",
    })
    return frame.groupby(ROW_KEYS, sort=True)[AGREEMENT_COUNTS].sum().astype(np.int64)


def agreement_from_counts(counts: pd.DataFrame) -> pd.DataFrame:
    """The agreement table from (summed) :func:`agreement_counts`: per row and overall
    ("all"), members, outside_band, agreement_outside (fraction), band, agreement_band,
    undetermined."""
    counts = counts.sort_index().astype(np.int64)
    total = counts.sum().to_frame().T
    total.index = pd.MultiIndex.from_tuples([("all",) * len(ROW_KEYS)], names=ROW_KEYS)
    c = pd.concat([counts, total])
    with np.errstate(invalid="ignore", divide="ignore"):
        table = pd.DataFrame({
            "members": c["members"], "outside_band": c["outside_band"],
            "agreement_outside": np.where(c["outside_band"] > 0,
                                          c["agree_outside"] / c["outside_band"], np.nan),
            "band": c["band"],
            "agreement_band": np.where(c["band"] > 0, c["agree_band"] / c["band"], np.nan),
            "undetermined": c["undetermined"],
        }, index=c.index)
    return table


def agreement_table(joined: pd.DataFrame) -> pd.DataFrame:
    """Per (alpha, m, inertia) row and overall: counts and agreement outside and inside the band."""
    return agreement_from_counts(agreement_counts(joined))


def confusion_table(joined: pd.DataFrame) -> pd.DataFrame:
    """Predicted stability x label, outside the band and in it (columns: the four labels)."""
    from .classify import LABELS

    where = np.where(joined["in_band"], "band", "outside band")
    return pd.crosstab([pd.Series(where, name="region", index=joined.index), joined["predicted"]],
                       joined["label"].astype(str)).reindex(columns=list(LABELS), fill_value=0)


def _switches(tau: np.ndarray, sim: np.ndarray, growth: np.ndarray) -> list[tuple[float, int]]:
    """Delays where the simulated stability changes, interpolated between grid points.

    Undetermined members are skipped. Between a stable and an unstable neighbour the switch is
    where the measured growth rate crosses zero (linear interpolation) if both rates are known
    and of opposite sign, else the midpoint. Returns [(tau_switch, +1 lost / -1 regained)].
    """
    known = sim != "undetermined"
    t, s, g = tau[known], sim[known], growth[known]
    out = []
    for j in range(1, len(t)):
        if s[j] == s[j - 1]:
            continue
        x = 0.5 * (t[j - 1] + t[j])
        if np.isfinite(g[j - 1]) and np.isfinite(g[j]) and g[j - 1] * g[j] < 0:
            x = t[j - 1] - g[j - 1] * (t[j] - t[j - 1]) / (g[j] - g[j - 1])
        out.append((float(x), 1 if s[j] == "unstable" else -1))
    return out


def boundary_table(joined: pd.DataFrame) -> pd.DataFrame:
    """Per (alpha, m, inertia): simulated critical delay against tau*, tau0 and tau_c.

    Columns: tau_sim (first loss of stability in the simulations, interpolated), spacing (the
    tau grid spacing there), tau_star (exact), tau0_paper, tau0_formula, tau_c_paper,
    error (tau_sim - tau_star), within_spacing (|error| <= spacing), switches_sim and
    switches_exact (all stability changes within the grid's tau range, "+" lost, "-" regained).
    """
    return pd.DataFrame([boundary_row(key, g) for key, g in
                         joined.groupby(ROW_KEYS, sort=True)])


def boundary_row(key: tuple, g: pd.DataFrame) -> dict:
    """One row of :func:`boundary_table` from the members ``g`` of row ``key`` (columns tau,
    simulated, growth_rate, tau_star, tau0_paper, tau0_formula, tau_c_paper)."""
    from .theory import crossings, stability_intervals

    g = g.sort_values("tau")
    tau = g["tau"].to_numpy()
    sw = _switches(tau, g["simulated"].to_numpy(), g["growth_rate"].to_numpy())
    first = next((x for x, d in sw if d > 0), np.nan)
    spacing = np.nan
    if np.isfinite(first):
        j = np.searchsorted(tau, first)
        spacing = float(tau[min(j, len(tau) - 1)] - tau[max(j - 1, 0)])
    alpha, m, I1, I2, I3 = key
    intervals = stability_intervals(alpha, m, (I1, I2, I3), float(tau.max()))
    exact = [(lo, -1) for lo, _ in intervals if lo > 0]
    exact += [(hi, +1) for _, hi in intervals if hi is not None and hi <= tau.max()]
    exact.sort()
    ts = float(g["tau_star"].iloc[0])
    return {
        **dict(zip(ROW_KEYS, key, strict=True)), "tau_sim": first, "spacing": spacing,
        "tau_star": ts,
        "tau0_paper": g["tau0_paper"].iloc[0], "tau0_formula": g["tau0_formula"].iloc[0],
        "tau_c_paper": g["tau_c_paper"].iloc[0], "error": first - ts,
        "within_spacing": bool(abs(first - ts) <= spacing) if np.isfinite(first) else
        bool(not np.isfinite(ts) or ts > tau.max()),
        "switches_sim": _fmt_switches(sw), "switches_exact": _fmt_switches(exact),
        "n_crossings_exact": len(crossings(alpha, m, (I1, I2, I3), float(tau.max()))),
    }


def _fmt_switches(sw) -> str:
    return " ".join(f"{'+' if d > 0 else '-'}{x:.4g}" for x, d in sw) or "none"


def paper_claims_text(boundary: pd.DataFrame) -> list[str]:
    """Plain-words verdicts on the paper's tau_c (6.11) and tau_0 (6.14)/(6.15) claims."""
    b = boundary[np.isfinite(boundary["tau_star"])]
    n = len(b)
    above = int((b["tau_c_paper"] > b["tau_star"]).sum())
    rel0 = (b["tau0_paper"] / b["tau_star"] - 1).abs()
    relf = (b["tau0_formula"] / b["tau_star"] - 1).abs()
    exact_f = int((relf < FORMULA_MATCH_RTOL).sum())
    case15 = b["alpha"].abs() * b["m"].abs() > 1
    n_case15 = int(case15.sum())
    n_case15_nan = int((case15 & b["tau0_formula"].isna()).sum())
    exact_14 = int((np.abs(_tau0_614(b) / b["tau_star"] - 1) < FORMULA_MATCH_RTOL).sum())
    lines = [
        f"- **tau_c (6.11)**, claimed to bound a delay range [0, tau_c) of asymptotic "
        f"stability: in {above} of {n} (alpha, m) rows tau_c lies *above* the exact critical "
        f"delay tau*, so the claim fails there (the equilibrium is already unstable on "
        f"(tau*, tau_c)); it holds in the other {n - above}.",
        f"- **tau_0 (6.14)/(6.15)** with the printed a of (6.13) misses the critical delay: "
        f"it differs from tau* by {100 * rel0.median():.1f}% (median; {100 * rel0.max():.1f}% "
        f"at worst).",
        f"- With the derived a in place of the printed one, the same formulas give tau* to "
        f"{FORMULA_MATCH_RTOL:g} in {exact_f} of {n} rows: the printed coefficient a is "
        f"wrong, not the crossing condition, for the first loss of stability.",
        f"- In {n_case15} rows |alpha m| > 1, where the paper switches to (6.15); in "
        f"{n_case15_nan} of them (6.15) has no positive root (tau0 = nan). Formula (6.14) with "
        f"the derived a, whatever the case split, gives tau* in {exact_14} of {n} rows.",
        "- The simulated critical delays side with the exact tau* (boundary table below); the "
        "paper's own examples are checked one by one in the errata table.",
    ]
    return lines


def _tau0_614(rows: pd.DataFrame) -> np.ndarray:
    """tau0 of (6.14), pi / (2 omega0), with the derived a, whatever the paper's case split."""
    from .theory import characteristic_coefficients

    a, b, c = characteristic_coefficients(rows["alpha"].to_numpy(), rows["m"].to_numpy(),
                                          rows["I1"].to_numpy(), rows["I2"].to_numpy(),
                                          rows["I3"].to_numpy())
    with np.errstate(invalid="ignore"):
        omega0 = 0.5 * (a + np.sqrt(a * a - 4 * (b - c)))
    return np.pi / (2 * omega0)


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
    from .lock import StoreLock
    from .survey import probe_writable, raise_on_signals

    root = Path(survey_dir)
    store = SurveyStore(root)
    if store.read_manifest() is None:
        raise bad_value("survey_dir", str(root), "a survey directory (with manifest.json)")
    with contextlib.ExitStack() as stack:
        if not locked:
            stack.enter_context(StoreLock(root, name="survey_dir"))
            probe_writable(root, "survey_dir")
        _set_report_state(store, "pending")
        try:
            with raise_on_signals():
                path = _write_report(root)
        except KeyboardInterrupt:
            raise ReportInterrupted(
                f"report interrupted: {root} holds the survey, its manifest says the report "
                f"is pending; write it with: delaymap report {root} (or resume: delaymap "
                f"survey {root / SPEC_FILE})") from None
        _set_report_state(store, "written")
    return path


def _set_report_state(store: SurveyStore, state: str) -> None:
    manifest = store.read_manifest()
    manifest["report"] = state
    store.write_manifest(manifest)


def _write_report(root: Path) -> Path:
    from . import figures
    from .classify import LABELS
    from .report_data import digest_survey
    from .theory import errata_table

    spec, paths, _ = verified_chunk_paths(root)
    if not paths:
        raise bad_value("survey_dir", str(root), "a survey with at least one finished chunk "
                        "(run or resume it first)")
    with atomic_open(root / MEMBERS_THEORY) as f:
        digest = digest_survey(spec, paths, f)
    agreement = agreement_from_counts(digest.counts)
    confusion = digest.confusion.reindex(columns=list(LABELS), fill_value=0).fillna(0)
    confusion = confusion.astype(np.int64)
    boundary = pd.DataFrame([boundary_row(key, digest.row_frame(key))
                             for key in digest.row_keys()])
    errata = errata_table()
    tables = root / "tables"
    tables.mkdir(parents=True, exist_ok=True)
    for name, table, index in (("agreement", agreement, True), ("confusion", confusion, True),
                               ("boundary", boundary, False), ("errata", errata, False)):
        _atomic_csv(table, tables / f"{name}.csv", index)
    figs = figures.survey_figures(digest.figure_frame(), spec, root / "figures",
                                  bifurcation=_bifurcation_row(digest, paths),
                                  examples=[digest.member_of_label(lab) for lab in
                                            ("converging", "periodic", "divergent")])

    total = agreement.iloc[-1]
    ok_agree = total["agreement_outside"] >= 0.99
    ok_bound = bool(boundary["within_spacing"].all())
    lines = [
        "# delaymap survey report", "",
        f"{digest.finished} of {spec.n_members} members finished; T = {spec.T:g}, h = {spec.h:g}, "
        f"{spec.dtype} on {spec.arch}; eps = {', '.join(f'{e:g}' for e in spec.eps)}.", "",
        "## Summary", "",
        f"- Agreement with the exact linear stability outside the boundary band: "
        f"**{100 * total['agreement_outside']:.2f}%** of {int(total['outside_band'])} members "
        f"({'meets' if ok_agree else 'misses'} the 99% target).",
        f"- Boundary band (|spectral abscissa| T < {BAND_E_FOLDS:g}): {int(total['band'])} "
        f"members, agreement there {100 * np.nan_to_num(total['agreement_band']):.1f}% "
        f"(not counted above).",
        f"- Simulated critical delay within one grid spacing of the exact tau* in "
        f"{int(boundary['within_spacing'].sum())} of {len(boundary)} (alpha, m, inertia) rows"
        f"{'' if ok_bound else ' (NOT all)'}.", "",
        "## What becomes of the paper's claims", "", *paper_claims_text(boundary), "",
        "## Figures", "", *[f"![{p.stem}](figures/{p.name})" for p in figs], "",
        "## Boundary: simulated critical delay against theory", "",
        _md(boundary.drop(columns=["I1", "I2", "I3"]) if boundary[["I1", "I2", "I3"]]
            .nunique().max() == 1 else boundary), "",
        "## Agreement per (alpha, m, inertia)", "", _md(agreement.reset_index()), "",
        "## Confusion matrix (predicted stability x label)", "", _md(confusion.reset_index()),
        "", "## Errata: the paper's section 6 against its own formulas and the exact values", "",
        _md(errata), "",
        "Exact values: crossings of the characteristic equation (6.10) with the derived a, "
        "confirmed by the pseudospectral abscissa; Hopf coefficients from the normal form on "
        "the invariant sphere (see docs/theory.md).", "",
    ]
    path = root / "report.md"
    atomic_write(path, "\n".join(lines))
    return path


def _bifurcation_row(digest, paths) -> tuple | None:
    """(alpha, m, inertia, members) of the row with the most periodic members (first such
    row in sorted order), its members read from the chunks alone; None without any."""
    import pyarrow.parquet as pq

    periodic = digest.counts.sort_index()["periodic"]
    if not (periodic > 0).any():
        return None
    alpha, m, I1, I2, I3 = periodic.idxmax()
    cols = ["member_id", "tau", "alpha", "m", "I1", "I2", "I3", "label", "last_abs_M2",
            "period"]
    filters = [("alpha", "==", alpha), ("m", "==", m), ("I1", "==", I1), ("I2", "==", I2),
               ("I3", "==", I3)]
    parts = [pq.read_table(p, columns=cols, filters=filters).to_pandas() for p in paths]
    rows = pd.concat(parts, ignore_index=True).sort_values("member_id", kind="stable")
    return alpha, m, (I1, I2, I3), rows.reset_index(drop=True)


def _md(df: pd.DataFrame) -> str:
    def fmt(x):
        if isinstance(x, float):
            return f"{x:.6g}"
        return x.replace("|", "\\|") if isinstance(x, str) else x

    return df.apply(lambda col: col.map(fmt) if col.dtype == object else col).to_markdown(
        index=False, floatfmt=".5g")


def _atomic_csv(df: pd.DataFrame, path: Path, index: bool) -> None:
    atomic_write(path, df.to_csv(index=index))
