"""The members a model's report reads, streamed one verified chunk at a time (any model).

:func:`read_joined` reads each chunk (only the columns asked for), joins it with the model's
theory (the model report's ``join``: per member, so chunk by chunk gives the rows a join of
the whole survey gives) and compacts it before the next chunk is read: string columns in
pandas' (Arrow-backed) string dtype, never as Python objects (a join's ``np.where`` of names
would cost a fresh ~60-byte string a member), and only the columns the report keeps survive.
So the report's memory is the compact frame plus one chunk, never every chunk's raw rows and
their joined copy at once (``benchmarks/report_memory.py --model``). The members of the
refinement levels (:mod:`delaymap.refine`) are read the same way with their ``level`` column
(:func:`read_refined_joined`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq

Join = Callable[[pd.DataFrame], pd.DataFrame]


def read_joined(paths: Sequence[Path], columns: Sequence[str], join: Join,
                optional: Sequence[str] = (), keep: Sequence[str] | None = None
                ) -> pd.DataFrame:
    """Every chunk of ``paths`` read, joined and compacted, concatenated in path order.

    Args:
        paths: verified chunk files (parquet).
        columns: the chunk columns to read (every chunk has them).
        join: the model's per-member join (adds its theory and verdict columns).
        optional: columns read where a chunk has them, NaN where it does not (older stores).
        keep: the columns of the result (default: all the join gives).

    Returns:
        One row per member, in path and row order; string columns as object columns over
        one shared string per value.
    """
    parts = []
    for path in paths:
        names = set(pq.read_schema(path).names)
        frame = pq.read_table(path, columns=[*columns, *(c for c in optional if c in names)]
                              ).to_pandas()
        for name in optional:
            if name not in frame:
                frame[name] = np.nan
        joined = join(frame)
        parts.append(_compact(joined if keep is None else joined[list(keep)]))
    return _concat(parts)


def read_refined_joined(level_paths: Sequence[tuple[int, Path]], columns: Sequence[str],
                        join: Join, optional: Sequence[str] = (),
                        keep: Sequence[str] | None = None) -> pd.DataFrame | None:
    """The members of the verified refinement-level chunks ``level_paths`` ((level, path),
    from :func:`delaymap.store.verified_level_paths`) as :func:`read_joined` gives them, with
    their ``level`` column; None without any."""
    if not level_paths:
        return None
    keep = None if keep is None else [*keep, "level"]
    return read_joined([p for _, p in level_paths], [*columns, "level"], join, optional, keep)


def with_refined(grid: pd.DataFrame, refined: pd.DataFrame | None) -> pd.DataFrame:
    """The grid's members with a ``level`` column (0), followed by the refined members (their
    columns that the grid has); the grid alone (unchanged) without refined members."""
    if refined is None:
        return grid
    return pd.concat([grid.assign(level=np.int64(0)),
                      refined[[c for c in grid.columns if c in refined] + ["level"]]],
                     ignore_index=True)


def _compact(frame: pd.DataFrame) -> pd.DataFrame:
    """String columns a join made as Python objects (``np.where`` of names) as pandas'
    string dtype (Arrow-backed from pandas 3: about 9 bytes a member instead of a pointer to
    a fresh ~60-byte string each)."""
    out = frame.reset_index(drop=True)
    for name in out.columns:
        if out[name].dtype == object:
            out[name] = out[name].astype("str")
    return out


def _concat(parts: list[pd.DataFrame]) -> pd.DataFrame:
    """The compact parts concatenated (string columns stay in the string dtype)."""
    return pd.concat(parts, ignore_index=True) if parts else pd.DataFrame()
