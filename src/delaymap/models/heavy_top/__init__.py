"""The heavy top with delayed dissipation, the seed's third system (its conclusion names it as
future work): equations on se(3)* (:mod:`.equations`), the kernel model and the geometry of its
state (:mod:`.model`, registered as ``heavy_top`` in :data:`delaymap.models.MODELS`), the
linear theory of the sleeping top by two routes (:mod:`.theory`, the summary ``delaymap theory
--model heavy_top`` prints :mod:`.summary`), an independent numpy integrator
(:mod:`.reference`), the top's fate names (:mod:`.fates`), the command-line flags (:mod:`.cli`)
and the one-member table of ``delaymap simulate`` (:mod:`.simulate`).
"""

# What delaymap.registry reads (strings: importing this package imports nothing).
NAME = "heavy_top"
KERNEL = "model:HEAVY_TOP"
SPEC = "spec"
REPORT = "report:write_report"
PRESETS = {"heavy-top": "preset.toml"}
CLI = "cli"
MEMBERS = "simulate:one_member"
FATES = "fates:top_fates"
CONTRACT = "contract:case"
STEP = "theory:max_step"
ABSCISSA = "theory:member_abscissa"
