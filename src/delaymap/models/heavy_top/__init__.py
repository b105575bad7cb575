"""The heavy top with delayed dissipation, the seed's third system (its conclusion names it as
future work): equations on se(3)* (:mod:`.equations`), the kernel model and the geometry of its
state (:mod:`.model`, registered as ``heavy_top`` in :data:`delaymap.models.MODELS`), the
linear theory of the sleeping top by two routes (:mod:`.theory`) and an independent numpy
integrator (:mod:`.reference`).
"""

# What delaymap.registry reads (strings: importing this package imports nothing).
NAME = "heavy_top"
KERNEL = "model:HEAVY_TOP"
SPEC = "spec"
REPORT = "report:write_report"
PRESETS = {"heavy-top": "preset.toml"}
CONTRACT = "contract:case"
STEP = "theory:max_step"
ABSCISSA = "theory:member_abscissa"
