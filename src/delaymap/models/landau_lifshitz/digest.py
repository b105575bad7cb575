"""One streaming pass over a Landau-Lifshitz survey's chunks for its report, in bounded memory.

:func:`digest_ll` reads the verified chunks one at a time (the columns the report needs), names
each member's fate as the report shows it (:func:`.verdicts.settled_fates`: a cycle two blocks
did not confirm is "precession not settled") and keeps, per member in member_id order, only

- the label code (int8 into ``labels``, -1 = not finished) and the fate code (int16 into
  ``fates``, -1 = not finished);
- the measured growth rate (the boundary interpolates its zero), t_singular and the
  classifier's amplitude (the cone angles are compared to 1e-8 degrees), float64, and
  fate_converged (bool);

28 bytes a member (the model's counterpart of the rigid body's :mod:`delaymap.report_data`).
Everything a member's row of the report needs is rebuilt from these and the grid
(:meth:`LLDigest.frame`: the member columns from the spec, the exact theory recomputed in
closed form), one row at a time (:meth:`LLDigest.rows`), so the report holds the arrays, one
chunk and one row, never every member's joined row.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq

from ...report_chunk import name_codes
from .verdicts import join_ll_theory, settled_fates

# The grid axes (spec attributes) of a row, in the order of the report's row keys
# (gamma, lambda, B, branch, m).
ROW_AXES = ("gamma", "lam", "B", "branch", "m")
# The grid axes of a member: tau, the row's, then the initial history (eps, psi).
_SHAPE_AXES = ("tau", "gamma", "lam", "B", "branch", "m", "eps", "psi")


@dataclass
class LLDigest:
    """Per-member arrays of a Landau-Lifshitz survey (see the module), shapes (n_members,)."""

    spec: object
    labels: list[str]
    label_codes: np.ndarray
    fates: list[str]
    fate_codes: np.ndarray
    growth: np.ndarray
    t_singular: np.ndarray
    amplitude: np.ndarray
    fate_converged: np.ndarray
    step_limited: int = 0
    smallest_step: float = float("inf")

    @property
    def finished(self) -> int:
        """Members read."""
        return int(np.count_nonzero(self.label_codes >= 0))

    def fate_of(self, ids: np.ndarray) -> np.ndarray:
        """Fate names (object array) of members ``ids`` (finished ones)."""
        return np.asarray(self.fates, dtype=object)[self.fate_codes[ids]]

    def fate_counts(self) -> pd.Series:
        """Finished members per fate, most common first (ties: by name)."""
        counts = np.bincount(self.fate_codes[self.fate_codes >= 0], minlength=len(self.fates))
        s = pd.Series(counts, index=pd.Index(self.fates, name="fate"), name="count")
        s = s[s > 0].sort_index()
        return s.sort_values(ascending=False, kind="stable")

    def rows(self) -> Iterator[tuple[tuple, np.ndarray]]:
        """(row key (gamma, lambda, B, branch, m), its finished member ids in member_id
        order) for every row with finished members, keys in increasing order."""
        spec = self.spec
        shape = spec.shape
        sorted_axes = [np.argsort(np.asarray(getattr(spec, a), dtype=float), kind="stable")
                       for a in ROW_AXES]
        grids = np.indices((shape[0], shape[6], shape[7]))
        t, e, p = (g.ravel() for g in grids)
        for index in itertools.product(*sorted_axes):
            full = [t, *(np.full_like(t, i) for i in index), e, p]
            ids = np.sort(np.ravel_multi_index(full, shape))
            ids = ids[self.label_codes[ids] >= 0]
            if len(ids):
                key = tuple(float(getattr(spec, a)[i]) for a, i in zip(ROW_AXES, index,
                                                                         strict=True))
                yield key, ids

    def frame(self, ids: np.ndarray) -> pd.DataFrame:
        """The members ``ids`` as the report's rows: the member columns, label, fate,
        growth_rate, t_singular, amplitude, fate_converged and the exact theory with the
        verdicts (:func:`.verdicts.join_ll_theory`)."""
        out = self.spec.members(np.asarray(ids, dtype=np.int64))
        out["label"] = np.asarray(self.labels, dtype=object)[self.label_codes[ids]]
        out["fate"] = self.fate_of(ids)
        out["growth_rate"] = self.growth[ids]
        out["t_singular"] = self.t_singular[ids]
        out["amplitude"] = self.amplitude[ids]
        out["fate_converged"] = self.fate_converged[ids]
        return join_ll_theory(out, self.spec.T)

    def figure_ids(self) -> np.ndarray:
        """The finished members the maps draw: the first gamma and m (the panels' own
        selection) and one initial phase psi (points of one (tau, lambda) pixel overdraw),
        in member_id order."""
        spec = self.spec
        shape = spec.shape
        axes = [np.arange(k) for k in shape]
        for name in ("gamma", "m"):
            axes[_SHAPE_AXES.index(name)] = [int(np.argmin(np.asarray(getattr(spec, name),
                                                                     dtype=float)))]
        axes[_SHAPE_AXES.index("psi")] = [0]
        grids = np.meshgrid(*axes, indexing="ij")
        ids = np.ravel_multi_index([g.ravel() for g in grids], shape)
        return ids[self.label_codes[ids] >= 0]


def digest_ll(spec, paths: Sequence[Path], columns: Sequence[str]) -> LLDigest:
    """One pass over the verified chunks ``paths`` of a Landau-Lifshitz survey (chunk columns
    ``columns``; t_singular and amplitude where a chunk has them, NaN else; the count of
    step-limited members and their smallest step h_member [time] where it has those)."""
    n = spec.n_members
    digest = LLDigest(spec=spec, labels=[], label_codes=np.full(n, -1, np.int8), fates=[],
                      fate_codes=np.full(n, -1, np.int16), growth=np.full(n, np.nan),
                      t_singular=np.full(n, np.nan), amplitude=np.full(n, np.nan),
                      fate_converged=np.zeros(n, dtype=bool))
    for path in paths:
        names = set(pq.read_schema(path).names)
        optional = [c for c in ("t_singular", "amplitude", "step_limited", "h_member")
                    if c in names]
        chunk = pq.read_table(path, columns=[*columns, *optional]).to_pandas()
        ids = chunk["member_id"].to_numpy(dtype=np.int64)
        digest.label_codes[ids] = name_codes(digest.labels, chunk["label"].astype(str))
        digest.fate_codes[ids] = name_codes(digest.fates, settled_fates(chunk))
        digest.growth[ids] = chunk["growth_rate"].to_numpy(dtype=float)
        digest.fate_converged[ids] = chunk["fate_converged"].to_numpy(dtype=bool)
        for name in ("t_singular", "amplitude"):
            if name in chunk:
                getattr(digest, name)[ids] = chunk[name].to_numpy(dtype=float)
        if "step_limited" in chunk:
            limited = chunk["step_limited"].to_numpy(dtype=bool)
            digest.step_limited += int(limited.sum())
            if limited.any() and "h_member" in chunk:
                digest.smallest_step = min(digest.smallest_step, float(
                    chunk["h_member"].to_numpy(dtype=float)[limited].min()))
    return digest
