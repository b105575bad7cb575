"""The model seam: one module per model defines everything model-specific.

A :class:`~delaymap.models.base.Model` holds the right-hand side f(M, M~) in component form
(plain arithmetic on 3-tuples, so the same function runs on numpy arrays in the reference
integrator and the theory, and is inlined into the Taichi kernels of both layouts), its
tangent map (the Jacobians in M and in M~ applied to a direction), its per-member kernel
parameters, its equilibria and observables. The kernels' scheme never names a model.
"""

from __future__ import annotations

import importlib

# Public name -> the submodule that defines it, imported when first used (PEP 562): a light
# submodule (a model's cli.py, argparse only) imports without numpy.
_EXPORTS = {"Model": "base", "RIGID_BODY": "rigid_body"}

__all__ = ["MODELS", "RIGID_BODY", "Model"]


def _registry() -> dict:
    """The kernel models by name: the rigid body and every package of delaymap.registry."""
    from ..registry import declared, resolve
    from .rigid_body import RIGID_BODY

    return {RIGID_BODY.name: RIGID_BODY,
            **{name: resolve(ref) for name, ref in declared("KERNEL").items()}}


def __getattr__(name: str):
    if name == "MODELS":
        value = _registry()
    elif name in _EXPORTS:
        value = getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    globals()[name] = value  # later lookups skip this function
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
