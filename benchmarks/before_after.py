"""The default survey before and after boundary refinement and the adaptive horizon.

Reads two survey directories' ``tables/boundary.csv`` (or the before one from git), prints per
row the relative error of the simulated first loss of stability against the exact tau* and the
undetermined share, and draws both into docs/figures/default_before_after.png.

    python benchmarks/before_after.py [BEFORE_BOUNDARY_CSV] [AFTER_SURVEY_DIR]

Defaults: the committed default survey of e3e9c7d (grid only, fixed T = 200: read with
``git show``) against results/default.
"""

from __future__ import annotations

import io
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from delaymap.figures_base import plt, save_figure
from delaymap.store import load_survey

BEFORE_COMMIT = "e3e9c7d"
OUT = Path("docs/figures/default_before_after.png")


def _before_tables() -> tuple[pd.DataFrame, pd.DataFrame]:
    def show(path):
        text = subprocess.run(["git", "show", f"{BEFORE_COMMIT}:{path}"], check=True,
                              capture_output=True, text=True).stdout
        return pd.read_csv(io.StringIO(text))

    return (show("results/default/tables/boundary.csv"),
            show("results/default/tables/agreement.csv"))


def main(argv: list[str]) -> int:
    if len(argv) > 1:
        before, before_agreement = pd.read_csv(argv[1]), None
    else:
        before, before_agreement = _before_tables()
    after_dir = Path(argv[2] if len(argv) > 2 else "results/default")
    after = pd.read_csv(after_dir / "tables" / "boundary.csv")
    rel_before = (before["tau_sim"] - before["tau_star"]) / before["tau_star"]
    rel_after = (after["tau_sim"] - after["tau_star"]) / after["tau_star"]
    labels = load_survey(after_dir, columns=["label"])["label"]
    undetermined_after = float((labels == "undetermined").mean())
    rows = [("tau* relative error, median", np.median(np.abs(rel_before)),
             np.median(np.abs(rel_after))),
            ("tau* relative error, worst", np.max(np.abs(rel_before)),
             np.max(np.abs(rel_after)))]
    if before_agreement is not None:
        total = before_agreement.iloc[-1]
        rows.append(("undetermined share", total["undetermined"] / total["members"],
                     undetermined_after))
    print(f"{'':34} {'before':>10} {'after':>10}")
    for name, b, a in rows:
        print(f"{name:34} {100 * b:9.3f}% {100 * a:9.3f}%")

    fig, ax = plt.subplots(figsize=(7.5, 3.6))
    x = np.arange(len(after))
    ax.semilogy(x, np.abs(rel_before), "o", ms=4, label="before: grid only, T = 200")
    ax.semilogy(x, np.abs(rel_after), "s", ms=4,
                label="after: --refine 4, growth-rate zero, T_max = 8 T")
    ax.axhline(1e-3, color="k", lw=0.8, ls="--", label="target 0.1%")
    ax.set_xlabel("row (alpha, m) of the default survey")
    ax.set_ylabel("|tau*_sim / tau* - 1|")
    ax.set_title("Default survey: simulated first loss of stability against the exact tau*")
    ax.legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, OUT)
    print(OUT)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
