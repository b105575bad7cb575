"""The option vocabularies the command line offers (arches, dtypes, kernel layouts, executors,
presets), in a module that imports nothing heavy (the registry's model packages declare
strings only), so ``delaymap --help`` starts without numpy,
pandas or Taichi. The modules that act on them import them from here."""

from .registry import declared  # (the model packages' declarations: strings, no imports)

# Taichi backends a run may ask for (delaymap.backend starts them).
ARCHES = ("cpu", "cuda", "vulkan", "metal")
# Floating-point types of the kernels.
DTYPES = ("float64", "float32")
# Kernel layouts (delaymap.layouts): members in SIMD lanes, or one member per thread.
LAYOUTS = ("lanes", "scalar")
# Where a survey's chunks run (delaymap.survey).
EXECUTORS = ("local", "dask")
# Shipped survey specs (delaymap/data), by preset name.
PRESETS = {"default": "default_survey.toml", "overnight": "overnight.toml",
           **declared("PRESETS")}
# The models ``delaymap simulate`` and ``delaymap theory`` offer besides the rigid body (their
# default, built in): each one's command-line module, which imports nothing heavy (its flags,
# EQUATION, THEORY_OF, REQUIRED, simulate_arguments, theory_report and theory_table).
MODEL_CLI = declared("CLI")
