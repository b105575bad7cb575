"""A regularised Landau-Lifshitz equation with delay: NOT the seed paper's (2.4).

dM/dt = gamma M x B + lambda / |M|^2 M x (M~ x B): (2.4) without its 1 / cos theta factor. It
has the same linear stability map as (2.4) and no finite-time singularity, and past the first
Hopf point it has stable precession cones (rotating waves). The kernel model is in
:mod:`.model` (registered as ``landau_lifshitz_regularised`` in
:data:`delaymap.models.MODELS`), its theory (linear map, rotating waves by two routes) in
:mod:`.theory`, the summary ``delaymap theory --model landau_lifshitz_regularised`` prints in
:mod:`.summary`, its command-line module :mod:`.cli` (the flags of (2.4)) and the one-member
table of ``delaymap simulate`` in :mod:`.simulate`.
"""

# What delaymap.registry reads (strings: importing this package imports nothing).
NAME = "landau_lifshitz_regularised"
KERNEL = "model:LL_REGULARISED"
SPEC = "spec"
REPORT = "report:write_report"
PRESETS = {"landau-lifshitz-regularised": "preset.toml"}
CLI = "cli"
MEMBERS = "simulate:one_member"
CONTRACT = "contract:case"
STEP = "theory:max_step"
ABSCISSA = "theory:member_abscissa"
