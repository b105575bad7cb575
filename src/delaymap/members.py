"""Ensemble members: one row per (tau, alpha, m, I1, I2, I3, eps, psi) point, validated.

A member is one trajectory of eq. (6.6) with its own parameters. The history is constant,
``M(s) = m (cos eps, sin eps cos psi, sin eps sin psi)`` for ``s <= 0``: a perturbation of
relative size ``eps`` [rad] of the equilibrium ``M1 = (m, 0, 0)`` in the direction ``psi`` [rad].
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import pandas as pd

from .validation import bad_value, finite_array, perturbation

MEMBER_COLUMNS = ("tau", "alpha", "m", "I1", "I2", "I3", "eps", "psi")


@dataclass(frozen=True)
class Members:
    """Validated member parameters, each a float64 array of shape (n,).

    tau [time] >= 0, alpha [1/(angular momentum)] finite, m [angular momentum] > 0,
    I1, I2, I3 [moment of inertia] > 0, eps [rad] finite, psi [rad] finite.
    """

    tau: np.ndarray
    alpha: np.ndarray
    m: np.ndarray
    I1: np.ndarray
    I2: np.ndarray
    I3: np.ndarray
    eps: np.ndarray
    psi: np.ndarray

    def __len__(self) -> int:
        return int(self.tau.shape[0])

    @property
    def inertia(self) -> np.ndarray:
        """Principal moments, shape (n, 3)."""
        return np.stack([self.I1, self.I2, self.I3], axis=1)

    def initial_state(self) -> np.ndarray:
        """The constant history M(s), s <= 0, shape (n, 3)."""
        se = np.sin(self.eps)
        return self.m[:, None] * np.stack(
            [np.cos(self.eps), se * np.cos(self.psi), se * np.sin(self.psi)], axis=1
        )

    def to_frame(self) -> pd.DataFrame:
        """The members as a DataFrame with the columns :data:`MEMBER_COLUMNS`."""
        return pd.DataFrame({c: getattr(self, c) for c in MEMBER_COLUMNS})

    def take(self, index: np.ndarray) -> Members:
        """The members at ``index`` (integer array), in that order."""
        return Members(**{c: getattr(self, c)[index] for c in MEMBER_COLUMNS})


def make_members(
    data: pd.DataFrame | Mapping[str, object] | None = None,
    *,
    tau=None,
    alpha=None,
    m=None,
    inertia=None,
    eps=0.05,
    psi=0.0,
) -> Members:
    """Validate member parameters and broadcast scalars to a common length.

    Either pass ``data`` (a DataFrame or mapping with the columns tau, alpha, m, I1, I2, I3 and
    optionally eps, psi) or the keywords. ``inertia`` is a triple (shared by all members) or an
    array of shape (n, 3). Array arguments must all have the same length n; scalars broadcast.

    Raises:
        DelaymapInputError: naming the parameter and the value when anything is missing,
            mismatched in length, non-finite or out of range.
    """
    if data is not None:
        cols = {}
        for name in MEMBER_COLUMNS:
            if name in data:
                cols[name] = finite_array(data[name], name)
        missing = [c for c in ("tau", "alpha", "m", "I1", "I2", "I3") if c not in cols]
        if missing:
            raise bad_value("members", f"columns {sorted(cols)}", f"a table with {missing}")
        cols.setdefault("eps", finite_array(eps, "eps"))
        cols.setdefault("psi", finite_array(psi, "psi"))
    else:
        for name, value in (("tau", tau), ("alpha", alpha), ("m", m), ("inertia", inertia)):
            if value is None:
                raise bad_value(name, None, "given (a number or an array)")
        inertia_arr = finite_array(inertia, "inertia")
        if inertia_arr.ndim == 1 and inertia_arr.shape == (3,):
            inertia_arr = inertia_arr[None, :]
        if inertia_arr.ndim != 2 or inertia_arr.shape[1] != 3:
            raise bad_value("inertia", inertia, "a triple (I1, I2, I3) or an array of shape (n, 3)")
        cols = {
            "tau": finite_array(tau, "tau"),
            "alpha": finite_array(alpha, "alpha"),
            "m": finite_array(m, "m"),
            "I1": inertia_arr[:, 0],
            "I2": inertia_arr[:, 1],
            "I3": inertia_arr[:, 2],
            "eps": finite_array(eps, "eps"),
            "psi": finite_array(psi, "psi"),
        }
    lengths = {k: v.size for k, v in cols.items() if v.ndim > 0 and v.size != 1}
    if len(set(lengths.values())) > 1:
        raise bad_value("members", f"lengths {lengths}", "arrays of one common length")
    n = next(iter(lengths.values()), 1)
    out = {}
    for name in MEMBER_COLUMNS:
        v = cols[name].reshape(-1)
        if v.ndim != 1 or (v.size != n and v.size != 1):
            raise bad_value(name, cols[name], f"a number or an array of length {n}")
        out[name] = np.ascontiguousarray(np.broadcast_to(v, (n,)), dtype=np.float64).copy()
    _check(out["tau"] >= 0, out["tau"], "tau", ">= 0")
    _check(out["m"] > 0, out["m"], "m", "> 0")
    perturbation(out["eps"], "eps")
    for name in ("I1", "I2", "I3"):
        _check(out[name] > 0, out[name], name, "> 0 (principal moments of inertia)")
    if n == 0:
        raise bad_value("members", "0 rows", "at least one member")
    return Members(**out)


def _check(ok: np.ndarray, v: np.ndarray, name: str, allowed: str) -> None:
    if not np.all(ok):
        raise bad_value(name, float(v[~ok][0]), allowed)


@dataclass(frozen=True)
class ModelMembers:
    """Members of a model other than the rigid body (see :mod:`delaymap.models`).

    tau [time] >= 0, m > 0 (|M|), eps [rad], psi [rad]: arrays of shape (n,); ``table``: every
    column given (the model's own parameters read by its ``kernel_params``). The constant
    history is m (cos eps, sin eps cos psi, sin eps sin psi), eps away from m e1, the
    equilibrium under study in the model's members convention.
    """

    tau: np.ndarray
    m: np.ndarray
    eps: np.ndarray
    psi: np.ndarray
    table: pd.DataFrame
    inertia = None

    def __len__(self) -> int:
        return int(self.tau.shape[0])

    def initial_state(self) -> np.ndarray:
        """The constant history M(s), s <= 0, shape (n, 3)."""
        se = np.sin(self.eps)
        return self.m[:, None] * np.stack(
            [np.cos(self.eps), se * np.cos(self.psi), se * np.sin(self.psi)], axis=1
        )

    def to_frame(self) -> pd.DataFrame:
        """The members' columns as given."""
        return self.table.copy()

    def take(self, index: np.ndarray) -> ModelMembers:
        """The members at ``index`` (integer array), in that order."""
        return make_model_members(self.table.iloc[index].reset_index(drop=True))


def make_model_members(data: pd.DataFrame | Mapping[str, object]) -> ModelMembers:
    """Validate a members table for a model other than the rigid body: columns tau, m and
    optionally eps (default 0.05), psi (default 0), plus the model's parameter columns; every
    value finite, tau >= 0, m > 0, at least one row."""
    table = pd.DataFrame(dict(data)).reset_index(drop=True)
    for name in ("tau", "m"):
        if name not in table:
            raise bad_value("members", f"columns {sorted(table.columns)}", f"a table with {name}")
    table = table.assign(eps=table.get("eps", 0.05), psi=table.get("psi", 0.0))
    cols = {}
    for name in table.columns:
        cols[name] = finite_array(table[name].to_numpy(), name)
    if len(table) == 0:
        raise bad_value("members", "0 rows", "at least one member")
    _check(cols["tau"] >= 0, cols["tau"], "tau", ">= 0")
    _check(cols["m"] > 0, cols["m"], "m", "> 0")
    perturbation(cols["eps"], "eps")
    return ModelMembers(tau=cols["tau"], m=cols["m"], eps=cols["eps"], psi=cols["psi"],
                        table=table)
