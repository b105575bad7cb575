"""The survey spec of the regularised variant: ``model = "landau_lifshitz_regularised"``.

The same grid keys, checks and members as the Landau-Lifshitz spec
(:mod:`delaymap.models.landau_lifshitz.spec`); only the model integrated differs (its hash
too: the spec's ``model`` is part of what determines the results).
"""

from __future__ import annotations

import dataclasses
from typing import Any

from ..landau_lifshitz import spec as paper

GRID_KEYS = paper.GRID_KEYS


@dataclasses.dataclass(frozen=True)
class RegularisedSpec(paper.LandauLifshitzSpec):
    """A validated survey of the regularised variant (fields as the Landau-Lifshitz spec's)."""

    model = "landau_lifshitz_regularised"


def build_spec(tables: dict[str, dict], settings: dict[str, Any]) -> RegularisedSpec:
    """Validate as the Landau-Lifshitz spec does, for the regularised model.

    Raises:
        DelaymapInputError: naming the field, the value and what is allowed.
    """
    spec = paper.build_spec(tables, settings)
    return RegularisedSpec(**{f.name: getattr(spec, f.name) for f in dataclasses.fields(spec)})
