"""The survey spec of the heavy top with delay: ``model = "heavy_top"``.

A spec file of this model has the top-level key ``model`` and its own grid keys::

    model = "heavy_top"
    [grid]
    tau = {start = 0.0, stop = 1.5, num = 61}    # [time]
    alpha = [0.1, 0.2]                           # delayed dissipation (> 0)
    inertia = [[0.5, 0.5, 0.8], [0.5, 0.45, 0.8]] # (I1, I2, I3) > 0 [mass length^2]
    c = [1.0, -1.0]                              # M g l [energy]: > 0 upright, < 0 hanging
    m = 3.0                                      # spin M . Gamma = m > 0 [angular momentum]
    [initial]
    eps = 0.05                                   # tilt of the history [rad]
    [integration]
    T = 200.0

The equilibrium under study is the top spinning about its figure axis e3 with the figure axis
vertical (Gamma = e3, M = m e3): standing up (the sleeping top) for c > 0, hanging straight
down for c < 0. Members are the Cartesian product of :data:`GRID_AXES` (C order, psi fastest).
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
from .theory import MAX_RATE_STEP

# Grid axes in member_id order (C order: psi varies fastest); tau must stay first.
GRID_AXES = ("tau", "alpha", "inertia", "c", "m", "eps", "psi")
# The spec's grid section: allowed keys, required keys, defaults.
GRID_KEYS = (("tau", "alpha", "inertia", "c", "m"), ("tau", "alpha", "inertia", "c", "m"), {})
# The step control (the model's step bound, .theory.max_step) shrinks a member's step to
# MAX_RATE_STEP / rate, by at most MAX_SHRINK times: a spec whose h is further off than that
# for its fastest member (on the time scales of the grid's extremes) is refused.


@dataclass(frozen=True)
class HeavyTopSpec(GridSpecMethods):
    """A validated heavy-top survey: grid axes (tuples of distinct values) and settings.

    tau [time] >= 0, alpha > 0, inertia: triples (I1, I2, I3) > 0 [mass length^2], c [energy]
    (M g l; its sign says whether the equilibrium stands up or hangs), m > 0 [angular
    momentum], eps, psi [rad]; the settings as in :class:`~delaymap.spec.SurveySpec`.
    """

    tau: tuple[float, ...]
    alpha: tuple[float, ...]
    inertia: tuple[tuple[float, float, float], ...]
    c: tuple[float, ...]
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

    model = "heavy_top"
    grid_axes = GRID_AXES
    member_axes = GRID_AXES  # the grid axes' names in the members table (xarray dims)

    def members(self, member_id: np.ndarray | None = None) -> pd.DataFrame:
        """Members as a DataFrame: member_id, tau, alpha, I1, I2, I3, c, m, eps, psi.

        Args:
            member_id: integer array of positions in the grid (default: all, in order).
        """
        ids = (np.arange(self.n_members, dtype=np.int64) if member_id is None
               else np.asarray(member_id, dtype=np.int64))
        idx = dict(zip(GRID_AXES, np.unravel_index(ids, self.shape), strict=True))
        inertia = np.asarray(self.inertia, dtype=float)[idx["inertia"]]
        cols = {"member_id": ids, "tau": np.asarray(self.tau)[idx["tau"]],
                "alpha": np.asarray(self.alpha)[idx["alpha"]],
                "I1": inertia[:, 0], "I2": inertia[:, 1], "I3": inertia[:, 2],
                "c": np.asarray(self.c)[idx["c"]], "m": np.asarray(self.m)[idx["m"]],
                "eps": np.asarray(self.eps)[idx["eps"]], "psi": np.asarray(self.psi)[idx["psi"]]}
        return pd.DataFrame(cols)

    def _grid_dict(self) -> tuple[dict[str, Any], dict[str, Any]]:
        grid = {name: axis_dict(getattr(self, name)) for name in ("tau", "alpha", "c", "m")}
        grid["inertia"] = [list(t) for t in self.inertia]
        return grid, {"eps": axis_dict(self.eps), "psi": axis_dict(self.psi)}


def _inertia_axis(value: Any) -> tuple[tuple[float, float, float], ...]:
    """grid.inertia: a triple or a list of triples, each > 0, finite, distinct."""
    items = value if value and isinstance(value[0], (list, tuple)) else [value]
    out = []
    for item in items:
        if (not isinstance(item, (list, tuple)) or len(item) != 3
                or not all(isinstance(x, (int, float)) and not isinstance(x, bool)
                           and math.isfinite(x) and x > 0 for x in item)):
            raise bad_value("grid.inertia", item, "triples (I1, I2, I3) of finite numbers > 0")
        out.append(tuple(float(x) for x in item))
    if len(set(out)) != len(out):
        raise bad_value("grid.inertia", value, "distinct triples")
    return tuple(out)


def build_spec(tables: dict[str, dict], settings: dict[str, Any]) -> HeavyTopSpec:
    """Validate the grid and initial sections of a heavy-top spec (the settings are already
    validated by :func:`delaymap.spec_settings.shared_settings`).

    Raises:
        DelaymapInputError: naming the field, the value and what is allowed.
    """
    grid, ini = tables["grid"], tables["initial"]
    inertia = _inertia_axis(grid["inertia"])
    raw = {name: grid[name] for name in ("tau", "alpha", "c", "m")}
    raw.update(eps=ini["eps"], psi=ini["psi"])
    names = {k: f"grid.{k}" for k in ("tau", "alpha", "c", "m")}
    names.update(eps="initial.eps", psi="initial.psi")
    total = len(inertia) * math.prod(axis_size(raw[k], names[k]) for k in raw)
    if total > MAX_MEMBERS:
        raise bad_value("grid", f"{total} members", f"at most {MAX_MEMBERS} (split the survey)")
    axes = {k: grid_axis(raw[k], names[k]) for k in raw}
    T, h = settings["T"], settings["h"]
    check_delays(axes["tau"], T, h)
    perturbation(axes["eps"], "initial.eps")
    if min(axes["alpha"]) <= 0:
        raise bad_value("grid.alpha", min(axes["alpha"]), "> 0 (the delayed dissipation)")
    if min(axes["m"]) <= 0 or max(axes["m"]) > MAX_M:
        bad = min(axes["m"]) if min(axes["m"]) <= 0 else max(axes["m"])
        raise bad_value("grid.m", bad, f"> 0 and <= {MAX_M:g}")
    i_min = min(min(t) for t in inertia)
    m_max, c_max = max(axes["m"]), max(abs(c) for c in axes["c"])
    rate = (m_max / i_min + math.sqrt(c_max / i_min)) * (1.0 + max(axes["alpha"]) * m_max)
    if h * rate > MAX_RATE_STEP * MAX_SHRINK:
        raise bad_value("integration.h", h, f"<= {MAX_RATE_STEP * MAX_SHRINK / rate:.3g} (h "
                        f"(m / I_min + sqrt(|c| / I_min)) (1 + alpha m) <= "
                        f"{MAX_RATE_STEP * MAX_SHRINK:g} for the fastest member: the step "
                        f"control shrinks a step at most {MAX_SHRINK:g} times to resolve the "
                        f"spin and the nutation)")
    return HeavyTopSpec(tau=axes["tau"], alpha=axes["alpha"], inertia=inertia, c=axes["c"],
                        m=axes["m"], eps=axes["eps"], psi=axes["psi"], **settings)
