"""The members of an earlier store_fates_check log, rerun with the current classifier and kernels.

    python benchmarks/recheck_fates.py LOG STORE

LOG is the printed output of ``benchmarks/store_fates_check.py`` on the survey store STORE
(logs kept in docs/benchmarks/). Every member the log names is found in STORE (by its printed
tau, alpha, m, eps, psi; the log rounds them) and integrated again through the survey's own
path (:func:`delaymap.chunking.compute_chunk` with STORE's spec: fate horizon, step halvings,
classifier). Its fate now is compared with the reference's fate in the log (the independent
integrator, which this does not rerun): "agree" (final, same family up to the body's
half-turns), "not final", or "WRONG" (final, another family). Prints each member whose fate
changed or does not agree, then the counts against the log's own verdicts.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from delaymap.attractor import fate_family
from delaymap.chunking import compute_chunk
from delaymap.spec import load_spec
from delaymap.store import load_survey

LINE = re.compile(r"tau = ([\d.e+-]+), alpha = ([\d.e+-]+), m = ([\d.e+-]+), eps = ([\d.]+), "
                  r"psi = ([\d.]+): survey '([^']+)', reference '([^']+)'.*-> (agree|DISAGREE)")
PARAMS = ["tau", "alpha", "m", "eps", "psi"]


def read_log(path: Path) -> pd.DataFrame:
    """The log's members: printed parameters, the survey's fate then, the reference's fate and
    the log's verdict."""
    rows = []
    for line in path.read_text().splitlines():
        if (hit := LINE.search(line)) is not None:
            t, a, m, e, p, then, ref, verdict = hit.groups()
            rows.append(dict(tau=float(t), alpha=float(a), m=float(m), eps=float(e), psi=float(p),
                             then=then, reference=ref, agreed=verdict == "agree"))
    return pd.DataFrame(rows)


def near(column: pd.Series, printed: float, digits: int) -> pd.Series:
    """Rows whose value prints as ``printed`` at ``digits`` significant digits (or 3 decimals
    for eps and psi, digits = 0)."""
    if digits == 0:
        return (column - printed).abs() <= 5.01e-4
    if printed == 0:
        return column.abs() < 1e-12
    unit = 10.0 ** (np.floor(np.log10(abs(printed))) - digits + 1)
    return (column - printed).abs() <= 0.501 * unit


def exact_members(log: pd.DataFrame, store: pd.DataFrame) -> pd.DataFrame:
    """The store's rows (full-precision parameters and inertia) of the log's members."""
    out = []
    for r in log.itertuples():
        sel = store[near(store["tau"], r.tau, 4) & near(store["alpha"], r.alpha, 3)
                    & near(store["m"], r.m, 3) & near(store["eps"], r.eps, 0)
                    & near(store["psi"], r.psi, 0)]
        if len(sel) > 1:  # a later refinement level or a second history at the same point
            sel = sel[sel["fate"] == r.then] if (sel["fate"] == r.then).any() else sel
        if len(sel) == 0:
            raise SystemExit(f"no member of the store prints as {r.tau}, {r.alpha}, {r.m}")
        out.append(sel.iloc[0][PARAMS + ["I1", "I2", "I3"]])
    return pd.DataFrame(out).reset_index(drop=True)


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print(__doc__.strip().splitlines()[2].strip())
        return 2
    log, root = read_log(Path(argv[0])), Path(argv[1])
    spec = load_spec(root / "survey.toml")
    table = exact_members(log, load_survey(root))
    table.insert(0, "member_id", np.arange(len(table)))
    now = compute_chunk(spec, table[["member_id", "tau", "alpha", "m", "I1", "I2", "I3", "eps",
                                     "psi"]])
    log["now"], log["final"] = now["fate"].to_numpy(), now["fate_converged"].to_numpy(bool)
    log["verdict"] = ["not final" if not fin else
                      "agree" if fate_family(f) == fate_family(ref) else "WRONG"
                      for f, fin, ref in zip(log["now"], log["final"], log["reference"],
                                             strict=True)]
    shown = log[(log["now"] != log["then"]) | (log["verdict"] != "agree")]
    with pd.option_context("display.width", 250, "display.max_rows", None):
        print(shown[["tau", "alpha", "m", "then", "now", "final", "reference", "verdict"]]
              .to_string())
    counts = pd.crosstab(log["agreed"].map({True: "agreed then", False: "disagreed then"}),
                         log["verdict"])
    print(counts.to_string())
    print(f"{len(log)} members: {int((log['verdict'] == 'agree').sum())} agree now "
          f"({int(log['agreed'].sum())} in the log), "
          f"{int((log['verdict'] == 'not final').sum())} not final, "
          f"{int((log['verdict'] == 'WRONG').sum())} final and wrong; "
          f"{int((log['now'] != log['then']).sum())} fates changed")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
