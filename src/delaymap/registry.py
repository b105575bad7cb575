"""The one list of the models besides the rigid body (the engine's default, built in).

Each entry of :data:`MODEL_PACKAGES` is a model package whose ``__init__`` declares, as strings
(it imports nothing, so the command line's parser stays light), with modules relative to the
package:

- ``NAME``: the model's key (``model = "..."`` in a spec, ``--model`` on the command line);
- ``KERNEL``: "module:ATTRIBUTE" of its kernel :class:`~delaymap.models.base.Model`;
- ``SPEC``: the module with its ``GRID_KEYS`` and ``build_spec`` (contract rule 8);
- ``REPORT``: "module:function" writing its report (contract rule 11);
- ``PRESETS``: {preset name: file in the package};
- ``CLI`` (optional): its command-line module (the flags of ``simulate`` and ``theory``);
- ``MEMBERS`` (optional): "module:function" of ``simulate``'s one-member table;
- ``FATES`` (optional): "module:function" of the model's own fate names for classified rows
  (read by ``simulate.MODEL_FATES``);
- ``CONTRACT``: "module:function" giving its case of the contract suite (a members table,
  the index of a member stable at its delay, that member's exact spectral abscissa);
- ``STEP``: "module:function" of its step bound (contract rule 12, read by
  ``stepcontrol.MAX_STEPS``);
- ``ABSCISSA``: "module:function" of its members' exact spectral abscissae (rule 13, read by
  ``classify.ABSCISSAE``);
- ``UNSTABLE_REST`` (optional): "module:function" naming the members at rest on an unstable
  equilibrium (rule 14, read by ``horizon.UNSTABLE_RESTS``).

The tables the engine reads (``models.MODELS``, ``spec.SPEC_MODELS``, ``report.MODEL_REPORTS``,
``choices.PRESETS``, ``choices.MODEL_CLI``, ``simulate.MODEL_MEMBERS``, ``simulate.MODEL_FATES``,
``stepcontrol.MAX_STEPS``, ``classify.ABSCISSAE``, ``horizon.UNSTABLE_RESTS``) are derived
from it: a model is its folder and one line here (and its package in pyproject.toml's list).
"""

from __future__ import annotations

import functools
import importlib

MODEL_PACKAGES = (
    "delaymap.models.landau_lifshitz",
    "delaymap.models.ll_regularised",
    "delaymap.models.heavy_top",
)


@functools.cache
def declared(key: str) -> dict[str, str]:
    """{model name: the package's ``key`` declaration made absolute} for every package that
    declares ``key`` (``PRESETS``: {preset name: "package:file"} over all packages)."""
    out: dict[str, str] = {}
    for package in MODEL_PACKAGES:
        decl = importlib.import_module(package)
        value = getattr(decl, key, None)
        if value is None:
            continue
        if key == "PRESETS":
            out.update({name: f"{package}:{file}" for name, file in value.items()})
        else:
            out[decl.NAME] = f"{package}.{value}"
    return out


def resolve(reference: str):
    """The object a "module:attribute" reference names (imported now)."""
    module, _, attribute = reference.partition(":")
    return getattr(importlib.import_module(module), attribute)
