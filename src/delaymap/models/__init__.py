"""The model seam: one module per model defines everything model-specific.

A :class:`~delaymap.models.base.Model` holds the right-hand side f(M, M~) in component form
(plain arithmetic on 3-tuples, so the same function runs on numpy arrays in the reference
integrator and the theory, and is inlined into the Taichi kernels of both layouts), its
tangent map (the Jacobians in M and in M~ applied to a direction), its per-member kernel
parameters, its equilibria and observables. The kernels' scheme never names a model.
"""

from .base import Model
from .heavy_top.model import HEAVY_TOP
from .landau_lifshitz import LANDAU_LIFSHITZ
from .ll_regularised.model import LL_REGULARISED
from .rigid_body import RIGID_BODY

MODELS = {RIGID_BODY.name: RIGID_BODY, LANDAU_LIFSHITZ.name: LANDAU_LIFSHITZ,
          HEAVY_TOP.name: HEAVY_TOP, LL_REGULARISED.name: LL_REGULARISED}

__all__ = ["MODELS", "RIGID_BODY", "Model"]
