"""Grid points whose members, started from different initial histories, reach different fates
(any model): the multistability table of a survey with several initial tilts.

A point is the members' row (the model's parameters) and delay tau; its members differ in the
initial history (eps, psi) only. Where they end differently the fate depends on the history:
coexisting attractors, or an attractor beside histories that escape it.
"""

from __future__ import annotations

import pandas as pd

# Rows of the table shown in report.md (the CSV holds all).
MD_ROWS = 20


def multistability_table(joined: pd.DataFrame, row_keys: list[str],
                         fate: str = "fate") -> pd.DataFrame:
    """Per point (row keys, tau) with more than one distinct fate over its members: the keys,
    members, n_fates and fates ("name (count)" by decreasing count)."""
    cols = [*row_keys, "tau", "members", "n_fates", "fates"]
    rows = []
    for key, g in joined.groupby([*row_keys, "tau"], sort=True):
        counts = g[fate].astype(str).value_counts()
        if len(counts) > 1:
            rows.append({**dict(zip([*row_keys, "tau"], key, strict=True)),
                         "members": int(len(g)), "n_fates": int(len(counts)),
                         "fates": "; ".join(f"{name} ({n})" for name, n in counts.items())})
    return pd.DataFrame(rows, columns=cols)


def multistability_lines(table: pd.DataFrame, n_histories: int) -> list[str]:
    """report.md's section on the table (``n_histories``: initial histories per point)."""
    from .report_text import markdown_table

    lines = ["## Multistability: one parameter point, several fates", ""]
    if n_histories < 2:
        return lines + ["The grid has one initial history per point: multistability cannot "
                        "be seen.", ""]
    if table.empty:
        return lines + ["At every point all initial histories reach the same fate.", ""]
    return lines + [f"{len(table)} points whose members, started from different initial "
                    f"histories, reach different fates (first {min(len(table), MD_ROWS)}; all "
                    f"in tables/multistability.csv):", "",
                    markdown_table(table.head(MD_ROWS)), ""]
