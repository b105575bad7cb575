"""One streaming pass over a survey's verified chunks for the report, in bounded memory.

:func:`digest_survey` reads the chunks one at a time (only the columns the report needs), joins
each with the theory (:func:`delaymap.report_agreement.join_theory`), appends it to
``members_theory.parquet`` and keeps:

- counts per (alpha, m, inertia) row for the agreement table, and for the confusion matrix;
- the per-row theory thresholds (tau*, tau0, tau_c: one value per row);
- per member, in member_id order, the label code (int8, -1 = not finished), the fate code
  (int16 into the fate names met so far, -1 = not finished) and the measured growth rate
  (float64), and, when the store has them, the two Lyapunov exponents (float32): 11 bytes per
  member (19 with the exponents), the "figure grids" from which the boundary table, the fate
  words, the multistability table and the figures are rebuilt row by row;
- counts per (row, fate); the step-limited members (count, and the first
  :data:`~delaymap.report_chunk.LIST_MAX_ROWS` of them); members at rest on another axis
  than +e1, joined with the linear theory of that axis (:func:`delaymap.theory.axis_theory`;
  counts, and the first :data:`~delaymap.report_chunk.LIST_MAX_ROWS`);
- every member's attractor family (sphere-drawn histories included; the rest of the digest
  holds the (eps, psi) cone's members only), for the coexisting attractors.

So the report's memory is the grids plus one chunk, not every member's row (about 3.4 kB).
The members of the refinement levels (:mod:`delaymap.refine`, a few per boundary) are read
whole into ``SurveyDigest.refined`` (:func:`read_refined`); the boundary table uses them, the
maps and agreement counts stay on the grid.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from .report_chunk import NOT_FINAL, digest_extras, digest_families, name_codes
from .spec import SurveySpec

# Columns of a chunk the report reads.
REPORT_COLUMNS = ["member_id", "tau", "alpha", "m", "I1", "I2", "I3", "eps", "psi", "label",
                  "fate", "growth_rate"]
# Read too when the chunk has them (older stores lack step_limited, most lack the exponents).
OPTIONAL_COLUMNS = ["step_limited", "h_member", "lyapunov1", "lyapunov2", "fate_converged"]
# Names that are no fate at all (the integration followed no solution): shown as they are.
NO_FATE = ("non-finite", "blow-up", "invariant lost")


def shown_fates(chunk: pd.DataFrame) -> np.ndarray:
    """The fate names the report shows for a chunk's rows: ``fate``, with NOT_FINAL appended
    where ``fate_converged`` is false (stores without that column: as stored)."""
    fate = chunk["fate"].astype(str).to_numpy().astype(object)
    if "fate_converged" not in chunk:
        return fate
    open_ = ~chunk["fate_converged"].to_numpy(dtype=bool) & ~np.isin(fate, NO_FATE)
    fate[open_] = fate[open_] + NOT_FINAL
    return fate
# Columns of members_theory.parquet.
THEORY_COLUMNS = ["member_id", "alpha", "m", "I1", "I2", "I3", "tau", "eps", "psi", "label",
                  "fate", "growth_rate", "spectral_abscissa", "predicted", "simulated",
                  "in_band", "agrees", "tau_star", "omega_star", "tau_c_paper", "tau0_paper",
                  "tau0_formula"]
ROW_THRESHOLDS = ["tau_star", "tau0_paper", "tau0_formula", "tau_c_paper"]
# At most this many members go into the stability-map and collapse figures; larger surveys
# are thinned along tau and alpha (a figure has fewer pixels than that).
FIGURE_MAX_MEMBERS = 1_000_000


@dataclass
class SurveyDigest:
    """What the report keeps of a survey after one pass (see the module docstring).

    codes: label index into ``labels`` per member_id, -1 where not finished, shape (n,);
    growth: growth rate [1/time] per member_id (NaN where not finished), shape (n,);
    counts: per row key (alpha, m, I1, I2, I3), summed agreement counts; confusion: summed
    crosstab; thresholds: per row key, the theory thresholds; finished: members read.
    """

    spec: SurveySpec
    labels: tuple[str, ...]
    codes: np.ndarray
    growth: np.ndarray
    counts: pd.DataFrame | None = None
    confusion: pd.DataFrame | None = None
    thresholds: dict = field(default_factory=dict)
    finished: int = 0
    fates: list = field(default_factory=list)
    fate_codes: np.ndarray | None = None
    lyapunov: np.ndarray | None = None
    fate_counts: dict = field(default_factory=dict)
    step_limited: int = 0
    step_limited_rows: list = field(default_factory=list)
    axis_counts: dict = field(default_factory=dict)
    axis_rows: list = field(default_factory=list)
    refined: pd.DataFrame | None = None
    families: list = field(default_factory=list)
    family_codes: np.ndarray | None = None

    def fate_code(self, names: np.ndarray) -> np.ndarray:
        """Codes (int16) of the fate names ``names``, new names appended to ``fates``."""
        return name_codes(self.fates, names).astype(np.int16)

    def fate_of(self, codes: np.ndarray) -> np.ndarray:
        """Fate names (object array) of ``codes``; "" for -1."""
        names = np.asarray(self.fates + [""], dtype=object)
        return names[np.where(codes >= 0, codes, len(self.fates))]

    def fate_table(self) -> pd.DataFrame:
        """Members per fate (columns, most common first) per (alpha, m, inertia) row and
        overall ("all"), index ROW_KEYS."""
        from .report_agreement import ROW_KEYS

        if not self.fate_counts:
            return pd.DataFrame()
        s = pd.Series(self.fate_counts)
        s.index = pd.MultiIndex.from_tuples([(*k, f) for k, f in s.index],
                                            names=[*ROW_KEYS, "fate"])
        table = s.unstack("fate", fill_value=0).sort_index().astype(np.int64)
        table = table[table.sum().sort_values(ascending=False, kind="stable").index]
        total = table.sum().to_frame().T
        total.index = pd.MultiIndex.from_tuples([("all",) * len(ROW_KEYS)], names=ROW_KEYS)
        return pd.concat([table, total])

    def point_fates(self) -> np.ndarray:
        """Fate codes per grid point (tau, alpha, m, inertia) x (eps, psi) cone, shape
        (n_points, n_eps * n_psi); -1 where not finished."""
        spec = self.spec
        return self.fate_codes.reshape(-1, spec.histories_per_point)[:, :spec.cone_histories]

    def dominant_fates(self) -> np.ndarray:
        """Per grid point (C order over tau, alpha, m, inertia), the most common fate code
        over its (eps, psi) members (ties: the first in member order), -1 if none finished."""
        codes = self.point_fates()
        if codes.shape[1] == 1:
            return codes[:, 0].copy()
        best = np.full(len(codes), -1, dtype=np.int16)
        count = np.zeros(len(codes), dtype=np.int64)
        for j in range(codes.shape[1] - 1, -1, -1):  # reversed: ties go to the first
            c = codes[:, j]
            n = (codes == c[:, None]).sum(axis=1)
            take = (c >= 0) & (n >= count)
            best[take], count[take] = c[take], n[take]
        return best

    def multistable(self) -> pd.DataFrame:
        """Grid points whose finished (eps, psi) members reach different fates: tau, alpha,
        m, I1, I2, I3, members, n_fates, fates (names with counts), point (flat index)."""
        codes = self.point_fates()
        cols = ["tau", "alpha", "m", "I1", "I2", "I3", "members", "n_fates", "fates", "point"]
        if codes.shape[1] < 2:
            return pd.DataFrame(columns=cols)
        srt = np.sort(codes, axis=1)
        distinct = ((np.diff(srt, axis=1) != 0) & (srt[:, 1:] >= 0)).sum(axis=1) + (
            srt[:, 0] >= 0)
        hits = np.flatnonzero(distinct > 1)
        spec = self.spec
        rows = []
        for p in hits:
            it, ia, im, ii = np.unravel_index(p, spec.point_shape)
            c = codes[p][codes[p] >= 0]
            u, n = np.unique(c, return_counts=True)
            order = np.argsort(-n, kind="stable")
            rows.append({"tau": spec.tau[it], "alpha": spec.alpha[ia], "m": spec.m[im],
                         "I1": spec.inertia[ii][0], "I2": spec.inertia[ii][1],
                         "I3": spec.inertia[ii][2], "members": int(len(c)),
                         "n_fates": int(len(u)),
                         "fates": "; ".join(f"{self.fates[u[k]]} ({n[k]})" for k in order),
                         "point": int(p)})
        return pd.DataFrame(rows, columns=cols)

    def basin_frame(self, point: int) -> pd.DataFrame:
        """The finished members of grid point ``point`` (flat index over tau, alpha, m,
        inertia): member columns and fate."""
        per = self.spec.histories_per_point
        ids = np.arange(point * per, point * per + self.spec.cone_histories, dtype=np.int64)
        ids = ids[self.fate_codes[ids] >= 0]
        frame = self.spec.members(ids)
        frame["fate"] = self.fate_of(self.fate_codes[ids])
        return frame

    def axis_table(self) -> pd.DataFrame:
        """Counts of the members at rest on another axis: axis, fate, members,
        predicted_stable (theory of that axis says the rotation is stable), agree."""
        rows = [{"fate": f, "axis": a, "members": n_all, "predicted_stable": n_ok}
                for (f, a), (n_all, n_ok) in sorted(self.axis_counts.items())]
        return pd.DataFrame(rows, columns=["fate", "axis", "members", "predicted_stable"])

    def row_keys(self) -> list[tuple]:
        """(alpha, m, I1, I2, I3) of every row with a finished member, sorted by value."""
        return sorted(self.thresholds)

    def row_ids(self, key: tuple) -> np.ndarray:
        """Member ids of row ``key`` in member_id order (over tau, eps, psi), finished only."""
        spec = self.spec
        ia, im = spec.alpha.index(key[0]), spec.m.index(key[1])
        ii = spec.inertia.index(tuple(key[2:]))
        nt = len(spec.tau)
        t, k = (g.ravel() for g in np.indices((nt, spec.cone_histories)))
        point = np.ravel_multi_index((t, np.full_like(t, ia), np.full_like(t, im),
                                      np.full_like(t, ii)), spec.point_shape)
        ids = point * spec.histories_per_point + k
        return ids[self.codes[ids] >= 0]

    def row_frame(self, key: tuple) -> pd.DataFrame:
        """The row's finished members: tau, simulated, growth_rate, label and thresholds;
        with refinement levels (``refined``) their members of the row too and a ``level``
        column (0 = grid)."""
        from .report_agreement import ROW_KEYS, UNSTABLE_LABELS

        ids = self.row_ids(key)
        label = np.asarray(self.labels, dtype=object)[self.codes[ids]]
        tau = np.asarray(self.spec.tau)[ids // (self.spec.n_members // len(self.spec.tau))]
        frame = pd.DataFrame({"member_id": ids, "tau": tau, "label": label,
                              "growth_rate": self.growth[ids]})
        if self.fate_codes is not None:
            frame["fate"] = self.fate_of(self.fate_codes[ids])
        if self.lyapunov is not None:
            frame["lyapunov2"] = self.lyapunov[ids, 1].astype(float)
        if self.refined is not None:
            r = self.refined
            sel = np.all(r[ROW_KEYS].to_numpy(dtype=float) == np.asarray(key, dtype=float),
                         axis=1)
            frame = pd.concat([frame.assign(level=np.int64(0)),
                               r.loc[sel, [c for c in frame.columns if c in r]
                                     + ["level"]]], ignore_index=True)
        label = frame["label"].to_numpy(dtype=object)
        frame.insert(3, "simulated", np.select(
            [label == "converging", np.isin(label, UNSTABLE_LABELS)],
            ["stable", "unstable"], "undetermined"))
        for name, value in zip(ROW_THRESHOLDS, self.thresholds[key], strict=True):
            frame[name] = value
        return frame

    def figure_frame(self) -> pd.DataFrame:
        """Finished members (member columns and label) for the map figures, thinned along
        tau and alpha to at most about :data:`FIGURE_MAX_MEMBERS`, in member_id order."""
        spec = self.spec
        if spec.n_members <= FIGURE_MAX_MEMBERS:
            ids = np.flatnonzero(self.codes >= 0)
        else:  # thin the grid itself (no n-sized index arrays): every stride-th tau and
            # alpha, all m and inertia, the first eps and psi
            per = spec.histories_per_point
            stride = math.ceil(math.sqrt(spec.n_members / per / FIGURE_MAX_MEMBERS))
            grids = np.meshgrid(np.arange(0, len(spec.tau), stride),
                                np.arange(0, len(spec.alpha), stride),
                                np.arange(len(spec.m)), np.arange(len(spec.inertia)),
                                indexing="ij")
            ids = np.ravel_multi_index([g.ravel() for g in grids], spec.point_shape) * per
            ids = ids[self.codes[ids] >= 0]
        frame = spec.members(ids)
        frame["label"] = np.asarray(self.labels, dtype=object)[self.codes[ids]]
        frame["fate"] = self.fate_of(self.fate_codes[ids])
        per = spec.histories_per_point
        frame["point_fate"] = self.fate_of(self.dominant_fates()[ids // per])
        if self.lyapunov is not None:
            frame["lyapunov1"] = self.lyapunov[ids, 0].astype(float)
            frame["lyapunov2"] = self.lyapunov[ids, 1].astype(float)
        return frame

    def member_of_label(self, label: str) -> pd.DataFrame | None:
        """The middle finished member (in member_id order) with this label, as a one-row
        frame of member columns and label; None if there is none."""
        code = self.labels.index(label)
        target = int(np.count_nonzero(self.codes == code)) // 2
        seen, block = 0, 1 << 20
        for start in range(0, len(self.codes), block):
            hits = np.flatnonzero(self.codes[start:start + block] == code)
            if seen + len(hits) > target:
                member = start + int(hits[target - seen])
                break
            seen += len(hits)
        else:
            return None
        frame = self.spec.members(np.array([member]))
        frame["label"] = label
        return frame


def read_refined(paths: list[tuple[int, Path]]) -> pd.DataFrame | None:
    """The members of the verified refinement-level chunks ``paths`` ((level, path), from
    :func:`delaymap.store.verified_level_paths`): member columns, label, fate, growth_rate,
    level (and lyapunov2 when stored), fates as the report shows them (:func:`shown_fates`);
    None without any."""
    import pyarrow.parquet as pq

    if not paths:
        return None
    frames = []
    for _, path in paths:
        names = set(pq.read_schema(path).names)
        extra = [c for c in ("lyapunov2", "fate_converged") if c in names]
        frame = pq.read_table(path, columns=REPORT_COLUMNS + ["level"] + extra).to_pandas()
        frame["fate"] = shown_fates(frame)
        frames.append(frame.drop(columns=[c for c in ("fate_converged",) if c in frame]))
    return pd.concat(frames, ignore_index=True)


def digest_survey(spec: SurveySpec, paths: list[Path], members_theory) -> SurveyDigest:
    """One pass over the chunk files ``paths``; writes the joined rows to the binary file
    object ``members_theory`` (Parquet) and returns the :class:`SurveyDigest`."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from .classify import LABELS
    from .report_agreement import agreement_counts, confusion_table, join_theory
    from .theory.spectrum import clear_cache

    digest = SurveyDigest(spec, tuple(LABELS), np.full(spec.n_members, -1, dtype=np.int8),
                          np.full(spec.n_members, np.nan))
    digest.fate_codes = np.full(spec.n_members, -1, dtype=np.int16)
    digest.family_codes = np.full(spec.n_members, -1, dtype=np.int16)
    writer = None
    try:
        for path in paths:
            names = set(pq.read_schema(path).names)
            extra = [c for c in OPTIONAL_COLUMNS if c in names]
            chunk = pq.read_table(path, columns=REPORT_COLUMNS + extra).to_pandas()
            chunk["fate"] = shown_fates(chunk)
            digest_families(digest, chunk)
            if spec.sphere_histories:  # the sphere's histories enter the attractors only
                chunk = chunk[spec.in_cone(chunk["member_id"].to_numpy())]
                if not len(chunk):
                    continue
                chunk = chunk.reset_index(drop=True)
            digest_extras(digest, chunk)
            joined = join_theory(chunk[REPORT_COLUMNS], spec.T)
            table = pa.Table.from_pandas(joined[THEORY_COLUMNS], preserve_index=False)
            if writer is None:
                writer = pq.ParquetWriter(members_theory, table.schema)
            writer.write_table(table.cast(writer.schema))
            ids = joined["member_id"].to_numpy()
            digest.codes[ids] = pd.Categorical(joined["label"].astype(str),
                                               categories=LABELS).codes
            digest.growth[ids] = joined["growth_rate"].to_numpy(dtype=float)
            digest.finished += len(joined)
            counts = agreement_counts(joined)
            conf = confusion_table(joined)
            digest.counts = counts if digest.counts is None else digest.counts.add(
                counts, fill_value=0)
            digest.confusion = conf if digest.confusion is None else digest.confusion.add(
                conf, fill_value=0)
            rows = joined.drop_duplicates(["alpha", "m", "I1", "I2", "I3"])
            for rec in rows.itertuples(index=False):
                key = (rec.alpha, rec.m, rec.I1, rec.I2, rec.I3)
                digest.thresholds.setdefault(key, tuple(getattr(rec, c) for c in ROW_THRESHOLDS))
            del chunk, joined, table
            # chunks hold disjoint delays: the theory's row cache (hundreds of bytes per
            # distinct scaled row) would grow with the survey and is dropped between chunks
            clear_cache()
    finally:
        if writer is not None:
            writer.close()
    return digest
