"""The survey spec of the Landau-Lifshitz equation with delay (2.4): ``model = "landau_lifshitz"``.

A spec file of this model has the top-level key ``model`` and its own grid keys::

    model = "landau_lifshitz"
    [grid]
    tau = {start = 0.0, stop = 8.0, num = 161}   # [time]
    lambda = [-0.1, -0.3]                        # delayed damping (any sign but 0)
    B = [0.5, 1.0]                               # |B| > 0 [field]
    branch = [-1, 1]                             # +1: M parallel to B, -1: antiparallel
    gamma = 1.0                                  # precession (default 1)
    m = 1.0                                      # |M| > 0 (default 1)
    [initial]                                    # as for the rigid body, and every
    eps = 0.05                                   # other section too
    [integration]
    T = 200.0

B enters through its magnitude and the branch: (2.4) is equivariant under rotations, so B's
direction is immaterial, and the members convention of :mod:`delaymap.models.landau_lifshitz.model`
puts B = branch |B| e1 so that the equilibrium under study is m e1 (the kernels' axis).
Members are the Cartesian product of :data:`LL_GRID_AXES` (C order, psi fastest).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from ...errors import bad_value
from ...spec import MAX_M, MAX_MEMBERS, GridSpecMethods
from ...spec_fields import axis_dict, axis_size, check_delays, grid_axis
from ...stepcontrol import MAX_SHRINK
from ...validation import perturbation
from .step import MAX_RATE_STEP

# Grid axes in member_id order (C order: psi varies fastest); tau must stay first.
LL_GRID_AXES = ("tau", "gamma", "lambda", "B", "branch", "m", "eps", "psi")
# The spec's grid section: allowed keys, required keys, defaults.
GRID_KEYS = (("tau", "gamma", "lambda", "B", "branch", "m"), ("tau", "lambda", "B"),
             {"gamma": 1.0, "branch": [-1.0, 1.0], "m": 1.0})
# The step control (the model's step bound, .step) shrinks a member's step to
# MAX_RATE_STEP / (|gamma| |B| + |lambda| |B| / m), by at most MAX_SHRINK times: a spec whose h
# is further off than that for its fastest member is refused.


@dataclass(frozen=True)
class LandauLifshitzSpec(GridSpecMethods):
    """A validated Landau-Lifshitz survey: grid axes (tuples of distinct values) and settings.

    tau [time] >= 0, gamma [1/(time field)], lam = lambda (!= 0), B = |B| > 0 [field],
    branch: +1 / -1 (M parallel / antiparallel to B), m = |M| > 0, eps, psi [rad]; the
    settings as in :class:`~delaymap.spec.SurveySpec`.
    """

    tau: tuple[float, ...]
    gamma: tuple[float, ...]
    lam: tuple[float, ...]
    B: tuple[float, ...]
    branch: tuple[float, ...]
    m: tuple[float, ...]
    eps: tuple[float, ...]
    psi: tuple[float, ...]
    T: float
    h: float
    dtype: str = "float64"
    arch: str = "cpu"
    n_windows: int = 40
    n_crossings: int = 16
    T_max: float | None = None
    lyapunov: bool = False
    chunk_size: int = 4096
    out: str | None = None
    classify: tuple[tuple[str, Any], ...] = ()
    report: bool = True
    refine: int = 0

    model = "landau_lifshitz"
    grid_axes = ("tau", "gamma", "lam", "B", "branch", "m", "eps", "psi")
    member_axes = LL_GRID_AXES  # the grid axes' names in the members table

    def members(self, member_id: np.ndarray | None = None) -> pd.DataFrame:
        """Members as a DataFrame: member_id and the columns of :data:`LL_GRID_AXES`.

        Args:
            member_id: integer array of positions in the grid (default: all, in order).
        """
        ids = (np.arange(self.n_members, dtype=np.int64) if member_id is None
               else np.asarray(member_id, dtype=np.int64))
        idx = np.unravel_index(ids, self.shape)
        cols = {"member_id": ids}
        for name, attr, k in zip(LL_GRID_AXES, self.grid_axes, idx, strict=True):
            cols[name] = np.asarray(getattr(self, attr), dtype=float)[k]
        return pd.DataFrame(cols)

    def _grid_dict(self) -> tuple[dict[str, Any], dict[str, Any]]:
        grid = {name: axis_dict(getattr(self, attr))
                for name, attr in zip(LL_GRID_AXES[:6], self.grid_axes[:6], strict=True)}
        return grid, {"eps": axis_dict(self.eps), "psi": axis_dict(self.psi)}


def build_spec(tables: dict[str, dict], settings: dict[str, Any]) -> LandauLifshitzSpec:
    """Validate the grid and initial sections of a Landau-Lifshitz spec (the settings are
    already validated by :func:`delaymap.spec_settings.shared_settings`).

    Raises:
        DelaymapInputError: naming the field, the value and what is allowed.
    """
    grid, ini = tables["grid"], tables["initial"]
    raw = {name: grid[name] for name in LL_GRID_AXES[:6]}
    raw.update(eps=ini["eps"], psi=ini["psi"])
    names = {k: f"grid.{k}" for k in LL_GRID_AXES[:6]}
    names.update(eps="initial.eps", psi="initial.psi")
    total = math.prod(axis_size(raw[k], names[k]) for k in LL_GRID_AXES)
    if total > MAX_MEMBERS:
        raise bad_value("grid", f"{total} members", f"at most {MAX_MEMBERS} (split the survey)")
    axes = {k: grid_axis(raw[k], names[k]) for k in LL_GRID_AXES}
    T, h = settings["T"], settings["h"]
    check_delays(axes["tau"], T, h)
    perturbation(axes["eps"], "initial.eps")
    if 0.0 in axes["lambda"]:
        raise bad_value("grid.lambda", 0.0, "non-zero (lambda = 0 leaves no damping: the "
                        "precession is neutral at every delay)")
    if min(axes["B"]) <= 0:
        raise bad_value("grid.B", min(axes["B"]), "> 0 (|B|; its direction is immaterial)")
    bad_branch = [b for b in axes["branch"] if b not in (-1.0, 1.0)]
    if bad_branch:
        raise bad_value("grid.branch", bad_branch[0], "+1 (M parallel to B) or -1 "
                        "(antiparallel)")
    if min(axes["m"]) <= 0 or max(axes["m"]) > MAX_M:
        bad = min(axes["m"]) if min(axes["m"]) <= 0 else max(axes["m"])
        raise bad_value("grid.m", bad, f"> 0 and <= {MAX_M:g}")
    rate = max(abs(g) for g in axes["gamma"]) * max(axes["B"]) + (
        max(abs(x) for x in axes["lambda"]) * max(axes["B"]) / min(axes["m"]))
    if h * rate > MAX_RATE_STEP * MAX_SHRINK:
        raise bad_value("integration.h", h, f"<= {MAX_RATE_STEP * MAX_SHRINK / rate:.3g} (h "
                        f"(|gamma| |B| + |lambda| |B| / m) <= {MAX_RATE_STEP * MAX_SHRINK:g} for "
                        f"the fastest member: the step control shrinks a step at most "
                        f"{MAX_SHRINK:g} times to resolve the precession and the damping)")
    return LandauLifshitzSpec(
        tau=axes["tau"], gamma=axes["gamma"], lam=axes["lambda"], B=axes["B"],
        branch=axes["branch"], m=axes["m"], eps=axes["eps"], psi=axes["psi"], **settings,
    )
