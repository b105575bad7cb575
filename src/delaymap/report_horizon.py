"""The report's summary line on undetermined members and the fate horizon.

One pass over the verified chunks (:func:`horizon_text`): the undetermined share, how many
members ran past T and how many fates are final; the horizons' median and mean from their
value counts (:func:`median_and_mean`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .report_agreement import BAND_E_FOLDS


def horizon_text(spec, paths: list[Path]) -> str:
    """The undetermined share (overall, and outside the members too slow to decide even at
    T_max: |spectral abscissa| T_max < BAND_E_FOLDS), how many members ran past T, and how
    many fates are final (one pass over the chunks' label, horizon and fate_converged
    columns; stores written before those columns count none). Per chunk, in memory that does
    not grow with the survey: counts, and the horizons as value counts (a member's horizon is
    one of T, 2 T, 4 T, ..., T_max), from which median and mean are exact."""
    import pyarrow.parquet as pq

    from .theory import spectral_abscissa
    from .theory.spectrum import clear_cache

    n = longer = final = undecided = decidable = 0
    horizons: dict[float, int] = {}
    member_cols = ["tau", "alpha", "m", "I1", "I2", "I3"]
    for path in paths:
        names = pq.read_schema(path).names
        cols = ["label", *member_cols] + [c for c in ("horizon", "fate_converged")
                                          if c in names]
        chunk = pq.read_table(path, columns=cols).to_pandas()
        n += len(chunk)
        rows = chunk.loc[chunk["label"] == "undetermined", member_cols]
        if len(rows):
            s = spectral_abscissa(*(rows[c].to_numpy() for c in member_cols))
            undecided += len(rows)
            decidable += int((np.abs(s) * spec.horizon_max >= BAND_E_FOLDS).sum())
            clear_cache()  # chunks hold disjoint delays (as in the digest)
        if "horizon" in chunk:
            hz = chunk["horizon"].to_numpy(float)
            longer += int((hz > spec.T).sum())
            for v, k in zip(*np.unique(hz, return_counts=True), strict=True):
                horizons[float(v)] = horizons.get(float(v), 0) + int(k)
        if "fate_converged" in chunk:
            final += int(chunk["fate_converged"].sum())
    span = ""
    if horizons:
        median, mean = median_and_mean(horizons)
        span = f" (median horizon {median:g}, mean {mean:.4g}; column horizon)"
    return (f"Undetermined: **{100 * undecided / max(n, 1):.2f}%** ({undecided} of {n} "
            f"members); outside the members too slow to decide even at T_max "
            f"(|spectral abscissa| T_max < {BAND_E_FOLDS:g}): **{100 * decidable / max(n, 1):.2f}"
            f"%** ({decidable}). Fates final (two successive blocks agreed, or the linear "
            f"regime decided): **{100 * final / max(n, 1):.2f}%** ({final}); the others are "
            f"shown \"(not final)\" and no boundary is drawn through them. {longer} members "
            f"ran past T = {spec.T:g} in doubling blocks until their fate was final, up to "
            f"T_max = {spec.horizon_max:g}{span}.")


def median_and_mean(counts: dict[float, int]) -> tuple[float, float]:
    """Median (as numpy's: the mean of the two middle values for an even count) and mean of
    the values ``counts`` holds with their multiplicities."""
    values = np.array(sorted(counts))
    cum = np.cumsum([counts[v] for v in values])
    total = int(cum[-1])

    def kth(k: int) -> float:  # the k-th smallest value, 0-based
        return float(values[np.searchsorted(cum, k, side="right")])

    median = kth(total // 2) if total % 2 else 0.5 * (kth(total // 2 - 1) + kth(total // 2))
    return median, float(sum(v * k for v, k in counts.items()) / total)
