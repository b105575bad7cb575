"""The heavy top with delayed dissipation, the seed's third system (its conclusion names it as
future work): equations on se(3)* (:mod:`.equations`), the linear theory of the sleeping top
by two routes (:mod:`.theory`) and an independent numpy integrator (:mod:`.reference`).

Status: the physics and its checks are here; the survey path (kernels, spec, report, preset)
waits for the state-generic kernel core of the model-packages issue.
"""
