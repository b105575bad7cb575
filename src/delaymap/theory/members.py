"""Per-member theory for surveys: the exact spectral abscissa, tau*, and the paper's thresholds."""

from __future__ import annotations

import numpy as np
import pandas as pd

from ..errors import bad_value
from .coefficients import paper_thresholds
from .crossings import tau_star
from .spectrum import spectral_abscissa

# Abscissa (relative to |m|) below which a member counts as asymptotically stable; the
# polished abscissa is exact to ~1e-15, and alpha = 0 (neutral, abscissa 0) must not pass.
STABLE_TOL = 1e-12

MEMBER_THEORY_COLUMNS = ("spectral_abscissa", "predicted_stable", "tau_star", "omega_star",
                         "tau_c_paper", "tau0_paper", "tau0_formula")


def member_theory(df: pd.DataFrame) -> pd.DataFrame:
    """The theory for every member row: a DataFrame aligned with ``df`` (same index).

    Args:
        df: columns tau [time], alpha, m, I1, I2, I3 (other columns are ignored).

    Returns:
        DataFrame with columns spectral_abscissa [1/time], predicted_stable (abscissa
        < -STABLE_TOL |m|), tau_star, omega_star (see :func:`tau_star`), tau_c_paper,
        tau0_paper, tau0_formula (see :func:`paper_thresholds`). Rows are reduced by the
        (tau |m|, alpha |m|) scaling and unique rows are computed once; 1e5 rows take about
        a minute on 2 cores.
    """
    missing = [c for c in ("tau", "alpha", "m", "I1", "I2", "I3") if c not in df]
    if missing:
        raise bad_value("df", f"columns {list(df.columns)}", f"a table with {missing}")
    tau, alpha, m, I1, I2, I3 = (df[c].to_numpy(dtype=float) for c in
                                 ("tau", "alpha", "m", "I1", "I2", "I3"))
    s = spectral_abscissa(tau, alpha, m, I1, I2, I3)
    ts, ws = tau_star(alpha, m, I1, I2, I3)
    pt = paper_thresholds(alpha, m, I1, I2, I3)
    return pd.DataFrame(
        {
            "spectral_abscissa": s,
            "predicted_stable": s < -STABLE_TOL * np.abs(m),
            "tau_star": ts,
            "omega_star": ws,
            "tau_c_paper": pt["tau_c_paper"].to_numpy(),
            "tau0_paper": pt["tau0_paper"].to_numpy(),
            "tau0_formula": pt["tau0_formula"].to_numpy(),
        },
        index=df.index,
    )
