"""Agreement of the simulated labels with the exact linear stability, member by member.

Agreement is about linear stability: a member predicted stable (spectral abscissa < 0) should be
labelled converging; one predicted unstable, periodic or divergent. Members whose perturbation
changes by less than ``exp(BAND_E_FOLDS)`` over the run (|abscissa| T < BAND_E_FOLDS) are too
close to the boundary to be decided within T: they are counted apart (the "band").

Owns the verdict columns (:func:`join_theory`, :func:`add_verdicts`), the per-row counts that
add up over chunks (:func:`agreement_counts`), the agreement table built from them and the
confusion matrix.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

# |spectral abscissa| * T below this: the run is too short to decide (e^2 ~ 7x change).
BAND_E_FOLDS = 2.0
ROW_KEYS = ["alpha", "m", "I1", "I2", "I3"]
UNSTABLE_LABELS = ("periodic", "divergent")


def join_theory(df: pd.DataFrame, T: float) -> pd.DataFrame:
    """Members with the theory columns, ``predicted``/``simulated`` stability and the band.

    Adds: the columns of :func:`delaymap.theory.member_theory`; predicted ("stable" or
    "unstable"); simulated ("stable", "unstable" or "undetermined", from the label);
    in_band (|abscissa| T < BAND_E_FOLDS); agrees (predicted == simulated).
    """
    from .theory import member_theory

    return add_verdicts(df.join(member_theory(df)), T)


def add_verdicts(out: pd.DataFrame, T: float) -> pd.DataFrame:
    """Adds predicted, simulated, in_band and agrees (see :func:`join_theory`) to members with
    predicted_stable, spectral_abscissa [1/time] and label columns; returns ``out``."""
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


def agreement_counts(joined: pd.DataFrame, keys: list[str] = ROW_KEYS) -> pd.DataFrame:
    """Per row (default (alpha, m, inertia)): integer counts that add up over chunks (index
    ``keys``, default ROW_KEYS).

    Columns :data:`AGREEMENT_COUNTS`: members, outside_band, agree_outside (agreeing members
    outside the band), band, agree_band, undetermined, periodic (labelled periodic).
    """
    frame = pd.DataFrame({
        **{k: joined[k] for k in keys},
        "members": 1,
        "outside_band": ~joined["in_band"],
        "agree_outside": ~joined["in_band"] & joined["agrees"],
        "band": joined["in_band"],
        "agree_band": joined["in_band"] & joined["agrees"],
        "undetermined": joined["simulated"] == "undetermined",
        "periodic": joined["label"].astype(str) == "periodic",
    })
    return frame.groupby(keys, sort=True)[AGREEMENT_COUNTS].sum().astype(np.int64)


def agreement_from_counts(counts: pd.DataFrame) -> pd.DataFrame:
    """The agreement table from (summed) :func:`agreement_counts`: per row and overall
    ("all"), members, outside_band, agreement_outside (fraction), band, agreement_band,
    undetermined."""
    counts = counts.sort_index().astype(np.int64)
    total = counts.sum().to_frame().T
    keys = list(counts.index.names)
    total.index = pd.MultiIndex.from_tuples([("all",) * len(keys)], names=keys)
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
