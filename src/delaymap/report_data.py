"""One streaming pass over a survey's verified chunks for the report, in bounded memory.

:func:`digest_survey` reads the chunks one at a time (only the columns the report needs), joins
each with the theory (:func:`delaymap.report.join_theory`), appends it to
``members_theory.parquet`` and keeps:

- counts per (alpha, m, inertia) row for the agreement table, and for the confusion matrix;
- the per-row theory thresholds (tau*, tau0, tau_c: one value per row);
- per member, in member_id order, the label code (int8, -1 = not finished) and the measured
  growth rate (float64): 9 bytes per member, the "figure grids" from which the boundary table
  and the figures are rebuilt row by row.

So the report's memory is the grids plus one chunk, not every member's row (about 3.4 kB).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from .spec import SurveySpec

# Columns of a chunk the report reads.
REPORT_COLUMNS = ["member_id", "tau", "alpha", "m", "I1", "I2", "I3", "eps", "psi", "label",
                  "fate", "growth_rate"]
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

    def row_keys(self) -> list[tuple]:
        """(alpha, m, I1, I2, I3) of every row with a finished member, sorted by value."""
        return sorted(self.thresholds)

    def row_ids(self, key: tuple) -> np.ndarray:
        """Member ids of row ``key`` in member_id order (over tau, eps, psi), finished only."""
        spec = self.spec
        ia, im = spec.alpha.index(key[0]), spec.m.index(key[1])
        ii = spec.inertia.index(tuple(key[2:]))
        nt, ne, npsi = len(spec.tau), len(spec.eps), len(spec.psi)
        t, e, p = (g.ravel() for g in np.indices((nt, ne, npsi)))
        ids = np.ravel_multi_index((t, np.full_like(t, ia), np.full_like(t, im),
                                    np.full_like(t, ii), e, p), spec.shape)
        return ids[self.codes[ids] >= 0]

    def row_frame(self, key: tuple) -> pd.DataFrame:
        """The row's finished members: tau, simulated, growth_rate, label and thresholds."""
        from .report import UNSTABLE_LABELS

        ids = self.row_ids(key)
        label = np.asarray(self.labels, dtype=object)[self.codes[ids]]
        tau = np.asarray(self.spec.tau)[np.unravel_index(ids, self.spec.shape)[0]]
        simulated = np.select([label == "converging", np.isin(label, UNSTABLE_LABELS)],
                              ["stable", "unstable"], "undetermined")
        frame = pd.DataFrame({"member_id": ids, "tau": tau, "label": label,
                              "simulated": simulated, "growth_rate": self.growth[ids]})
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
            per_eps = len(spec.eps) * len(spec.psi)
            stride = math.ceil(math.sqrt(spec.n_members / per_eps / FIGURE_MAX_MEMBERS))
            grids = np.meshgrid(np.arange(0, len(spec.tau), stride),
                                np.arange(0, len(spec.alpha), stride),
                                np.arange(len(spec.m)), np.arange(len(spec.inertia)), [0], [0],
                                indexing="ij")
            ids = np.ravel_multi_index([g.ravel() for g in grids], spec.shape)
            ids = ids[self.codes[ids] >= 0]
        frame = spec.members(ids)
        frame["label"] = np.asarray(self.labels, dtype=object)[self.codes[ids]]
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


def digest_survey(spec: SurveySpec, paths: list[Path], members_theory) -> SurveyDigest:
    """One pass over the chunk files ``paths``; writes the joined rows to the binary file
    object ``members_theory`` (Parquet) and returns the :class:`SurveyDigest`."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from .classify import LABELS
    from .report import agreement_counts, confusion_table, join_theory
    from .theory.spectrum import clear_cache

    digest = SurveyDigest(spec, tuple(LABELS), np.full(spec.n_members, -1, dtype=np.int8),
                          np.full(spec.n_members, np.nan))
    writer = None
    try:
        for path in paths:
            chunk = pq.read_table(path, columns=REPORT_COLUMNS).to_pandas()
            joined = join_theory(chunk, spec.T)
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
