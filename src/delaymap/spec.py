"""The survey spec: a (tau, alpha, m, inertia, eps, psi) grid and how to integrate it.

A spec comes from a TOML file (see ``delaymap/data/default_survey.toml``), from CLI flags laid
over a file, or from a Python mapping of the same shape::

    [grid]
    tau = {start = 0.0, stop = 3.0, num = 121}   # or a list of values, or one number
    alpha = [0.1, 0.2, 0.3]
    m = {start = 0.5, stop = 2.5, num = 5}
    inertia = [0.8, 0.5, 0.4]                   # one triple, or a list of triples
    histories = {sphere = 64, seed = 0}         # optional: constant histories drawn on the
                                                # sphere per point, after the (eps, psi) cone
    [initial]
    eps = 0.05                                  # [rad], number, list or range
    psi = 0.0                                   # [rad], number, list or range
    [integration]
    T = 200.0                                   # final time [time]
    h = 0.01                                    # largest step [time]
    dtype = "float64"
    arch = "cpu"
    n_windows = 40
    n_crossings = 128                           # kept section crossings C (period-k up to C / 2)
    T_max = 3200.0                              # optional: members whose fate is not final run
                                                # on up to T_max (default 16 T; = T: off)
    [features]                                  # optional
    lyapunov = false                            # two largest Lyapunov exponents (float64 only)
    [run]
    chunk_size = 4096                           # most members per chunk
    refine = 0                                  # rounds of boundary bisection in tau
    continuation = "off"                        # or "up", "down", "both": follow attractors
                                                # along tau (delaymap.survey_continuation)
    continuation_stride = 1                     # every k-th delay of the grid is followed
    out = "results/default"                     # optional output directory
    [classify]                                  # optional: ClassifierConfig fields by name
    rate_tol = 0.004
    [report]
    enabled = true                              # write DIR/report.md at the end

Every field is checked (type, range, finiteness, total grid size), and so is what the later
stages need, before anything runs: every inertia triple has I1 > I2 and I1 > I3, 0 < alpha <=
MAX_ALPHA, 0 < m <= MAX_M, the step resolves the fastest rate (MAX_RATE_STEP), and every delay's
step counts fit the kernels' int32 (:func:`delaymap.plan.plan_steps`). An error names the field
(``grid.tau``), the value and what is allowed, and unknown keys get the nearest valid key.
A relative ``run.out`` in a spec file is resolved against the file's directory.
Members are the Cartesian product of the grid axes in the order of :data:`GRID_AXES`;
``member_id`` is the C-order position in that product, stable for a given spec. With
``grid.histories`` (the rigid body), every grid point (tau, alpha, m, inertia) holds
H = len(eps) len(psi) + sphere histories: first the (eps, psi) cone in C order, then the
sphere-drawn constant histories (:func:`delaymap.basins.sphere_histories`, seeded);
``member_id = point * H + history``, so a spec without sphere histories keeps its ids.
"""

from __future__ import annotations

import dataclasses
import importlib
import os
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .basins import MAX_HISTORIES, sphere_histories
from .choices import PRESETS
from .errors import bad_value
from .registry import declared
from .spec_fields import axis_dict, axis_size, check_delays, grid_axis, inertia_axis
from .spec_methods import SpecCore
from .spec_settings import SECTIONS, read_tables, shared_settings
from .validation import momentum, perturbation

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

# Grid axes in member_id order (C order: psi varies fastest).
GRID_AXES = ("tau", "alpha", "m", "inertia", "eps", "psi")
# Largest total grid: the driver keeps about 64 bytes per member (order, estimates), 1.3 GB here.
MAX_MEMBERS = 20_000_000
# Largest |M| and alpha: M^2 / I and alpha M^2 / I must stay far from float32 overflow.
MAX_M = 1e6
MAX_ALPHA = 1e6
# Fastest rate of the model times the step: h m / I_min * max(1, alpha m) at most this. The
# step control (delaymap.stepcontrol) shrinks a member's step to RK4's stability limit for its
# fastest rate (rotation m / I, dissipation alpha m^2 / I), but by at most MAX_SHRINK = 100:
# beyond that no step the integrator takes resolves the member.
MAX_RATE_STEP = 100.0


# The models a spec can survey (its top-level ``model`` key), the one list of them: the
# module that owns each model's spec, with its GRID_KEYS (the grid section's allowed keys,
# required keys, defaults) and its ``build_spec(tables, settings)``; imported when used (those
# modules import this one). The rigid body's spec is built here (None).
SPEC_MODELS = {"rigid_body": None, **declared("SPEC")}
_RIGID_BODY_GRID_KEYS = (SECTIONS["grid"] + ("histories",), ("tau", "alpha", "m", "inertia"),
                         {"histories": 0})


def grid_keys(model: str) -> tuple:
    """(allowed keys, required keys, defaults) of ``model``'s grid section."""
    module = SPEC_MODELS[model]
    return _RIGID_BODY_GRID_KEYS if module is None else importlib.import_module(module).GRID_KEYS


class GridSpecMethods(SpecCore):
    """What every model's survey spec does the same way (:class:`SpecCore`), and copies with
    changes."""

    def replace(self, **changes: Any):
        """A copy with ``changes`` applied (keys of any section but classify), re-validated."""
        d = self.to_dict()
        sections = {**SECTIONS, "grid": grid_keys(self.model)[0]}
        for key, value in changes.items():
            for section, keys in sections.items():
                if keys is not None and key in keys:
                    d.setdefault(section, {})[key] = value
                    break
            else:
                names = ", ".join(k for keys in sections.values() if keys for k in keys)
                raise bad_value("replace", key, f"a spec field ({names})")
        return spec_from_dict(d)


@dataclass(frozen=True)
class SurveySpec(GridSpecMethods):
    """A validated rigid-body survey: grid axes (tuples of distinct values) and run settings.

    tau [time] >= 0, alpha [1/(angular momentum)], m [angular momentum] > 0, inertia: triples
    (I1, I2, I3) > 0, eps, psi [rad]; T, h [time]; classify: ClassifierConfig overrides as
    sorted (name, value) pairs; out: output directory or None (the caller picks one);
    lyapunov: integrate the two largest Lyapunov exponents too (float64 only); refine: rounds
    of boundary bisection in tau after the grid (:mod:`delaymap.refine`; not in the hash);
    sphere_histories, history_seed: constant histories drawn on the sphere per grid point
    after the (eps, psi) cone, and their seed (:func:`delaymap.basins.sphere_histories`);
    continuation: "off", or the sweeps in tau run after the grid ("up", "down", "both":
    :mod:`delaymap.survey_continuation`; not in the hash), along every
    ``continuation_stride``-th delay.
    """

    tau: tuple[float, ...]
    alpha: tuple[float, ...]
    m: tuple[float, ...]
    inertia: tuple[tuple[float, float, float], ...]
    eps: tuple[float, ...]
    psi: tuple[float, ...]
    T: float
    h: float
    dtype: str = "float64"
    arch: str = "cpu"
    n_windows: int = 40
    n_crossings: int = 128
    T_max: float | None = None  # longest horizon of members not final; None: 16 T
    lyapunov: bool = False
    chunk_size: int = 4096
    out: str | None = None
    classify: tuple[tuple[str, Any], ...] = ()
    report: bool = True
    refine: int = 0
    continuation: str = "off"
    continuation_stride: int = 1
    sphere_histories: int = 0
    history_seed: int = 0

    model = "rigid_body"
    grid_axes = GRID_AXES
    refines_primary_cycle = True

    @property
    def point_shape(self) -> tuple[int, int, int, int]:
        """Shape of the grid points (tau, alpha, m, inertia), C order."""
        return (len(self.tau), len(self.alpha), len(self.m), len(self.inertia))

    @property
    def cone_histories(self) -> int:
        """Histories of the (eps, psi) cone per grid point: len(eps) * len(psi)."""
        return len(self.eps) * len(self.psi)

    @property
    def histories_per_point(self) -> int:
        """H: the cone's histories and the sphere-drawn ones, per grid point."""
        return self.cone_histories + self.sphere_histories

    @property
    def shape(self) -> tuple[int, ...]:
        """Grid shape: (tau, alpha, m, inertia, eps, psi), or with sphere-drawn histories
        (tau, alpha, m, inertia, history), history of length H."""
        if not self.sphere_histories:
            return (*self.point_shape, len(self.eps), len(self.psi))
        return (*self.point_shape, self.histories_per_point)

    def history_angles(self) -> tuple[np.ndarray, np.ndarray]:
        """(eps, psi) [rad] of the H histories of a grid point, shapes (H,): the cone in C
        order (psi fastest), then the sphere draws."""
        eps = np.repeat(np.asarray(self.eps, dtype=float), len(self.psi))
        psi = np.tile(np.asarray(self.psi, dtype=float), len(self.eps))
        if self.sphere_histories:
            e, p = sphere_histories(self.sphere_histories, self.history_seed)
            eps, psi = np.concatenate([eps, e]), np.concatenate([psi, p])
        return eps, psi

    def in_cone(self, member_id: np.ndarray) -> np.ndarray:
        """Whether each member (grid or refinement level) starts from the (eps, psi) cone:
        refinement members always do; shape of ``member_id``, bool."""
        ids = np.asarray(member_id, dtype=np.int64)
        return (ids >= self.n_members) | (ids % self.histories_per_point < self.cone_histories)

    def members(self, member_id: np.ndarray | None = None) -> pd.DataFrame:
        """Members as a DataFrame: member_id and the member columns (tau ... psi).

        Args:
            member_id: integer array of positions in the grid (default: all, in order).
        """
        ids = (np.arange(self.n_members, dtype=np.int64) if member_id is None
               else np.asarray(member_id, dtype=np.int64))
        point, history = np.divmod(ids, self.histories_per_point)
        idx = np.unravel_index(point, self.point_shape)
        inertia = np.asarray(self.inertia, dtype=float)[idx[3]]
        eps, psi = self.history_angles()
        return pd.DataFrame({
            "member_id": ids,
            "tau": np.asarray(self.tau)[idx[0]],
            "alpha": np.asarray(self.alpha)[idx[1]],
            "m": np.asarray(self.m)[idx[2]],
            "I1": inertia[:, 0], "I2": inertia[:, 1], "I3": inertia[:, 2],
            "eps": eps[history],
            "psi": psi[history],
        })

    def _grid_dict(self) -> tuple[dict[str, Any], dict[str, Any]]:
        grid = {"tau": axis_dict(self.tau), "alpha": axis_dict(self.alpha),
                "m": axis_dict(self.m), "inertia": [list(t) for t in self.inertia]}
        if self.sphere_histories:  # only when set: stores without it keep their hash
            grid["histories"] = {"sphere": self.sphere_histories, "seed": self.history_seed}
        return grid, {"eps": axis_dict(self.eps), "psi": axis_dict(self.psi)}


def load_spec(path: str | Path | None = None, overrides: Mapping[str, Mapping] | None = None,
              *, preset: str | None = None) -> SurveySpec:
    """Read a survey spec from a TOML file (default: the embedded default survey).

    Args:
        path: TOML file; None takes ``preset`` (default "default").
        overrides: {section: {key: value}} laid over the file before validation (CLI flags).
        preset: name of a shipped spec, one of :data:`PRESETS`; only without ``path``.

    Raises:
        DelaymapInputError: unreadable file, invalid TOML or any invalid field.
    """
    if path is not None and preset is not None:
        raise bad_value("preset", preset, "left out when a config file is given")
    if path is None:
        name = preset or "default"
        if name not in PRESETS:
            raise bad_value("preset", name, f"one of {', '.join(PRESETS)}")
        package, _, file = PRESETS[name].rpartition(":")  # "package:file", or a file in data
        text = resources.files(package or "delaymap.data").joinpath(file).read_text()
        where = f"preset {name}"
    else:
        from .outdir import regular_or_absent

        if not regular_or_absent(path, "config"):
            raise bad_value("config", str(path), "an existing, readable TOML spec file")
        try:
            text = Path(path).read_text()
        except (OSError, UnicodeDecodeError) as exc:
            raise bad_value("config", str(path), f"a readable TOML file ({exc})") from None
        where = str(path)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise bad_value("config", where, f"valid TOML ({exc})") from None
    for section, table in (overrides or {}).items():
        existing = data.setdefault(section, {})
        if isinstance(existing, dict):  # else spec_from_dict reports the bad section
            existing.update(table)
    spec = spec_from_dict(data)
    if path is not None and spec.out is not None and not os.path.isabs(spec.out):
        # a spec file's run.out is relative to the file, wherever the command runs
        base = Path(os.path.abspath(path)).parent
        spec = dataclasses.replace(spec, out=os.path.normpath(base / spec.out))
    return spec


def spec_from_dict(data: Any) -> SurveySpec:
    """Validate a nested mapping (the TOML shape) into a survey spec.

    The top-level key ``model`` (default "rigid_body") picks the model (one of
    :data:`SPEC_MODELS`): "rigid_body" gives a :class:`SurveySpec`, another model the spec of
    its module (its own grid keys, its own spec class built on :class:`GridSpecMethods`).

    Raises:
        DelaymapInputError: on any invalid, missing or unknown field, naming it.
    """
    if not isinstance(data, Mapping):
        raise bad_value("config", type(data).__name__, "a table of sections")
    model = data.get("model", "rigid_body")
    if model not in SPEC_MODELS:
        raise bad_value("model", model, f"one of {', '.join(map(repr, SPEC_MODELS))}")
    tables = read_tables({k: v for k, v in data.items() if k != "model"}, grid_keys(model))
    settings = shared_settings(tables)
    if SPEC_MODELS[model] is not None:
        settings.pop("continuation_stride")
        if settings.pop("continuation") != "off":
            raise bad_value("run.continuation", tables["run"]["continuation"],
                            f"'off' for model {model!r} (continuation in tau follows the "
                            f"rigid body's attractors only)")
        return importlib.import_module(SPEC_MODELS[model]).build_spec(tables, settings)
    T, h = settings["T"], settings["h"]
    grid, ini = tables["grid"], tables["initial"]

    sizes = {}
    raw = {"tau": grid["tau"], "alpha": grid["alpha"], "m": grid["m"],
           "eps": ini["eps"], "psi": ini["psi"]}
    names = {"tau": "grid.tau", "alpha": "grid.alpha", "m": "grid.m",
             "eps": "initial.eps", "psi": "initial.psi"}
    for axis, value in raw.items():
        sizes[axis] = axis_size(value, names[axis])
    inertia = inertia_axis(grid["inertia"])
    n_sphere, seed = history_axis(grid["histories"])
    points = sizes["tau"] * sizes["alpha"] * sizes["m"] * len(inertia)
    total = points * (sizes["eps"] * sizes["psi"] + n_sphere)
    if total > MAX_MEMBERS:
        raise bad_value("grid", f"{total} members", f"at most {MAX_MEMBERS} (split the survey)")
    axes = {axis: grid_axis(raw[axis], names[axis]) for axis in raw}
    check_delays(axes["tau"], T, h)
    if min(axes["m"]) <= 0:
        raise bad_value("grid.m", min(axes["m"]), "> 0")
    perturbation(axes["eps"], "initial.eps")
    momentum(axes["m"], "grid.m", max(max(t) for t in inertia), T)
    if max(axes["m"]) > MAX_M:
        raise bad_value("grid.m", max(axes["m"]), f"<= {MAX_M:g}")
    if min(axes["alpha"]) <= 0 or max(axes["alpha"]) > MAX_ALPHA:
        bad = min(axes["alpha"]) if min(axes["alpha"]) <= 0 else max(axes["alpha"])
        raise bad_value("grid.alpha", bad, f"> 0 and <= {MAX_ALPHA:g} (dissipation: the "
                        f"theory needs M1 asymptotically stable at tau = 0)")
    i_min = min(min(t) for t in inertia)
    m_max = max(axes["m"])
    rate_step = h * m_max / i_min * max(1.0, max(axes["alpha"]) * m_max)
    if rate_step > MAX_RATE_STEP:
        raise bad_value("integration.h", h, f"<= {h * MAX_RATE_STEP / rate_step:.3g} for "
                        f"m = {m_max:g}, alpha = {max(axes['alpha']):g}, I_min = {i_min:g} "
                        f"(h m / I_min * max(1, alpha m) <= {MAX_RATE_STEP:g}: the RK4 step, "
                        f"shrunk at most 100 times by the step control, must resolve the "
                        f"fastest rate)")

    return SurveySpec(
        tau=axes["tau"], alpha=axes["alpha"], m=axes["m"], inertia=inertia,
        eps=axes["eps"], psi=axes["psi"], sphere_histories=n_sphere, history_seed=seed,
        **settings,
    )


def history_axis(value: Any) -> tuple[int, int]:
    """(sphere histories per grid point, seed) from ``grid.histories``: an integer N, or a
    table {sphere = N, seed = S} (seed default 0); N in [0, MAX_HISTORIES], S >= 0."""
    from .spec_fields import check_key, integer

    if isinstance(value, Mapping):
        for key in value:
            check_key(key, ["sphere", "seed"], "grid.histories")
        if "sphere" not in value:
            raise bad_value("grid.histories.sphere", None, "given (histories drawn on the "
                            "sphere per grid point)")
        n = integer(value["sphere"], "grid.histories.sphere", 0, MAX_HISTORIES)
        return n, integer(value.get("seed", 0), "grid.histories.seed", 0, 2**63 - 1)
    return integer(value, "grid.histories", 0, MAX_HISTORIES), 0


