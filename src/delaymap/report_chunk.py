"""What one chunk adds to a :class:`~delaymap.report_data.SurveyDigest` beyond the agreement
counts: every member's attractor family (sphere-drawn histories included), and, for the
cone's members, fate codes and counts, exponents, step-limited and other-axis members; and the
name-to-code table the digests grow chunk by chunk (:func:`name_codes`).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

# The suffix of a fate that was still open at T_max (fate_converged false): the report shows
# the last block's name with it, counts it apart and draws no boundary through it.
NOT_FINAL = " (not final)"
# Rows kept of the step-limited and other-axis lists (the counts are complete).
LIST_MAX_ROWS = 50


def name_codes(known: list[str], names) -> np.ndarray:
    """Codes (int64) of ``names`` (strings, shape (n,)) as indices into ``known``; names not
    in it yet are appended to it (a code table that grows chunk by chunk)."""
    uniq, inv = np.unique(np.asarray(names, dtype=str), return_inverse=True)
    for name in uniq:
        if name not in known:
            known.append(str(name))
    return np.array([known.index(u) for u in uniq], dtype=np.int64)[inv]


def digest_families(digest, chunk: pd.DataFrame) -> None:
    """The attractor family of every member of a chunk, sphere-drawn histories included
    (:func:`delaymap.basins.attractor_family`: mirror images alike; open or no fate:
    unsettled), as codes into ``digest.families``."""
    from .basins import attractor_family

    fate = chunk["fate"].astype(str).to_numpy()
    final = (chunk["fate_converged"].to_numpy(dtype=bool) if "fate_converged" in chunk
             else np.ones(len(chunk), dtype=bool))
    pairs, inverse = np.unique(np.char.add(fate.astype(str), np.where(final, "|1", "|0")),
                               return_inverse=True)
    names = [attractor_family(p[:-2], p.endswith("|1")) for p in pairs]
    codes = name_codes(digest.families, names)
    digest.family_codes[chunk["member_id"].to_numpy()] = codes[inverse].astype(np.int16)


def digest_extras(digest, chunk: pd.DataFrame) -> None:
    """Fate codes and counts, exponents, step-limited and other-axis members of one chunk."""
    from .report_agreement import ROW_KEYS
    from .theory import axis_theory

    ids = chunk["member_id"].to_numpy()
    fate = chunk["fate"].astype(str).to_numpy()
    digest.fate_codes[ids] = digest.fate_code(fate)
    keyed = chunk[ROW_KEYS].assign(fate=fate).value_counts()
    for key, n in keyed.items():
        k = (tuple(key[:-1]), key[-1])
        digest.fate_counts[k] = digest.fate_counts.get(k, 0) + int(n)
    if "lyapunov1" in chunk:
        if digest.lyapunov is None:
            digest.lyapunov = np.full((digest.spec.n_members, 2), np.nan, dtype=np.float32)
        digest.lyapunov[ids, 0] = chunk["lyapunov1"].to_numpy(float)
        digest.lyapunov[ids, 1] = chunk["lyapunov2"].to_numpy(float)
    if "step_limited" in chunk:
        lim = chunk[chunk["step_limited"].astype(bool)]
        digest.step_limited += len(lim)
        room = LIST_MAX_ROWS - sum(len(r) for r in digest.step_limited_rows)
        if room > 0 and len(lim):
            cols = ["member_id", "tau", "alpha", "m", "I1", "I2", "I3", "eps", "psi"]
            cols += ["h_member"] if "h_member" in lim else []
            digest.step_limited_rows.append(lim[cols + ["label", "fate"]].head(room))
    at_rest = (chunk["label"].astype(str).to_numpy() == "divergent") & np.char.startswith(
        fate.astype(str), "equilibrium ") & (fate != "equilibrium +e1") & ~np.char.endswith(
        fate.astype(str), NOT_FINAL)
    if at_rest.any():
        sel = chunk[at_rest].reset_index(drop=True)
        axis = sel["fate"].astype(str).str[-1].astype(int).to_numpy()
        th = axis_theory(sel["tau"].to_numpy(), sel["alpha"].to_numpy(), sel["m"].to_numpy(),
                         sel["I1"].to_numpy(), sel["I2"].to_numpy(), sel["I3"].to_numpy(),
                         axis)
        joined = pd.concat([sel[["member_id", "tau", "alpha", "m", "I1", "I2", "I3", "eps",
                                 "psi", "fate"]], th[["axis", "spectral_abscissa",
                                                      "predicted_stable", "tau_star"]]], axis=1)
        for (f, a), g in joined.groupby(["fate", "axis"]):
            n_all, n_ok = digest.axis_counts.get((f, int(a)), (0, 0))
            digest.axis_counts[(f, int(a))] = (n_all + len(g),
                                               n_ok + int(g["predicted_stable"].sum()))
        room = LIST_MAX_ROWS - sum(len(r) for r in digest.axis_rows)
        if room > 0:
            digest.axis_rows.append(joined.head(room))
