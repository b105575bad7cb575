"""What every model's survey spec does the same way: :class:`SpecCore`.

A spec class (the rigid body's :class:`delaymap.spec.SurveySpec`, a model package's own)
provides its fields and grid axes; these methods give its shape, member count, hash and TOML
form the same way for every model (:class:`delaymap.spec.GridSpecMethods` adds the copies
with changes, which need the spec registry).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from typing import Any

import numpy as np

from .spec_settings import T_MAX_FACTOR


class SpecCore:
    """What every model's survey spec does the same way; a spec class provides the fields
    (its grid axes, tau first, and the settings of :func:`_settings`), ``model``,
    ``grid_axes``, ``_grid_dict()`` and ``members(member_id)``."""

    model: str
    grid_axes: tuple[str, ...]
    # Whether boundary refinement also bisects where the primary cycle starts or stops (the
    # rigid body's secondary boundary, :func:`delaymap.refine.differs`).
    refines_primary_cycle = False

    @property
    def row_columns(self) -> list[str]:
        """The member columns that name a row: every column of :meth:`members` but member_id
        and tau (members of one row differ in tau only; :mod:`delaymap.refine`)."""
        columns = self.members(np.zeros(1, dtype=np.int64)).columns
        return [c for c in columns if c not in ("member_id", "tau")]

    @property
    def shape(self) -> tuple[int, ...]:
        """Grid shape, one entry per axis of ``grid_axes`` (C order, the last fastest)."""
        return tuple(len(getattr(self, a)) for a in self.grid_axes)

    @property
    def n_members(self) -> int:
        return math.prod(self.shape)

    @property
    def horizon_max(self) -> float:
        """T_max [time]: how far members whose fate is not final are continued (T: not at
        all; see :mod:`delaymap.horizon`)."""
        return T_MAX_FACTOR * self.T if self.T_max is None else self.T_max

    def in_cone(self, member_id: np.ndarray) -> np.ndarray:
        """Whether each member starts from the grid's (eps, psi) cone of small tilts (the
        members the linear theory, the boundaries and the refinement are about): every member,
        unless the spec draws histories on the sphere (:class:`SurveySpec`)."""
        return np.ones(np.shape(member_id), dtype=bool)

    def member_tau(self) -> np.ndarray:
        """tau of every member in member_id order, shape (n_members,) (tau is the slowest
        axis)."""
        reps = self.n_members // len(self.tau)
        return np.repeat(np.asarray(self.tau, dtype=float), reps)

    def classifier_config(self):
        """The :class:`~delaymap.classify.ClassifierConfig` with this spec's overrides."""
        from .classify import ClassifierConfig

        return ClassifierConfig(**dict(self.classify))

    def _settings_dict(self) -> dict[str, dict[str, Any]]:
        run: dict[str, Any] = {"chunk_size": self.chunk_size, "refine": self.refine}
        if getattr(self, "continuation", "off") != "off":
            run.update(continuation=self.continuation,
                       continuation_stride=self.continuation_stride)
        horizon = {} if self.T_max is None else {"T_max": self.T_max}
        if self.out is not None:
            run["out"] = self.out
        return {
            "integration": {"T": self.T, "h": self.h, "dtype": self.dtype, "arch": self.arch,
                            "n_windows": self.n_windows, "n_crossings": self.n_crossings,
                            **horizon},
            "features": {"lyapunov": self.lyapunov},
            "run": run,
            "classify": dict(self.classify),
            "report": {"enabled": self.report},
        }

    def to_dict(self) -> dict[str, Any]:
        """The spec as the nested mapping a TOML file holds.

        An axis is written as {start, stop, num} when np.linspace reproduces its values
        exactly, else as the list of its values.
        """
        head = {} if self.model == "rigid_body" else {"model": self.model}
        grid, initial = self._grid_dict()
        return {**head, "grid": grid, "initial": initial, **self._settings_dict()}

    def science(self) -> dict[str, Any]:
        """What determines the results (model, grid, initial, integration, full classifier
        config)."""
        d = self.to_dict()
        # the horizon members are continued to decides their labels, set or by default
        integration = {**d["integration"], "T_max": self.horizon_max}
        science = {"grid": d["grid"], "initial": d["initial"], "integration": integration,
                   "classify": dataclasses.asdict(self.classifier_config())}
        if self.model != "rigid_body":  # rigid-body stores keep their hash
            science["model"] = self.model
        if self.lyapunov:  # only when on: stores without the switch keep their hash
            science["features"] = d["features"]
        return science

    def hash(self) -> str:
        """16 hex digits of SHA-256 over :meth:`science`: equal hashes give equal results."""
        text = json.dumps(self.science(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def to_toml(self) -> str:
        """The spec as TOML text (written by ``tomli_w``, so any string, a path with non-ASCII
        characters included, round-trips) that :func:`load_spec` reads back to an equal spec."""
        import tomli_w

        return tomli_w.dumps(self.to_dict())
