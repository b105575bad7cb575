"""The Landau-Lifshitz equation with delayed damping, eq. (2.4) of the seed paper: the kernel
model and the geometry of its state (:mod:`.model`, registered as ``landau_lifshitz`` in
:data:`delaymap.models.MODELS`), the exact linear theory of the equilibria M = +-m B/|B|
(:mod:`.theory`, its linearisation and characteristic function :mod:`.linearisation`, the
summary ``delaymap theory --model landau_lifshitz`` prints :mod:`.summary`, the stability
figure :mod:`.theory_figures`), the survey spec (:mod:`.spec`), the report (:mod:`.report`,
its basin of the linearly stable equilibrium :mod:`.basin` and its figures :mod:`.figures`),
the command-line flags (:mod:`.cli`, argparse only), the one-member table of ``delaymap
simulate`` (:mod:`.simulate`) and the shipped spec ``preset.toml`` (``--preset
landau-lifshitz``).
"""

# What delaymap.registry reads (strings: importing this package imports nothing).
NAME = "landau_lifshitz"
KERNEL = "model:LANDAU_LIFSHITZ"
SPEC = "spec"
REPORT = "report:write_ll_report"
PRESETS = {"landau-lifshitz": "preset.toml"}
CLI = "cli"
MEMBERS = "simulate:one_member"
CONTRACT = "contract:case"
STEP = "step:max_step"
ABSCISSA = "theory:member_abscissa"
