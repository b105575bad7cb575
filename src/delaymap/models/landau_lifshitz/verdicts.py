"""Each Landau-Lifshitz member against the exact theory, and its fate as the report names it:
per member, so a chunk, a row or the whole survey give the same rows."""

from __future__ import annotations

import pandas as pd

from ...report_agreement import add_verdicts
from . import theory as ll


def join_ll_theory(df: pd.DataFrame, T: float) -> pd.DataFrame:
    """Members with spectral_abscissa [1/time], predicted_stable, predicted / simulated
    stability, in_band (|abscissa| T < BAND_E_FOLDS) and agrees, from the exact theory."""
    args = (df["tau"], df["gamma"], df["lambda"], df["B"], df["m"], df["branch"])
    out = df.copy()
    out["spectral_abscissa"] = ll.spectral_abscissa(*args)
    out["predicted_stable"] = ll.is_stable(*args)
    return add_verdicts(out, T)


def settled_fates(joined: pd.DataFrame) -> pd.Series:
    """The fate column with a cycle that two successive blocks did not confirm renamed
    "precession not settled" (a cone still widening or narrowing is no cycle)."""
    fate = joined["fate"].astype(str)
    unsure = ~joined["fate_converged"].astype(bool) & fate.str.contains("cycle")
    return fate.where(~unsure, "precession not settled")
